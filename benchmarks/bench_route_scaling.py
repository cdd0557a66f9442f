"""How the default route's cost grows with the passage: 50 to 1500 nm on real GFS, 3000 nm on a synthetic field.

Each passage is routed by the whole ``sailopt route`` process at the defaults (a fresh
subprocess: imports, GRIB reading, roadmaps, search, refinement, output), timed by wall clock
with its peak resident memory (``ru_maxrss`` of the child). The numba kernels' on-disk cache is
warmed by one route first. The route is then sailed by the independent fine-step check
(:func:`sailopt.routing.sailcheck.sail_check`), and again at 4× the effort (``--nodes`` × 4:
four times the nodes and links in every stage) to show how far the default is from converged.

Real passages: NCEP GFS 0.25° run 2026-03-04 06z over the NE Atlantic (shared data), Class 40
polar, no manoeuvre cost, departure at the first forecast time. The 3000 nm passage (off Cape St
Vincent to off Grenada, real land) runs in-process on a synthetic trade-wind field, 0.25°, 3-hourly over
20 days: easterly 7 m/s veering and strengthening towards the south-west, with a travelling
wave of ±2 m/s (no GRIB of that size is shipped).

Run: ``python benchmarks/bench_route_scaling.py [--only 50 1000] [--markdown docs/tables/route_scaling.md]
[--keep-from docs/tables/route_scaling.md]`` (``--keep-from``: the passages not run
keep their rows from that earlier table, marked "earlier run").
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from report import emit_table

from sailopt.boat import read_polar
from sailopt.geo import distance_m
from sailopt.routing.defaults import DEFAULT_NODES
from sailopt.routing.sailcheck import sail_check
from sailopt.weather import WindField, open_forecast

REPO = Path(__file__).resolve().parents[1]
SHARED = Path(os.environ.get("SAILOPT_SHARED_DATA", REPO.parent / "shared" / "data"))
GRIB = SHARED / "grib" / "gfs-0p25-ne-atlantic-2026030406.grb2"
POLAR = SHARED / "polars" / "opencpn" / "Class_40.pol"
NM = 1852.0

PASSAGES = {
    # nominal nm: (name, start, goal)
    50: ("off Ushant -> S Biscay approaches", (47.6, -6.2), (46.9, -6.9)),
    200: ("Brittany -> Galicia", (47.0, -5.5), (43.8, -8.5)),
    500: ("Lisbon -> Madeira", (38.6, -9.7), (32.9, -16.5)),
    1000: ("Ushant -> Madeira", (48.4, -5.6), (32.9, -16.5)),
    1500: ("Lizard -> W of the Azores", (49.8, -5.3), (33.5, -30.0)),
}
SYNTHETIC = ("off Cape St Vincent -> off Grenada (synthetic trades)", (37.0, -10.5), (13.5, -61.5))


def synthetic_trades() -> WindField:
    """The 3000 nm passage's field (see the module notes)."""
    lat = np.arange(5.0, 40.0 + 1e-9, 0.25)
    lon = np.arange(-70.0, -5.0 + 1e-9, 0.25)
    time = np.datetime64("2026-01-01T00:00", "ns") + np.arange(0, 20 * 24 + 1, 3) * np.timedelta64(3600, "s").astype("m8[ns]")
    hours = np.arange(time.size)[:, None, None] * 3.0
    la, lo = lat[None, :, None], lon[None, None, :]
    speed = 7.0 + 0.08 * (30.0 - la) + 2.0 * np.sin(2 * np.pi * (lo / 15.0 + hours / 96.0))
    direction = 75.0 - 0.5 * (30.0 - la) + 10.0 * np.cos(2 * np.pi * hours / 120.0)  # from, degrees
    rad = np.radians(direction)
    u = -speed * np.sin(rad) * np.ones((time.size, 1, 1))
    v = -speed * np.cos(rad) * np.ones((time.size, 1, 1))
    return WindField.from_arrays(lat, lon % 360.0, time, u, v)


CHILD = """
import json, resource, sys
from sailopt.cli import main
rc = main(json.loads(sys.argv[1]))
print("peak_kb", resource.getrusage(resource.RUSAGE_SELF).ru_maxrss, file=sys.stderr)
sys.exit(rc)
"""
"""The child process: the CLI's ``main``, then its own peak resident memory on stderr."""


def cli_route(start, goal, nodes: int) -> dict:
    """One ``sailopt route`` process; returns its JSON report with wall time and peak memory."""
    cli = ["route", "--grib", str(GRIB), "--polar", str(POLAR), "--start", f"{start[0]},{start[1]}",
           "--goal", f"{goal[0]},{goal[1]}", "--tack-time", "0", "--gybe-time", "0", "--nodes", str(nodes),
           "--json", "--quiet"]
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-c", CHILD, json.dumps(cli)], check=False, capture_output=True,
                          text=True, cwd=REPO)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        return {"error": proc.stderr.strip().splitlines()[-1] if proc.stderr.strip() else str(proc.returncode)}
    report = json.loads(proc.stdout)
    peak_kb = int(proc.stderr.strip().splitlines()[-1].split()[-1])
    report["wall_s"], report["peak_mb"] = wall, peak_kb / 1024
    return report


