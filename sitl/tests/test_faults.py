"""Injected faults: lossy links still converge with a retrying GCS; silence,
reboot and latency behave as announced; the fault pattern follows the seed."""

import random
import time

import pytest

from gcs import M, waypoints
from sortie_sitl.link import FaultyPipe, PipeFaults


def _upload_and_verify(mock, gcs, n=12):
    items = waypoints(n)
    res = gcs.upload(mock.sysid, items, step_timeout=0.25, retries=40, total_timeout=30)
    assert res.result == M.MAV_MISSION_ACCEPTED, res
    back = gcs.download(mock.sysid, step_timeout=0.25, retries=40)
    assert back is not None
    assert [(m.x, m.y) for m in back[1:]] == [(i.x, i.y) for i in items[1:]]
    return items


@pytest.mark.parametrize("faults", [
    ["--drop", "0.2"],
    ["--duplicate", "0.3"],
    ["--reorder", "0.3"],
    ["--drop-in", "0.15", "--drop-out", "0.15", "--duplicate", "0.2", "--reorder", "0.2", "--latency-ms", "20"],
])
def test_lossy_link_converges_with_a_retrying_gcs(start_mock, faults):
    mock, gcs = start_mock("--seed", "3", "--rerequest-ms", "150", *faults)
    items = _upload_and_verify(mock, gcs)
    dump = mock.stop()
    assert [(d["x"], d["y"]) for d in dump["mission"]] == [(i.x, i.y) for i in items]
    c = dump["counters"]
    # The faults really happened (otherwise this test proves nothing).
    if "--drop" in faults or "--drop-in" in faults:
        assert c["dropped_in"] > 0 and c["dropped_out"] > 0
    if "--duplicate" in faults:
        assert c["duplicated_in"] > 0 and c["duplicated_out"] > 0
    if "--reorder" in faults:
        assert c["reordered_in"] > 0 and c["reordered_out"] > 0


def test_latency_delays_answers(start_mock):
    mock, gcs = start_mock("--latency-ms", "150")
    t0 = time.monotonic()
    gcs.conn.mav.mission_request_list_send(mock.sysid, 1, 0)
    assert gcs.recv(["MISSION_COUNT"], 2) is not None
    rtt = time.monotonic() - t0
    assert 0.3 <= rtt < 1.0


def test_silent_after_stops_everything(start_mock):
    mock, gcs = start_mock("--silent-after", "2")
    res = gcs.upload(mock.sysid, waypoints(4), step_timeout=0.3, retries=3)
    assert res.result is None and res.requests[:3] == [0, 1, 2]
    assert gcs.recv(["HEARTBEAT"], 1.5) is None  # heartbeats stopped too
    dump = mock.stop()
    assert dump["mission"] == [] and any("silent" in e for e in dump["events"])


def test_reboot_loses_the_mission_and_comes_back_busy(start_mock):
    mock, gcs = start_mock("--reboot-at", "3", "--reboot-quiet-ms", "1000", "--reboot-busy-ms", "1500")
    first = waypoints(2)  # 3 items: never sends seq 3
    assert gcs.upload(mock.sysid, first).result == M.MAV_MISSION_ACCEPTED
    assert len(mock.request_dump()["mission"]) == 3
    items = waypoints(5)
    gcs.conn.mav.mission_count_send(mock.sysid, 1, len(items), 0)
    for seq in range(4):
        req = gcs.recv(["MISSION_REQUEST_INT"], 1)
        assert req is not None and req.seq == seq
        items[seq].send(gcs.conn, mock.sysid)
    t_reboot = time.monotonic()
    # Quiet while rebooting: nothing at all, heartbeats included.
    assert gcs.conn.recv_match(blocking=True, timeout=0.8) is None
    assert gcs.recv(["HEARTBEAT"], 1.0) is not None
    # Right after the reboot: NO_SPACE, as an ArduPilot just booted.
    gcs.conn.mav.mission_count_send(mock.sysid, 1, 2, 0)
    assert gcs.recv(["MISSION_ACK"], 1).type == M.MAV_MISSION_NO_SPACE
    assert time.monotonic() - t_reboot < 2.5
    # The mission is gone: only home reads back.
    assert len(gcs.download(mock.sysid)) == 1
    # The reboot fires once: a retried upload goes through once the vehicle is ready.
    while True:
        result = gcs.upload(mock.sysid, items).result
        if result != M.MAV_MISSION_NO_SPACE or time.monotonic() - t_reboot > 6:
            break
        time.sleep(0.1)
    assert result == M.MAV_MISSION_ACCEPTED
    assert time.monotonic() - t_reboot >= 2.5
    dump = mock.stop()
    assert dump["reboots"] == 1 and len(dump["mission"]) == 6


def test_pipe_is_deterministic_per_seed_and_loses_the_announced_share():
    def run(seed):
        pipe = FaultyPipe(PipeFaults(drop=0.25, duplicate=0.1, reorder=0.1), random.Random(seed))
        out = []
        for i in range(4000):
            pipe.push(i.to_bytes(2, "big"), now=i * 0.01)
            out.extend(pipe.due(i * 0.01))
        out.extend(pipe.due(1e9))
        return pipe, [int.from_bytes(b, "big") for b in out]

    a, out_a = run(5)
    b, out_b = run(5)
    _, out_c = run(6)
    assert out_a == out_b and out_a != out_c
    assert 0.22 < a.dropped / 4000 < 0.28
    assert 0.07 < a.duplicated / 3000 < 0.13
    assert len(out_a) == 4000 - a.dropped + a.duplicated
    swaps = sum(1 for x, y in zip(out_a, out_a[1:]) if y < x)
    assert swaps > 100  # reordered packets arrive after a later one


def test_pipe_releases_a_held_packet_when_nothing_follows():
    pipe = FaultyPipe(PipeFaults(reorder=1.0), random.Random(1))
    pipe.push(b"a", now=0.0)
    assert pipe.due(0.1) == []
    assert pipe.due(0.6) == [b"a"]


def test_pipe_latency():
    pipe = FaultyPipe(PipeFaults(latency_s=0.2), random.Random(1))
    pipe.push(b"a", now=1.0)
    assert pipe.due(1.19) == [] and pipe.due(1.2) == [b"a"]
