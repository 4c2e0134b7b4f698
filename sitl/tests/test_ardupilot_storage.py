"""What ArduPilot's storage keeps of an item (AP_Mission's conversions), over
loopback for the read-back and on its own for the upload checks."""

import math

from gcs import M, Item
from sortie_sitl import storage_ardupilot
from sortie_sitl.mission import MissionItem

LAT, LON = round(-35.36e7), round(149.16e7)


def _mi(command, frame=3, p=(0.0, 0.0, 0.0, 0.0), x=LAT, y=LON, z=100.0):
    return MissionItem(1, frame, command, 0, 1, *p, x, y, z, 0)


def test_readback_keeps_only_what_the_15_byte_command_holds(start_mock):
    mock, gcs = start_mock()
    items = [
        Item(0, 0, 16, LAT, LON, 584.0),
        Item(1, 3, 22, 0, 0, 80.0, param1=15.7, param2=3.0, param3=4.0, param4=5.0),
        Item(2, 3, 16, LAT, LON + 10000, 100.079, param1=2.0, param2=30.6, param3=300.0, param4=45.0),
        Item(3, 6, 19, LAT, LON + 20000, 90.0, param1=20.9, param2=0.5, param3=-75.0, param4=0.5),
        Item(4, 3, 19, LAT, LON + 30000, 90.0, param1=20.0, param3=75.0),
        Item(5, 2, 178, 7, 9, 1.5, param1=0.0, param2=20.5, param3=-1.0, param4=3.0),
        Item(6, 2, 203, 1, 2, 3.0, param1=1.0, param2=2.5, param3=-1.0, param4=1.0),
        Item(7, 2, 177, 0, 0, 0.0, param1=2.0, param2=-1.0, param3=5.0),
        Item(8, 2, 20, 0, 0, 0.0),
        Item(9, 3, 21, LAT, LON, 0.0, param1=5.0, param2=2.0, param4=-3.0, autocontinue=0),
    ]
    assert gcs.upload(mock.sysid, items).result == M.MAV_MISSION_ACCEPTED
    back = gcs.download(mock.sysid)
    p = [(b.param1, b.param2, b.param3, b.param4) for b in back]
    assert p[1] == (15.0, 0.0, 0.0, 0.0)  # takeoff: minimum pitch only, an integer
    assert p[2] == (0.0, 30.0, 255.0, 0.0)  # waypoint: one byte each of acceptance and pass radius
    assert p[3] == (20.0, 0.0, -1.0, 1.0) and p[4] == (20.0, 0.0, 1.0, 0.0)  # loiter radius: its sign only
    assert p[5] == (0.0, 20.5, -1.0, 0.0)  # change speed: type, speed, throttle
    assert p[6] == (1.0, 2.0, -1.0, 1.0)  # digicam: one byte each (the zoom step signed)
    assert p[7] == (2.0, -1.0, 0.0, 0.0)
    assert p[9] == (5.0, 0.0, 0.0, -1.0) and back[9].autocontinue == 1  # land: direction; autocontinue always 1
    assert [b.frame for b in back] == [0, 3, 3, 3, 3, 0, 0, 0, 0, 3]  # frame 2 and the _INT ones rewritten
    assert (back[5].x, back[5].y, back[5].z) == (0, 0, 0.0)  # no Location: x/y/z not kept
    assert (back[6].x, back[6].y) == (1, 2)  # digicam x/y as unscaled integers
    assert abs(back[2].z - 100.07) < 1e-4  # whole centimetres


def test_altitudes_are_kept_in_whole_centimetres():
    # int32 cm = z * 100 truncated, read back as cm * 0.01f.
    assert storage_ardupilot.readback(_mi(16, z=100.07), None).z == \
        storage_ardupilot.readback(_mi(16, z=100.079), None).z
    assert abs(storage_ardupilot.readback(_mi(16, z=100.07), None).z - 100.07) < 1e-4


def test_upload_checks_of_mavlink_int_to_mission_cmd():
    check = storage_ardupilot.check
    nan = math.nan
    assert check(_mi(16, p=(0, 0, 0, nan)), 5) == M.MAV_MISSION_ACCEPTED  # a waypoint's yaw may be NaN
    assert check(_mi(16, p=(nan, 0, 0, 0)), 5) == M.MAV_MISSION_INVALID_PARAM1
    assert check(_mi(178, frame=2, p=(0, 20, 0, nan)), 5) == M.MAV_MISSION_INVALID_PARAM4
    assert check(_mi(16, p=(0, math.inf, 0, 0)), 5) == M.MAV_MISSION_INVALID_PARAM2
    assert check(_mi(16, x=910000000), 5) == M.MAV_MISSION_INVALID_PARAM5_X
    assert check(_mi(16, z=nan), 5) == M.MAV_MISSION_INVALID_PARAM7
    assert check(_mi(16, frame=1), 5) == M.MAV_MISSION_UNSUPPORTED_FRAME
    assert check(_mi(178, frame=1), 5) == M.MAV_MISSION_ACCEPTED  # no Location: the frame is not looked at
    assert check(_mi(177, frame=2, p=(0, 1, 0, 0)), 5) == M.MAV_MISSION_ERROR  # DO_JUMP to home
    assert check(_mi(177, frame=2, p=(5, 1, 0, 0)), 5) == M.MAV_MISSION_ERROR  # beyond the upload
    assert check(_mi(177, frame=2, p=(4, 1, 0, 0)), 5) == M.MAV_MISSION_ACCEPTED


def test_a_refused_item_ends_the_upload(start_mock):
    mock, gcs = start_mock()
    items = [Item(0, 0, 16, LAT, LON, 584.0), Item(1, 2, 178, 0, 0, 0.0, param2=20.0, param4=float("nan"))]
    res = gcs.upload(mock.sysid, items)
    assert res.result == M.MAV_MISSION_INVALID_PARAM4 and res.requests == [0, 1]
    assert mock.stop()["mission"] == []


def test_an_item_after_the_upload_gets_error(start_mock):
    mock, gcs = start_mock()
    items = [Item(0, 0, 16, LAT, LON, 584.0), Item(1, 3, 16, LAT, LON, 100.0)]
    assert gcs.upload(mock.sysid, items).result == M.MAV_MISSION_ACCEPTED
    items[1].send(gcs.conn, mock.sysid)  # a GCS that lost our ACK repeats the last item
    ack = gcs.recv(["MISSION_ACK"], 2)
    assert ack is not None and ack.type == M.MAV_MISSION_ERROR
