"""The lossy relay on its own: transparent without faults, both link layouts,
the mock behind it, its flags, and its faults seeded as the mock's own link."""

from __future__ import annotations

import random
import socket
import subprocess
import sys

from conftest import free_udp_port
from gcs import Gcs, M, waypoints
from procs import RELAY, Mock, Relay

import lossy_relay
from sortie_sitl.link import FaultyPipe, PipeFaults


def test_relay_without_faults_passes_everything_sitl_layout(tmp_path):
    """vehicle --udpout--> relay (udpin) --udpout--> GCS (udpin)."""
    gcs_port, relay_port = free_udp_port(), free_udp_port()
    gcs = Gcs(f"udpin:127.0.0.1:{gcs_port}")
    relay = Relay(tmp_path, f"udpin:127.0.0.1:{relay_port}", f"udpout:127.0.0.1:{gcs_port}")
    mock = Mock(tmp_path, 51, f"udpout:127.0.0.1:{relay_port}")
    try:
        assert gcs.wait_heartbeat(5).get_srcSystem() == 51
        items = waypoints(6)
        res = gcs.upload(51, items)
        assert res.result == M.MAV_MISSION_ACCEPTED and res.requests == list(range(len(items)))
        assert len(gcs.download(51)) == len(items)
    finally:
        gcs.close()
        assert mock.stop() == 0
        assert relay.stop() == 0
    s = relay.stats()
    for d in ("in", "out"):
        assert s[d]["received"] > 0 and s[d]["sent"] == s[d]["received"]
        assert s[d]["dropped"] == s[d]["duplicated"] == s[d]["reordered"] == s[d]["undeliverable"] == 0
    assert [(i["x"], i["y"]) for i in mock.dump()["mission"]] == [(i.x, i.y) for i in items]


def test_relay_reverse_layout_with_losses_and_the_mock(tmp_path):
    """GCS --udpout--> relay (udpin) --udpout--> vehicle (udpin): the relay replies to
    whoever wrote last on its GCS side, as pymavlink does."""
    vehicle_port, relay_port = free_udp_port(), free_udp_port()
    mock = Mock(tmp_path, 52, f"udpin:127.0.0.1:{vehicle_port}", "--rerequest-ms", "150")
    relay = Relay(tmp_path, f"udpout:127.0.0.1:{vehicle_port}", f"udpin:127.0.0.1:{relay_port}",
                  "--drop", "0.15", "--duplicate", "0.2", "--reorder", "0.2", "--latency-ms", "5", "--seed", "4")
    gcs = Gcs(f"udpout:127.0.0.1:{relay_port}")
    try:
        heard = None
        for _ in range(20):
            gcs.hello()
            heard = gcs.wait_heartbeat(0.5)
            if heard is not None:
                break
        assert heard is not None and heard.get_srcSystem() == 52
        items = waypoints(12)
        res = gcs.upload(52, items, step_timeout=0.25, retries=40, total_timeout=30)
        assert res.result == M.MAV_MISSION_ACCEPTED, res
    finally:
        gcs.close()
        assert mock.stop() == 0
        assert relay.stop() == 0
    assert [(i["x"], i["y"]) for i in mock.dump()["mission"]] == [(i.x, i.y) for i in items]
    s = relay.stats()
    assert s["dropped_in"] > 0 and s["dropped_out"] > 0
    assert s["duplicated_in"] > 0 and s["duplicated_out"] > 0
    assert s["reordered_in"] + s["reordered_out"] > 0


def test_relay_faults_are_seeded_as_the_mocks_link():
    """Same seed, same probabilities, same packets: the relay drops, doubles and holds
    back exactly what the mock's own Link would (its pipes are link.py's FaultyPipe,
    seeded '<seed>:in' toward the vehicle and '<seed>:out' from it)."""
    args = lossy_relay.parse_args(["--vehicle", "udpin:127.0.0.1:0", "--gcs", "udpin:127.0.0.1:0",
                                   "--drop-in", "0.3", "--drop-out", "0.1", "--duplicate", "0.2",
                                   "--reorder", "0.2", "--seed", "9"])
    relay = lossy_relay.Relay(args)
    try:
        for direction, tag, drop in ((relay.to_vehicle, "in", 0.3), (relay.from_vehicle, "out", 0.1)):
            mine = FaultyPipe(PipeFaults(drop, 0.2, 0.2, 0.0), random.Random(f"9:{tag}"))
            out_a, out_b = [], []
            for i in range(500):
                data = i.to_bytes(2, "big")
                direction.pipe.push(data, i * 0.01)
                mine.push(data, i * 0.01)
                out_a += direction.pipe.due(i * 0.01)
                out_b += mine.due(i * 0.01)
            assert out_a == out_b
            assert (direction.pipe.dropped, direction.pipe.duplicated, direction.pipe.reordered) == \
                (mine.dropped, mine.duplicated, mine.reordered)
    finally:
        relay.vehicle.close()
        relay.gcs.close()


def _run(*args):
    return subprocess.run([sys.executable, str(RELAY), *args], capture_output=True, text=True, timeout=20)


def test_relay_bad_flags_and_a_port_in_use_exit_2(tmp_path):
    ok = ["--vehicle", "udpin:127.0.0.1:0", "--gcs", "udpout:127.0.0.1:14550"]
    p = _run(*ok, "--drop", "1.5")
    assert p.returncode == 2 and "--drop" in p.stderr
    p = _run("--vehicle", "tcp:127.0.0.1:5760", "--gcs", "udpout:127.0.0.1:14550")
    assert p.returncode == 2 and "--vehicle" in p.stderr
    p = _run("--vehicle", "udpin:127.0.0.1:0")
    assert p.returncode == 2 and "--gcs" in p.stderr
    p = _run(*ok, "--stats", str(tmp_path / "no" / "s.json"))
    assert p.returncode == 2 and "folder does not exist" in p.stderr
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    try:
        p = _run("--vehicle", f"udpin:127.0.0.1:{s.getsockname()[1]}", "--gcs", "udpout:127.0.0.1:14550")
    finally:
        s.close()
    assert p.returncode == 2 and "in use" in p.stderr
