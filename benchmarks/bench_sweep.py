"""Departure/ensemble sweep: per-route cost with a shared roadmap, and Dask speed-up with 1 and 2 workers.

Routes the sample passage (off Lorient to off A Coruña) on the shipped synthetic forecast and
on perturbed copies of it (the "members", written to a temporary folder as netCDF), for every
departure of a window.

1. Per-route cost, in this process: ``plan_route`` for each run (the coarse roadmap rebuilt every
   time) against one ``coarse_roadmap`` and then ``corridor_stages`` (then ``refine_route``) per
   run (the coarse roadmap shared, as :func:`sailopt.sweep.run_sweep` does), without and with
   the continuous refinement; the durations found are checked to be equal.
2. Speed-up: :func:`sailopt.sweep.run_sweep` on a LocalCluster of 1 and then 2 worker processes
   (one thread each). Each cluster runs the sweep twice: "cold" (workers import the router and
   read the forecasts) and "warm" (forecasts cached on the workers); the sweep wall time excludes
   the cluster start and the roadmap build on the client. The workers' CPU time, as a share of
   workers x wall time, shows how much of the machine they got (other load lowers it).

Usage: python benchmarks/bench_sweep.py [--nodes N] [--members N] [--every 12h] [--rebuild-runs N] [--no-refine]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import numpy as np

from sailopt.boat import robotic_sailboat_polar
from sailopt.routing.defaults import DEFAULT_GYBE_TIME_S, DEFAULT_TACK_TIME_S
from sailopt.routing.passage import DETOURS, coarse_roadmap, corridor_stages
from sailopt.routing.planner import plan_route
from sailopt.routing.refine import refine_route
from sailopt.sweep import LOOPBACK_HTTP, departure_times, run_sweep
from sailopt.weather import open_forecast
from sailopt.weather.windfield import WindField

REPO = Path(__file__).resolve().parents[1]
SAMPLE = REPO / "weather_samples" / "gfs-synthetic-biscay-0p25.grb2"
POINTS = [(47.3, -3.6), (43.7, -8.3)]
WINDOW = ("2026-01-15T00:00Z", "2026-01-18T00:00Z")


def write_members(field: WindField, count: int, folder: Path) -> list[Path]:
    """``count`` perturbed copies of ``field`` (wind rotated and scaled) as netCDF files."""
    paths = []
    for k in range(count):
        angle = np.radians(10.0 * (k + 1) * (-1) ** k)
        scale = 1.0 + 0.05 * (k + 1) * (-1) ** (k + 1)
        c, s = np.cos(angle), np.sin(angle)
        member = WindField.from_arrays(field.lat, field.lon, field.time,
                                       scale * (c * field.u - s * field.v), scale * (s * field.u + c * field.v))
        path = folder / f"member{k + 1:02d}.nc"
        member.to_dataset().to_netcdf(path, engine="h5netcdf")
        paths.append(path)
    return paths


def per_route_cost(polar, paths: list[Path], departs: np.ndarray, nodes: int, runs: int) -> None:
    """Rebuild-per-run against shared-roadmap cost on the first ``runs`` (member, departure) pairs."""
    winds = [open_forecast(p) for p in paths]
    pairs = [(w, d) for w in winds for d in departs][:runs]
    plan_route(winds[0], polar, POINTS, departs[0], nodes=nodes)  # warm-up: OMPL, land mask, numba, CasADi

    t0 = time.perf_counter()
    coarse = coarse_roadmap(winds[0], POINTS, nodes=nodes, detour=DETOURS[0], seed=0, obstacles=None,
                            land_margin_m=0.0, time=departs[0])
    build_s = time.perf_counter() - t0
    roadmap = coarse.roadmap
    print(f"per-route cost over {len(pairs)} runs, coarse {roadmap.stats.n_nodes} nodes / {roadmap.graph.n_edges} "
          f"edges (coarse roadmap build {build_s * 1e3:.0f} ms):")
    for refine in (False, True):
        t0 = time.perf_counter()
        rebuilt = [plan_route(w, polar, POINTS, d, nodes=nodes, refine=refine).route.duration_s for w, d in pairs]
        rebuild_s = (time.perf_counter() - t0) / len(pairs)
        t0 = time.perf_counter()
        shared = []
        for w, d in pairs:
            route = corridor_stages(coarse, w, polar, POINTS, float(d.astype(np.int64)), seed=0, obstacles=None,
                                    land_margin_m=0.0, tack_time_s=DEFAULT_TACK_TIME_S,
                                    gybe_time_s=DEFAULT_GYBE_TIME_S).route
            if refine:
                route = refine_route(route, w, polar, tack_time_s=DEFAULT_TACK_TIME_S,
                                     gybe_time_s=DEFAULT_GYBE_TIME_S).route
            shared.append(route.duration_s)
        shared_s = (time.perf_counter() - t0) / len(pairs)
        assert shared == rebuilt, "shared-roadmap durations differ from plan_route"
        what = "search + refine" if refine else "search only"
        print(f"  {what:16s} rebuild roadmap every run (plan_route) {rebuild_s * 1e3:7.1f} ms/route, "
              f"shared roadmap {shared_s * 1e3:7.1f} ms/route: {rebuild_s / shared_s:5.1f} x")


def speed_up(polar, paths: list[Path], nodes: int, every: str, refine: bool) -> None:
    """Sweep wall time on 1 and on 2 worker processes."""
    from distributed import Client, LocalCluster

    walls = {}
    for workers in (1, 2):
        with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                          dashboard_address=None, scheduler_kwargs=LOOPBACK_HTTP) as cluster, \
                Client(cluster) as client:
            for phase in ("cold", "warm"):
                cpu0 = sum(client.run(time.process_time).values())
                result = run_sweep(paths[0], polar, POINTS, members=paths[1:], nodes=nodes, refine=refine,
                                   client=client, depart_from=WINDOW[0], depart_to=WINDOW[1], every=every)
                cpu_s = sum(client.run(time.process_time).values()) - cpu0
                wall = walls[workers, phase] = result.timings_s["sweep"]
                n_runs, failed = len(result.runs), int(result.runs["error"].notna().sum())
                print(f"  {workers} worker{'s' if workers > 1 else ' '} {phase}: {n_runs} runs ({failed} failed) in "
                      f"{wall:6.2f} s ({wall / n_runs * 1e3:6.1f} ms/run); worker CPU {cpu_s:6.2f} s = "
                      f"{100 * cpu_s / (workers * wall):3.0f} % of {workers} x wall")
    for phase in ("cold", "warm"):
        print(f"  speed-up 1 -> 2 workers, {phase}: {walls[1, phase] / walls[2, phase]:.2f} x")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--nodes", type=int, default=3000, help="roadmap nodes (default 3000)")
    parser.add_argument("--members", type=int, default=2, help="perturbed members besides the forecast (default 2)")
    parser.add_argument("--every", default="12h", help="departure interval (default 12h)")
    parser.add_argument("--no-refine", action="store_true", help="sweep without the continuous refinement")
    parser.add_argument("--rebuild-runs", type=int, default=8, help="runs timed with a rebuilt roadmap (default 8)")
    args = parser.parse_args()

    polar = robotic_sailboat_polar()
    departs = departure_times(*WINDOW, args.every)
    print(f"sample passage {POINTS[0]} -> {POINTS[1]}, {departs.size} departures every {args.every} x "
          f"{args.members + 1} members, {args.nodes} nodes, {os.cpu_count()} CPUs, "
          f"load average {os.getloadavg()[0]:.1f} at start")
    with tempfile.TemporaryDirectory(prefix="sailopt-bench-") as tmp:
        paths = [SAMPLE, *write_members(open_forecast(SAMPLE), args.members, Path(tmp))]
        per_route_cost(polar, paths, departs, args.nodes, args.rebuild_runs)
        print(f"sweep on a LocalCluster ({'no refinement' if args.no_refine else 'search + refine'}; "
              f"sweep wall time, the roadmap built once on the client):")
        speed_up(polar, paths, args.nodes, args.every, not args.no_refine)


if __name__ == "__main__":
    main()
