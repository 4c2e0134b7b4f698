"""Processes the MAVSDK and relay tests start: a MAVSDK vehicle, the lossy relay,
the mock; each waits for its ready file and is stopped with SIGTERM."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Optional

SITL = Path(__file__).resolve().parent.parent
MAVSDK_VEHICLE = SITL / "mavsdk_vehicle.py"
RELAY = SITL / "lossy_relay.py"
MOCK = SITL / "mock_autopilot.py"


class Proc:
    def __init__(self, tmp: Path, name: str, cmd: list[str], ready: Optional[Path], timeout: float = 15.0):
        self.name = name
        self.ready = ready
        self.stderr_path = tmp / f"{name}.stderr"
        self._stderr = open(self.stderr_path, "w")
        self.proc = subprocess.Popen(cmd, stderr=self._stderr, stdin=subprocess.DEVNULL)
        self.pid = self.proc.pid
        self.info: dict = {}
        if ready is not None:
            deadline = time.monotonic() + timeout
            while not ready.exists():
                if self.proc.poll() is not None:
                    self._stderr.close()
                    raise RuntimeError(f"{name} exited {self.proc.returncode}: {self.stderr_path.read_text()}")
                if time.monotonic() > deadline:
                    self.stop()
                    raise RuntimeError(f"{name} did not become ready: {self.stderr_path.read_text()}")
                time.sleep(0.02)
            self.info = json.loads(ready.read_text())

    def stderr(self) -> str:
        if not self._stderr.closed:
            self._stderr.flush()
        return self.stderr_path.read_text()

    def stop(self, sig: int = signal.SIGTERM, timeout: float = 10.0) -> Optional[int]:
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(5)
        if not self._stderr.closed:
            self._stderr.close()
        return self.proc.returncode


class Vehicle(Proc):
    def __init__(self, tmp: Path, sysid: int, link: str, *args: str, name: Optional[str] = None):
        name = name or f"mavsdk-{sysid}"
        self.sysid = sysid
        self.dump_path = tmp / f"{name}.dump.json"
        ready = tmp / f"{name}.ready.json"
        super().__init__(tmp, name, [sys.executable, str(MAVSDK_VEHICLE), "--sysid", str(sysid), "--link", link,
                                     "--ready-file", str(ready), "--dump", str(self.dump_path), *args], ready)

    def dump(self) -> dict:
        return json.loads(self.dump_path.read_text())


class Relay(Proc):
    def __init__(self, tmp: Path, vehicle: str, gcs: str, *args: str, name: str = "relay"):
        self.stats_path = tmp / f"{name}.stats.json"
        ready = tmp / f"{name}.ready.json"
        super().__init__(tmp, name, [sys.executable, str(RELAY), "--vehicle", vehicle, "--gcs", gcs,
                                     "--ready-file", str(ready), "--stats", str(self.stats_path), *args], ready)

    def stats(self) -> dict:
        return json.loads(self.stats_path.read_text())


class Mock(Proc):
    def __init__(self, tmp: Path, sysid: int, link: str, *args: str):
        name = f"mock-{sysid}"
        self.sysid = sysid
        self.dump_path = tmp / f"{name}.dump.json"
        ready = tmp / f"{name}.ready.json"
        super().__init__(tmp, name, [sys.executable, str(MOCK), "--sysid", str(sysid), "--link", link,
                                     "--ready-file", str(ready), "--dump", str(self.dump_path), *args], ready)

    def dump(self) -> dict:
        return json.loads(self.dump_path.read_text())


def children_of(pid: int) -> list[int]:
    """Live processes whose parent is `pid` (from /proc)."""
    out = []
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/stat") as f:
                stat = f.read()
        except OSError:
            continue
        # pid (comm) state ppid ...: comm may hold spaces, so split after the last ')'.
        fields = stat[stat.rfind(")") + 2:].split()
        if len(fields) > 1 and int(fields[1]) == pid:
            out.append(int(entry))
    return out


def processes_named(word: str) -> list[int]:
    out = []
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/cmdline", "rb") as f:
                cmdline = f.read().replace(b"\0", b" ").decode(errors="replace")
        except OSError:
            continue
        if word in cmdline:
            out.append(int(entry))
    return out
