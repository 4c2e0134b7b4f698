"""Parameters and the home position, as ArduPilot and PX4 answer for them."""

import struct
import subprocess
import sys

from conftest import MOCK
from gcs import M

ARDUPILOT = {"WP_RADIUS": (90, M.MAV_PARAM_TYPE_INT16), "WP_LOITER_RAD": (60, M.MAV_PARAM_TYPE_INT16),
             "AIRSPEED_CRUISE": (12, M.MAV_PARAM_TYPE_REAL32), "AIRSPEED_MIN": (9, M.MAV_PARAM_TYPE_INT16),
             "AIRSPEED_MAX": (22, M.MAV_PARAM_TYPE_INT16), "ROLL_LIMIT_DEG": (45, M.MAV_PARAM_TYPE_REAL32)}
PX4 = {"FW_AIRSPD_MAX": 20, "FW_AIRSPD_MIN": 10, "FW_AIRSPD_TRIM": 15, "FW_R_LIM": 50, "NAV_ACC_RAD": 10,
       "NAV_LOITER_RAD": 80}


def _read(gcs, sysid, name="", index=-1, types=("PARAM_VALUE",), timeout=1.0):
    gcs.conn.mav.param_request_read_send(sysid, 1, name.encode(), index)
    return gcs.recv(list(types), timeout)


def _list(gcs, sysid):
    gcs.conn.mav.param_request_list_send(sysid, 1)
    got = []
    while True:
        m = gcs.recv(["PARAM_VALUE"], 0.5)
        if m is None:
            return got
        got.append(m)


def test_ardupilot_serves_arduplane_names_types_and_defaults(start_mock):
    mock, gcs = start_mock("--param", "WP_RADIUS=120", "--param", "MY_EXTRA=2.5")
    listed = _list(gcs, mock.sysid)
    assert [m.param_id for m in listed] == list(ARDUPILOT) + ["MY_EXTRA"]
    assert [m.param_index for m in listed] == list(range(7)) and {m.param_count for m in listed} == {7}
    values = {m.param_id: (m.param_value, m.param_type) for m in listed}
    assert values["WP_RADIUS"] == (120, M.MAV_PARAM_TYPE_INT16)
    assert values["MY_EXTRA"] == (2.5, M.MAV_PARAM_TYPE_REAL32)
    for name, (value, ptype) in ARDUPILOT.items():
        if name != "WP_RADIUS":
            assert values[name] == (value, ptype)
    # By name the reply's index is the request's (-1); by index, that index.
    m = _read(gcs, mock.sysid, "AIRSPEED_MAX")
    assert (m.param_id, m.param_value, m.param_index) == ("AIRSPEED_MAX", 22, 65535)
    m = _read(gcs, mock.sysid, index=5)
    assert (m.param_id, m.param_index) == ("ROLL_LIMIT_DEG", 5)
    # An unknown name or index gets nothing at all.
    assert _read(gcs, mock.sysid, "NO_SUCH_PARAM", types=("PARAM_VALUE", "PARAM_ERROR"), timeout=0.5) is None
    assert _read(gcs, mock.sysid, index=99, types=("PARAM_VALUE", "PARAM_ERROR"), timeout=0.5) is None


def test_px4_serves_its_names_with_a_hash_first_and_param_error_for_unknown(start_mock):
    mock, gcs = start_mock("--autopilot", "px4", "--param", "NAV_ACC_RAD=25", "--param", "MY_INT=7")
    listed = _list(gcs, mock.sysid)
    assert listed[0].param_id == "_HASH_CHECK" and listed[0].param_type == M.MAV_PARAM_TYPE_UINT32
    assert [m.param_id for m in listed[1:]] == sorted(list(PX4) + ["MY_INT"])
    values = {m.param_id: m for m in listed[1:]}
    for name, value in PX4.items():
        assert values[name].param_type == M.MAV_PARAM_TYPE_REAL32
        assert values[name].param_value == (25 if name == "NAV_ACC_RAD" else value)
    # An INT32 goes byte for byte in the float field.
    raw = values["MY_INT"]
    assert raw.param_type == M.MAV_PARAM_TYPE_INT32
    assert struct.unpack("<i", struct.pack("<f", raw.param_value))[0] == 7
    m = _read(gcs, mock.sysid, "FW_R_LIM")
    assert (m.param_value, m.param_index) == (50, values["FW_R_LIM"].param_index)
    err = _read(gcs, mock.sysid, "NO_SUCH_PARAM", types=("PARAM_VALUE", "PARAM_ERROR"))
    assert err.get_type() == "PARAM_ERROR" and err.error == M.MAV_PARAM_ERROR_DOES_NOT_EXIST
    assert err.param_id == "NO_SUCH_PARAM"