def in_process_route(wind, polar, start, goal, nodes: int) -> dict:
    """The same route in this process (for the synthetic field), with its wall time."""
    from sailopt.routing.planner import plan_route

    t0 = time.perf_counter()
    plan = plan_route(wind, polar, [start, goal], wind.time[0], nodes=nodes, tack_time_s=0.0, gybe_time_s=0.0)
    wall = time.perf_counter() - t0
    r = plan.route
    return {"wall_s": wall, "peak_mb": float("nan"), "duration_s": r.duration_s,
            "waypoints": [{"lat": a, "lon": b} for a, b in zip(r.lat.tolist(), r.lon.tolist(), strict=True)],
            "stages": [vars(st) for st in plan.stages], "refinement": plan.refinement.reason}


def sailed_h(report: dict, wind, polar) -> float:
    lat = np.array([w["lat"] for w in report["waypoints"]])
    lon = np.array([w["lon"] for w in report["waypoints"]])
    check = sail_check(lat, lon, wind, polar, wind.time[0])
    return check.duration_s / 3600.0 if check.sailable else float("nan")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", type=int, nargs="+", help="nominal lengths to run (nm; 3000 = synthetic)")
    parser.add_argument("--markdown", type=Path, help="write the table here")
    parser.add_argument("--keep-from", type=Path, help="earlier table whose rows the passages not run keep")
    args = parser.parse_args(argv)
    wanted = set(args.only or [*PASSAGES, 3000])
    polar = read_polar(POLAR) if POLAR.is_file() else None
    rows = []
    have_real = GRIB.is_file() and polar is not None
    if not have_real:
        print(f"skipped the real passages: shared data not found ({GRIB}, {POLAR})")
    else:
        wind = open_forecast([GRIB])
        cli_route(*PASSAGES[50][1:], DEFAULT_NODES)  # warm the numba cache
        for nominal, (name, start, goal) in PASSAGES.items():
            if nominal not in wanted:
                continue
            rows.append(measure(name, start, goal, wind, polar, lambda s, g, n: cli_route(s, g, n)))
            print(" | ".join(rows[-1]), flush=True)
    if 3000 in wanted and polar is not None:
        wind = synthetic_trades()
        name, start, goal = SYNTHETIC
        rows.append(measure(name, start, goal, wind, polar, lambda s, g, n: in_process_route(wind, polar, s, g, n),
                            whole_process=False))
        print(" | ".join(rows[-1]), flush=True)
    header = ["passage", "great circle", "stages: nodes", "edges (all stages)", "wall", "OMPL share", "peak memory",
              "ETA sailed", "at 4x effort", "default / 4x", "refinement"]
    title = (f"Default `sailopt route` (--nodes {DEFAULT_NODES}) against passage length, {os.cpu_count()} CPUs; "
             f"Class 40, no manoeuvre cost; ETA sailed by the fine-step check. `bench_route_scaling.py`:")
    lines = [title, "", "| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    if args.keep_from:
        rows = merge_earlier(rows, args.keep_from.read_text(encoding="utf-8"))
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    emit_table("\n".join(lines) + "\n", args.markdown)
    return 0


def merge_earlier(rows: list[list[str]], earlier: str) -> list[list[str]]:
    """``rows`` plus the rows of the ``earlier`` table's passages not among them, in passage order."""
    names = [name for name, _, _ in PASSAGES.values()] + [SYNTHETIC[0]]
    done = {row[0]: row for row in rows}
    for line in earlier.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        name = cells[0].removesuffix(" (earlier run)")
        if name in names and name not in done:
            done[name] = [f"{name} (earlier run)", *cells[1:]]
    return [done[name] for name in names if name in done]


def measure(name, start, goal, wind, polar, route, whole_process: bool = True) -> list[str]:
    gc_nm = float(distance_m(*start, *goal)) / NM
    default = route(start, goal, DEFAULT_NODES)
    if "error" in default:
        return [name, f"{gc_nm:.0f} nm", "failed: " + default["error"], "", "", "", "", "", "", "", ""]
    effort = route(start, goal, 4 * DEFAULT_NODES)
    eta = sailed_h(default, wind, polar)
    eta4 = sailed_h(effort, wind, polar) if "error" not in effort else float("nan")
    stages = default["stages"]
    ompl = sum(st["ompl_s"] for st in stages) / default["wall_s"]
    wall = f"{default['wall_s']:.1f} s" + ("" if whole_process else " (in process)")
    peak = f"{default['peak_mb']:.0f} MB" if np.isfinite(default["peak_mb"]) else "-"
    return [name, f"{gc_nm:.0f} nm", " / ".join(str(st["nodes"]) for st in stages),
            f"{sum(st['edges'] for st in stages)}", wall, f"{100 * ompl:.1f}%", peak, f"{eta:.2f} h",
            f"{eta4:.2f} h", f"{eta / eta4:.4f}", default["refinement"].split(":")[0]]


if __name__ == "__main__":
    sys.exit(main())
