#!/usr/bin/env python3
"""Upload benchmark: `sortie upload` against MAVProxy's `wp load`, same mission, same vehicle,
same run. Prints a table with the ratios.

    bench/setup_mavproxy.sh && sitl/setup.sh
    cargo build --release --bin sortie --example fast_vehicle
    bench/.venv-mavproxy/bin/python bench/upload_bench.py [--items 1000] [--vehicles 50] [--fleet-items 100] [--download]

Both uploaders are timed the same way, on the vehicle's side: from the vehicle receiving
MISSION_COUNT to it sending MISSION_ACK ACCEPTED (the vehicle stamps its log lines when the
event happens). `--sortie BIN` times another build than target/release/sortie (or a script
that runs one with other options, e.g. `--window 1`); `--baseline OTHER/sortie` also times
another build on the same seeds, each run right before ours, to compare two builds on a
machine whose speed drifts. Vehicles: the pymavlink mock of sitl/ (which bounds both
uploaders: it is the slow side) and `fast_vehicle`, the Rust in-memory vehicle served over
UDP, which is not.
Loss is applied by the vehicle to each datagram in both directions (`--drop` on the mock).
sortie's runs at the different losses alternate seed by seed, and the loss ratio is printed
with a bootstrap interval: single lossy uploads vary several-fold on a shared machine.
MAVProxy is given --mavproxy-cap seconds; beyond that its time is reported as "> cap".
"""

from __future__ import annotations

import argparse
import contextlib
import math
import os
import random
import re
import socket
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Callable, Iterator

ROOT = Path(__file__).resolve().parent.parent
MOCK_PY = ROOT / "sitl/.venv/bin/python"
MOCK = ROOT / "sitl/mock_autopilot.py"
FAST = ROOT / "target/release/examples/fast_vehicle"
SORTIE = ROOT / "target/release/sortie"
MAVPROXY = ROOT / "bench/.venv-mavproxy/bin/mavproxy.py"


STAMP = re.compile(r"\[\w+ \d+ @(\d+\.\d+)\]")

_next_port = 20000 + os.getpid() % 5000


def free_port() -> int:
    """A free UDP port below Linux's ephemeral range (32768-60999), so that no vehicle's own
    sending socket can have taken it by the time the uploader binds it."""
    global _next_port
    while True:
        _next_port += 1
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            try:
                s.bind(("127.0.0.1", _next_port))
            except OSError:
                continue
            return _next_port


def write_mission(path: Path, n: int, salt: int = 0) -> None:
    rows = ["QGC WPL 110"]
    for i in range(n):
        if i == 0:
            frame, cmd = 0, 16
        elif i == 1:
            frame, cmd = 3, 22
        elif i % 7 == 3:
            frame, cmd = 2, 178
        else:
            frame, cmd = 3, 16
        lat = -35.363262 + salt * 0.001 + i * 0.0000900
        lon = 149.165237 + salt * 0.001 - i * 0.0000700
        if frame == 2 or i == 1:
            lat = lon = 0.0
        alt = 584.09 if i == 0 else 100 + (i % 50) * 0.5
        p2 = 22.5 if cmd == 178 else 0
        rows.append(f"{i}\t0\t{frame}\t{cmd}\t0\t{p2}\t0\t0\t{lat:.7f}\t{lon:.7f}\t{alt}\t1")
    path.write_text("\n".join(rows) + "\n")


