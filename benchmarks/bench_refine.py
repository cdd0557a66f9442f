"""Route refinement: gap to the analytic optimum in uniform wind, gain over the graph route in forecasts.

Uniform cases (6 m/s from the north, open water, 60 nm legs): dead upwind (tack time 0 and
60 s), dead downwind and beam reach, for the robotic sailboat polar and (if present) the Class 40
polar; the analytic optimum is distance / best upwind VMG (+ one tack), distance / best downwind
VMG (+ one gybe) and distance / polar speed at 90°. Printed: the graph route's and the refined
route's gap to it, and the tacks + gybes of both (the refinement may drop the graph's excursions).

Forecast cases: the shipped synthetic Biscay sample and (if present) the real GFS 0.25° NE
Atlantic run of 2026-03-04 06z, Class 40 / robotic polar. Printed: graph and refined durations,
the gain and the refinement wall time. ``--plot DIR`` writes one PNG map per forecast case.

Usage: python benchmarks/bench_refine.py [--nodes N] [--seeds K] [--plot DIR] [--markdown docs/tables/refine.md]
(prints both tables in markdown; ``--markdown`` also writes them to that file)
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np
from report import emit_table

from sailopt.boat import read_polar, robotic_sailboat_polar
from sailopt.geo import distance_m
from sailopt.routing.planner import plan_route
from sailopt.routing.refine import refine_route
from sailopt.weather import WindField, open_forecast

REPO = Path(__file__).resolve().parents[1]
SHARED = Path(os.environ.get("SAILOPT_SHARED_DATA", REPO.parent / "shared" / "data"))
SAMPLE_GRIB = REPO / "weather_samples" / "gfs-synthetic-biscay-0p25.grb2"
REAL_GRIB = SHARED / "grib" / "gfs-0p25-ne-atlantic-2026030406.grb2"
CLASS40 = SHARED / "polars" / "opencpn" / "Class_40.pol"
DEPART = np.datetime64("2026-03-04T06:00:00")
TWS_MS = 6.0
TACK_S, GYBE_S = 60.0, 40.0


def polars() -> list:
    out = [robotic_sailboat_polar()]
    if CLASS40.is_file():
        out.append(read_polar(CLASS40))
    return out


def uniform_cases(nodes: int, seeds: int) -> list[str]:
    """The uniform-wind table (markdown lines)."""
    wind = WindField.uniform(TWS_MS, 0.0, lat_range=(42.0, 48.0), lon_range=(330.0, 340.0),
                             time_range=(DEPART, DEPART + np.timedelta64(10, "D")), resolution_deg=0.25)
    lines = [(f"Refinement in uniform wind (`bench_refine.py`): {TWS_MS:g} m/s from the north, 60 nm legs, {nodes} "
              f"nodes, seeds 0..{seeds - 1}; gap to the analytic optimum, mean (min..max), %; tacks + gybes per "
              "seed, graph > refined:"), "",
             "| polar | case | graph gap % | refined gap % | refine s | manoeuvres |", "|---|---|---|---|---|---|"]
    for polar in polars():
        vmg_up = float(polar.best_vmg(TWS_MS, True)[1])
        vmg_down = float(polar.best_vmg(TWS_MS, False)[1])
        beam = float(polar.speed(TWS_MS, np.pi / 2))
        cases = [
            ("upwind t=0", (44.0, 335.0), (45.0, 335.0), 0.0, 0.0, vmg_up, 0.0),
            ("upwind t=60", (44.0, 335.0), (45.0, 335.0), TACK_S, GYBE_S, vmg_up, TACK_S),
            ("downwind", (45.0, 335.0), (44.0, 335.0), TACK_S, GYBE_S, vmg_down, GYBE_S),
            ("beam reach", (45.0, 334.3), (45.0, 335.7), TACK_S, GYBE_S, beam, 0.0),
        ]
        for name, start, goal, tack, gybe, made_good_ms, manoeuvre_s in cases:
            best = float(distance_m(*start, *goal)) / made_good_ms + manoeuvre_s
            graph_gap, refined_gap, wall, turns = [], [], [], []
            for seed in range(seeds):
                route = plan_route(wind, polar, [start, goal], DEPART, nodes=nodes, seed=seed,
                                   tack_time_s=tack, gybe_time_s=gybe, refine=False).route
                t0 = time.perf_counter()
                res = refine_route(route, wind, polar, land=None, tack_time_s=tack, gybe_time_s=gybe)
                wall.append(time.perf_counter() - t0)
                graph_gap.append(100 * (route.duration_s / best - 1))
                refined_gap.append(100 * (res.route.duration_s / best - 1))
                turns.append(f"{route.tacks + route.gybes}>{res.route.tacks + res.route.gybes}")
            lines.append(f"| {polar.name} | {name} | {_span(graph_gap)} | {_span(refined_gap)} | {np.mean(wall):.2f} | "
                         f"{' '.join(turns)} |")
            print(lines[-1], flush=True)
    return lines


def _span(values: list[float]) -> str:
    return f"{np.mean(values):.3f} ({min(values):.3f}..{max(values):.3f})"


def forecast_cases(nodes: int, seeds: int, plot: Path | None) -> list[str]:
    """The forecast table (markdown lines)."""
    cases = [("synthetic Biscay", SAMPLE_GRIB, "robotic", [(47.3, -3.6), (43.7, -8.3)], 0)]
    if REAL_GRIB.is_file() and CLASS40.is_file():
        cases += [
            ("GFS round Ushant", REAL_GRIB, "class40", [(47.6, -4.2), (49.9, -3.5)], 4),
            ("GFS Brest-Lisbon", REAL_GRIB, "class40", [(46.0, -5.0), (38.5, -9.6)], 0),
            ("GFS open ocean", REAL_GRIB, "class40", [(48.0, -6.0), (40.0, -20.0)], 8),
        ]
    lines = [(f"Refinement on forecasts (`bench_refine.py`): {nodes} nodes, tack {TACK_S:g} s, gybe {GYBE_S:g} s; "
              "graph route against refined route:"), "",
             "| case | seed | graph h | refined h | gain % | refine s | IPOPT iterations | result |",
             "|---|---|---|---|---|---|---|---|"]
    for name, grib, polar_name, points, step in cases:
        wind = open_forecast([grib])
        polar = robotic_sailboat_polar() if polar_name == "robotic" else read_polar(CLASS40)
        for seed in range(seeds):
            plan = plan_route(wind, polar, points, wind.time[step], nodes=nodes, seed=seed,
                              tack_time_s=TACK_S, gybe_time_s=GYBE_S, refine=False)
            t0 = time.perf_counter()
            res = refine_route(plan.route, wind, polar, tack_time_s=TACK_S, gybe_time_s=GYBE_S)
            wall = time.perf_counter() - t0
            refined = "-" if res.refined_duration_s is None else f"{res.refined_duration_s / 3600:.2f}"
            lines.append(f"| {name} | {seed} | {res.graph_duration_s / 3600:.2f} | {refined} | "
                         f"{100 * res.gain_s / res.graph_duration_s:.2f} | {wall:.2f} | "
                         f"{res.solver_stats.get('iterations', '-')} | {res.reason} |")
            print(lines[-1], flush=True)
            if plot is not None and seed == 0:
                _plot(res, plot / f"refine-{name.lower().replace(' ', '-')}.png", name)
    return lines


def _plot(res, path: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from global_land_mask import globe

    g, r = res.graph_route, res.refined_route if res.refined_route is not None else res.graph_route
    lon_g, lon_r = (g.lon + 180) % 360 - 180, (r.lon + 180) % 360 - 180
    fig, ax = plt.subplots(figsize=(7, 7))
    lat_min, lat_max = min(g.lat.min(), r.lat.min()) - 0.5, max(g.lat.max(), r.lat.max()) + 0.5
    lon_min, lon_max = min(lon_g.min(), lon_r.min()) - 0.5, max(lon_g.max(), lon_r.max()) + 0.5
    la, lo = np.meshgrid(np.linspace(lat_min, lat_max, 400), np.linspace(lon_min, lon_max, 400), indexing="ij")
    ax.contourf(lo, la, globe.is_land(la, lo), levels=[0.5, 1.5], colors=["#d9c9a3"])
    ax.plot(lon_g, g.lat, ".-", color="0.5", lw=1, label=f"graph {g.duration_s / 3600:.2f} h")
    ax.plot(lon_r, r.lat, "-", color="tab:blue", lw=2,
            label=f"refined {r.duration_s / 3600:.2f} h" + ("" if res.improved else " (rejected)"))
    ax.set_title(f"{title}: {res.reason[:60]}", fontsize=9)
    ax.set_xlabel("longitude (deg)")
    ax.set_ylabel("latitude (deg)")
    ax.set_aspect(1 / np.cos(np.radians(0.5 * (lat_min + lat_max))))
    ax.legend()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    print(f"  figure written to {path}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--nodes", type=int, default=1500)
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--plot", type=Path, default=None, help="folder for one PNG map per forecast case")
    parser.add_argument("--markdown", type=Path, help="also write both tables to this file")
    args = parser.parse_args()
    lines = uniform_cases(args.nodes, args.seeds) + [""] + forecast_cases(2 * args.nodes, args.seeds, args.plot)
    emit_table("\n".join(lines) + "\n", args.markdown)


if __name__ == "__main__":
    main()
