"""The pure parts without sockets: the mission state machine on a fake clock,
the signature checks."""

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from sortie_sitl.dump import EventLog
from sortie_sitl.mission import Home, MissionServer, Nack, ProtocolConfig
from sortie_sitl.signing import Verdict, Verifier

GCS = (255, 190)
HOME = Home(-35.0, 149.0, 500.0)


def _server(**kw):
    nacks = kw.pop("nacks", [])
    return MissionServer(1, HOME, ProtocolConfig(**kw), nacks, EventLog())


def _item(seq, frame=3, command=16, x=-350000000, y=1490000000, z=50.0, mission_type=0):
    return mavlink2.MAVLink_mission_item_int_message(1, 1, seq, frame, command, 0, 1, 0, 0, 0, 0, x, y, z,
                                                     mission_type)


def _count(n, mission_type=0):
    return mavlink2.MAVLink_mission_count_message(1, 1, n, mission_type)


def _types(msgs):
    return [(m.get_type(), getattr(m, "seq", getattr(m, "type", None))) for m in msgs]


def test_timers_rerequest_each_second_and_cancel_at_eight():
    s = _server()
    assert _types(s.handle(_count(2), GCS, 0.0)) == [("MISSION_REQUEST_INT", 0)]
    # MissionItemProtocol::update: more than 1000 ms since the last request.
    assert s.tick(1.0) == []
    assert _types(s.tick(1.01)) == [("MISSION_REQUEST_INT", 0)]
    assert s.tick(1.5) == []
    assert _types(s.tick(2.02)) == [("MISSION_REQUEST_INT", 0)]
    # An item resets the silence clock.
    assert _types(s.handle(_item(0), GCS, 5.0)) == [("MISSION_REQUEST_INT", 1)]
    out = []
    t = 5.0
    while not out or out[-1].get_type() != "MISSION_ACK":
        t += 0.25
        out += s.tick(t)
    # More than 8 s after the last item, "Mission upload timeout" then the cancel.
    assert t == 13.25 and out[-1].type == mavlink2.MAV_MISSION_OPERATION_CANCELLED
    assert out[-2].get_type() == "STATUSTEXT" and out[-2].text == "Mission upload timeout"
    assert s.mission() == [] and s.uploads_failed == 1 and s.upload is None


def test_an_item_outside_an_upload_gets_error():
    # GCS_MAVLINK::handle_mission_item: the protocol is not receiving.
    s = _server()
    s.handle(_count(2), GCS, 0.0)
    s.handle(_item(0), GCS, 0.1)
    assert _types(s.handle(_item(1), GCS, 0.2)) == [("STATUSTEXT", None), ("MISSION_ACK", 0)]
    # The GCS repeats its last item (our ACK was lost): ERROR, the mission stays.
    assert _types(s.handle(_item(1), GCS, 0.3)) == [("MISSION_ACK", mavlink2.MAV_MISSION_ERROR)]
    assert s.uploads_completed == 1 and len(s.mission()) == 2
    # During an upload: a wrong seq from anyone is INVALID_SEQUENCE, the right
    # seq from another GCS is DENIED (MissionItemProtocol::handle_mission_item).
    s.handle(_count(2), GCS, 1.0)
    assert _types(s.handle(_item(1), (254, 1), 1.1)) == [("MISSION_ACK", mavlink2.MAV_MISSION_INVALID_SEQUENCE)]
    assert _types(s.handle(_item(0), (254, 1), 1.2)) == [("MISSION_ACK", mavlink2.MAV_MISSION_DENIED)]
    assert _types(s.handle(_item(0), GCS, 1.3)) == [("MISSION_REQUEST_INT", 1)]


def test_readback_rewrites_int_frames_rtl_and_home_only_for_the_flight_plan():
    s = _server()
    items = [_item(0, frame=0), _item(1, frame=6), _item(2, frame=5, z=700.0), _item(3, frame=11),
             _item(4, frame=6, command=20), _item(5, frame=2, command=178, x=0, y=0)]
    s.handle(_count(len(items)), GCS, 0.0)
    for i, it in enumerate(items):
        out = s.handle(it, GCS, 0.1 * i)
    assert out[-1].type == 0
    back = s.readback(0)
    assert [b.frame for b in back] == [0, 3, 0, 10, 0, 0]  # frame 2 (DO_*) reads back as 0
    assert (back[0].x, back[0].y, back[0].z) == (-350000000, 1490000000, 500.0)
    assert (back[4].x, back[4].y, back[4].z) == (0, 0, 0.0)
    assert [m.frame for m in s.mission()] == [0, 6, 5, 11, 6, 2]  # stored as uploaded
    exact = _server(rewrite_readback=False)
    exact.handle(_count(2), GCS, 0)
    exact.handle(_item(0, frame=6), GCS, 0)
    exact.handle(_item(1, frame=6), GCS, 0)
    assert [b.frame for b in exact.readback(0)] == [6, 6]


