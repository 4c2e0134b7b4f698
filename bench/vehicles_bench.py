#!/usr/bin/env python3
"""Upload benchmark per vehicle side: `sortie upload --verify` to the mock answering as
ArduPilot, the mock answering as PX4, and MAVSDK's own vehicle side (MissionRawServer), lossless
and through the seeded lossy relay. Prints one table row per vehicle and loss: median time of
the upload and its read-back (sortie's own figure, from the first message after the vehicle's
heartbeat and probe), copies sent per item, and how many runs ended with the vehicle holding
exactly the mission.

    sitl/setup.sh && cargo build --release --bin sortie
    sitl/.venv/bin/python bench/vehicles_bench.py [--items 200] [--seeds 20] [--losses 0 0.2]

Lossy runs go through sitl/lossy_relay.py (`--drop` each way, plus `--duplicate` and
`--reorder` with --faults), for every vehicle alike. A run that fails is counted, never timed.

`--mavproxy RUNS` (after bench/setup_mavproxy.sh) adds a second table: the upload alone, timed
by the mock's own stamps (first MISSION_COUNT to its ACCEPTED), sortie's `upload` against
MAVProxy's `wp load` of the same file through the same relay, MAVProxy given --mavproxy-cap s.
"""

from __future__ import annotations

import argparse
import json
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from upload_bench import free_port, mavproxy_wp_load  # noqa: E402  (the same dir)

ROOT = Path(__file__).resolve().parent.parent
PY = ROOT / "sitl/.venv/bin/python"
SORTIE = ROOT / "target/release/sortie"
HOME = (-35.363262, 149.165237, 584.0)

def write_mission(path: Path, n: int) -> None:
    """Home, take-off, waypoints with a speed change now and then, RTL: as a sortie's."""
    rows = ["QGC WPL 110"]
    for i in range(n):
        frame, cmd, p2, lat, lon, alt = 3, 16, 0.0, HOME[0] + i * 9e-5, HOME[1] - i * 7e-5, 100.0
        if i == 0:
            frame, alt, lat, lon = 0, HOME[2], HOME[0], HOME[1]
        elif i == 1:
            cmd = 22
        elif i == n - 1:
            frame, cmd, lat, lon, alt = 2, 20, 0.0, 0.0, 0.0
        elif i % 7 == 3:
            frame, cmd, p2, lat, lon, alt = 2, 178, 20.0, 0.0, 0.0, 0.0
        rows.append(f"{i}\t0\t{frame}\t{cmd}\t0\t{p2}\t0\t0\t{lat:.7f}\t{lon:.7f}\t{alt}\t1")
    path.write_text("\n".join(rows) + "\n")


def wait_for(path: Path, proc: subprocess.Popen, what: str) -> None:
    t0 = time.monotonic()
    while not path.exists():
        if proc.poll() is not None or time.monotonic() - t0 > 30:
            raise RuntimeError(f"{what} did not start")
        time.sleep(0.02)


STAMP = re.compile(r"@(\d+\.\d+)\]\s+(count \d+ type 0 from 255/|accepted \d+ items type 0)")


def upload_seconds(log: Path) -> float | None:
    """First MISSION_COUNT from a ground station to the vehicle's ACCEPTED, by the vehicle's
    own stamps in its --verbose log: the upload alone, whichever program sent it."""
    count_at = None
    for m in STAMP.finditer(log.read_text(errors="replace")):
        if m.group(2).startswith("count") and count_at is None:
            count_at = float(m.group(1))
        elif m.group(2).startswith("accepted") and count_at is not None:
            return float(m.group(1)) - count_at
    return None