class Vehicle:
    """A vehicle process whose log lines are timestamped as they arrive."""

    def __init__(self, kind: str, sysid: int, port: int, loss: float, seed: int) -> None:
        link = f"udpout:127.0.0.1:{port}"
        if kind == "mock":
            cmd = [str(MOCK_PY), str(MOCK), "--sysid", str(sysid), "--link", link, "--verbose",
                   "--seed", str(seed)]
            if loss:
                cmd += ["--drop", str(loss)]
        else:
            cmd = [str(FAST), str(sysid), link, str(loss), str(seed)]
        # The log goes to a file, read by polling: a pipe read line by line costs this process a
        # wake-up per line on the two cores the vehicle and the uploader need, and a full pipe
        # blocks the vehicle (at 20 % loss the mock logs 3 500 lines in 0.2 s). Measured with
        # one build, the two readers alternating, 9 seeds: medians 0.081 / 0.080 s lossless,
        # 0.269 s through the pipe against 0.252 s from the file at 20 %, where the pipe also
        # gave the three slowest runs (0.42-0.63 s).
        self.log = tempfile.NamedTemporaryFile(prefix=f"{kind}-{sysid}-", suffix=".log")
        self.proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=self.log)
        self.count_at: float | None = None
        self.accepted_at: float | None = None
        self.done = threading.Event()
        self._stop = threading.Event()
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        with open(self.log.name, encoding="utf-8", errors="replace") as f:
            partial = ""
            while not self.done.is_set():
                chunk = f.read()
                if not chunk:
                    if self._stop.is_set():
                        return
                    time.sleep(0.01)
                    continue
                lines = (partial + chunk).split("\n")
                partial = lines.pop()
                for line in lines:
                    self._line(line)

    def _line(self, line: str) -> None:
        # The vehicle's own stamp of the event (a millisecond upload is shorter than this
        # reader's polling period); the time read if there is none.
        m = STAMP.search(line)
        now = float(m.group(1)) if m else time.time()
        if " count " in line and "from 255/" in line and self.count_at is None:
            self.count_at = now
        elif " accepted " in line and self.accepted_at is None and self.count_at is not None:
            self.accepted_at = now
            self.done.set()

    def seconds(self) -> float | None:
        if self.count_at is None or self.accepted_at is None:
            return None
        return self.accepted_at - self.count_at

    def stop(self) -> None:
        self.proc.terminate()
        try:
            self.proc.wait(5)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        self._stop.set()
        self.log.close()


