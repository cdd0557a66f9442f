"""Routes through strong real currents, planned with and without them, each sailed in the currents.

Passages: the Agulhas Current (ESA GlobCurrent L4, 2002-01-01..03-31, daily, in the shared data's
``currents/globcurrent-agulhas-2002/``) downstream (East London -> Knysna, with the current) and
upstream; the Florida Strait and the Gulf Stream (CMEMS DUACS altimetry 2019-02-23, one analysis
held for the passage: ``currents/duacs-global-geostrophic/``) northward. No forecast of the shared
data covers these places at these dates, so the wind is synthetic: 7 m/s veering 60° over three
days, the same for both plans.

For each passage: the route planned in still water (what sailopt did before currents), its time
when sailed in the currents (the exact physics, ``evaluate_path`` with the currents), the route
planned with the currents, its claimed time and its time sailed by the independent fine-step
check (``sail_check`` with the currents, 30 s steps), and the wall time of both plans.

Run: ``python benchmarks/bench_route_currents.py [--nodes N] [--markdown docs/tables/route_currents.md]``
(prints the table in markdown; ``--markdown`` also writes it; skipped without the shared data).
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

from sailopt.boat import robotic_sailboat_polar
from sailopt.errors import SailoptError
from sailopt.routing import RoutingOptions, plan_route
from sailopt.routing.conditions import SailingConditions
from sailopt.routing.defaults import DEFAULT_NODES
from sailopt.routing.evaluate import evaluate_path
from sailopt.routing.sailcheck import sail_check
from sailopt.weather import WindField, open_currents

REPO = Path(__file__).resolve().parents[1]
SHARED = Path(os.environ.get("SAILOPT_SHARED_DATA", REPO.parent / "shared" / "data"))
CURRENTS = SHARED / "currents"
NM = 1852.0

PASSAGES = (
    # name, currents file, hold, start, goal, departure, wind grid (lat0, lat1, lon0, lon1), wind from (deg) at 0 h
    ("Agulhas downstream (East London -> Knysna)", "globcurrent-agulhas-2002/globcurrent-agulhas-2002-01-01_2002-03-31.nc",
     False, (-33.30, 28.30), (-34.40, 23.20), "2002-01-10T00", (-38.0, -31.0, 20.0, 31.0), 150.0),
    ("Agulhas upstream (Knysna -> East London)", "globcurrent-agulhas-2002/globcurrent-agulhas-2002-01-01_2002-03-31.nc",
     False, (-34.40, 23.20), (-33.30, 28.30), "2002-01-10T00", (-38.0, -31.0, 20.0, 31.0), 330.0),
    ("Florida Strait and Gulf Stream (Miami -> off Charleston)", "duacs-global-geostrophic", True,
     (25.60, -79.95), (32.30, -79.00), "2019-02-23T00", (23.0, 34.0, -82.0, -75.0), 100.0),
)


def synthetic_wind(box: tuple[float, float, float, float], depart: str, from_deg: float) -> WindField:
    """7 m/s from ``from_deg`` at the departure, veering 60° over 72 h, 3-hourly for 10 days, on a 0.25° grid."""
    lat = np.arange(box[0], box[1] + 1e-9, 0.25)
    lon = np.arange(box[2], box[3] + 1e-9, 0.25)
    hours = np.arange(0, 241, 3)
    times = (np.datetime64(depart, "s") + (hours * 3600).astype("timedelta64[s]")).astype("datetime64[ns]")
    direction = np.radians(from_deg + 60.0 * np.minimum(hours, 72) / 72.0)
    u = -7.0 * np.sin(direction)[:, None, None] * np.ones((1, lat.size, lon.size))
    v = -7.0 * np.cos(direction)[:, None, None] * np.ones((1, lat.size, lon.size))
    return WindField.from_arrays(lat, lon, times, u, v)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--nodes", type=int, default=DEFAULT_NODES)
    parser.add_argument("--markdown", type=Path, help="also write the table to this file")
    args = parser.parse_args()
    if not CURRENTS.is_dir():
        print(f"skipped: no shared data at {CURRENTS}")
        return 0
    polar = robotic_sailboat_polar()
    rows = []
    for name, file, hold, start, goal, depart, box, from_deg in PASSAGES:
        wind = synthetic_wind(box, depart, from_deg)
        currents = open_currents(CURRENTS / file, hold=hold, nan_as_zero=True)
        conditions = SailingConditions(currents=currents)
        options = RoutingOptions(nodes=args.nodes)
        try:
            t0 = time.perf_counter()
            still = plan_route(wind, polar, [start, goal], depart, options).route
            t1 = time.perf_counter()
            aware = plan_route(wind, polar, [start, goal], depart, options.replace(conditions=conditions)).route
            t2 = time.perf_counter()
        except SailoptError as exc:
            rows.append(f"| {name} | failed: {exc} | | | | | | |")
            continue
        try:
            still_in_current = evaluate_path(still.lat, still.lon, wind, polar, still.time[0], still.tack_time_s,
                                             still.gybe_time_s, conditions=conditions).duration_s
        except SailoptError:
            still_in_current = math.nan  # the still-water route cannot be sailed in the currents
        check = sail_check(aware.lat, aware.lon, wind, polar, aware.time[0], tack_time_s=aware.tack_time_s,
                           gybe_time_s=aware.gybe_time_s, conditions=conditions)
        sailed = check.duration_s if check.sailable else math.nan
        gain = (still_in_current - aware.duration_s) / still_in_current
        in_current = (f"{still_in_current / 3600:.2f} h" if math.isfinite(still_in_current)
                      else "cannot be sailed (current too strong)")
        checked = f"{sailed / 3600:.2f} h" if math.isfinite(sailed) else f"not sailable: {check.reason}"
        rows.append(
            f"| {name} | {still.duration_s / 3600:.2f} h | {in_current} | "
            f"{aware.duration_s / 3600:.2f} h | {checked} | {sailed / aware.duration_s:.4f} | "
            f"{f'{100 * gain:.1f}%' if math.isfinite(gain) else '-'} | {t1 - t0:.1f} s / {t2 - t1:.1f} s |"
        )
        print(f"{name}: {aware.distance_m / NM:.0f} nm with currents, {still.distance_m / NM:.0f} nm without",
              file=sys.stderr)
    lines = [
        (f"Routes through real currents (robotic sailboat polar, {args.nodes} nodes, refinement on; synthetic "
         "wind 7 m/s veering 60° in 72 h; currents: ESA GlobCurrent Agulhas 2002 daily, CMEMS DUACS 2019-02-23 held)."),
        "",
        ("| passage | planned in still water | that route sailed in the currents | planned with the currents "
         "| fine-step check (30 s) | check / claimed | time saved | wall: still / currents |"),
        "|---|---|---|---|---|---|---|---|",
        *rows,
        "",
    ]
    emit_table("\n".join(lines), args.markdown)
    return 0


if __name__ == "__main__":
    sys.exit(main())
