"""The mission protocol against the mock over loopback, from a pymavlink GCS."""

import time

from gcs import M, Item, waypoints


def test_upload_download_round_trip_with_ardupilot_readback(start_mock):
    mock, gcs = start_mock("--home", "-35.1,149.2,600.5")
    items = waypoints(4, frame=6)
    items[2].param4 = float("nan")
    items[3].z = 584.09
    items.append(Item(5, 2, 178, 0, 0, 0.0, param1=0, param2=25.0, param3=-1))  # DO_CHANGE_SPEED
    items.append(Item(6, 6, 20, 0, 0, 0.0))  # RTL
    res = gcs.upload(mock.sysid, items)
    assert res.result == M.MAV_MISSION_ACCEPTED
    assert res.requests == list(range(len(items)))
    assert res.request_types == {"MISSION_REQUEST_INT"}

    back = gcs.download(mock.sysid)
    assert back is not None and len(back) == len(items)
    # seq 0 is the vehicle's own home, in MAV_FRAME_GLOBAL, whatever was uploaded.
    assert (back[0].frame, back[0].command) == (0, 16)
    assert (back[0].x, back[0].y) == (-351000000, 1492000000)
    assert abs(back[0].z - 600.5) < 1e-3
    for sent, got in zip(items[1:5], back[1:5]):
        assert (got.seq, got.command, got.x, got.y) == (sent.seq, sent.command, sent.x, sent.y)
        assert got.frame == (3 if sent.frame == 6 else sent.frame)  # 6 reads back as 3
        assert abs(got.z - sent.z) < 1e-3
    assert back[2].param4 == 0.0  # ArduPlane keeps no yaw for a waypoint
    assert back[5].param2 == 25.0 and back[5].frame == 0  # frame 2 reads back as 0
    assert (back[6].command, back[6].frame) == (20, 0)  # RTL reads back with frame 0

    dump = mock.stop()
    assert dump["sysid"] == mock.sysid
    assert dump["uploads_completed"] == 1 and dump["uploads_failed"] == 0
    stored = dump["mission"]
    # The dump holds exactly what was uploaded, home at seq 0 included.
    assert [(d["seq"], d["frame"], d["command"], d["x"], d["y"]) for d in stored] == \
        [(i.seq, i.frame, i.command, i.x, i.y) for i in items]
    assert stored[0]["current"] == 1
    assert stored[2]["param4"] is None  # NaN is written as null
    assert abs(stored[3]["z"] - 584.09) < 1e-4


def test_old_requests_mode_asks_with_mission_request(start_mock):
    mock, gcs = start_mock("--old-requests")
    res = gcs.upload(mock.sysid, waypoints(3))
    assert res.result == M.MAV_MISSION_ACCEPTED
    assert res.request_types == {"MISSION_REQUEST"}
    assert len(mock.stop()["mission"]) == 4


def test_mission_item_float_is_converted_to_deg_e7(start_mock):
    mock, gcs = start_mock()
    conn = gcs.conn
    conn.mav.mission_count_send(mock.sysid, 1, 2, 0)
    lat, lon = -35.3612345, 149.1654321
    for seq in range(2):
        req = gcs.recv(["MISSION_REQUEST_INT"], 2.0)
        assert req is not None and req.seq == seq
        conn.mav.mission_item_send(mock.sysid, 1, seq, 3, 16, 0, 1, 0, 0, 0, 0, lat, lon + seq * 0.01, 120.0, 0)
    ack = gcs.recv(["MISSION_ACK"], 2.0)
    assert ack is not None and ack.type == M.MAV_MISSION_ACCEPTED
    stored = mock.stop()["mission"]
    # float32 on the wire: within ~1e-5 deg of what was meant.
    assert abs(stored[1]["x"] - lat * 1e7) < 200 and abs(stored[1]["y"] - (lon + 0.01) * 1e7) < 200


def test_download_of_empty_vehicle_is_home_only(start_mock):
    mock, gcs = start_mock()
    back = gcs.download(mock.sysid)
    assert back is not None and len(back) == 1
    assert (back[0].x, back[0].y) == (round(-35.363262e7), round(149.165237e7))


def test_download_with_old_request_gets_float_items(start_mock):
    mock, gcs = start_mock()
    assert gcs.upload(mock.sysid, waypoints(2)).result == M.MAV_MISSION_ACCEPTED
    back = gcs.download(mock.sysid, use_int=False)
    assert back is not None and [m.get_type() for m in back] == ["MISSION_ITEM"] * 3
    assert abs(back[2].y - 149.164) < 1e-5