def sortie_upload(mission_dir: Path, vehicles: list[tuple[str, int]], timeout: float,
                  sortie: Path) -> tuple[int, float, str]:
    """Upload each vehicle's mission as a lone file (`upload FILE --vehicle ID=URL`): these
    synthetic missions are shaped for the link, not plans an airframe flies, so they go with
    --no-checks; several vehicles are several uploads at once."""
    t0 = time.monotonic()
    procs = [subprocess.Popen([str(sortie), "upload", str(mission_dir / f"{vid}.waypoints"),
                               "--vehicle", f"{vid}=udpin:127.0.0.1:{port}", "--no-checks"],
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
             for vid, port in vehicles]
    code, out = 0, ""
    for p in procs:
        o, _ = p.communicate(timeout=timeout)
        code = code or p.returncode
        out += o
    return code, time.monotonic() - t0, out


def start_mavproxy(port: int, cwd: Path) -> subprocess.Popen:
    """MAVProxy headless on udpin:PORT, commands on stdin, paced: a command given before the
    link is up is lost."""
    env = {k: v for k, v in os.environ.items() if k != "DISPLAY"}
    return subprocess.Popen([str(MAVPROXY), f"--master=udpin:127.0.0.1:{port}", "--no-state"],
                            stdin=subprocess.PIPE, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            text=True, env=env, cwd=cwd)


def mavproxy_wp_load(port: int, mission: Path, wait: Callable[[], object]) -> None:
    """MAVProxy's `wp load` of `mission` to the vehicle heard on udpin:PORT; `wait()` returns
    once the upload is over or given up on, and MAVProxy is told to exit."""
    p = start_mavproxy(port, mission.parent)
    try:
        time.sleep(4)  # link up (heartbeats heard) before the command, as the recipe says
        assert p.stdin is not None
        p.stdin.write(f"wp load {mission}\n")
        p.stdin.flush()
        wait()
        try:
            p.stdin.write("exit\n")
            p.stdin.flush()
        except BrokenPipeError:
            pass
    finally:
        try:
            p.wait(3)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()


def mavproxy_upload(port: int, mission: Path, vehicle: Vehicle, cap: float) -> float | None:
    mavproxy_wp_load(port, mission, lambda: vehicle.done.wait(cap))
    return vehicle.seconds()


@contextlib.contextmanager
def fresh_vehicle(kind: str, loss: float, seed: int) -> Iterator[tuple[int, Vehicle]]:
    """A new vehicle (system 1) on a free port, up and heartbeating; stopped afterwards."""
    port = free_port()
    v = Vehicle(kind, 1, port, loss, seed)
    try:
        time.sleep(0.5 if kind == "fast" else 1.5)
        yield port, v
    finally:
        v.stop()


def timed(kind: str, d: Path, loss: float, seed: int, gcs: str, cap: float,
          sortie: Path) -> float | None:
    """One upload of d/B.waypoints by `gcs` ("sortie" or "mavproxy") to a fresh vehicle."""
    with fresh_vehicle(kind, loss, seed) as (port, v):
        if gcs == "mavproxy":
            return mavproxy_upload(port, d / "B.waypoints", v, cap)
        code, _, out = sortie_upload(d, [("B", port)], timeout=120, sortie=sortie)
        v.done.wait(5)
        if code != 0:
            print(f"  sortie failed ({kind}, loss {loss}):\n{out}", file=sys.stderr)
            return None
        return v.seconds()


DOWNLOADED = re.compile(r"downloaded (\d+) items in ([0-9.]+) s")


def timed_download(kind: str, d: Path, loss: float, seed: int, sortie: Path) -> float | None:
    """Upload d/B.waypoints to a fresh vehicle, then time `sortie download` of it (its own
    figure: first request to the last item, without the wait for a heartbeat)."""
    with fresh_vehicle(kind, loss, seed) as (port, _):
        code, _, out = sortie_upload(d, [("B", port)], timeout=120, sortie=sortie)
        if code != 0:
            print(f"  sortie upload failed ({kind}, loss {loss}):\n{out}", file=sys.stderr)
            return None
        r = subprocess.run([str(sortie), "download", "--connect", f"udpin:127.0.0.1:{port}",
                            "--out", str(d / "read-back.waypoints")],
                           capture_output=True, text=True, timeout=120)
        m = DOWNLOADED.search(r.stdout)
        if r.returncode != 0 or not m:
            print(f"  sortie download failed ({kind}, loss {loss}):\n{r.stdout}{r.stderr}", file=sys.stderr)
            return None
        return float(m.group(2))


def median(xs: list[float | None]) -> float | None:
    if not xs or any(x is None for x in xs):
        return None
    return statistics.median(xs)  # type: ignore[arg-type]


def sortie_runs(kind: str, d: Path, losses: list[float], seed: int, cap: float, repeat: int,
                sortie: Path, baseline: Path | None
                ) -> tuple[dict[float, list[float | None]], dict[float, list[float | None]]]:
    """`repeat` sortie uploads at each loss (seeds seed, seed+1, ...), the losses taken in turn
    for each seed, and the baseline build's, each run right before ours. On a shared machine
    only runs made back to back compare: with every lossless run first and every lossy one
    after, a machine that slowed down in between moved the loss ratio."""
    ours: dict[float, list[float | None]] = {loss: [] for loss in losses}
    base: dict[float, list[float | None]] = {loss: [] for loss in losses}
    for r in range(repeat):
        for loss in losses:
            if baseline:
                base[loss].append(timed(kind, d, loss, seed + r, "sortie", cap, sortie=baseline))
            ours[loss].append(timed(kind, d, loss, seed + r, "sortie", cap, sortie=sortie))
    return ours, base


def mavproxy_median(kind: str, d: Path, loss: float, seed: int, cap: float, repeat: int,
                    sortie: Path) -> float | None:
    """MAVProxy's median (one run when lossy: it waits out the vehicle's 1 s re-requests and
    reaches the cap)."""
    return median([timed(kind, d, loss, seed + r, "mavproxy", cap, sortie=sortie)
                   for r in range(1 if loss else repeat)])


def ratio_interval(lossy: list[float], lossless: list[float], seed: int,
                   rounds: int = 2000, level: float = 0.9) -> tuple[float, float]:
    """Bootstrap interval of median(lossy) / median(lossless): both samples redrawn with
    replacement, `rounds` times (seeded, so a table is reproducible from its runs). Single
    uploads at 20 % loss vary by 4x on this machine, so one ratio of medians of 9 says little
    on its own about a 3x target."""
    rng = random.Random(seed)
    ratios = sorted(
        statistics.median(rng.choices(lossy, k=len(lossy)))
        / statistics.median(rng.choices(lossless, k=len(lossless)))
        for _ in range(rounds))
    tail = (1 - level) / 2
    return ratios[int(tail * rounds)], ratios[min(rounds - 1, int((1 - tail) * rounds))]


def fmt(s: float | None, cap: float | None = None) -> str:
    if s is None:
        return f"> {cap:.0f} s" if cap else "failed"
    return f"{s:.3f} s"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--items", type=int, default=1000)
    ap.add_argument("--losses", type=float, nargs="+", default=[0.0, 0.2])
    ap.add_argument("--vehicles", type=int, default=50)
    ap.add_argument("--fleet-items", type=int, default=100)
    ap.add_argument("--mavproxy-cap", type=float, default=30.0)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--repeat", type=int, default=21,
                    help="sortie's runs per cell (the median is shown: on a shared machine one run of a 10 ms upload says "
                         "little, and single uploads at 20 %% loss vary several-fold: with 9 the ratio's 90 %% interval "
                         "spanned 1.8-4.1x)")
    ap.add_argument("--mavproxy-repeat", type=int, default=5,
                    help="MAVProxy's lossless runs per cell (each starts a MAVProxy; lossy, one run reaches the cap)")
    ap.add_argument("--skip-mavproxy", action="store_true", help="time sortie only (quick iterations)")
    ap.add_argument("--kinds", nargs="+", default=["mock", "fast"], choices=["mock", "fast"])
    ap.add_argument("--sortie", type=Path, default=SORTIE,
                    help="the sortie binary timed (a script that runs one with other options will do)")
    ap.add_argument("--download", action="store_true",
                    help="also time `sortie download` (what --verify reads back) of the same mission")
    ap.add_argument("--baseline", type=Path,
                    help="another sortie binary, timed on the same seeds, each run right before ours")
    a = ap.parse_args()
    for f in (a.sortie, FAST, MOCK_PY) + (() if a.skip_mavproxy else (MAVPROXY,)) + ((a.baseline,) if a.baseline else ()):
        if not f.exists():
            sys.exit(f"missing {f}: see the usage at the top of {__file__}")

    with tempfile.TemporaryDirectory() as t:
        tmp = Path(t)
        print(f"## {a.items}-item mission, one vehicle (vehicle-side time COUNT -> ACK ACCEPTED, median of {a.repeat}"
              f" for sortie, {a.mavproxy_repeat} for MAVProxy)\n")
        extra = " baseline | baseline / sortie |" if a.baseline else ""
        print("| vehicle | loss | sortie | MAVProxy wp load | MAVProxy / sortie |" + extra)
        print("|---|---|---|---|---|" + ("---|---|" if a.baseline else ""))
        for kind in a.kinds:
            d = tmp / f"{kind}-{a.items}"
            d.mkdir()
            write_mission(d / "B.waypoints", a.items)
            our_runs, base_runs = sortie_runs(kind, d, a.losses, a.seed, a.mavproxy_cap, a.repeat,
                                              a.sortie, a.baseline)
            for loss in a.losses:
                ours = median(our_runs[loss])
                base = median(base_runs[loss]) if a.baseline else None
                theirs = None if a.skip_mavproxy else mavproxy_median(
                    kind, d, loss, a.seed, a.mavproxy_cap, a.mavproxy_repeat, a.sortie)
                theirs_cell = "skipped" if a.skip_mavproxy else fmt(theirs, a.mavproxy_cap)
                if a.skip_mavproxy or not ours:
                    ratio = "-"
                elif theirs:
                    ratio = f"{theirs / ours:.2f}x"
                else:
                    ratio = f"> {a.mavproxy_cap / ours:.1f}x"
                base_cells = ""
                if a.baseline:
                    base_ratio = f"{base / ours:.2f}x" if base and ours else "-"
                    base_cells = f" {fmt(base)} | {base_ratio} |"
                print(f"| {kind} | {loss:.0%} | {fmt(ours)} | {theirs_cell} | {ratio} |{base_cells}", flush=True)
                lossless = median(our_runs.get(0.0, []))
                if loss > 0 and ours and lossless:
                    lo, hi = ratio_interval(our_runs[loss], our_runs[0.0], a.seed)  # type: ignore[arg-type]
                    print(f"|  | sortie at {loss:.0%} / lossless | {ours / lossless:.2f}x "
                          f"(90 % bootstrap interval {lo:.2f}-{hi:.2f}x) | | |", flush=True)

        if a.download:
            print(f"\n## Download of the same mission (`sortie download`, its own time from the first request, median of {a.repeat})\n")
            print("| vehicle | loss | sortie download |" + (" baseline |" if a.baseline else ""))
            print("|---|---|---|" + ("---|" if a.baseline else ""))
            for kind in a.kinds:
                d = tmp / f"download-{kind}"
                d.mkdir()
                write_mission(d / "B.waypoints", a.items)
                for loss in a.losses:
                    base_runs, our_runs = [], []
                    for r in range(a.repeat):
                        if a.baseline:
                            base_runs.append(timed_download(kind, d, loss, a.seed + r, a.baseline))
                        our_runs.append(timed_download(kind, d, loss, a.seed + r, a.sortie))
                    base_cell = f" {fmt(median(base_runs))} |" if a.baseline else ""
                    print(f"| {kind} | {loss:.0%} | {fmt(median(our_runs))} |{base_cell}", flush=True)

        if a.vehicles < 1:
            return
        print(f"\n## {a.vehicles} vehicles at once, {a.fleet_items} items each, pymavlink mocks, no loss\n")
        print("| uploader | vehicles accepted | first COUNT -> last ACK | slowest vehicle | process wall time (incl. heartbeat wait) |")
        print("|---|---|---|---|---|")
        d = tmp / "fleet"
        d.mkdir()
        for k in range(a.vehicles):
            write_mission(d / f"V{k + 1:02d}.waypoints", a.fleet_items, salt=k)
        ours = fleet_run(a, d, "sortie")
        theirs = None if a.skip_mavproxy else fleet_run(a, d, "mavproxy")
        if ours and theirs:
            print(f"|  | MAVProxy / sortie (first COUNT -> last ACK) | {theirs / ours:.1f}x | | |")


