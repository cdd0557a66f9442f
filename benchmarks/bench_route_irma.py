"""The irma-2017 case: sailopt beside OpenCPN weather_routing_pi's published results.

Shared data ``cases/irma-2017/`` (GFS 1.0° 2017-09-06 18z, 0-144 h, with hurricane Irma): the
plugin's 11 configurations (WeatherRoutingConfiguration.XML), their boats and polars, and
``reference_results.csv`` (its durations, transcribed from screenshots). We route the same
start/end, departure and boat: TackingTime=0 (so tack and gybe 0 s), WindStrength scales the
wind (0.45 for cfg 2). A boat with several polars (Boat-Test*.XML) sails the fastest of them
at each TWS/TWA (each table held at its last column above its range, as sailopt's reader does);
this is our reading of the plugin's cross-over with CrossOverPercentage 0. Configurations 6-11
are one route with different time steps; the plugin's answers swing from 2d 14:43 to 5d 04:30,
so the table gives the best of them. Every leg of our routes is checked against the Natural
Earth 1:10m ocean (independent of the router's global_land_mask).

Run: ``python benchmarks/bench_route_irma.py [--nodes 5000] [--markdown docs/tables/route_irma.md]``
(prints the table in markdown; ``--markdown`` also writes it to that file; skipped without the
shared data).
"""

from __future__ import annotations

import argparse
import csv
import importlib.util
import os
import re
import sys
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
from report import emit_table

from sailopt.boat import Polar, read_polar
from sailopt.errors import SailoptError
from sailopt.routing import RoutingOptions, plan_route
from sailopt.weather import WindField, open_forecast

REPO = Path(__file__).resolve().parents[1]
SHARED = Path(os.environ.get("SAILOPT_SHARED_DATA", REPO.parent / "shared" / "data"))
CASE = SHARED / "cases" / "irma-2017"
OCEAN = SHARED / "land" / "ne_10m_ocean.zip"
NM = 1852.0