def test_clear_all_empties_the_mission(start_mock):
    mock, gcs = start_mock()
    assert gcs.upload(mock.sysid, waypoints(3)).result == M.MAV_MISSION_ACCEPTED
    assert len(mock.request_dump()["mission"]) == 4
    assert gcs.clear(mock.sysid) == M.MAV_MISSION_ACCEPTED
    deadline = time.monotonic() + 2
    while mock.dump()["mission"] and time.monotonic() < deadline:
        time.sleep(0.02)
    assert mock.dump()["mission"] == []  # written on the change, not only at exit
    assert len(gcs.download(mock.sysid)) == 1


def test_count_zero_is_a_clear(start_mock):
    mock, gcs = start_mock()
    assert gcs.upload(mock.sysid, waypoints(2)).result == M.MAV_MISSION_ACCEPTED
    assert gcs.upload(mock.sysid, []).result == M.MAV_MISSION_ACCEPTED
    assert mock.stop()["mission"] == []


def _wrong_seq_then_go_on(mock, gcs) -> list:
    """Item 1 where 0 is wanted, then items 0, 1, 2 each after the request before it.
    Returns what came between the wrong item and the request for item 1."""
    items = waypoints(2)
    conn = gcs.conn
    conn.mav.mission_count_send(mock.sysid, 1, 3, 0)
    assert gcs.recv(["MISSION_REQUEST_INT"], 2).seq == 0
    items[1].send(conn, mock.sysid)  # out of order
    # Sent at once, as a GCS that did not wait for the answer: the mock answers the wrong
    # item before it takes item 0, so whatever it said about the wrong one comes first.
    items[0].send(conn, mock.sysid)
    between = []
    while True:
        m = gcs.recv(["MISSION_REQUEST_INT", "MISSION_ACK"], 2)
        assert m is not None, f"no request for item 1 after {between}"
        if m.get_type() == "MISSION_REQUEST_INT" and m.seq == 1:
            break
        between.append((m.get_type(), m.type if m.get_type() == "MISSION_ACK" else m.seq))
    for seq in (1, 2):
        if seq == 2:
            assert gcs.recv(["MISSION_REQUEST_INT"], 2).seq == 2
        items[seq].send(conn, mock.sysid)
    assert gcs.recv(["MISSION_ACK"], 2).type == M.MAV_MISSION_ACCEPTED
    assert len(mock.stop()["mission"]) == 3
    return between


def test_wrong_seq_gets_invalid_sequence_only_and_the_upload_goes_on(start_mock):
    # ArduPilot's handle_mission_item: MISSION_ACK INVALID_SEQUENCE and nothing else.
    mock, gcs = start_mock()
    assert _wrong_seq_then_go_on(mock, gcs) == [("MISSION_ACK", M.MAV_MISSION_INVALID_SEQUENCE)]


def test_wrong_seq_answers_can_be_set_to_rerequest_or_to_nothing(start_mock):
    mock, gcs = start_mock("--wrong-seq", "rerequest")
    assert _wrong_seq_then_go_on(mock, gcs) == [("MISSION_ACK", M.MAV_MISSION_INVALID_SEQUENCE),
                                                ("MISSION_REQUEST_INT", 0)]
    mock, gcs = start_mock("--wrong-seq", "ignore")
    assert _wrong_seq_then_go_on(mock, gcs) == []


def test_rerequest_after_silence_then_cancel_after_timeout(start_mock):
    mock, gcs = start_mock("--rerequest-ms", "200", "--upload-timeout-ms", "900")
    conn = gcs.conn
    items = waypoints(3)
    conn.mav.mission_count_send(mock.sysid, 1, 4, 0)
    assert gcs.recv(["MISSION_REQUEST_INT"], 2).seq == 0
    items[0].send(conn, mock.sysid)
    t0 = time.monotonic()
    seen = []
    ack = None
    while time.monotonic() - t0 < 3:
        m = gcs.recv(["MISSION_REQUEST_INT", "MISSION_ACK"], 3)
        if m is None:
            break
        if m.get_type() == "MISSION_ACK":
            ack = m
            break
        seen.append((round(time.monotonic() - t0, 2), m.seq))
    elapsed = time.monotonic() - t0
    # seq 1 asked for at once, then again about every 200 ms of silence...
    assert [s for _, s in seen] == [1] * len(seen) and len(seen) >= 4
    # ...and the vehicle gave up after ~900 ms with OPERATION_CANCELLED.
    assert ack is not None and ack.type == M.MAV_MISSION_OPERATION_CANCELLED
    assert 0.8 <= elapsed <= 2.0
    dump = mock.stop()
    assert dump["mission"] == [] and dump["uploads_failed"] == 1
    assert any("timeout" in e for e in dump["events"])


def test_failed_upload_keeps_the_previous_mission(start_mock):
    mock, gcs = start_mock("--nack", "2:MAV_MISSION_INVALID_PARAM1")
    first = waypoints(1)  # two items: does not reach seq 2
    assert gcs.upload(mock.sysid, first).result == M.MAV_MISSION_ACCEPTED
    res = gcs.upload(mock.sysid, waypoints(5, lat0=-35.0))
    assert res.result == M.MAV_MISSION_INVALID_PARAM1
    assert res.requests == [0, 1, 2]
    dump = mock.stop()
    assert [d["x"] for d in dump["mission"]] == [i.x for i in first]
    assert dump["uploads_completed"] == 1 and dump["uploads_failed"] == 1


