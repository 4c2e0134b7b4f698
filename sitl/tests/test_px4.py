"""--autopilot px4 over loopback: the answers of PX4's mavlink_mission.cpp."""

import time

from gcs import M, Item, waypoints

PX4 = ("--autopilot", "px4")


def _upload(mock, gcs, items):
    res = gcs.upload(mock.sysid, items)
    assert res.result == M.MAV_MISSION_ACCEPTED, res
    return res


def _texts(gcs, timeout=0.3):
    out = []
    while True:
        m = gcs.recv(["STATUSTEXT"], timeout)
        if m is None:
            return out
        out.append(m.text)


def _until_ack(gcs):
    """The STATUSTEXTs up to the next MISSION_ACK, and its result."""
    texts = []
    while True:
        m = gcs.recv(["STATUSTEXT", "MISSION_ACK"], 2)
        assert m is not None, texts
        if m.get_type() == "MISSION_ACK":
            return texts, m.type
        texts.append(m.text)


def _start_download(gcs, sysid, n):
    gcs.conn.mav.mission_request_list_send(sysid, 1, 0)
    assert gcs.recv(["MISSION_COUNT"], 2).count == n


def test_heartbeat_says_px4_fixed_wing(start_mock):
    mock, gcs = start_mock(*PX4)
    hb = gcs.wait_heartbeat(3)
    assert (hb.autopilot, hb.type, hb.custom_mode) == (M.MAV_AUTOPILOT_PX4, M.MAV_TYPE_FIXED_WING, 1 << 16)


def test_no_home_item_and_frames_and_fields_come_back_as_px4_keeps_them(start_mock):
    mock, gcs = start_mock(*PX4)
    lat, lon = round(-35.36e7), round(149.16e7)
    items = [
        Item(0, 3, 22, lat, lon, 80.0, param1=15.0, param2=3.0, param3=4.0, param4=-90.0),  # takeoff
        Item(1, 0, 16, lat, lon + 20000, 650.0, param1=2.0, param2=30.0, param3=40.0, param4=45.0),
        Item(2, 6, 19, lat, lon + 40000, 90.0, param1=20.0, param2=0.5, param3=-75.0, param4=0.5),
        Item(3, 2, 178, 7, 9, 1.5, param1=1.0, param2=25.5, param3=-1.0, param4=3.0),
        Item(4, 2, 177, 0, 0, 0.0, param1=1.0, param2=3.0),
        Item(5, 2, 203, 1, 2, 0.0, param1=1.0, param4=1.0),
        Item(6, 2, 20, 0, 0, 0.0),
        Item(7, 3, 21, lat, lon, 0.0, param1=5.0, param2=2.0, param4=float("nan")),
    ]
    _upload(mock, gcs, items)
    back = gcs.download(mock.sysid)
    assert [b.seq for b in back] == list(range(8))  # seq 0 is the first item, no home
    assert [b.frame for b in back] == [6, 5, 6, 2, 2, 2, 2, 6]  # 0/3 as their _INT twins
    p = [(b.param1, b.param2, b.param3, b.param4) for b in back]
    assert p[0] == (0.0, 0.0, 0.0, 270.0)  # takeoff keeps only the yaw, wrapped to 0..360
    assert p[1][:3] == (2.0, 30.0, 0.0) and abs(p[1][3] - 45.0) < 1e-4  # no pass radius
    assert p[2] == (20.0, 1.0, -75.0, 1.0)  # heading and exit flags as 0/1
    assert p[3] == (1.0, 25.5, -1.0, 3.0) and (back[3].x, back[3].y, back[3].z) == (7, 9, 1.5)
    assert p[4][:2] == (1.0, 3.0) and p[5] == (1.0, 0.0, 0.0, 1.0) and (back[5].x, back[5].y) == (1, 2)
    assert p[7][:3] == (0.0, 2.0, 0.0)  # land: precision mode kept, abort altitude not
    assert (back[1].x, back[1].y, back[1].z) == (items[1].x, items[1].y, 650.0)
    dump = mock.stop()
    assert dump["autopilot"] == "px4"
    assert [d["frame"] for d in dump["mission"]] == [i.frame for i in items]  # the dump: as uploaded


def test_terrain_frames_and_positional_rtl_are_refused(start_mock):
    mock, gcs = start_mock(*PX4)
    for item, result in ((Item(0, 10, 16, 1, 1, 50.0), M.MAV_MISSION_UNSUPPORTED_FRAME),
                         (Item(0, 3, 20, 1, 1, 50.0), M.MAV_MISSION_UNSUPPORTED)):
        res = gcs.upload(mock.sysid, [item])
        assert res.result == result
    assert mock.stop()["mission"] == []


def test_wrong_seq_is_ignored_and_the_wanted_item_asked_again_every_250_ms(start_mock):
    mock, gcs = start_mock(*PX4)
    conn = gcs.conn
    items = waypoints(2)
    conn.mav.mission_count_send(mock.sysid, 1, 3, 0)
    assert gcs.recv(["MISSION_REQUEST", "MISSION_REQUEST_INT"], 2).seq == 0
    items[0].send(conn, mock.sysid)
    assert gcs.recv(["MISSION_REQUEST_INT"], 2).seq == 1
    t0 = time.monotonic()
    asked = []
    while time.monotonic() - t0 < 1.3:
        items[2].send(conn, mock.sysid)  # the wrong one, every 100 ms
        m = gcs.recv(["MISSION_REQUEST_INT", "MISSION_ACK"], 0.1)
        if m is not None:
            asked.append((m.get_type(), m.seq if m.get_type() != "MISSION_ACK" else m.type))
    # No answer to the wrong items; the wanted one again about every 250 ms (4-5 in 1.3 s).
    assert set(asked) == {("MISSION_REQUEST_INT", 1)} and 3 <= len(asked) <= 7, asked
    items[1].send(conn, mock.sysid)
    assert gcs.recv(["MISSION_REQUEST_INT"], 2).seq == 2
    items[2].send(conn, mock.sysid)
    assert gcs.recv(["MISSION_ACK"], 2).type == M.MAV_MISSION_ACCEPTED


