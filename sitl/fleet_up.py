#!/usr/bin/env python3
"""Start one mock autopilot per vehicle of a fleet file and keep them up
until Ctrl-C (or SIGTERM), so the whole sortie flow can be tried on one
machine.

    sitl/.venv/bin/python sitl/fleet_up.py --fleet FLEET.toml [--dump-dir DIR] [-- MOCK FLAGS...]

The fleet file is the one sortie's uploader reads:

    [[vehicle]]
    id = "P01-FY-1-1"
    connect = "udpin:127.0.0.1:14551"   # the GCS side's connection string
    sysid = 11
    # optional, for the mock only:
    home = [-35.363262, 149.165237, 584.0]          # lat, lon (degrees), altitude AMSL (m)
    autopilot = "px4"                               # or "ardupilot" (the default)
    params = { FW_AIRSPD_MAX = 25.0, NAV_ACC_RAD = 15 }

For a GCS on `udpin:HOST:PORT` the mock gets `--link udpout:HOST:PORT`; for a
GCS on `udpout:HOST:PORT` it gets `--link udpin:HOST:PORT`. Flags after `--`
go to every mock (e.g. `-- --fly --time-scale 10 --old-requests`); so do
flags this script does not know, without the `--`. A vehicle's own keys come
after those, so they win.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import signal
import shutil
import subprocess
import sys
import tempfile
import time
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Optional, Union

HERE = Path(__file__).resolve().parent
MOCK = HERE / "mock_autopilot.py"


class FleetError(ValueError):
    pass


AUTOPILOTS = ("ardupilot", "px4")


@dataclass(frozen=True)
class Vehicle:
    id: str
    connect: str
    sysid: int
    home: Optional[tuple[float, float, float]] = None
    autopilot: Optional[str] = None
    params: tuple[tuple[str, Union[int, float]], ...] = ()

    @property
    def mock_link(self) -> str:
        kind, host, port = self.connect.split(":")
        if host in ("0.0.0.0", ""):
            host = "127.0.0.1"  # a GCS listening on all interfaces is reached on loopback
        return f"{'udpout' if kind == 'udpin' else 'udpin'}:{host}:{port}"

    def mock_flags(self) -> list[str]:
        """The flags of the optional keys."""
        flags = []
        if self.home is not None:
            flags.append("--home=" + ",".join(repr(float(v)) for v in self.home))
        if self.autopilot is not None:
            flags += ["--autopilot", self.autopilot]
        for name, value in self.params:
            flags += ["--param", f"{name}={value!r}"]
        return flags


def _number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _home(where: str, v):
    if v is None:
        return None
    if not (isinstance(v, list) and len(v) == 3 and all(_number(x) for x in v)):
        raise FleetError(f"{where}: `home` must be [lat, lon, alt_m], three numbers, got {v!r}")
    lat, lon, alt = (float(x) for x in v)
    if not (-90 <= lat <= 90 and -180 <= lon <= 180):
        raise FleetError(f"{where}: `home` latitude/longitude out of range: {v!r}")
    return lat, lon, alt


def _autopilot(where: str, v):
    if v is not None and v not in AUTOPILOTS:
        raise FleetError(f"{where}: `autopilot` must be one of {', '.join(AUTOPILOTS)}, got {v!r}")
    return v


def _params(where: str, v):
    if v is None:
        return ()
    if not isinstance(v, dict):
        raise FleetError(f"{where}: `params` must be a table {{ NAME = value, ... }}, got {v!r}")
    for name, value in v.items():
        if not re.fullmatch(r"[A-Za-z0-9_]{1,16}", name):
            raise FleetError(f"{where}: `params` name {name!r} is not a parameter name (1-16 of A-Z, 0-9, _)")
        if not _number(value):
            raise FleetError(f"{where}: `params` {name} must be a number, got {value!r}")
    return tuple(v.items())


def load_fleet(path: str) -> list[Vehicle]:
    try:
        with open(path, "rb") as f:
            data = tomllib.load(f)
    except OSError as e:
        raise FleetError(f"{path}: cannot read: {e}") from e
    except tomllib.TOMLDecodeError as e:
        raise FleetError(f"{path}: not valid TOML: {e}") from e
    entries = data.get("vehicle")
    if not isinstance(entries, list) or not entries:
        raise FleetError(f"{path}: no [[vehicle]] entries")
    out: list[Vehicle] = []
    for i, v in enumerate(entries, start=1):
        where = f"{path}: vehicle #{i}"
        if not isinstance(v, dict):
            raise FleetError(f"{where}: not a table")
        vid = v.get("id")
        if not isinstance(vid, str) or not vid:
            raise FleetError(f"{where}: `id` must be a non-empty string")
        where = f"{path}: vehicle #{i} ({vid})"
        sysid = v.get("sysid")
        if not isinstance(sysid, int) or isinstance(sysid, bool) or not 1 <= sysid <= 255:
            raise FleetError(f"{where}: `sysid` must be an integer 1..255, got {sysid!r}")
        connect = v.get("connect")
        if not isinstance(connect, str) or not re.fullmatch(r"(udpin|udpout):[^:]*:\d{1,5}", connect):
            raise FleetError(f"{where}: `connect` must be udpin:HOST:PORT or udpout:HOST:PORT, got {connect!r}")
        port = int(connect.rsplit(":", 1)[1])
        if not 1 <= port <= 65535:
            raise FleetError(f"{where}: port {port} out of range")
        out.append(Vehicle(vid, connect, sysid, _home(where, v.get("home")),
                           _autopilot(where, v.get("autopilot")), _params(where, v.get("params"))))
    for field in ("id", "sysid", "connect"):
        seen: dict = {}
        for v in out:
            key = getattr(v, field)
            if key in seen:
                raise FleetError(f"{path}: vehicles {seen[key]} and {v.id} share {field} {key!r}")
            seen[key] = v.id
    return out


def _python() -> str:
    venv = HERE / ".venv" / "bin" / "python"
    return str(venv) if venv.exists() else sys.executable


def _safe(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9._-]", "_", name)


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    passthrough: list[str] = []
    if "--" in argv:
        cut = argv.index("--")
        argv, passthrough = argv[:cut], argv[cut + 1:]
    # allow_abbrev off: a mock flag such as --dump must not be taken for --dump-dir.
    p = argparse.ArgumentParser(prog="fleet_up.py", description=__doc__.split("\n\n")[0], allow_abbrev=False)
    p.add_argument("--fleet", required=True,
                   help="fleet TOML ([[vehicle]] id, connect, sysid; optional home, autopilot, params)")
    p.add_argument("--dump-dir", help="each mock writes DIR/<id>.json (its held mission, events, flight)")
    p.add_argument("--ready-file", help="written once every mock is serving (JSON list of the vehicles)")
    p.add_argument("--verbose", action="store_true", help="mocks print their events to stderr")
    p.add_argument("--remove-fleet-file", action="store_true",
                   help="delete the fleet file once read (one written for this run, e.g. by `sortie sitl up --plan`)")
    # Flags this script does not know go to every mock too, with or without `--`.
    a, unknown = p.parse_known_args(argv)
    passthrough = unknown + passthrough
    try:
        fleet = load_fleet(a.fleet)
    except FleetError as e:
        print(f"fleet_up: {e}", file=sys.stderr)
        return 2
    finally:
        if a.remove_fleet_file:
            Path(a.fleet).unlink(missing_ok=True)

    # Without --dump-dir the dumps go to a folder of this run's, removed when it ends.
    own_dir = not a.dump_dir
    run_dir = Path(a.dump_dir) if a.dump_dir else Path(tempfile.mkdtemp(prefix="sortie-sitl-"))
    run_dir.mkdir(parents=True, exist_ok=True)
    stopping = False

    def stop(signum, frame):
        nonlocal stopping
        stopping = True

    signal.signal(signal.SIGINT, stop)
    signal.signal(signal.SIGTERM, stop)

    procs: list[tuple[Vehicle, subprocess.Popen, Path]] = []
    for v in fleet:
        ready = run_dir / f".ready-{_safe(v.id)}.json"
        ready.unlink(missing_ok=True)
        cmd = [_python(), str(MOCK), "--sysid", str(v.sysid), "--link", v.mock_link,
               "--ready-file", str(ready), "--dump", str(run_dir / f"{_safe(v.id)}.json"), *passthrough,
               *v.mock_flags()]
        if a.verbose:
            cmd.append("--verbose")
        procs.append((v, subprocess.Popen(cmd, start_new_session=True), ready))

    status = 0
    try:
        deadline = time.monotonic() + 20
        while not stopping and not all(r.exists() for _, _, r in procs):
            for v, proc, _ in procs:
                if proc.poll() is not None:
                    print(f"fleet_up: mock for {v.id} exited with {proc.returncode}", file=sys.stderr)
                    return 1
            if time.monotonic() > deadline:
                print("fleet_up: mocks did not come up within 20 s", file=sys.stderr)
                return 1
            time.sleep(0.05)
        if not stopping:
            for v, proc, _ in procs:
                print(f"{v.id}: sysid {v.sysid}, GCS {v.connect} <-> mock {v.mock_link} (pid {proc.pid})")
            print(f"fleet_up: {len(procs)} mocks up; dumps in {run_dir}; Ctrl-C to stop", flush=True)
            if a.ready_file:
                tmp = Path(a.ready_file + ".tmp")
                tmp.write_text(json.dumps([{"id": v.id, "sysid": v.sysid, "connect": v.connect,
                                            "autopilot": v.autopilot or "ardupilot",
                                            "link": v.mock_link, "pid": proc.pid,
                                            "dump": str(run_dir / f"{_safe(v.id)}.json")}
                                           for v, proc, _ in procs], indent=1))
                os.replace(tmp, a.ready_file)
        while not stopping:
            for v, proc, _ in procs:
                if proc.poll() is not None and proc.returncode != 0:
                    print(f"fleet_up: mock for {v.id} died with {proc.returncode}", file=sys.stderr)
                    status = 1
                    stopping = True
            time.sleep(0.2)
    finally:
        for _, proc, _ in procs:
            if proc.poll() is None:
                proc.send_signal(signal.SIGTERM)
        for _, proc, _ in procs:
            try:
                proc.wait(5)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(5)
        if own_dir:
            shutil.rmtree(run_dir, ignore_errors=True)
    return status


if __name__ == "__main__":
    sys.exit(main())