def test_nack_by_number_and_limited_times(start_mock):
    mock, gcs = start_mock("--nack", "1:1:1")
    assert gcs.upload(mock.sysid, waypoints(3)).result == M.MAV_MISSION_ERROR
    assert gcs.upload(mock.sysid, waypoints(3)).result == M.MAV_MISSION_ACCEPTED


def test_no_space_beyond_max_items(start_mock):
    mock, gcs = start_mock("--max-items", "5")
    res = gcs.upload(mock.sysid, waypoints(5))  # 6 items with home
    assert res.result == M.MAV_MISSION_NO_SPACE and res.requests == []
    assert gcs.upload(mock.sysid, waypoints(4)).result == M.MAV_MISSION_ACCEPTED


def test_boot_busy_answers_no_space_then_accepts(start_mock):
    t0 = time.monotonic()
    mock, gcs = start_mock("--boot-busy-ms", "2500")
    conn = gcs.conn
    conn.mav.mission_count_send(mock.sysid, 1, 2, 0)
    ack = gcs.recv(["MISSION_ACK"], 1.0)
    assert ack is not None and ack.type == M.MAV_MISSION_NO_SPACE
    # A GCS that retries gets through once the vehicle is ready, not before.
    while True:
        result = gcs.upload(mock.sysid, waypoints(1)).result
        if result != M.MAV_MISSION_NO_SPACE or time.monotonic() - t0 > 6:
            break
        time.sleep(0.1)
    assert result == M.MAV_MISSION_ACCEPTED
    assert 2.5 <= time.monotonic() - t0 < 4.5


def test_second_gcs_is_denied_during_an_upload(start_mock):
    mock, gcs = start_mock()
    conn = gcs.conn
    conn.mav.mission_count_send(mock.sysid, 1, 3, 0)
    assert gcs.recv(["MISSION_REQUEST_INT"], 2).seq == 0
    # Another component of the GCS (same socket) starts its own upload.
    conn.mav.srcComponent = 191
    conn.mav.mission_count_send(mock.sysid, 1, 2, 0)
    ack = gcs.recv(["MISSION_ACK"], 2)
    assert ack.type == M.MAV_MISSION_DENIED and ack.target_component == 191
    conn.mav.srcComponent = 190
    items = waypoints(2)
    items[0].send(conn, mock.sysid)
    assert gcs.recv(["MISSION_REQUEST_INT"], 2).seq == 1


def test_messages_for_another_sysid_are_ignored(start_mock):
    mock, gcs = start_mock(sysid=9)
    gcs.conn.mav.mission_request_list_send(10, 1, 0)
    assert gcs.recv(["MISSION_COUNT"], 0.5) is None
    gcs.conn.mav.mission_request_list_send(9, 1, 0)
    assert gcs.recv(["MISSION_COUNT"], 1.0).count == 1


def test_vehicle_on_udpin_serves_after_hearing_from_the_gcs(start_mock):
    mock, gcs = start_mock(vehicle_listens=True, sysid=12)
    hb = gcs.wait_heartbeat(3)
    assert (hb.type, hb.autopilot, hb.get_srcSystem(), hb.get_srcComponent()) == \
        (M.MAV_TYPE_FIXED_WING, M.MAV_AUTOPILOT_ARDUPILOTMEGA, 12, 1)
    assert gcs.upload(12, waypoints(3)).result == M.MAV_MISSION_ACCEPTED
    assert len(mock.stop()["mission"]) == 4


def test_heartbeat_is_mavlink2_at_1hz(start_mock):
    mock, gcs = start_mock()
    t0 = time.monotonic()
    beats = 0
    while time.monotonic() - t0 < 2.05:
        m = gcs.recv(["HEARTBEAT"], 2.1 - (time.monotonic() - t0))
        if m is not None:
            beats += 1
            assert m.get_msgbuf()[0] == 0xFD  # MAVLink 2 magic
    assert beats in (2, 3)


def test_fence_items_are_stored_apart_without_home(start_mock):
    mock, gcs = start_mock()
    fence = [Item(i, 0, 5001, round(-35.36e7) + i * 1000, round(149.16e7), 0.0, param1=3, mission_type=1)
             for i in range(3)]
    assert gcs.upload(mock.sysid, fence, mission_type=1).result == M.MAV_MISSION_ACCEPTED
    back = gcs.download(mock.sysid, mission_type=1)
    assert [m.x for m in back] == [i.x for i in fence]
    dump = mock.stop()
    assert dump["mission"] == [] and len(dump["fence"]) == 3
