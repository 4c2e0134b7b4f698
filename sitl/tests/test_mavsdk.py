"""MAVSDK's own vehicle side (MissionRawServer, in mavsdk_vehicle.py) against a
pymavlink GCS: what it announces, a round trip of a mixed mission on a clean
link and through the lossy relay, its retry rules, and the process around it."""

from __future__ import annotations

import math
import signal
import socket
import struct
import subprocess
import sys
import time

from conftest import free_udp_port
from gcs import Gcs, Item, M
from polite_gcs import PoliteGcs, Stats
from procs import MAVSDK_VEHICLE, Relay, Vehicle, children_of, processes_named

FIELDS = ("seq", "frame", "command", "current", "autocontinue", "param1", "param2", "param3", "param4",
          "x", "y", "z", "mission_type")
FLOATS = {"param1", "param2", "param3", "param4", "z"}


def f32(v: float) -> float:
    return struct.unpack("<f", struct.pack("<f", v))[0]


def mixed_mission(n_legs: int = 4) -> list[Item]:
    """Home, takeoff, then legs of waypoints, loiters, speed changes and camera
    triggers, and RTL: commands 16, 22, 19, 178, 203, 20 (MISSION_ITEM_INT)."""
    lat0, lon0 = -353632620, 1491652370
    items = [Item(0, 0, 16, lat0, lon0, 584.0, current=1)]

    def add(frame, command, x=0, y=0, z=0.0, **kw):
        items.append(Item(len(items), frame, command, x, y, z, **kw))

    add(3, 22, lat0 + 1000, lon0, 80.25, param1=12.5)                      # NAV_TAKEOFF, pitch
    for leg in range(n_legs):
        lat, lon = lat0 + 20000 * (leg + 1), lon0 + 15000 * (leg % 3)
        add(6, 16, lat, lon, 100.0 + leg * 7.3, param2=30.0, param4=float("nan"))  # WAYPOINT, yaw NaN
        add(2, 178, param1=0.0, param2=22.0 + leg, param3=-1.0)           # DO_CHANGE_SPEED
        add(6, 16, lat + 5000, lon - 7000, 120.123, param1=2.0)           # WAYPOINT with hold
        add(3, 19, lat + 9000, lon - 9000, 110.0, param1=30.0, param3=-80.0)  # LOITER_TIME
        add(2, 203, x=0, y=0, z=1.0, param1=1.0)                          # DO_DIGICAM_CONTROL, shoot
        add(6, 16, lat + 12000, lon, 95.5)
    add(2, 20)                                                            # RTL
    return items


def same_item(sent: Item, got: dict) -> list[str]:
    """Field-by-field differences between what was sent and a dump's or a download's
    item (float32 on the wire; NaN is null in JSON)."""
    diffs = []
    for name in FIELDS:
        want, have = getattr(sent, name), got[name]
        if name in FLOATS:
            want = f32(want)
            if math.isnan(want):
                if not (have is None or (isinstance(have, float) and math.isnan(have))):
                    diffs.append(f"{name}: sent NaN, got {have}")
                continue
        if have != want:
            diffs.append(f"{name}: sent {want!r}, got {have!r}")
    return diffs


def assert_holds(items: list[Item], got: list[dict], what: str) -> None:
    assert len(got) == len(items), f"{what}: {len(got)} items, sent {len(items)}"
    for sent, have in zip(items, got):
        d = same_item(sent, have)
        assert not d, f"{what}, seq {sent.seq}: {d}"


def msg_dict(m) -> dict:
    return {name: getattr(m, name) for name in FIELDS}


def start_direct(tmp_path, sysid: int, *args: str):
    port = free_udp_port()
    gcs = Gcs(f"udpin:127.0.0.1:{port}")
    vehicle = Vehicle(tmp_path, sysid, f"udpout:127.0.0.1:{port}", *args)
    assert gcs.wait_heartbeat(5) is not None, "no heartbeat from the MAVSDK vehicle"
    return vehicle, gcs


def collect(gcs, types, want, timeout: float) -> list:
    """Messages of `types` until `want(messages)` holds or the timeout passes."""
    out = []
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and not want(out):
        m = gcs.recv(types, deadline - time.monotonic())
        if m is not None:
            out.append(m)
    return out