def test_second_count_asks_for_item_0_before_it_and_is_refused_after(start_mock):
    mock, gcs = start_mock(*PX4)
    conn = gcs.conn
    items = waypoints(2)
    conn.mav.mission_count_send(mock.sysid, 1, 3, 0)
    assert gcs.recv(["MISSION_REQUEST", "MISSION_REQUEST_INT"], 2).seq == 0
    conn.mav.mission_count_send(mock.sysid, 1, 3, 0)
    assert gcs.recv(["MISSION_REQUEST", "MISSION_REQUEST_INT", "MISSION_ACK"], 2).seq == 0
    items[0].send(conn, mock.sysid)
    assert gcs.recv(["MISSION_REQUEST_INT"], 2).seq == 1
    conn.mav.mission_count_send(mock.sysid, 1, 5, 0)
    assert _until_ack(gcs) == (["WPM: REJ. CMD: Busy\t"], M.MAV_MISSION_ERROR)
    items[1].send(conn, mock.sysid)  # the upload goes on
    assert gcs.recv(["MISSION_REQUEST_INT"], 2).seq == 2
    items[2].send(conn, mock.sysid)
    assert gcs.recv(["MISSION_ACK"], 2).type == M.MAV_MISSION_ACCEPTED
    # After the upload: the last item again is ACCEPTED again, another gets ERROR.
    items[2].send(conn, mock.sysid)
    assert gcs.recv(["MISSION_ACK"], 2).type == M.MAV_MISSION_ACCEPTED
    items[1].send(conn, mock.sysid)
    assert _until_ack(gcs) == (["IGN MISSION_ITEM: No transfer\t"], M.MAV_MISSION_ERROR)


def test_download_out_of_order_aborts_and_later_requests_are_ignored(start_mock):
    mock, gcs = start_mock(*PX4)
    _upload(mock, gcs, waypoints(4))
    conn = gcs.conn
    _start_download(gcs, mock.sysid, 5)
    conn.mav.mission_request_int_send(mock.sysid, 1, 0, 0)
    assert gcs.recv(["MISSION_ITEM_INT"], 2).seq == 0
    conn.mav.mission_request_int_send(mock.sysid, 1, 0, 0)  # a repeat of the last is served
    assert gcs.recv(["MISSION_ITEM_INT"], 2).seq == 0
    conn.mav.mission_request_int_send(mock.sysid, 1, 3, 0)  # ahead of the expected 1
    assert gcs.recv(["MISSION_ACK"], 2).type == M.MAV_MISSION_ERROR
    assert _texts(gcs) == ["WPM: REJ. CMD: Req. WP was unexpected\t"]
    conn.mav.mission_request_int_send(mock.sysid, 1, 1, 0)
    assert gcs.recv(["MISSION_ITEM_INT", "MISSION_ACK"], 0.6) is None  # idle: ignored


def test_after_the_last_item_the_download_stays_busy_until_the_gcs_acks(start_mock):
    mock, gcs = start_mock(*PX4)
    _upload(mock, gcs, waypoints(1))
    conn = gcs.conn
    _start_download(gcs, mock.sysid, 2)
    for seq in (0, 1):
        conn.mav.mission_request_int_send(mock.sysid, 1, seq, 0)
        assert gcs.recv(["MISSION_ITEM_INT"], 2).seq == seq
    # Still sending the list: a count and a clear are refused, the clear with no ACK.
    conn.mav.mission_count_send(mock.sysid, 1, 2, 0)
    assert _until_ack(gcs) == (["WPM: IGN MISSION_COUNT: Busy\t"], M.MAV_MISSION_ERROR)
    conn.mav.mission_clear_all_send(mock.sysid, 1, 0)
    assert _texts(gcs, 0.5) == ["WPM: IGN CLEAR CMD: Busy\t"]
    conn.mav.mission_ack_send(mock.sysid, 1, M.MAV_MISSION_ACCEPTED, 0)
    assert gcs.clear(mock.sysid) == M.MAV_MISSION_ACCEPTED
    deadline = time.monotonic() + 2
    while mock.request_dump()["mission"] and time.monotonic() < deadline:
        pass
    assert mock.dump()["mission"] == []


def test_flight_starts_at_seq_0(start_mock):
    mock, gcs = start_mock(*PX4, "--fly", "--fly-on-upload", "--time-scale", "100")
    items = waypoints(2, frame=3)[1:]
    for i, item in enumerate(items):
        item.seq = i
    _upload(mock, gcs, items)
    deadline = time.monotonic() + 10
    while "flight" not in mock.request_dump() and time.monotonic() < deadline:
        time.sleep(0.1)
    flight = mock.stop()["flight"]
    assert flight["nav_items"] == [0, 1] and flight["reached"] == [0, 1]
