#!/usr/bin/env python3
"""Plan quality against an OR-Tools routing baseline of the same problem: `sortie plan` on the
paper scenario and on generated scenarios, then an OR-Tools multi-depot routing model of the
same problem, flown through sortie's own geometry and checks (`sortie plan --routes`), with the
ratio sortie / baseline and the gap of each to sortie's stated lower bound.

    cargo build --release --bin sortie
    bench/plan_quality.sh [--targets 100 300 1000 2000] [--seed 1] [--long 60]

(bench/plan_quality.sh makes bench/.venv with the pinned OR-Tools, bench/requirements.txt.)

The baseline's model, per required sensor (each sortie carries one sensor, as sortie's do):
- nodes: the bases that own a reconnaissance airframe (vehicle starts and ends) and the
  targets; vehicles: at each such base, for each reconnaissance type it owns, enough sorties
  for the whole job (no deadline: an airframe may fly again after its turnaround, so the number
  of sorties from a base is not the number of airframes it owns; sortie's own allocator turns
  the sorties into airframes and take-offs afterwards);
- arc cost, km (to the metre): for S-2 (optical, range r) the distance less part of what
  touching the discs can save, max(0, d − 0.5 a) between targets (S2_CREDIT = 0.25 of the 2a
  a turn between two discs can save at most: on a straight run of discs touching saves
  nothing) and max(0, d − a) from a base, a = r − 0.1 km (sortie's aim inside the disc); for
  S-1 (side-looking) the distance between targets;
- one dimension per vehicle: the sortie's usable length, endurance × (1 − reserve) less the
  climb and descent at 8°, over (1 + the planner's flown allowance), at cruise speed;
- PATH_CHEAPEST_ARC, then GUIDED_LOCAL_SEARCH for the time budget; then each route's order
  by LKH-3 (the `elkai` wheel, a yardstick only: its licence is non-commercial) on the same
  arc costs, kept where shorter.
Its routes (which targets, from which base, in which order) go to `sortie plan --routes`, which
builds the sensor geometry, airframes, relays and missions and runs the pre-takeoff checks, as
for a plan of its own: both columns are measured by one checker. When a route comes out over
endurance there (the model's arc costs are an approximation of the flown geometry), the
usable length is scaled down by the overshoot and the model solved again.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import subprocess
import sys
import tempfile
import time
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SORTIE = ROOT / "target/release/sortie"
EARTH_RADIUS_KM = 6371.0
CLIMB_ANGLE_DEG = 8.0
OPTICAL_MARGIN_KM = 0.1
# Share of the 2a a leg between two S-2 targets is credited in the model (see the doc).
S2_CREDIT = float(os.environ.get('S2_CREDIT', '0.25'))


def flown_allowance(sc: dict) -> float:
    """The planner's allowance on a sortie's time (src/plan/mod.rs flown_allowance)."""
    pts = [(b["x_km"], b["y_km"]) for b in sc["bases"]]
    pts += [(t["x_km"], t["y_km"]) for g in sc["groups"] for t in g["targets"]]
    far = max(math.hypot(x, y) for x, y in pts)
    sensor = max(s.get("swath_km", s.get("range_km", 0.0)) for s in sc["sensors"])
    s = min(max((far + sensor + 1.0) / EARTH_RADIUS_KM, 0.0), 0.99)
    shrink = 1.0 / math.sqrt(1.0 - s * s) - 1.0
    return max(0.005 + shrink, 0.01)


def usable_km(sc: dict, a: dict) -> float:
    """What a sortie of airframe type `a` may fly in the plane (the planner's Eq. 10 check)."""
    usable_h = a["endurance_h"] * (1.0 - sc["options"]["reserve_fraction"])
    climb_km = 2.0 * a["altitude_m"] / 1000.0 / math.sin(math.radians(CLIMB_ANGLE_DEG))
    return (usable_h - climb_km / a["speed_kmh"]) / (1.0 + flown_allowance(sc)) * a["speed_kmh"]


def solve_sensor(sc: dict, sensor: dict, seconds: float, scale: float, sorties_hint: int,
                 lkh: bool = True):
    """OR-Tools routes for one sensor: [(base name, [target names in order])], or None."""
    import numpy as np
    from ortools.constraint_solver import pywrapcp, routing_enums_pb2

    recon = {a["name"]: a for a in sc["airframes"] if a["role"] == "recon"}
    depots = [b for b in sc["bases"] if any(b.get("fleet", {}).get(n, 0) > 0 for n in recon)]
    targets = [t for g in sc["groups"] for t in g["targets"]]
    xy = np.array([(b["x_km"], b["y_km"]) for b in depots]
                  + [(t["x_km"], t["y_km"]) for t in targets])
    nd = len(depots)
    d = np.hypot(xy[:, None, 0] - xy[None, :, 0], xy[:, None, 1] - xy[None, :, 1])
    if sensor["kind"] == "optical" and S2_CREDIT > 0:
        aim = max(sensor["range_km"] - OPTICAL_MARGIN_KM, sensor["range_km"] * 0.5)
        credit = np.full(d.shape, 2.0 * aim * S2_CREDIT)
        credit[:nd, :] = aim
        credit[:, :nd] = aim
        credit[:nd, :nd] = 0.0
        d = np.maximum(d - credit, 0.0)
    cost = np.rint(d * 1000.0).astype(np.int64)
    vehicles = []  # (depot index, airframe type)
    per_depot = max(2, math.ceil(2.0 * sorties_hint / max(nd, 1)) + 2)
    for i, b in enumerate(depots):
        for name, a in recon.items():
            if b.get("fleet", {}).get(name, 0) > 0:
                vehicles += [(i, a)] * per_depot
    manager = pywrapcp.RoutingIndexManager(len(xy), len(vehicles), [v[0] for v in vehicles],
                                           [v[0] for v in vehicles])
    routing = pywrapcp.RoutingModel(manager)
    transit = routing.RegisterTransitMatrix(cost.tolist())
    routing.SetArcCostEvaluatorOfAllVehicles(transit)
    caps = [int(usable_km(sc, a) * scale * 1000.0) for _, a in vehicles]
    routing.AddDimensionWithVehicleCapacity(transit, 0, caps, True, "budget")
    params = pywrapcp.DefaultRoutingSearchParameters()
    params.first_solution_strategy = routing_enums_pb2.FirstSolutionStrategy.PATH_CHEAPEST_ARC
    params.local_search_metaheuristic = (
        routing_enums_pb2.LocalSearchMetaheuristic.GUIDED_LOCAL_SEARCH)
    params.time_limit.FromMilliseconds(max(int(seconds * 1000), 100))
    sol = routing.SolveWithParameters(params)
    if sol is None:
        return None
    out = []
    for v, (depot, _) in enumerate(vehicles):
        idx = routing.Start(v)
        nodes = []
        while not routing.IsEnd(idx):
            node = manager.IndexToNode(idx)
            if node >= nd:
                nodes.append(node)
            idx = sol.Value(routing.NextVar(idx))
        if nodes:
            nodes = lkh_order(cost, depot, nodes) if lkh else nodes
            out.append((depots[depot]["name"], [targets[i - nd]["name"] for i in nodes]))
    return out


def lkh_order(cost, depot: int, nodes: list[int]) -> list[int]:
    """The route's targets re-ordered by LKH-3 (elkai) on the same arc costs, from its base."""
    if len(nodes) < 3:
        return nodes
    import elkai

    ids = [depot, *nodes]
    m = [[int(cost[i][j]) for j in ids] for i in ids]
    tour = elkai.DistanceMatrix(m).solve_tsp(runs=1)
    if len(tour) == len(ids) + 1 and tour[0] == tour[-1]:
        tour = tour[:-1]
    k = tour.index(0)
    tour = tour[k:] + tour[:k]
    better = [ids[i] for i in tour[1:]]
    length = lambda seq: sum(int(cost[a][b]) for a, b in zip([depot, *seq], [*seq, depot]))
    return better if length(better) <= length(nodes) else nodes


def sortie_plan(scen: Path, out: Path, extra: list[str]) -> tuple[int, float, str, str]:
    t0 = time.monotonic()
    p = subprocess.run([str(SORTIE), "plan", str(scen), "--out", str(out), "--quiet", "--json",
                        *extra], capture_output=True, text=True)
    return p.returncode, time.monotonic() - t0, p.stdout, p.stderr


def refusal(stdout: str, stderr: str) -> str:
    """Why `sortie plan --json` refused: with --json its error is a JSON object on stdout."""
    try:
        return str(json.loads(stdout)["error"]).splitlines()[0]
    except (ValueError, KeyError, TypeError, IndexError):
        return (stderr.strip().splitlines() or ["no message"])[0]


def figures(out: Path, summary: str) -> dict:
    plan = json.loads((out / "plan.json").read_text())
    s = json.loads(summary)
    recon = [x for x in plan["sorties"] if x["role"] == "recon"]
    t = plan["totals"]
    return {
        "km": t.get("flown_km", t["distance_km"]),
        "sorties": len(recon),
        "airframes": len({x["airframe_id"] for x in recon}),
        "exposure": t["exposure_h"],
        "relays": (plan.get("relays") or {}).get("airframes", 0),
        "bounds": {b["sensor"]: b for b in s.get("bounds", [])},
        "plane_km": {b["sensor"]: b["plan_km"] for b in s.get("bounds", [])},
    }


def baseline(scen: Path, out: Path, seconds: float, bounds: dict) -> tuple[dict | None, float, str]:
    """Solve, fly through sortie, shrink the budget while a route is over endurance."""
    sc = tomllib.loads(scen.read_text())
    required = sc["requirements"]["observe_with"]
    sensors = {s["name"]: s for s in sc["sensors"]}
    recon = [a for a in sc["airframes"] if a["role"] == "recon"]
    longest = max(usable_km(sc, a) for a in recon)
    t0 = time.monotonic()
    scale = 1.0
    why = ""
    for _ in range(4):
        routes = []
        for name in required:
            b = bounds.get(name, {})
            hint = max(b.get("sorties_at_least", 1),
                       math.ceil(b.get("bound_km", 0.0) / longest))
            r = solve_sensor(sc, sensors[name], seconds / len(required), scale, hint)
            if r is None:
                return None, time.monotonic() - t0, "no solution within the time budget"
            routes += [{"base": base, "sensor": name, "targets": ts} for base, ts in r]
        rfile = out.with_suffix(".routes.json")
        rfile.write_text(json.dumps({"sorties": routes}))
        code, _, stdout, stderr = sortie_plan(scen, out, ["--routes", str(rfile)])
        if code == 0:
            return figures(out, stdout), time.monotonic() - t0, ""
        why = refusal(stdout, stderr)
        # Over endurance: the model's costs fell short of the flown geometry; ask for less.
        if "over the" not in why and "fail the pre-takeoff" not in why:
            break
        scale *= 0.95
    return None, time.monotonic() - t0, why[:120]


def main() -> None:
    global SORTIE
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--targets", type=int, nargs="*", default=[100, 300, 1000, 2000])
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--no-paper", action="store_true", help="leave out missions/paper.toml")
    ap.add_argument("--long", type=float, default=0.0, metavar="S",
                    help="also a baseline row per scenario with S seconds of OR-Tools search")
    ap.add_argument("--sortie", type=Path, default=SORTIE)
    a = ap.parse_args()
    SORTIE = a.sortie
    if not SORTIE.exists():
        sys.exit(f"{SORTIE} is missing: cargo build --release --bin sortie")
    import ortools
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, {platform.system()}; "
          f"OR-Tools {ortools.__version__}; generated scenarios: `sortie scenario generate "
          f"--targets N --seed {a.seed}`")
    print()
    print("| scenario | planner | OR-Tools s | FY-1 km flown | sorties | airframes | exposure h "
          "| relay airframes | wall s | sortie km / this | S-1 over bound | S-2 over bound |")
    print("|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    with tempfile.TemporaryDirectory() as tmp:
        scens = [] if a.no_paper else [("paper", ROOT / "missions/paper.toml")]
        for n in a.targets:
            p = Path(tmp) / f"g{n}.toml"
            subprocess.run([str(SORTIE), "scenario", "generate", "--targets", str(n), "--seed",
                            str(a.seed), "--out", str(p), "--force"], check=True,
                           stdout=subprocess.DEVNULL)
            scens.append((f"generated {n}", p))
        for label, scen in scens:
            out = Path(tmp) / (scen.stem + "-sortie")
            code, wall, stdout, stderr = sortie_plan(scen, out, [])
            if code != 0:
                print(f"| {label} | sortie | | {refusal(stdout, stderr)[:80]} | | | | | {wall:.1f} | | | |")
                continue
            mine = figures(out, stdout)
            bounds = mine["bounds"]

            def row(who: str, budget: str, f: dict, w: float, ratio: str) -> None:
                over = []
                for s in ("S-1", "S-2"):
                    b = bounds.get(s)
                    km = f["plane_km"].get(s)
                    over.append(f"{(km / b['bound_km'] - 1) * 100:.1f} %"
                                if b and km and b["bound_km"] > 0 else "")
                print(f"| {label} | {who} | {budget} | {f['km']:.1f} | {f['sorties']} | "
                      f"{f['airframes']} | {f['exposure']:.2f} | {f['relays']} | {w:.1f} | "
                      f"{ratio} | {over[0]} | {over[1]} |", flush=True)

            budgets = [max(wall, 1.0)] + ([a.long] if a.long > 0 else [])
            results = []
            for i, seconds in enumerate(budgets):
                bout = Path(tmp) / f"{scen.stem}-ortools{i}"
                f, w, why = baseline(scen, bout, seconds, bounds)
                results.append((seconds, f, w, why))
            row("sortie", "", mine, wall, "")
            for seconds, f, w, why in results:
                if f is None:
                    print(f"| {label} | OR-Tools | {seconds:.1f} | {why} | | | | | {w:.1f} | | | |")
                else:
                    row("OR-Tools", f"{seconds:.1f}", f, w, f"{mine['km'] / f['km']:.3f}")


if __name__ == "__main__":
    main()
