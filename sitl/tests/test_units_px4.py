"""PX4's mission state machine on a fake clock: its timers and the branches
that take seconds to reach over a socket."""

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from sortie_sitl.dump import EventLog
from sortie_sitl.mission import Home, ProtocolConfig
from sortie_sitl.mission_px4 import Px4MissionServer

GCS = (255, 190)
M = mavlink2


def _server():
    return Px4MissionServer(1, Home(-35.0, 149.0, 500.0), ProtocolConfig(rerequest_s=0.25, upload_timeout_s=5.0),
                            [], EventLog())


def _item(seq, frame=3, command=16):
    return M.MAVLink_mission_item_int_message(1, 1, seq, frame, command, 0, 1, 0, 0, 0, 0,
                                              -350000000, 1490000000 + seq, 50.0, 0)


def _types(msgs):
    return [(m.get_type(), getattr(m, "seq", getattr(m, "type", getattr(m, "text", None)))) for m in msgs]


def _upload(s, n, t=0.0):
    s.handle(M.MAVLink_mission_count_message(1, 1, n, 0), GCS, t)
    for seq in range(n):
        out = s.handle(_item(seq), GCS, t)
    assert out[-1].type == M.MAV_MISSION_ACCEPTED


def test_upload_re_asks_after_250_ms_and_gives_up_after_5_s_with_a_statustext_only():
    s = _server()
    # _int_mode is false at boot: the first request is the float MISSION_REQUEST.
    assert _types(s.handle(M.MAVLink_mission_count_message(1, 1, 2, 0), GCS, 0.0)) == [("MISSION_REQUEST", 0)]
    assert s.tick(0.25) == []
    assert _types(s.tick(0.26)) == [("MISSION_REQUEST", 0)]
    assert _types(s.handle(_item(0), GCS, 1.0)) == [("MISSION_REQUEST_INT", 1)]
    out, t = [], 1.0
    while not any(m.get_type() == "STATUSTEXT" for m in out):
        t += 0.02
        out += s.tick(t)
    assert 6.0 < t <= 6.1 and _types(out)[-1] == ("STATUSTEXT", "Operation timeout\t")
    assert [m.get_type() for m in out].count("MISSION_REQUEST_INT") >= 15  # every 250 ms meanwhile
    assert not s.uploading() and s.mission() == [] and s.uploads_failed == 1
    # Idle again: a new upload starts.
    assert _types(s.handle(M.MAVLink_mission_count_message(1, 1, 1, 0), GCS, t))[0][1] == 0


def test_wrong_items_count_as_activity():
    s = _server()
    s.handle(M.MAVLink_mission_count_message(1, 1, 2, 0), GCS, 0.0)
    for k in range(1, 20):
        assert s.handle(_item(1), GCS, k * 0.5) == []  # ignored, but it resets the 5 s
        s.tick(k * 0.5)
    assert s.uploading()


def test_the_download_stays_busy_for_5_s_without_the_gcs_ack():
    s = _server()
    _upload(s, 1)
    s.handle(M.MAVLink_mission_request_list_message(1, 1, 0), GCS, 1.0)
    assert _types(s.handle(M.MAVLink_mission_request_int_message(1, 1, 0, 0), GCS, 1.1)) == [("MISSION_ITEM_INT", 0)]
    out = s.handle(M.MAVLink_mission_clear_all_message(1, 1, 0), GCS, 2.0)
    assert _types(out) == [("STATUSTEXT", "WPM: IGN CLEAR CMD: Busy\t")]
    assert _types(s.tick(6.0)) == []
    assert _types(s.tick(6.2)) == [("STATUSTEXT", "Operation timeout\t")]
    assert _types(s.handle(M.MAVLink_mission_clear_all_message(1, 1, 0), GCS, 6.3)) == [("MISSION_ACK", 0)]


def test_a_new_request_list_after_the_last_item_needs_no_ack():
    # handle_mission_request_list: "we can proceed even if MISSION_ACK was never received".
    s = _server()
    _upload(s, 1)
    s.handle(M.MAVLink_mission_request_list_message(1, 1, 0), GCS, 1.0)
    s.handle(M.MAVLink_mission_request_int_message(1, 1, 0, 0), GCS, 1.1)
    out = s.handle(M.MAVLink_mission_request_list_message(1, 1, 0), (254, 1), 1.2)
    assert _types(out) == [("MISSION_COUNT", None)] and out[0].count == 1 and out[0].target_system == 254


def test_a_download_from_another_gcs_is_ignored_while_one_runs():
    s = _server()
    _upload(s, 2)
    s.handle(M.MAVLink_mission_request_list_message(1, 1, 0), GCS, 1.0)
    out = s.handle(M.MAVLink_mission_request_list_message(1, 1, 0), (254, 1), 1.1)
    assert _types(out) == [("STATUSTEXT", "Mission download request ignored, already active\t")]
    # A request from the other GCS is a partner mismatch.
    out = s.handle(M.MAVLink_mission_request_int_message(1, 1, 0, 0), (254, 1), 1.2)
    assert _types(out) == [("STATUSTEXT", "WPM: REJ. CMD: partner id mismatch\t")]


def test_broadcast_and_other_targets_are_not_ours():
    # CHECK_SYSID_COMPID_MISSION: target_system must be ours, not 0.
    s = _server()
    assert s.handle(M.MAVLink_mission_request_list_message(0, 0, 0), GCS, 0.0) == []
    assert s.handle(M.MAVLink_mission_request_list_message(1, 190, 0), GCS, 0.0) != []


def test_an_unsupported_ack_switches_between_int_and_float():
    s = _server()
    s.handle(M.MAVLink_mission_count_message(1, 1, 1, 0), GCS, 0.0)
    out = s.handle(M.MAVLink_mission_ack_message(1, 1, M.MAV_MISSION_UNSUPPORTED, 0), GCS, 0.1)
    assert _types(out) == [("MISSION_REQUEST_INT", 0)]
    out = s.handle(M.MAVLink_mission_ack_message(1, 1, M.MAV_MISSION_OPERATION_CANCELLED, 0), GCS, 0.2)
    assert out == [] and not s.uploading()


def test_frame_6_from_a_float_item_and_a_fence_in_a_flight_plan_are_refused():
    s = _server()
    s.handle(M.MAVLink_mission_count_message(1, 1, 2, 0), GCS, 0.0)
    floaty = M.MAVLink_mission_item_message(1, 1, 0, 6, 16, 0, 1, 0, 0, 0, 0, -35.0, 149.0, 50.0, 0)
    out = s.handle(floaty, GCS, 0.1)
    assert _types(out) == [("STATUSTEXT", "IGN MISSION_ITEM: Invalid item\t"),
                           ("MISSION_ACK", M.MAV_MISSION_UNSUPPORTED_FRAME)]
    s.handle(M.MAVLink_mission_count_message(1, 1, 2, 0), GCS, 0.2)
    out = s.handle(_item(0, command=M.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION), GCS, 0.3)
    assert _types(out) == [("MISSION_ACK", M.MAV_MISSION_ERROR)] and not s.uploading()
