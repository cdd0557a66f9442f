"""The default mission (``sailopt mission``): planned against sailed, per leg, and how fast it runs.

Runs the command line's default mission (the shipped real GFS sample, ``SAMPLE_MISSION_*`` in
``sailopt/cli.py``) twice: once end to end as a user does (``python -m sailopt mission --json
--out DIR``: forecast, route, simulation and the files, one process, wall-clock time), once in
process for the breakdown (routing and simulation wall times, simulated seconds per second).
Prints the mission's figures against its targets (sailed ETA within 3 % of planned, crosstrack
<= 20 m outside manoeuvres and <= the 50 m corridor half-width in them, no stall over 30 s,
>= 1000x real time) and the per-leg table.

Run: ``python benchmarks/bench_mission.py [--markdown docs/tables/mission.md] [--figures docs/figures]``
(``--figures`` copies the mission's map and time-series figures there).
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from report import emit_table

from sailopt.boat import robotic_sailboat_course_polar
from sailopt.cli import SAMPLE_FORECAST, SAMPLE_MISSION_DEPART, SAMPLE_MISSION_GOAL, SAMPLE_MISSION_START
from sailopt.closed_loop import MISSION_PLANNER_PARAMS, run_mission
from sailopt.weather import open_forecast

ETA_TARGET = 0.03
CROSSTRACK_TARGET_M = 20.0
STALL_TARGET_S = 30.0
SPEEDUP_TARGET = 1000.0
WALL_TARGET_S = 60.0


def end_to_end(out: Path) -> tuple[dict, float]:
    """``sailopt mission --json --out out`` in a fresh process: its report and wall-clock seconds."""
    start = time.perf_counter()
    done = subprocess.run([sys.executable, "-m", "sailopt", "mission", "--json", "--out", str(out)],
                          capture_output=True, text=True, check=True)
    return json.loads(done.stdout), time.perf_counter() - start


def in_process() -> tuple[object, float]:
    """The default mission through :func:`run_mission`, and its wall-clock seconds (routing + sailing)."""
    wind = open_forecast([Path(__file__).resolve().parents[1] / SAMPLE_FORECAST])
    start = time.perf_counter()
    result = run_mission(wind, robotic_sailboat_course_polar(), SAMPLE_MISSION_START, SAMPLE_MISSION_GOAL,
                         SAMPLE_MISSION_DEPART)
    return result, time.perf_counter() - start


def _route_source(report: dict) -> str:
    """Which route the mission sails: the refined one (with the graph route's ETA), or the graph route and why."""
    if report["refinement"] == "accepted":
        return f"the refined route; the graph route's {report['graph_duration_s'] / 3600:.2f} h"
    return f"the graph route; refinement: {report['refinement']}"


def table(report: dict, cli_wall_s: float, result: object, mission_wall_s: float) -> str:
    """The markdown tables: the targets, then the legs."""
    corridor = MISSION_PLANNER_PARAMS.corridor_half_width_m
    rows = [
        ("sailed / planned ETA - 1", f"{100 * report['eta_error_fraction']:+.2f} %", f"within ±{100 * ETA_TARGET:.0f} %",
         abs(report["eta_error_fraction"]) <= ETA_TARGET),
        ("max crosstrack outside manoeuvres", f"{report['max_crosstrack_m']:.1f} m", f"<= {CROSSTRACK_TARGET_M:.0f} m",
         report["max_crosstrack_m"] <= CROSSTRACK_TARGET_M),
        ("max crosstrack in manoeuvres", f"{report['max_crosstrack_manoeuvring_m']:.1f} m", f"<= {corridor:.0f} m",
         report["max_crosstrack_manoeuvring_m"] <= corridor),
        ("longest stall", f"{report['longest_stall_s']:.1f} s", f"<= {STALL_TARGET_S:.0f} s",
         report["longest_stall_s"] <= STALL_TARGET_S),
        ("simulated s per wall-clock s", f"{result.speedup:.0f}", f">= {SPEEDUP_TARGET:.0f}",
         result.speedup >= SPEEDUP_TARGET),
        ("whole mission, `sailopt mission --out` (1 process)", f"{cli_wall_s:.1f} s", f"< {WALL_TARGET_S:.0f} s",
         cli_wall_s < WALL_TARGET_S),
    ]
    caption = (
        f"Default mission ({SAMPLE_MISSION_START} -> {SAMPLE_MISSION_GOAL}, departing {SAMPLE_MISSION_DEPART} UTC, "
        f"real GFS sample): planned {report['planned_duration_s'] / 3600:.2f} h over "
        f"{report['route_distance_m'] / 1000:.1f} km ({_route_source(report)}), sailed {report['sailed_duration_s'] / 3600:.2f} h; "
        f"tacks planned {report['planned_tacks']}, sailed {report['sailed_tacks']}; gybes planned "
        f"{report['planned_gybes']}, sailed {report['sailed_gybes']}; {report['no_go_s']:.0f} s in the no-go zone; "
        f"rudder RMS {report['rudder_rms_deg']:.1f}°, mean rate {report['rudder_rate_deg_s']:.2f}°/s. "
        f"In process: routing and sailing {mission_wall_s:.1f} s, of which the simulation {result.wall_s:.1f} s."
    )
    lines = [
        caption,
        "",
        "| figure | measured | target | met |",
        "|---|---|---|---|",
        *(f"| {name} | {value} | {target} | {'yes' if ok else 'no'} |" for name, value, target, ok in rows),
        "",
        "| leg | length (km) | planned (s) | sailed (s) | crosstrack max / RMS (m) | in manoeuvres (m) | tacks planned / sailed |",
        "|---|---|---|---|---|---|---|",
    ]
    for leg in report["legs"]:
        lines.append(
            f"| {leg['index']} | {leg['length_m'] / 1000:.2f} | {leg['planned_duration_s']:.0f} | "
            f"{leg['sailed_duration_s']:.0f} | {leg['max_crosstrack_m']:.1f} / {leg['rms_crosstrack_m']:.1f} | "
            f"{leg['max_crosstrack_manoeuvring_m']:.1f} | {leg['planned_tacks']} / {leg['sailed_tacks']} |")
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--markdown", type=Path, help="also write the table to this file")
    parser.add_argument("--figures", type=Path, help="copy mission_map.png and mission_timeseries.png here")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        report, cli_wall = end_to_end(Path(tmp) / "mission")
        if args.figures:
            args.figures.mkdir(parents=True, exist_ok=True)
            for name in ("map", "timeseries"):
                shutil.copy(report["files"][name], args.figures / Path(report["files"][name]).name)
    result, mission_wall = in_process()
    emit_table(table(report, cli_wall, result, mission_wall), args.markdown)


if __name__ == "__main__":
    main()