def test_bad_param_flags_exit_2():
    def run(*args):
        return subprocess.run([sys.executable, str(MOCK), "--sysid", "1", "--link", "udpout:127.0.0.1:14550", *args],
                              capture_output=True, text=True, timeout=20)

    for args in (["--param", "WP_RADIUS=12.5"], ["--param", "NOVALUE"], ["--param", "X=abc"],
                 ["--speed-ms", "15", "--param", "AIRSPEED_CRUISE=14"],
                 ["--autopilot", "px4", "--old-requests"]):
        p = run(*args)
        assert p.returncode == 2, (args, p.stderr)


def _command(gcs, sysid, command, param1, n):
    """Send a COMMAND_LONG; the next `n` acks and home/position messages, in order."""
    gcs.conn.mav.command_long_send(sysid, 1, command, 0, param1, 0, 0, 0, 0, 0, 0)
    order = []
    for _ in range(n):
        m = gcs.recv(["COMMAND_ACK", "HOME_POSITION", "GPS_GLOBAL_ORIGIN", "GLOBAL_POSITION_INT"], 1.0)
        assert m is not None, order
        order.append(m)
    return order


def _kinds(order):
    return [(m.get_type(), getattr(m, "result", None)) for m in order]


def test_ardupilot_home_on_request(start_mock):
    mock, gcs = start_mock("--home", "-35.1,149.2,600.5")
    # REQUEST_MESSAGE: the ACK first, the message queued after it.
    ack, home = _command(gcs, mock.sysid, M.MAV_CMD_REQUEST_MESSAGE, 242, 2)
    assert _kinds([ack, home]) == [("COMMAND_ACK", M.MAV_RESULT_ACCEPTED), ("HOME_POSITION", None)]
    assert (home.latitude, home.longitude, home.altitude) == (-351000000, 1492000000, 600500)
    # The deprecated GET_HOME_POSITION: home and origin at once, then the ACK.
    order = _command(gcs, mock.sysid, M.MAV_CMD_GET_HOME_POSITION, 0, 3)
    assert _kinds(order) == [("HOME_POSITION", None), ("GPS_GLOBAL_ORIGIN", None),
                             ("COMMAND_ACK", M.MAV_RESULT_ACCEPTED)]
    ack, pos = _command(gcs, mock.sysid, M.MAV_CMD_REQUEST_MESSAGE, 33, 2)
    assert ack.result == M.MAV_RESULT_ACCEPTED
    assert (pos.lat, pos.lon, pos.alt, pos.relative_alt) == (-351000000, 1492000000, 600500, 0)
    # An id ArduPilot has no message for: FAILED.
    assert _kinds(_command(gcs, mock.sysid, M.MAV_CMD_REQUEST_MESSAGE, 9999, 1)) == \
        [("COMMAND_ACK", M.MAV_RESULT_FAILED)]


def test_px4_home_on_request(start_mock):
    mock, gcs = start_mock("--autopilot", "px4", "--home", "-35.1,149.2,600.5")
    for command, param1 in ((M.MAV_CMD_REQUEST_MESSAGE, 242), (M.MAV_CMD_GET_HOME_POSITION, 0)):
        home, ack = _command(gcs, mock.sysid, command, param1, 2)
        # The stream sends the message, then the ACK.
        assert _kinds([home, ack]) == [("HOME_POSITION", None), ("COMMAND_ACK", M.MAV_RESULT_ACCEPTED)]
        assert (home.latitude, home.longitude, home.altitude) == (-351000000, 1492000000, 600500)
    assert _kinds(_command(gcs, mock.sysid, M.MAV_CMD_REQUEST_MESSAGE, 9999, 1)) == \
        [("COMMAND_ACK", M.MAV_RESULT_DENIED)]
