"""Fixtures: start a mock autopilot process on a free loopback port and a
pymavlink GCS for it; stop it and read its dump afterwards."""

from __future__ import annotations

import json
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
SITL = HERE.parent
sys.path.insert(0, str(SITL))
sys.path.insert(0, str(HERE))

from gcs import Gcs  # noqa: E402

MOCK = SITL / "mock_autopilot.py"


def free_udp_port() -> int:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


class MockProcess:
    def __init__(self, tmp: Path, sysid: int, args: list[str], vehicle_listens: bool = False,
                 port: int | None = None):
        self.port = port if port is not None else free_udp_port()
        self.sysid = sysid
        self.ready = tmp / f"ready-{sysid}-{self.port}.json"
        self.dump_path = tmp / f"dump-{sysid}-{self.port}.json"
        mode = "udpin" if vehicle_listens else "udpout"
        cmd = [sys.executable, str(MOCK), "--sysid", str(sysid), "--link", f"{mode}:127.0.0.1:{self.port}",
               "--ready-file", str(self.ready), "--dump", str(self.dump_path), *args]
        self.stderr_path = tmp / f"stderr-{sysid}-{self.port}.txt"
        self._stderr = open(self.stderr_path, "w")
        self.proc = subprocess.Popen(cmd, stderr=self._stderr)
        deadline = time.monotonic() + 10
        while not self.ready.exists():
            if self.proc.poll() is not None:
                raise RuntimeError(f"mock exited {self.proc.returncode}: {self.stderr_path.read_text()}")
            if time.monotonic() > deadline:
                raise RuntimeError("mock did not become ready")
            time.sleep(0.02)
        self.info = json.loads(self.ready.read_text())

    def gcs_url(self) -> str:
        # The GCS takes the other side of the vehicle's link.
        if self.info["link"].startswith("udpin"):
            return f"udpout:127.0.0.1:{self.port}"
        return f"udpin:127.0.0.1:{self.port}"

    def dump(self) -> dict:
        return json.loads(self.dump_path.read_text())

    def request_dump(self, timeout: float = 2.0) -> dict:
        before = self.dump_path.stat().st_mtime_ns if self.dump_path.exists() else 0
        self.proc.send_signal(signal.SIGUSR1)
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self.dump_path.exists() and self.dump_path.stat().st_mtime_ns != before:
                return self.dump()
            time.sleep(0.02)
        return self.dump()

    def stop(self) -> dict:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(5)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(5)
        self._stderr.close()
        return self.dump()


TEST_LIMIT_S = 60


@pytest.fixture(autouse=True)
def bounded_run_time():
    """Every test ends within TEST_LIMIT_S: a hang fails the test instead of the CI run."""

    def too_long(signum, frame):
        raise TimeoutError(f"test ran longer than {TEST_LIMIT_S} s")

    previous = signal.signal(signal.SIGALRM, too_long)
    signal.alarm(TEST_LIMIT_S)
    yield
    signal.alarm(0)
    signal.signal(signal.SIGALRM, previous)


@pytest.fixture
def start_mock(tmp_path):
    started: list[tuple[MockProcess, list[Gcs]]] = []

    def start(*args: str, sysid: int = 7, vehicle_listens: bool = False, key: bytes | None = None,
              wait_heartbeat: bool = True):
        port = free_udp_port()
        if vehicle_listens:
            mock = MockProcess(tmp_path, sysid, list(args), vehicle_listens, port)
            gcs = Gcs(mock.gcs_url(), key=key)
        else:
            # As with SITL: the GCS listens first, so the first heartbeat is not lost.
            gcs = Gcs(f"udpin:127.0.0.1:{port}", key=key)
            mock = MockProcess(tmp_path, sysid, list(args), vehicle_listens, port)
        started.append((mock, [gcs]))
        if vehicle_listens:
            gcs.hello()
        if wait_heartbeat:
            assert gcs.wait_heartbeat(5.0) is not None, "no heartbeat from the mock"
        return mock, gcs

    yield start
    for mock, gcss in started:
        for g in gcss:
            g.close()
        mock.stop()
