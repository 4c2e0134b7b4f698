"""The process as a test harness sees it: flags, signals, files."""

import json
import signal
import subprocess
import sys
import time

from conftest import MOCK, free_udp_port
from gcs import Gcs, M, waypoints


def _run(*args, timeout=20):
    return subprocess.run([sys.executable, str(MOCK), *args], capture_output=True, text=True, timeout=timeout)


def test_sigint_writes_the_dump_and_exits_cleanly(tmp_path):
    port = free_udp_port()
    gcs = Gcs(f"udpin:127.0.0.1:{port}")
    ready, dump = tmp_path / "r.json", tmp_path / "d.json"
    proc = subprocess.Popen([sys.executable, str(MOCK), "--sysid", "3", "--link", f"udpout:127.0.0.1:{port}",
                             "--ready-file", str(ready), "--dump", str(dump)])
    try:
        deadline = time.monotonic() + 10
        while not ready.exists():
            assert time.monotonic() < deadline and proc.poll() is None
            time.sleep(0.02)
        info = json.loads(ready.read_text())
        assert info["pid"] == proc.pid and info["sysid"] == 3 and info["local_port"] > 0
        assert gcs.wait_heartbeat(3).get_srcSystem() == 3
        assert gcs.upload(3, waypoints(2)).result == M.MAV_MISSION_ACCEPTED
    finally:
        proc.send_signal(signal.SIGINT)
        proc.wait(5)
        gcs.close()
    assert proc.returncode == 0
    data = json.loads(dump.read_text())
    assert data["uploads_completed"] == 1 and len(data["mission"]) == 3


def test_bad_flags_exit_2_naming_the_flag(tmp_path):
    p = _run("--sysid", "0", "--link", "udpout:127.0.0.1:14550")
    assert p.returncode == 2 and "--sysid" in p.stderr
    p = _run("--sysid", "1", "--link", "tcp:127.0.0.1:5760")
    assert p.returncode == 2 and "--link" in p.stderr
    p = _run("--sysid", "1", "--link", "udpout:127.0.0.1:14550", "--nack", "3:SOMETHING")
    assert p.returncode == 2 and "--nack" in p.stderr
    p = _run("--sysid", "1", "--link", "udpout:127.0.0.1:14550", "--drop", "1.5")
    assert p.returncode == 2 and "--drop" in p.stderr
    p = _run("--sysid", "1", "--link", "udpout:127.0.0.1:14550", "--dump", str(tmp_path / "no" / "d.json"))
    assert p.returncode == 2 and "folder does not exist" in p.stderr


def test_port_in_use_is_reported(tmp_path):
    import socket

    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    try:
        p = _run("--sysid", "1", "--link", f"udpin:127.0.0.1:{s.getsockname()[1]}")
    finally:
        s.close()
    assert p.returncode == 2 and "in use" in p.stderr