def _land_checker():
    spec = importlib.util.spec_from_file_location("_route_real", REPO / "tests" / "test_route_real.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.legs_on_land


def parse_duration_h(text: str) -> float:
    m = re.fullmatch(r"(\d+)d (\d+):(\d+)", text.strip())
    return int(m[1]) * 24 + int(m[2]) + int(m[3]) / 60 if m else float("nan")


def fmt_h(hours: float) -> str:
    if not np.isfinite(hours):
        return "-"
    minutes = round(float(hours) * 60)
    return f"{minutes // 1440}d {minutes % 1440 // 60:02d}:{minutes % 60:02d}"


def boat_polar(boat_xml: str) -> Polar:
    """One polar for an OpenCPN boat file: the fastest of its polars at each TWS/TWA."""
    root = ET.parse(CASE / "boat" / boat_xml).getroot()
    files = [re.split(r"[\\/]", p.get("FileName"))[-1] for p in root.iter("Polar")]
    polars = [read_polar(CASE / "polars" / name) for name in files]
    if len(polars) == 1:
        return polars[0]
    tws = np.union1d(np.concatenate([p.tws_kn for p in polars]), np.arange(0.0, 61.0, 1.0))
    twa = np.union1d(np.concatenate([p.twa_deg for p in polars]), np.arange(0.0, 181.0, 1.0))
    g_twa, g_tws = np.meshgrid(twa, tws, indexing="ij")
    bsp = np.max([p.speed_kn(g_tws, g_twa) for p in polars], axis=0)
    return Polar(tws, twa, bsp, name="+".join(Path(f).stem for f in files), source=boat_xml)


def scaled(wind: WindField, factor: float) -> WindField:
    if factor == 1.0:
        return wind
    return WindField.from_arrays(wind.lat, wind.lon, wind.time, wind.u * factor, wind.v * factor)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--nodes", type=int, default=5000)
    parser.add_argument("--markdown", type=Path, help="also write the table to this file")
    args = parser.parse_args(argv)
    if not CASE.is_dir():
        print(f"skipped: {CASE} not found (set SAILOPT_SHARED_DATA)")
        return 0
    legs_on_land = _land_checker() if OCEAN.is_file() else None
    wind0 = open_forecast([next(CASE.glob("*.grib2"))])
    strength = {}
    for i, c in enumerate(ET.parse(CASE / "WeatherRoutingConfiguration.XML").getroot().iter("Configuration"), 1):
        strength[str(i)] = float(c.get("WindStrength", "1"))
    with open(CASE / "reference_results.csv", newline="") as handle:
        rows = list(csv.DictReader(line for line in handle if not line.startswith("#")))
    best_ref: dict[tuple, float] = {}
    for r in rows:
        key = (r["start"], r["end"].replace("Frragoso", "Fragoso"), r["start_utc"], r["boat_xml"])
        best_ref[key] = min(best_ref.get(key, np.inf), parse_duration_h(r["duration"]))
    options = RoutingOptions(nodes=args.nodes, tack_time_s=0.0, gybe_time_s=0.0)
    land_note = ("land = legs leaving the Natural Earth 1:10m ocean (0 = none)" if legs_on_land else
                 "land check SKIPPED (no land/ne_10m_ocean.zip in the shared data)")
    lines = [
        (f"Irma 2017 against OpenCPN weather_routing_pi (`bench_route_irma.py`): GFS 1.0° run "
         f"{str(wind0.time[0])[:13]}Z, {len(wind0.time)} steps; the plugin's durations transcribed from its "
         f"manual's screenshots; sailopt at {args.nodes} nodes, tack and gybe 0 s (the plugin's TackingTime=0), "
         f"wind scaled by each configuration's WindStrength. OpenCPN = the plugin's time for that configuration "
         f"(its time step dt); best = the best of the plugin's times for the same route, departure and boat; "
         f"ours / best < 1: sailopt's route is faster. Boats with several polars (Boat-Test*.XML, configurations "
         f"1-4) sail the fastest of them at each point, our reading of the plugin's cross-over: read those "
         f"ratios with care. {land_note}; wall = the whole `plan_route`."),
        "",
        ("| cfg | route | start (UTC) | dt h | OpenCPN | best | sailopt | ours / best | nm sailed | nm great circle "
         "| tacks / gybes | land | wall s |"),
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    print(f"irma-2017: {args.nodes} nodes; one row per configuration as it is routed, then the table", flush=True)
    done: dict[tuple, bool] = {}
    for r in rows:
        key = (r["start"], r["end"].replace("Frragoso", "Fragoso"), r["start_utc"], r["boat_xml"])
        ref_h = parse_duration_h(r["duration"])
        route_name = f"{r['start']} → {r['end'].replace('Frragoso', 'Fragoso')}"
        label = (f"| {r['cfg']} | {route_name} | {r['start_utc'][:16].replace('T', ' ')} | "
                 f"{int(r['dt_s']) / 3600:.0f} | {fmt_h(ref_h)} | ")
        if key in done:  # same route, departure and boat, other time step: ours is the same
            lines.append(label + f"{fmt_h(best_ref[key])} | (as above) | | | | | | |")
            print(lines[-1], flush=True)
            continue
        points = [(float(r["start_lat"]), float(r["start_lon"])), (float(r["end_lat"]), float(r["end_lon"]))]
        wind = scaled(wind0, strength.get(r["cfg"].rstrip("b"), 1.0))
        t0 = time.perf_counter()
        try:
            route = plan_route(wind, boat_polar(r["boat_xml"]), points, np.datetime64(r["start_utc"].rstrip("Z")),
                               options).route
        except SailoptError as error:
            message = str(error).replace("|", "/")[:160]
            lines.append(label + f"{fmt_h(best_ref[key])} | no route: {message} | | | | | | |")
            print(lines[-1], flush=True)
            done[key] = False
            continue
        wall = time.perf_counter() - t0
        hours = route.duration_s / 3600
        land = "-" if legs_on_land is None else str(len(legs_on_land(route.lat, route.lon, OCEAN)))
        ratio = hours / best_ref[key] if np.isfinite(best_ref[key]) else float("nan")
        done[key] = True
        lines.append(label + f"{fmt_h(best_ref[key])} | {fmt_h(hours)} | "
                     + (f"{ratio:.3f}" if np.isfinite(ratio) else "-")
                     + f" | {route.distance_m / NM:.0f} | {route.great_circle_m / NM:.0f} | "
                     f"{route.tacks} / {route.gybes} | {land} | {wall:.1f} |")
        print(lines[-1], flush=True)
    emit_table("\n".join(lines) + "\n", args.markdown)
    return 0


if __name__ == "__main__":
    sys.exit(main())
