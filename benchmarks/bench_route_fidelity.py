"""Route fidelity: the duration sailopt reports against an independent fine-step sailing of its waypoints.

Every passage is routed with ``plan_route`` at the defaults (refinement on), then its waypoints
are sailed by :func:`sailopt.routing.sailcheck.sail_check` (30 s steps, re-aimed at each leg's
end, wind and polar looked up at the boat's own position and time, no router code) with the
same manoeuvre times. The table gives the claimed and the sailed duration, their ratio, and
the largest wind shift the boat meets within 3 h (a front: >= 30 deg). Passages on the shared
real data (../shared/data or $SAILOPT_SHARED_DATA) are skipped without it.

Run: ``python benchmarks/bench_route_fidelity.py [--nodes 3000] [--markdown docs/tables/route_fidelity.md]``
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np
from report import emit_table

from sailopt.boat import read_polar
from sailopt.errors import NoRouteError
from sailopt.routing.planner import plan_route
from sailopt.routing.sailcheck import sail_check
from sailopt.weather import open_forecast

REPO = Path(__file__).resolve().parents[1]
SHARED = Path(os.environ.get("SAILOPT_SHARED_DATA", REPO.parent / "shared" / "data"))
ROBOTIC = REPO / "sailopt" / "data" / "robotic_sailboat.pol"
CLASS40 = SHARED / "polars" / "opencpn" / "Class_40.pol"
FIRST40 = SHARED / "polars" / "opencpn" / "First_40.pol"
NE_ATL = SHARED / "grib" / "gfs-0p25-ne-atlantic-2026030406.grb2"

PASSAGES = [
    # name, forecast, polar, points, departure offset (h after the first valid time), tack = gybe time (s)
    ("default: real GFS sample Lorient -> A Coruna", REPO / "weather_samples" / "gfs-0p25-biscay-2025112906.grb2",
     ROBOTIC, [(47.3, -3.6), (43.7, -8.3)], 0, 60.0),
    ("synthetic sample Lorient -> A Coruna", REPO / "weather_samples" / "gfs-synthetic-biscay-0p25.grb2", ROBOTIC,
     [(47.3, -3.6), (43.7, -8.3)], 0, 60.0),
    ("GFS NE Atl. Biscay, Class 40", NE_ATL, CLASS40, [(47.0, -5.5), (43.8, -8.5)], 0, 0.0),
    ("GFS NE Atl. western approaches, Class 40", NE_ATL, CLASS40, [(49.0, -6.0), (46.0, -12.0)], 24, 0.0),
    ("GFS NE Atl. Biscay -> west of Ireland, Class 40", NE_ATL, CLASS40, [(46.0, -4.0), (51.5, -11.5)], 48, 0.0),
    ("GFS NE Atl. Irish Sea approach, First 40", NE_ATL, FIRST40, [(47.5, -7.0), (51.0, -10.5)], 72, 60.0),
    ("GFS 1h/3h Biscay, First 40", SHARED / "grib" / "gfs-0p25-biscay-1h3h-steps-2026030600.grb2", FIRST40,
     [(47.3, -3.6), (44.0, -9.0)], 0, 60.0),
    ("GFS 384h Biscay 2025-11-29, Class 40", SHARED / "grib" / "gfs-0p25-biscay-384h-2025112906.grb2", CLASS40,
     [(47.5, -3.5), (43.5, -9.5)], 36, 0.0),
    ("AROME Brittany, First 40", SHARED / "grib" / "arome-0p025-brittany-2026032706.grb2", FIRST40,
     [(48.2, -5.2), (47.4, -3.3)], 0, 60.0),
    ("ECMWF IFS Brittany, Class 40", SHARED / "grib" / "ecmwf-ifs-0p25-brittany-2026022712.grb2", CLASS40,
     [(48.3, -5.6), (47.6, -3.9)], 0, 0.0),
]



def run(nodes: int) -> list[dict]:
    """Route every passage whose files exist and sail it in the fine-step check; one row per passage."""
    rows = []
    for name, grib, polar_path, points, offset_h, manoeuvre_s in PASSAGES:
        if not (Path(grib).is_file() and Path(polar_path).is_file()):
            print(f"skip {name}: data not found", file=sys.stderr)
            continue
        wind = open_forecast(grib)
        polar = read_polar(polar_path)
        depart = wind.time[0] + np.timedelta64(int(offset_h * 3600), "s")
        began = time.perf_counter()
        try:
            plan = plan_route(wind, polar, points, depart, nodes=nodes, tack_time_s=manoeuvre_s,
                              gybe_time_s=manoeuvre_s)
        except NoRouteError as exc:
            print(f"{name}: no route at {nodes} nodes: {exc}", file=sys.stderr)
            continue
        wall = time.perf_counter() - began
        route = plan.route
        check = sail_check(route.lat, route.lon, wind, polar, route.time[0], tack_time_s=manoeuvre_s,
                           gybe_time_s=manoeuvre_s)
        rows.append({
            "passage": name, "claimed_h": route.duration_s / 3600, "sailed_h": check.duration_s / 3600,
            "ratio": check.duration_s / route.duration_s, "sailable": check.sailable,
            "shift_deg": check.max_wind_shift_deg(), "refined": plan.refinement is not None and plan.refinement.improved,
            "wall_s": wall,
        })
        print(f"{name}: claimed {rows[-1]['claimed_h']:.2f} h, sailed {rows[-1]['sailed_h']:.2f} h, "
              f"shift {rows[-1]['shift_deg']:.0f} deg", file=sys.stderr)
    return rows


def table(rows: list[dict], nodes: int) -> str:
    """The markdown table of :func:`run`'s rows."""
    lines = [
        f"Fine-step check of the default routes ({nodes} nodes, refinement on; `bench_route_fidelity.py`):",
        "",
        "| passage | claimed | sailed (30 s steps) | sailed / claimed | sailable | max wind shift in 3 h | refined | wall |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['passage']} | {r['claimed_h']:.2f} h | {r['sailed_h']:.2f} h | {r['ratio']:.4f} | "
            f"{'yes' if r['sailable'] else 'NO'} | {r['shift_deg']:.0f}° | {'yes' if r['refined'] else 'no'} | "
            f"{r['wall_s']:.1f} s |"
        )
    worst = max(abs(r["ratio"] - 1.0) for r in rows) if rows else float("nan")
    fronts = sum(r["shift_deg"] >= 30.0 for r in rows)
    lines += ["", (f"Worst disagreement {100 * worst:.3f}%; {fronts} passages meet a wind shift of 30° or more "
                   "within 3 h.")]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--nodes", type=int, default=3000)
    parser.add_argument("--markdown", type=Path, help="also write the table to this file")
    args = parser.parse_args(argv)
    text = table(run(args.nodes), args.nodes)
    emit_table(text, args.markdown)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