def test_heartbeat_home_position_and_params(tmp_path):
    vehicle, gcs = start_direct(tmp_path, 31, "--home", "-35.1,149.2,600.5",
                                "--param", "ALPHA=3", "--param", "BETA_GAMMA=2.5")
    try:
        hb = gcs.wait_heartbeat(3)
        assert (hb.get_srcSystem(), hb.get_srcComponent()) == (31, 1)
        # What MAVSDK says for an autopilot component: GENERIC / GENERIC, which sortie's
        # client accepts (it skips only MAV_TYPE_GCS and MAV_AUTOPILOT_INVALID).
        assert (hb.type, hb.autopilot) == (M.MAV_TYPE_GENERIC, M.MAV_AUTOPILOT_GENERIC)

        # MAV_CMD_REQUEST_MESSAGE(HOME_POSITION) is answered: HOME_POSITION, then the ACK.
        gcs.conn.mav.command_long_send(31, 1, M.MAV_CMD_REQUEST_MESSAGE, 0, 242, 0, 0, 0, 0, 0, 0)
        got = collect(gcs, ["HOME_POSITION", "COMMAND_ACK"],
                      lambda ms: any(m.get_type() == "COMMAND_ACK" for m in ms)
                      and any(m.get_type() == "HOME_POSITION" for m in ms), 3)
        acks = [m for m in got if m.get_type() == "COMMAND_ACK"]
        homes = [m for m in got if m.get_type() == "HOME_POSITION"]
        assert acks and acks[0].command == M.MAV_CMD_REQUEST_MESSAGE and acks[0].result == M.MAV_RESULT_ACCEPTED
        assert homes and (homes[0].latitude, homes[0].longitude) == (-351000000, 1492000000)
        # MAVSDK 4.1.0 scales the altitude by 1e-3 instead of 1e3 (mm): 600.5 m goes out as 0.
        assert homes[0].altitude == int(600.5 * 1e-3) == 0

        # Parameters: integers go out as MAV_PARAM_TYPE_INT32 in the bytes of the float.
        gcs.conn.mav.param_request_read_send(31, 1, b"ALPHA", -1)
        p = gcs.recv(["PARAM_VALUE"], 2)
        assert p is not None and p.param_id == "ALPHA" and p.param_type == M.MAV_PARAM_TYPE_INT32
        assert struct.unpack("<i", struct.pack("<f", p.param_value))[0] == 3
        gcs.conn.mav.param_request_list_send(31, 1)
        values = collect(gcs, ["PARAM_VALUE"], lambda ms: len({m.param_id for m in ms}) >= 2, 3)
        by_name = {m.param_id: m for m in values}
        assert set(by_name) == {"ALPHA", "BETA_GAMMA"} and by_name["BETA_GAMMA"].param_count == 2
        assert by_name["BETA_GAMMA"].param_type == M.MAV_PARAM_TYPE_REAL32 and by_name["BETA_GAMMA"].param_value == 2.5
    finally:
        gcs.close()
        assert vehicle.stop() == 0


def test_upload_readback_and_clear_hold_exactly_what_was_sent(tmp_path):
    vehicle, gcs = start_direct(tmp_path, 32)
    try:
        items = mixed_mission(5)
        assert len(items) >= 30 and {i.command for i in items} == {16, 19, 20, 22, 178, 203}
        res = gcs.upload(32, items)
        assert res.result == M.MAV_MISSION_ACCEPTED
        assert res.requests == list(range(len(items))) and res.request_types == {"MISSION_REQUEST_INT"}
        deadline = time.monotonic() + 3
        while vehicle.dump()["uploads_received"] < 1 and time.monotonic() < deadline:
            time.sleep(0.02)
        dump = vehicle.dump()
        assert dump["uploads_received"] == 1 and dump["incoming_results"] == {"SUCCESS": 1}
        # MAVSDK's app gets every field as sent: nothing is rewritten.
        assert_holds(items, dump["mission"], "the vehicle's incoming mission")

        # A download serves the last incoming mission; the app hands nothing over.
        back = gcs.download(32)
        assert back is not None
        assert_holds(items, [msg_dict(m) for m in back], "the download")

        # A geofence is a plan of its own (mission_type 1), kept beside the mission.
        fence = [Item(i, 5, 5001, -353600000 + 3000 * i, 1491600000 + 2000 * (i % 2), 0.0, param1=3.0,
                      mission_type=1) for i in range(3)]
        assert gcs.upload(32, fence, mission_type=1).result == M.MAV_MISSION_ACCEPTED
        back = gcs.download(32, mission_type=1)
        assert back is not None
        assert_holds(fence, [msg_dict(m) for m in back], "the fence download")
        assert len(gcs.download(32)) == len(items)

        assert gcs.clear(32) == M.MAV_MISSION_ACCEPTED
        deadline = time.monotonic() + 3
        while vehicle.dump()["clears"] < 1 and time.monotonic() < deadline:
            time.sleep(0.02)
        dump = vehicle.dump()
        assert dump["clears"] == 1 and dump["mission"] == []
        assert_holds(fence, dump["fence"], "the fence after clearing the mission")
        assert gcs.download(32) == []  # MISSION_COUNT 0
        assert len(gcs.download(32, mission_type=1)) == len(fence)
    finally:
        gcs.close()
        assert vehicle.stop() == 0
    assert vehicle.dump()["mission"] == []


