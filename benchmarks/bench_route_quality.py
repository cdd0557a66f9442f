"""Gap to the analytic optimum in uniform wind as the roadmap grows.

Uniform 6 m/s (11.7 kn) wind from the north over open sea (mid-Atlantic, 33N 36W); 100 nm
passages dead upwind (along a meridian: bound distance / best upwind VMG + one tack), dead
downwind (distance / downwind VMG + one gybe, or straight at 180° if faster) and on a beam reach
(distance / polar speed at 90°). Tack 60 s, gybe 40 s. Wall time is the whole ``plan_route``
(roadmap + search + refinement) after a warm-up run (numba compilation excluded). Same cases as
``tests/test_route_quality.py``.

Run: ``python benchmarks/bench_route_quality.py [--nodes 500 1000 2000 5000] [--seeds 3]
[--markdown docs/tables/route_quality.md]`` (the Class 40 polar comes from the shared data and is
skipped without it). Prints a markdown table: gap to the optimum per case, mean (worst) over the
seeds, mean edges and wall time per route.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from pathlib import Path

import numpy as np
from report import emit_table

from sailopt.boat import read_polar, robotic_sailboat_polar
from sailopt.geo import distance_m
from sailopt.routing.planner import plan_route
from sailopt.weather import WindField

REPO = Path(__file__).resolve().parents[1]
SHARED = Path(os.environ.get("SAILOPT_SHARED_DATA", REPO.parent / "shared" / "data"))
NM = 1852.0
M_PER_DEG = math.pi * 6_371_008.8 / 180.0
TWS = 6.0
TACK, GYBE = 60.0, 40.0
START = (33.0, -36.0)
GOALS = {
    "upwind": (START[0] + 100 * NM / M_PER_DEG, START[1]),
    "downwind": (START[0] - 100 * NM / M_PER_DEG, START[1]),
    "reach": (START[0], START[1] + 100 * NM / (M_PER_DEG * math.cos(math.radians(START[0])))),
}


def optimum_s(polar, case: str) -> float:
    d = float(distance_m(*START, *GOALS[case]))
    if case == "upwind":
        return d / float(polar.best_vmg(TWS, upwind=True)[1]) + TACK
    if case == "downwind":
        straight = float(polar.speed(TWS, math.pi))
        return min(d / straight if straight > 0 else math.inf, d / float(polar.best_vmg(TWS, upwind=False)[1]) + GYBE)
    return d / float(polar.speed(TWS, math.pi / 2))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--nodes", type=int, nargs="+", default=[500, 1000, 2000, 5000])
    parser.add_argument("--seeds", type=int, default=3, help="seeds per size; the table shows mean and worst gap")
    parser.add_argument("--markdown", type=Path, help="also write the table to this file")
    args = parser.parse_args(argv)
    wind = WindField.uniform(TWS, 0.0, lat_range=(28.0, 42.0), lon_range=(320.0, 335.0),
                             time_range=(np.datetime64("2026-01-01"), np.datetime64("2026-03-01")))
    polars = [("robotic", robotic_sailboat_polar())]
    class40 = SHARED / "polars" / "opencpn" / "Class_40.pol"
    if class40.is_file():
        polars.append(("Class_40", read_polar(class40)))
    else:
        print(f"(Class_40 skipped: {class40} not found)")
    plan_route(wind, polars[0][1], [START, GOALS["reach"]], "2026-01-10", nodes=200)  # warm-up (numba)
    lines = [
        (f"Gap to the analytic optimum (`bench_route_quality.py`): uniform {TWS:g} m/s wind from the north, 100 nm "
         f"legs from {START[0]:g}N {-START[1]:g}W, tack {TACK:g} s / gybe {GYBE:g} s, refinement on; gap = "
         f"duration / optimum − 1, mean (worst) over {args.seeds} seeds; edges and wall time per route (mean):"),
        "",
        "| polar | nodes | edges | " + " | ".join(GOALS) + " | wall s |",
        "|---|---|---|" + "---|" * len(GOALS) + "---|",
    ]
    for pname, polar in polars:
        best = {c: optimum_s(polar, c) for c in GOALS}
        lines.append(f"| {pname} | optimum | | " + " | ".join(f"{best[c] / 3600:.3f} h" for c in GOALS) + " | |")
        for nodes in args.nodes:
            gaps = {c: [] for c in GOALS}
            walls, edges = [], []
            for seed in range(args.seeds):
                for case, goal in GOALS.items():
                    t0 = time.perf_counter()
                    plan = plan_route(wind, polar, [START, goal], "2026-01-10", nodes=nodes, seed=seed,
                                      tack_time_s=TACK, gybe_time_s=GYBE)
                    walls.append(time.perf_counter() - t0)
                    edges.append(plan.roadmap.stats.n_edges)
                    gaps[case].append(plan.route.duration_s / best[case] - 1.0)
            cells = " | ".join(f"{100 * np.mean(g):+.3f}% ({100 * np.max(g):+.3f}%)" for g in gaps.values())
            lines.append(f"| {pname} | {nodes} | {int(np.mean(edges))} | {cells} | {np.mean(walls):.2f} |")
            print(lines[-1], flush=True)
    emit_table("\n".join(lines) + "\n", args.markdown)
    return 0


if __name__ == "__main__":
    sys.exit(main())