def test_unsupported_frame_is_refused():
    s = _server()
    s.handle(_count(2), GCS, 0.0)
    out = s.handle(_item(0, frame=1), GCS, 0.1)  # MAV_FRAME_LOCAL_NED
    assert _types(out) == [("MISSION_ACK", mavlink2.MAV_MISSION_UNSUPPORTED_FRAME)]
    assert s.upload is None


def test_clear_from_another_gcs_during_an_upload_is_denied():
    s = _server()
    s.handle(_count(3), GCS, 0.0)
    out = s.handle(mavlink2.MAVLink_mission_clear_all_message(1, 1, 0), (254, 1), 0.1)
    # MissionItemProtocol::cancel_upload answers DENIED, then the clear fails: ERROR too.
    assert _types(out) == [("MISSION_ACK", mavlink2.MAV_MISSION_DENIED), ("MISSION_ACK", mavlink2.MAV_MISSION_ERROR)]
    assert s.upload is not None


def test_nack_times_count_down():
    s = _server(nacks=[Nack(0, mavlink2.MAV_MISSION_ERROR, 2)])
    for expect in (mavlink2.MAV_MISSION_ERROR, mavlink2.MAV_MISSION_ERROR):
        s.handle(_count(1), GCS, 0.0)
        assert s.handle(_item(0), GCS, 0.1)[0].type == expect
    s.handle(_count(1), GCS, 0.0)
    assert s.handle(_item(0), GCS, 0.1)[-1].type == mavlink2.MAV_MISSION_ACCEPTED


class _Sink:
    def write(self, data):
        self.data = bytes(data)


def _frame(key, stamp, msg=None):
    mav = mavlink2.MAVLink(_Sink(), 255, 190)
    mav.signing.secret_key = key
    mav.signing.sign_outgoing = True
    mav.signing.timestamp = stamp
    mav.send(msg or mavlink2.MAVLink_mission_request_list_message(1, 1, 0))
    return mav.file.data


def test_verifier_verdicts():
    key = bytes(32)
    v = Verifier(key)
    now = 10**12
    ok = _frame(key, now)
    assert v.check(ok, 255, 190, now)[0] is Verdict.OK
    assert v.check(ok, 255, 190, now)[0] is Verdict.REPLAY
    flipped = bytearray(_frame(key, now + 5))
    flipped[12] ^= 0x01
    assert v.check(bytes(flipped), 255, 190, now)[0] is Verdict.BAD_SIGNATURE
    unsigned = mavlink2.MAVLink_mission_request_list_message(1, 1, 0).pack(mavlink2.MAVLink(None, 255, 190))
    assert v.check(unsigned, 255, 190, now)[0] is Verdict.UNSIGNED


def test_forged_frame_with_a_future_timestamp_does_not_lock_out_the_real_sender():
    key, wrong = bytes(32), bytes([1] * 32)
    v = Verifier(key)
    now = 10**12
    assert v.check(_frame(key, now), 255, 190, now)[0] is Verdict.OK
    assert v.check(_frame(wrong, now + 10**9), 255, 190, now)[0] is Verdict.BAD_SIGNATURE
    assert v.check(_frame(key, now + 1), 255, 190, now)[0] is Verdict.OK


def test_outgoing_signing_timestamps_follow_the_wall_clock():
    from sortie_sitl.runner import Packer
    from sortie_sitl.signing import timestamp_now

    wall = [1.9e9]
    packer = Packer(1, bytes(32), wall=lambda: wall[0])
    hb = mavlink2.MAVLink_heartbeat_message(1, 3, 0, 0, 3, 3)

    def stamp(frame):
        return int.from_bytes(frame[-12:-6], "little")

    first = stamp(packer.pack(hb))
    assert first == timestamp_now(1.9e9)
    assert stamp(packer.pack(hb)) == first + 1  # strictly increasing within the same 10 us
    wall[0] += 120.0  # two minutes later a new GCS must still accept us
    assert stamp(packer.pack(hb)) == timestamp_now(1.9e9 + 120.0)
    # A fresh receiver (its clock = wall) accepts it as a new stream.
    v = Verifier(bytes(32))
    assert v.check(packer.pack(hb), 1, 1, timestamp_now(wall[0]))[0] is Verdict.OK