def test_round_trip_through_a_lossy_relay(tmp_path):
    """20 % loss each way, 20 % duplicates, 20 % reordering, between the polite GCS
    and MAVSDK (its protocol timeout at 0.25 s to keep the test short)."""
    gcs_port, relay_port = free_udp_port(), free_udp_port()
    gcs = PoliteGcs(f"udpin:127.0.0.1:{gcs_port}")
    relay = Relay(tmp_path, f"udpin:127.0.0.1:{relay_port}", f"udpout:127.0.0.1:{gcs_port}",
                  "--drop", "0.2", "--duplicate", "0.2", "--reorder", "0.2", "--seed", "11")
    vehicle = Vehicle(tmp_path, 33, f"udpout:127.0.0.1:{relay_port}", "--timeout-s", "0.25")
    try:
        assert gcs.wait_heartbeat(8) is not None
        items = mixed_mission(4)
        up, down = Stats(), Stats()
        t0 = time.monotonic()
        result = gcs.upload(33, items, step_timeout=0.12, stall_timeout=1.6, final_quiet=0.7,
                            total_timeout=25, stats=up)
        assert result == M.MAV_MISSION_ACCEPTED, up
        up.notes.append(f"took {time.monotonic() - t0:.1f} s")
        t0 = time.monotonic()
        back = gcs.download(33, step_timeout=0.12, tries=3, total_timeout=25, stats=down)
        assert back is not None, down
        down.notes.append(f"took {time.monotonic() - t0:.1f} s")
        assert_holds(items, [msg_dict(m) for m in back], "the download through the relay")
        assert_holds(items, vehicle.dump()["mission"], "the vehicle's incoming mission")
        assert gcs.clear(33) == M.MAV_MISSION_ACCEPTED
        print(f"upload: {up}\ndownload: {down}")  # shown by pytest -s, or on failure
    finally:
        gcs.close()
        vehicle_rc = vehicle.stop()
        relay_rc = relay.stop()
    assert vehicle_rc == 0 and relay_rc == 0
    dump = vehicle.dump()
    assert dump["mission"] == [] and dump["clears"] >= 1 and dump["uploads_received"] >= 1
    stats = relay.stats()
    for key in ("dropped", "duplicated", "reordered"):
        assert stats["in"][key] > 0 and stats["out"][key] > 0, (key, stats)
    assert not processes_named("mavsdk_server")