def fleet_run(a, d: Path, gcs: str) -> float | None:
    """All vehicles at once: one `sortie upload` for the fleet, or one MAVProxy per vehicle
    (MAVProxy drives one vehicle per process, as operators run it), every `wp load` given at
    the same moment. Returns first COUNT -> last ACK, as the vehicles saw it."""
    vehicles, entries = [], []
    for k in range(a.vehicles):
        port = free_port()
        vehicles.append(Vehicle("mock", k + 1, port, 0.0, a.seed))
        entries.append((f"V{k + 1:02d}", port))
    procs = []
    try:
        time.sleep(max(3.0, a.vehicles * 0.08))
        wall = math.nan
        if gcs == "sortie":
            code, wall, out = sortie_upload(d, entries, timeout=300, sortie=a.sortie)
            if code != 0:
                print(out, file=sys.stderr)
        else:
            for _, port in entries:
                procs.append(start_mavproxy(port, d))
            # Every MAVProxy up and hearing its vehicle (they start slowly, 50 on two cores).
            time.sleep(max(8.0, a.vehicles * 0.4))
            t0 = time.monotonic()
            for (vid, _), p in zip(entries, procs):
                assert p.stdin is not None
                p.stdin.write(f"wp load {d / (vid + '.waypoints')}\n")
                p.stdin.flush()
            deadline = time.monotonic() + a.mavproxy_cap
            for v in vehicles:
                v.done.wait(max(0.0, deadline - time.monotonic()))
            wall = time.monotonic() - t0
        for v in vehicles:
            v.done.wait(5 if gcs == "sortie" else 0)
        starts = [v.count_at for v in vehicles if v.count_at]
        ends = [v.accepted_at for v in vehicles if v.accepted_at]
        ok = sum(1 for v in vehicles if v.seconds() is not None)
        per = [v.seconds() for v in vehicles if v.seconds() is not None]
        span = max(ends) - min(starts) if ok == a.vehicles else None
        name = "sortie (one process)" if gcs == "sortie" else "MAVProxy wp load (one process per vehicle)"
        slowest = f"{max(per):.3f} s" if per else "-"
        print(f"| {name} | {ok}/{a.vehicles} | {fmt(span, a.mavproxy_cap)} | {slowest} | {wall:.3f} s |", flush=True)
        return span
    finally:
        for p in procs:
            try:
                if p.stdin:
                    p.stdin.write("exit\n")
                    p.stdin.flush()
            except (BrokenPipeError, ValueError):
                pass
        for p in procs:
            try:
                p.wait(3)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
        for v in vehicles:
            v.stop()


if __name__ == "__main__":
    main()