def run_one(kind: str, loss: float, seed: int, mission: Path, n: int, faults: bool,
            tmp: Path, sortie: Path = SORTIE, mavproxy: float | None = None,
            verbose: bool = False) -> tuple[bool, float | None, int | None]:
    """One `sortie upload --verify` to a fresh vehicle: (holds the mission, sortie's seconds,
    retries). With `mavproxy` (a cap in seconds; mock vehicles only), MAVProxy's `wp load` of
    the same file instead: (holds the mission, the vehicle's upload seconds, None). `verbose`
    (or `mavproxy`) keeps the vehicle's --verbose log in tmp/v-SEED.log."""
    gcs, vport = free_port(), free_port()
    procs = []
    try:
        link = f"udpout:127.0.0.1:{gcs}"
        if loss > 0:
            ready = tmp / f"relay-{seed}.ready"
            args = ["--drop", str(loss), "--seed", str(seed)]
            if faults:
                args += ["--duplicate", "0.1", "--reorder", "0.1"]
            p = subprocess.Popen([str(PY), str(ROOT / "sitl/lossy_relay.py"), "--vehicle",
                                  f"udpin:127.0.0.1:{vport}", "--gcs", f"udpout:127.0.0.1:{gcs}",
                                  "--ready-file", str(ready), *args],
                                 stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            procs.append(p)
            wait_for(ready, p, "relay")
            link = f"udpout:127.0.0.1:{vport}"
        ready, dump = tmp / f"v-{seed}.ready", tmp / f"v-{seed}.json"
        for f in (ready, dump):
            f.unlink(missing_ok=True)
        script = "mavsdk_vehicle.py" if kind == "mavsdk" else "mock_autopilot.py"
        cmd = [str(PY), str(ROOT / "sitl" / script), "--sysid", "7", "--link", link,
               "--ready-file", str(ready), "--dump", str(dump),
               f"--home={HOME[0]},{HOME[1]},{HOME[2]}"]
        if kind == "px4":
            cmd += ["--autopilot", "px4"]
        log = tmp / f"v-{seed}.log"
        if verbose or mavproxy is not None:
            cmd += ["--verbose"]
        with open(log, "w") as lf:
            p = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=lf)
        procs.append(p)
        wait_for(ready, p, kind)
        if mavproxy is not None:
            cap = mavproxy

            def accepted() -> None:
                t0 = time.monotonic()
                while upload_seconds(log) is None and time.monotonic() - t0 < cap:
                    time.sleep(0.1)

            mavproxy_wp_load(gcs, mission, accepted)
            seconds = upload_seconds(log)
            p.terminate()
            p.wait(10)
            held = json.loads(dump.read_text())["mission"]
            # MAVProxy sends item 0 as any other: PX4, which keeps no home, stores it too.
            return seconds is not None and len(held) == n, seconds, None
        r = subprocess.run([str(sortie), "upload", str(mission), "--vehicle",
                            f"B=udpin:127.0.0.1:{gcs}", "--no-checks", "--verify"],
                           capture_output=True, text=True, timeout=300)
        row = next((l for l in r.stdout.splitlines() if l.startswith("B ")), "")
        m = re.search(r"\s(\d+)\s+(\d+)\s+(\d+\.\d+)\s+uploaded, verified", row)
        if r.returncode != 0 or not m:
            return False, None, None
        retries, seconds = int(m.group(2)), float(m.group(3))
        p.terminate()
        p.wait(10)
        held = json.loads(dump.read_text())["mission"]
        expected = n if kind == "ardupilot" else n - 1  # the others keep no home item
        return len(held) == expected, seconds, retries
    finally:
        for p in procs:
            if p.poll() is None:
                p.terminate()
                try:
                    p.wait(10)
                except subprocess.TimeoutExpired:
                    p.kill()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--items", type=int, default=200)
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--losses", type=float, nargs="+", default=[0.0, 0.2])
    ap.add_argument("--kinds", nargs="+", default=["ardupilot", "px4", "mavsdk"])
    ap.add_argument("--sortie", type=Path, default=SORTIE,
                    help="the sortie binary to measure (default: target/release/sortie)")
    ap.add_argument("--faults", action="store_true",
                    help="lossy runs also duplicate and reorder 10 %% of the datagrams")
    ap.add_argument("--mavproxy", type=int, default=0, metavar="RUNS",
                    help="also time MAVProxy's `wp load` (bench/setup_mavproxy.sh) to the mock, "
                         "RUNS per row, against sortie's upload alone by the same vehicle stamps")
    ap.add_argument("--mavproxy-cap", type=float, default=30.0)
    a = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="sortie-vbench-") as t:
        tmp = Path(t)
        mission = tmp / "B.waypoints"
        write_mission(mission, a.items)
        print(f"{a.items} items, {a.seeds} runs per row, upload --verify; "
              f"lossy links {'also duplicate and reorder 10 %' if a.faults else 'lose only'}")
        print("| vehicle | loss | median s (upload + read-back) | copies sent per item | "
              "holds the mission |")
        print("|---|---|---|---|---|")
        for kind in a.kinds:
            for loss in a.losses:
                times, copies, ok = [], [], 0
                runs = a.seeds if loss > 0 else max(3, a.seeds // 4)
                for seed in range(runs):
                    good, s, retries = run_one(kind, loss, seed + 1, mission, a.items, a.faults,
                                               tmp, a.sortie)
                    ok += good
                    if good and s is not None and retries is not None:
                        times.append(s)
                        # Upload and read-back each send about one message per item.
                        copies.append(1 + retries / (2 * a.items))
                med = f"{statistics.median(times):.3f}" if times else "-"
                cp = f"{statistics.median(copies):.2f}" if copies else "-"
                print(f"| {kind} | {loss:.0%} | {med} | {cp} | {ok} / {runs} |", flush=True)
        if a.mavproxy:
            mavproxy_table(a, mission, tmp)


def mavproxy_table(a, mission: Path, tmp: Path) -> None:
    """sortie's upload and MAVProxy's `wp load` timed alike: the vehicle's first COUNT to its
    ACCEPTED, through the same relay, to the mock answering as each autopilot."""
    print()
    print(f"upload alone, vehicle-side stamps, {a.mavproxy} runs per row; MAVProxy capped at "
          f"{a.mavproxy_cap:.0f} s")
    print("| vehicle | loss | sortie median s | held | MAVProxy wp load median s | held | "
          "MAVProxy / sortie |")
    print("|---|---|---|---|---|---|---|")
    for kind in [k for k in a.kinds if k != "mavsdk"]:
        for loss in a.losses:
            cells = []
            for cap in (None, a.mavproxy_cap):
                times, ok = [], 0
                for seed in range(a.mavproxy):
                    if cap is None:
                        good, _, _ = run_one(kind, loss, seed + 1, mission, a.items, a.faults,
                                             tmp, a.sortie, verbose=True)
                        s = upload_seconds(tmp / f"v-{seed + 1}.log") if good else None
                    else:
                        good, s, _ = run_one(kind, loss, seed + 1, mission, a.items, a.faults,
                                             tmp, a.sortie, mavproxy=cap)
                    ok += good
                    times.append(s if good and s is not None else float("inf"))
                med = statistics.median(times)
                cells.append((med, ok))
            (ours, our_ok), (theirs, their_ok) = cells
            fmt = lambda m: f"> {a.mavproxy_cap:.0f}" if m == float("inf") else f"{m:.3f}"
            ratio = ("-" if ours == float("inf") else
                     f"> {a.mavproxy_cap / ours:.0f}x" if theirs == float("inf") else f"{theirs / ours:.1f}x")
            print(f"| {kind} | {loss:.0%} | {fmt(ours)} | {our_ok} / {a.mavproxy} | {fmt(theirs)} | "
                  f"{their_ok} / {a.mavproxy} | {ratio} |", flush=True)


if __name__ == "__main__":
    sys.exit(main())