def test_retry_rules_of_the_upload(tmp_path):
    """MavlinkMissionTransferServer::ReceiveIncomingMission: one request per protocol
    timeout, 5 in all, then it gives up without a word and its app (and later
    downloads) get the items received so far. Items with the wrong seq, duplicates
    and a second MISSION_COUNT are ignored."""
    vehicle, gcs = start_direct(tmp_path, 34, "--timeout-s", "0.25")
    c = gcs.conn
    try:
        items = mixed_mission(1)[:5]
        c.mav.mission_count_send(34, 1, len(items), 0)
        req = gcs.recv(["MISSION_REQUEST_INT"], 2)
        assert req is not None and req.seq == 0
        items[0].send(c, 34)
        items[0].send(c, 34)                       # a duplicate: ignored
        items[2].send(c, 34)                       # the wrong seq: ignored
        c.mav.mission_count_send(34, 1, len(items), 0)  # BUSY to the app, nothing on the wire
        i1 = items[1]                              # MISSION_ITEM (float): not taken
        c.mav.mission_item_send(34, 1, 1, i1.frame, i1.command, 0, 1, i1.param1, i1.param2, i1.param3,
                                i1.param4, i1.x / 1e7, i1.y / 1e7, i1.z, 0)
        c.mav.mission_ack_send(34, 1, M.MAV_MISSION_OPERATION_CANCELLED, 0)  # not a cancel
        got = collect(gcs, ["MISSION_REQUEST_INT", "MISSION_ACK"], lambda ms: False, 2.5)
        assert [m.get_type() for m in got] == ["MISSION_REQUEST_INT"] * 5, got
        assert {m.seq for m in got} == {1}
        dump = vehicle.dump()
        assert dump["incoming_results"] == {"BUSY": 1, "TIMEOUT": 1}
        assert_holds(items[:1], dump["mission"], "after the timeout")
        back = gcs.download(34)
        assert back is not None and len(back) == 1  # the partial mission is served
        # The transfer is over: a new count starts a new one.
        assert gcs.upload(34, items).result == M.MAV_MISSION_ACCEPTED
        # Nothing is awaited after the final ACK: a repeat of the last item gets no answer.
        items[-1].send(c, 34)
        assert gcs.recv(["MISSION_ACK", "MISSION_REQUEST_INT"], 0.8) is None
    finally:
        gcs.close()
        assert vehicle.stop() == 0


def test_retry_rules_of_the_download(tmp_path):
    """MavlinkMissionTransferServer::SendOutgoingMission::process_mission_request_int:
    a request ahead of the next item is ignored ("sequence incorrect"), a repeated one
    is served and rewinds the transfer to it, and an item is sent at most 5 times in a
    row ("retries exceeded"), after which the transfer is dead."""
    # A long protocol timeout, so that no timeout counts as a retry between the steps.
    vehicle, gcs = start_direct(tmp_path, 35, "--verbose", "--timeout-s", "2")
    c = gcs.conn
    try:
        items = mixed_mission(1)[:4]
        assert gcs.upload(35, items).result == M.MAV_MISSION_ACCEPTED

        def ask(seq, quiet=0.3):
            c.mav.mission_request_int_send(35, 1, seq, 0)
            m = gcs.recv(["MISSION_ITEM_INT", "MISSION_ACK"], quiet)
            if m is None:
                return None
            return (m.get_type(), m.seq if m.get_type() == "MISSION_ITEM_INT" else m.type)

        c.mav.mission_request_list_send(35, 1, 0)
        assert gcs.recv(["MISSION_COUNT"], 2).count == 4
        assert ask(0, 2) == ("MISSION_ITEM_INT", 0)
        assert ask(2) is None                      # ahead: ignored
        assert ask(1, 2) == ("MISSION_ITEM_INT", 1)
        assert ask(0, 2) == ("MISSION_ITEM_INT", 0)  # a stale repeat: served, and rewinds
        assert ask(2) is None                      # so the next in-order request is ignored
        assert ask(1, 2) == ("MISSION_ITEM_INT", 1)  # re-aligned
        for _ in range(4):
            assert ask(1, 2) == ("MISSION_ITEM_INT", 1)
        assert ask(1) is None                      # a 6th send: retries exceeded, transfer over
        assert ask(2) is None
        # A new download works; the deprecated MISSION_REQUEST gets UNSUPPORTED.
        c.mav.mission_request_list_send(35, 1, 0)
        assert gcs.recv(["MISSION_COUNT"], 2).count == 4
        c.mav.mission_request_send(35, 1, 0, 0)
        ack = gcs.recv(["MISSION_ACK"], 2)
        assert ack is not None and ack.type == M.MAV_MISSION_UNSUPPORTED
        assert ask(0, 2) == ("MISSION_ITEM_INT", 0)
        c.mav.mission_ack_send(35, 1, M.MAV_MISSION_ACCEPTED, 0)
    finally:
        gcs.close()
        assert vehicle.stop() == 0
    log = vehicle.stderr()
    assert "sequence incorrect" in log and "retries exceeded" in log  # MAVSDK's own log


