"""Departure/ensemble sweep: per-route cost with a shared roadmap, and Dask speed-up with 1 and 2 workers.

Routes the sample passage (off Lorient to off A Coruña) on the shipped forecast (the real NCEP
GFS 0.25° extract ``weather_samples/gfs-0p25-biscay-2025112906.grb2``, run 2025-11-29 06Z) and on
perturbed copies of it (the "members", wind rotated and scaled, written to a temporary folder as
netCDF), for every departure of a window that opens at the forecast's first time.

1. Per-route cost, in this process: ``plan_route`` for each run (the coarse roadmap rebuilt every
   time) against one ``coarse_roadmap`` and then ``corridor_stages`` (then ``refine_route``) per
   run (the coarse roadmap shared, as :func:`sailopt.routing.sweep.run_sweep` does), without and with
   the continuous refinement; the durations found are checked to be equal.
2. Speed-up: :func:`sailopt.routing.sweep.run_sweep` on a LocalCluster of 1 and then 2 worker processes
   (one thread each). Each cluster runs the sweep twice: "cold" (workers import the router and
   read the forecasts) and "warm" (forecasts cached on the workers); the sweep wall time excludes
   the cluster start and the roadmap build on the client. The workers' CPU time, as a share of
   workers x wall time, shows how much of the machine they got (other load lowers it).

Usage: python benchmarks/bench_sweep.py [--quick] [--nodes N] [--members N] [--window 72h] [--every 12h]
[--rebuild-runs N] [--no-refine] [--markdown docs/tables/sweep.md]
(prints both tables in markdown; ``--markdown`` also writes them to that file). ``--quick``: 3
departures (window 24 h) x the forecast and 1 member (6 runs per sweep instead of 21), 4 rebuilt
runs instead of 8, and no refinement anywhere: on the hourly real GFS sample a refined route took
~2 min on average on a loaded 2-core machine, which puts the default run near an hour.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from report import emit_table

from sailopt.boat import robotic_sailboat_polar
from sailopt.routing import plan_route, refine_route
from sailopt.routing.defaults import DEFAULT_GYBE_TIME_S, DEFAULT_TACK_TIME_S
from sailopt.routing.passage import DETOURS, coarse_roadmap, corridor_stages
from sailopt.routing.sweep import LOOPBACK_HTTP, departure_times, parse_duration, run_sweep
from sailopt.timeutil import format_utc
from sailopt.weather import open_forecast
from sailopt.weather.windfield import WindField

REPO = Path(__file__).resolve().parents[1]
SAMPLE = REPO / "weather_samples" / "gfs-0p25-biscay-2025112906.grb2"
POINTS = [(47.3, -3.6), (43.7, -8.3)]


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


def per_route_cost(polar, paths: list[Path], departs: np.ndarray, nodes: int, runs: int,
                   modes: tuple[bool, ...] = (False, True)) -> list[str]:
    """Rebuild-per-run against shared-roadmap cost on the first ``runs`` (member, departure) pairs (table lines)."""
    winds = [open_forecast(p) for p in paths]
    pairs = [(w, d) for w in winds for d in departs][:runs]
    plan_route(winds[0], polar, POINTS, departs[0], nodes=nodes, refine=True in modes)  # warm-up: OMPL, numba, ...

    t0 = time.perf_counter()
    coarse = coarse_roadmap(winds[0], POINTS, nodes=nodes, detour=DETOURS[0], seed=0, obstacles=None,
                            land_margin_m=0.0, time=departs[0])
    build_s = time.perf_counter() - t0
    roadmap = coarse.roadmap
    lines = [
        (f"Per-route cost over {len(pairs)} (member, departure) runs, in one process; coarse roadmap "
         f"{roadmap.stats.n_nodes} nodes / {roadmap.graph.n_edges} edges, built in {build_s * 1e3:.0f} ms; "
         f"the durations found with the shared roadmap equal `plan_route`'s:"),
        "",
        ("| work per run | rebuild the roadmap every run (`plan_route`), ms/route | shared coarse roadmap, ms/route "
         "| rebuild / shared |"),
        "|---|---|---|---|",
    ]
    for refine in modes:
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
        what = "search + refinement" if refine else "search only (`--no-refine`)"
        lines.append(f"| {what} | {rebuild_s * 1e3:.0f} | {shared_s * 1e3:.0f} | {rebuild_s / shared_s:.2f}× |")
        print(lines[-1], flush=True)
    return lines


def speed_up(polar, paths: list[Path], nodes: int, window: tuple, every: str, refine: bool) -> list[str]:
    """Sweep wall time on 1 and on 2 worker processes (table lines)."""
    from distributed import Client, LocalCluster

    lines = [
        (f"`run_sweep` on a LocalCluster of 1 and 2 worker processes (one thread each), "
         f"{'search + refinement' if refine else 'no refinement'}; wall = the sweep's own time (cluster start "
         f"and the coarse roadmap built on the client excluded); cold = fresh workers (imports, forecasts "
         f"read), warm = the same workers again; worker CPU = the workers' CPU time / (workers × wall):"),
        "",
        "| workers | phase | runs (failed) | wall s | ms/run | worker CPU | speed-up 1 → 2 workers |",
        "|---|---|---|---|---|---|---|",
    ]
    walls = {}
    rows = []
    for workers in (1, 2):
        with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                          dashboard_address=None, scheduler_kwargs=LOOPBACK_HTTP) as cluster, \
                Client(cluster) as client:
            for phase in ("cold", "warm"):
                cpu0 = sum(client.run(time.process_time).values())
                result = run_sweep(paths[0], polar, POINTS, members=paths[1:], nodes=nodes, refine=refine,
                                   client=client, depart_from=window[0], depart_to=window[1], every=every)
                cpu_s = sum(client.run(time.process_time).values()) - cpu0
                wall = walls[workers, phase] = result.timings_s["sweep"]
                n_runs, failed = len(result.runs), int(result.runs["error"].notna().sum())
                rows.append((workers, phase, f"{n_runs} ({failed})", f"{wall:.1f}", f"{wall / n_runs * 1e3:.0f}",
                             f"{100 * cpu_s / (workers * wall):.0f}%"))
                print(f"  {workers} worker(s) {phase}: {n_runs} runs ({failed} failed) in {wall:.1f} s", flush=True)
    for workers, phase, *cells in rows:
        gain = f"{walls[1, phase] / walls[2, phase]:.2f}×" if workers == 2 else ""
        lines.append(f"| {workers} | {phase} | " + " | ".join(cells) + f" | {gain} |")
    return lines


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true",
                        help="3 departures (window 24h) x the forecast and 1 member, 4 rebuilt runs (6 runs per sweep, "
                             "not 21), no refinement")
    parser.add_argument("--nodes", type=int, default=3000, help="roadmap nodes (default 3000)")
    parser.add_argument("--members", type=int, help="perturbed members besides the forecast (default 2; --quick 1)")
    parser.add_argument("--window", help="departure window from the forecast's first time (default 72h; --quick 24h)")
    parser.add_argument("--every", default="12h", help="departure interval (default 12h)")
    parser.add_argument("--no-refine", action="store_true",
                        help="sweep without the continuous refinement (the per-route table still has both)")
    parser.add_argument("--rebuild-runs", type=int, help="runs timed with a rebuilt roadmap (default 8; --quick 4)")
    parser.add_argument("--markdown", type=Path, help="also write both tables to this file")
    args = parser.parse_args(argv)
    members = args.members if args.members is not None else (1 if args.quick else 2)
    rebuild_runs = args.rebuild_runs if args.rebuild_runs is not None else (4 if args.quick else 8)
    window_text = args.window or ("24h" if args.quick else "72h")

    polar = robotic_sailboat_polar()
    forecast = open_forecast(SAMPLE)
    first = forecast.time[0]
    window = (first, first + parse_duration(window_text))
    departs = departure_times(*window, args.every)
    load = os.getloadavg()[0]
    t_start = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="sailopt-bench-") as tmp:
        paths = [SAMPLE, *write_members(forecast, members, Path(tmp))]
        cost = per_route_cost(polar, paths, departs, args.nodes, rebuild_runs, (False,) if args.quick else (False, True))
        sweep = speed_up(polar, paths, args.nodes, window, args.every, not (args.no_refine or args.quick))
    caption = (f"Sweeps (`bench_sweep.py{' --quick' if args.quick else ''}`): the sample passage "
               f"{POINTS[0]} → {POINTS[1]} on `{SAMPLE.relative_to(REPO)}` and {members} perturbed "
               f"member{'s' if members != 1 else ''} (wind rotated and scaled), {departs.size} departures "
               f"every {args.every} from {format_utc(window[0])} to {format_utc(window[1])}, robotic-sailboat "
               f"polar, {args.nodes} nodes; {os.cpu_count()} CPUs, load average {load:.1f} at the start "
               f"(the machine is shared: wall times are indicative); {time.perf_counter() - t_start:.0f} s "
               f"in all.")
    emit_table("\n".join([caption, "", *cost, "", *sweep]) + "\n", args.markdown)
    return 0


if __name__ == "__main__":
    sys.exit(main())
