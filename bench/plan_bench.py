#!/usr/bin/env python3
"""`sortie plan` end to end as a user runs it, on generated scenarios of growing size: wall
time and peak memory of the whole command (planning, missions, pre-takeoff checks, every file
written), the share of missions that pass their checks, relay airframes against the lower
bound the plan states, and the reconnaissance kilometres as the missions fly them.

    cargo build --release --bin sortie
    python3 bench/plan_bench.py [--targets 100 1000 2000 5000 10000] [--seed 1]

Peak memory is the plan process's own maximum resident set (wait4), so it needs no /usr/bin/time.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SORTIE = ROOT / "target/release/sortie"


def run(args: list[str]) -> tuple[int, float, float, str]:
    """Exit code, wall seconds and peak RSS (MiB) of `sortie ARGS`, and its stderr."""
    t0 = time.monotonic()
    p = subprocess.Popen([str(SORTIE), *args], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                         text=True)
    assert p.stderr is not None
    err = p.stderr.read()
    # This child's own resource use (not every child's so far, as getrusage gives).
    _, status, usage = os.wait4(p.pid, 0)
    wall = time.monotonic() - t0
    p.returncode = os.waitstatus_to_exitcode(status)
    return p.returncode, wall, usage.ru_maxrss / 1024, err


def ratio(relays: dict) -> str:
    """Relay airframes over their stated lower bound: the gap the scale issue asks about."""
    bound = relays.get("lower_bound", 0)
    return f"{relays.get('airframes', 0) / bound:.2f}" if bound else ""


def main() -> None:
    global SORTIE
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--targets", type=int, nargs="+", default=[100, 1000, 2000, 5000, 10000])
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--sortie", type=Path, default=SORTIE, help="the sortie binary timed")
    a = ap.parse_args()
    SORTIE = a.sortie
    if not SORTIE.exists():
        sys.exit(f"{SORTIE} is missing: cargo build --release --bin sortie")
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, {platform.system()}; "
          f"sortie plan end to end, scenarios from `sortie scenario generate --targets N --seed {a.seed}`")
    print()
    print("| targets | exit | wall s | peak MiB | missions passing | FY-1 sorties | FY-1 km flown | relay airframes | relay lower bound | relays / bound |")
    print("|---:|---:|---:|---:|---|---:|---:|---:|---:|---:|")
    with tempfile.TemporaryDirectory() as tmp:
        for n in sorted(a.targets):
            scen = Path(tmp) / f"g{n}.toml"
            out = Path(tmp) / f"g{n}"
            subprocess.run([str(SORTIE), "scenario", "generate", "--targets", str(n), "--seed",
                            str(a.seed), "--out", str(scen), "--force"], check=True,
                           stdout=subprocess.DEVNULL)
            code, wall, peak, err = run(["plan", str(scen), "--out", str(out), "--quiet"])
            if code != 0:
                last = [l for l in err.splitlines() if l.startswith("error")][-1:] or ["?"]
                print(f"| {n} | {code} | {wall:.1f} | {peak:.0f} | {last[0][:80]} | | | | | |",
                      flush=True)
                continue
            plan = json.loads((out / "plan.json").read_text())
            v = subprocess.run([str(SORTIE), "validate", str(out)], capture_output=True, text=True)
            rows = [l for l in v.stdout.splitlines()
                    if l.split() and "-FY-" in l.split()[0]]
            ok = sum(1 for l in rows if l.rstrip().endswith("  ok"))
            recon = [s for s in plan["sorties"] if s["role"] == "recon"]
            km = plan["totals"].get("flown_km", plan["totals"]["distance_km"])
            relays = plan.get("relays") or {}
            print(f"| {n} | 0 | {wall:.1f} | {peak:.0f} | {ok} of {len(rows)} | {len(recon)} | "
                  f"{km:.0f} | {relays.get('airframes', 0)} | {relays.get('lower_bound', 0)} | "
                  f"{ratio(relays)} |",
                  flush=True)


if __name__ == "__main__":
    main()