def test_count_zero_then_an_upload_deadlocks_mavsdk_4_1(tmp_path):
    """MAVSDK 4.1.0: after an upload of 0 items, the first item of the next upload
    blocks its receive thread for good (ReceiveIncomingMission::process_mission_item_int
    waits on a mutex). The wrapper notices the missing heartbeats and, on SIGTERM,
    exits with 3 instead of hanging in MAVSDK's teardown. Update this test when a
    MAVSDK release fixes it."""
    vehicle, gcs = start_direct(tmp_path, 36)
    c = gcs.conn
    try:
        c.mav.mission_count_send(36, 1, 0, 0)
        ack = gcs.recv(["MISSION_ACK"], 2)
        assert ack is not None and ack.type == M.MAV_MISSION_ACCEPTED
        items = mixed_mission(1)[:3]
        c.mav.mission_count_send(36, 1, 3, 0)
        assert gcs.recv(["MISSION_REQUEST_INT"], 2).seq == 0
        items[0].send(c, 36)
        assert gcs.recv(["MISSION_REQUEST_INT", "MISSION_ACK"], 1.0) is None
        deadline = time.monotonic() + 8
        while not vehicle.dump()["hung"] and time.monotonic() < deadline:
            time.sleep(0.1)
        assert vehicle.dump()["hung"]
        assert gcs.wait_heartbeat(1.5) is None
    finally:
        gcs.close()
        rc = vehicle.stop()
    assert rc == 3 and "teardown hung" in vehicle.stderr()
    assert not children_of(vehicle.pid)


def test_signals_stop_it_cleanly_and_several_run_at_once(tmp_path):
    """No mavsdk_server child and no gRPC port in 4.x (the library runs in-process), so
    several vehicles share nothing; SIGTERM and SIGINT write the dump and exit 0."""
    port = free_udp_port()
    gcs = Gcs(f"udpin:127.0.0.1:{port}")
    a = Vehicle(tmp_path, 37, f"udpout:127.0.0.1:{port}")
    b = Vehicle(tmp_path, 38, f"udpout:127.0.0.1:{port}", "--mav-type", str(M.MAV_TYPE_FIXED_WING))
    try:
        heard = {}
        deadline = time.monotonic() + 5
        while len(heard) < 2 and time.monotonic() < deadline:
            hb = gcs.wait_heartbeat(1)
            if hb is not None:
                heard[hb.get_srcSystem()] = hb.type
        assert heard == {37: M.MAV_TYPE_GENERIC, 38: M.MAV_TYPE_FIXED_WING}
        assert children_of(a.pid) == [] and children_of(b.pid) == []
        assert not processes_named("mavsdk_server")
    finally:
        gcs.close()
        rc_a = a.stop(signal.SIGTERM)
        rc_b = b.stop(signal.SIGINT)
    assert rc_a == 0 and rc_b == 0
    for v in (a, b):
        assert v.dump()["heartbeats_sent"] > 0 and not v.dump()["hung"]
        assert not children_of(v.pid)


def _run(*args, timeout=20):
    return subprocess.run([sys.executable, str(MAVSDK_VEHICLE), *args], capture_output=True, text=True,
                          timeout=timeout)


def test_bad_flags_and_a_port_in_use_exit_2(tmp_path):
    p = _run("--sysid", "0", "--link", "udpout:127.0.0.1:14550")
    assert p.returncode == 2 and "--sysid" in p.stderr
    p = _run("--sysid", "1", "--link", "tcp:127.0.0.1:5760")
    assert p.returncode == 2 and "--link" in p.stderr
    p = _run("--sysid", "1", "--link", "udpout:127.0.0.1:14550", "--param", "NOVALUE")
    assert p.returncode == 2 and "--param" in p.stderr
    p = _run("--sysid", "1", "--link", "udpout:127.0.0.1:14550", "--dump", str(tmp_path / "no" / "d.json"))
    assert p.returncode == 2 and "folder does not exist" in p.stderr
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    try:
        p = _run("--sysid", "1", "--link", f"udpin:127.0.0.1:{s.getsockname()[1]}")
    finally:
        s.close()
    assert p.returncode == 2 and "in use" in p.stderr
