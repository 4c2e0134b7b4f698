"""Third-party yardsticks for `sortie bench tsp`: OR-Tools (routing, guided local search) and
LKH-3 (through the `elkai` wheel) on the same TSPLIB instances, at the same time budget.

Run through bench/peers.sh, which creates bench/.venv from bench/requirements.txt.
Both peers run single-threaded. elkai has no time limit: it runs LKH once (runs=1) and we
report how long that took. LKH-3's licence is non-commercial: a yardstick, never a dependency.
"""

import argparse
import csv
import math
import sys
import time
from pathlib import Path


def read_tsplib(path):
    """TSPLIB coordinates and edge weight type (the types the shared instances use)."""
    kind, coords, in_coords, dim = None, [], False, None
    for line in Path(path).read_text().splitlines():
        line = line.strip()
        if not line or line == "EOF":
            continue
        if in_coords:
            f = line.split()
            coords.append((float(f[1]), float(f[2])))
            if len(coords) == dim:
                in_coords = False
            continue
        key, _, value = line.partition(":")
        key, value = key.strip(), value.strip()
        if key == "DIMENSION":
            dim = int(value)
        elif key == "EDGE_WEIGHT_TYPE":
            kind = value
        elif key == "NODE_COORD_SECTION":
            in_coords = True
    return kind, coords


def geo_rad(x):
    deg = int(x)
    return 3.141592 * (deg + 5.0 * (x - deg) / 3.0) / 180.0


def distance(kind, a, b):
    dx, dy = a[0] - b[0], a[1] - b[1]
    if kind == "EUC_2D":
        return int(math.sqrt(dx * dx + dy * dy) + 0.5)
    if kind == "CEIL_2D":
        return int(math.ceil(math.sqrt(dx * dx + dy * dy)))
    if kind == "ATT":
        r = math.sqrt((dx * dx + dy * dy) / 10.0)
        t = int(r + 0.5)
        return t + 1 if t < r else t
    if kind == "GEO":
        la, lo, lb, lob = geo_rad(a[0]), geo_rad(a[1]), geo_rad(b[0]), geo_rad(b[1])
        q1, q2, q3 = math.cos(lo - lob), math.cos(la - lb), math.cos(la + lb)
        return int(6378.388 * math.acos(0.5 * ((1 + q1) * q2 - (1 - q1) * q3)) + 1.0)
    raise SystemExit(f"{kind}: edge weight type not handled by peers.py")


def matrix_of(path):
    kind, pts = read_tsplib(path)
    n = len(pts)
    return [[0 if i == j else distance(kind, pts[i], pts[j]) for j in range(n)] for i in range(n)]


def tour_length(m, tour):
    return sum(m[tour[i]][tour[(i + 1) % len(tour)]] for i in range(len(tour)))


def check_tour(m, tour, who):
    if sorted(tour) != list(range(len(m))):
        raise SystemExit(f"{who} returned something that is not a tour")


def ortools_run(m, seconds):
    from ortools.constraint_solver import pywrapcp, routing_enums_pb2

    n = len(m)
    manager = pywrapcp.RoutingIndexManager(n, 1, 0)
    routing = pywrapcp.RoutingModel(manager)
    transit = routing.RegisterTransitMatrix(m)
    routing.SetArcCostEvaluatorOfAllVehicles(transit)
    p = pywrapcp.DefaultRoutingSearchParameters()
    p.first_solution_strategy = routing_enums_pb2.FirstSolutionStrategy.PATH_CHEAPEST_ARC
    p.local_search_metaheuristic = routing_enums_pb2.LocalSearchMetaheuristic.GUIDED_LOCAL_SEARCH
    p.time_limit.FromMilliseconds(int(seconds * 1000))
    t0 = time.perf_counter()
    sol = routing.SolveWithParameters(p)
    dt = time.perf_counter() - t0
    index, tour = routing.Start(0), []
    while not routing.IsEnd(index):
        tour.append(manager.IndexToNode(index))
        index = sol.Value(routing.NextVar(index))
    check_tour(m, tour, "OR-Tools")
    return tour_length(m, tour), dt


def lkh_run(m, runs):
    import elkai

    t0 = time.perf_counter()
    tour = elkai.DistanceMatrix(m).solve_tsp(runs=runs)
    dt = time.perf_counter() - t0
    if len(tour) == len(m) + 1 and tour[0] == tour[-1]:
        tour = tour[:-1]
    check_tour(m, tour, "elkai")
    return tour_length(m, tour), dt


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dir", help="folder with NAME.tsp and optima.csv")
    ap.add_argument("--time-limit", type=float, default=10.0)
    ap.add_argument("--lkh-runs", type=int, default=1)
    ap.add_argument("--only", default="", help="comma-separated instance names")
    a = ap.parse_args()
    only = set(filter(None, a.only.split(",")))
    rows = list(csv.DictReader(open(Path(a.dir) / "optima.csv")))
    print(f"### Peers — OR-Tools GLS {a.time_limit:g} s, LKH-3 (elkai) runs={a.lkh_runs}, one thread each\n")
    print("| instance | n | optimum | OR-Tools length | OR-Tools gap % | OR-Tools s | LKH-3 length | LKH-3 gap % | LKH-3 s |")
    print("|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        name, opt = r["name"], float(r["optimal_length"])
        if only and name not in only:
            continue
        m = matrix_of(Path(a.dir) / f"{name}.tsp")
        ol, ot = ortools_run(m, a.time_limit)
        ll, lt = lkh_run(m, a.lkh_runs)
        print(
            f"| {name} | {len(m)} | {opt:g} | {ol} | {100 * (ol / opt - 1):.3f} | {ot:.2f} "
            f"| {ll} | {100 * (ll / opt - 1):.3f} | {lt:.2f} |",
            flush=True,
        )


if __name__ == "__main__":
    sys.exit(main())
