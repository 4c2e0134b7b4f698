"""MAVLink 2 signing: with a key the mock signs what it sends and turns away
unsigned, wrongly signed and replayed messages."""

import subprocess
import sys
import time

from conftest import MOCK, free_udp_port
from gcs import M, waypoints
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

KEY = bytes(range(1, 33))
OTHER_KEY = bytes(range(2, 34))


def _key_file(tmp_path, key=KEY):
    path = tmp_path / "signing.key"
    path.write_text(key.hex().upper()[:32] + " " + key.hex()[32:] + "\n")
    return str(path)


class _Sink:
    def write(self, data):
        self.data = bytes(data)


def _signed_frame(msg, key, timestamp, compid=190):
    mav = mavlink2.MAVLink(_Sink(), 255, compid)
    mav.signing.secret_key = key
    mav.signing.sign_outgoing = True
    mav.signing.link_id = 3
    mav.signing.timestamp = timestamp
    mav.send(msg)
    return mav.file.data


def test_signed_gcs_is_served_and_replies_are_signed(start_mock, tmp_path):
    mock, gcs = start_mock("--signing-key", _key_file(tmp_path), key=KEY)
    hb = gcs.wait_heartbeat(2)
    assert hb.get_signed()  # pymavlink checked it with the same key
    assert gcs.upload(mock.sysid, waypoints(3)).result == M.MAV_MISSION_ACCEPTED
    back = gcs.download(mock.sysid)
    assert len(back) == 4 and all(m.get_signed() for m in back)
    dump = mock.stop()
    assert len(dump["mission"]) == 4
    assert dump["rejected_unsigned"] == 0 and dump["rejected_bad_signature"] == 0


def test_unsigned_messages_are_rejected(start_mock, tmp_path):
    # A GCS without a key still hears the (signed) heartbeat: pymavlink does not check.
    mock, gcs = start_mock("--signing-key", _key_file(tmp_path))
    res = gcs.upload(mock.sysid, waypoints(2), step_timeout=0.3, retries=2)
    assert res.result is None and res.requests == []
    dump = mock.stop()
    assert dump["rejected_unsigned"] >= 1 and dump["mission"] == []
    assert any("rejected unsigned MISSION_COUNT" in e for e in dump["events"])


def test_wrong_key_is_rejected(start_mock, tmp_path):
    # The GCS's pymavlink turns the mock's heartbeats away (wrong key), so do
    # not wait for one; it learns the mock's address from the raw datagrams.
    mock, gcs = start_mock("--signing-key", _key_file(tmp_path), key=OTHER_KEY, wait_heartbeat=False)
    time.sleep(0.3)
    res = gcs.upload(mock.sysid, waypoints(2), step_timeout=0.3, retries=2)
    assert res.result is None and res.requests == []
    dump = mock.stop()
    assert dump["rejected_bad_signature"] >= 1 and dump["rejected_replay"] == 0
    assert dump["mission"] == []


def test_replayed_message_is_rejected(start_mock, tmp_path):
    mock, gcs = start_mock("--signing-key", _key_file(tmp_path), key=KEY)
    from sortie_sitl.signing import timestamp_now

    frame = _signed_frame(mavlink2.MAVLink_mission_request_list_message(mock.sysid, 1, 0), KEY, timestamp_now())
    gcs.conn.write(frame)
    first = gcs.recv(["MISSION_COUNT"], 1.0)
    assert first is not None and first.count == 1
    gcs.conn.write(frame)  # the very same bytes again
    assert gcs.recv(["MISSION_COUNT"], 0.6) is None
    # A new stream (another component) whose timestamp is ten minutes old is a replay too.
    old = _signed_frame(mavlink2.MAVLink_mission_request_list_message(mock.sysid, 1, 0), KEY,
                        timestamp_now() - 10 * 60 * 100_000, compid=191)
    gcs.conn.write(old)
    assert gcs.recv(["MISSION_COUNT"], 0.6) is None
    # ...while a fresh one from that component is served.
    gcs.conn.write(_signed_frame(mavlink2.MAVLink_mission_request_list_message(mock.sysid, 1, 0), KEY,
                                 timestamp_now() + 10, compid=191))
    assert gcs.recv(["MISSION_COUNT"], 1.0) is not None
    dump = mock.stop()
    assert dump["rejected_replay"] == 2 and dump["rejected_bad_signature"] == 2
    assert any("rejected replay MISSION_REQUEST_LIST" in e for e in dump["events"])


def test_malformed_key_file_is_a_usage_error(tmp_path):
    bad = tmp_path / "bad.key"
    bad.write_text("abcd\n")
    port = free_udp_port()
    p = subprocess.run([sys.executable, str(MOCK), "--sysid", "1", "--link", f"udpout:127.0.0.1:{port}",
                        "--signing-key", str(bad)], capture_output=True, text=True, timeout=20)
    assert p.returncode == 2
    assert "bad.key" in p.stderr and "64 hex" in p.stderr
