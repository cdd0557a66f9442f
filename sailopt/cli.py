"""The ``sailopt`` command line.

Units are parsed and printed here, and only here. Every :class:`~sailopt.errors.SailoptError`
(and every bad argument) becomes one line on stderr and exit code 2, never a traceback.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import logging
import math
import os
import sys
import time
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NoReturn

import numpy as np

from sailopt import __version__
from sailopt.errors import SailoptError
from sailopt.fileio import OutputGroup
from sailopt.routing.defaults import (
    DEFAULT_GYBE_TIME_S,
    DEFAULT_MISSION_NODES,
    DEFAULT_NODES,
    DEFAULT_TACK_TIME_S,
    MAX_NODES,
)
from sailopt.timeutil import format_utc, parse_utc
from sailopt.units import ms_to_kn

EXIT_USAGE = 2

SAMPLE_FORECAST = Path("weather_samples") / "gfs-0p25-biscay-2025112906.grb2"
"""The shipped sample forecast, a real NCEP GFS 10 m wind extract (relative to the repository)."""

SAMPLE_START = (47.3, -3.6)
"""Start of the sample passage: off Lorient, south of Groix (lat, lon degrees)."""

SAMPLE_GOAL = (43.7, -8.3)
"""Goal of the sample passage: off Ferrol and A Coruña, Galicia (lat, lon degrees)."""

MAX_SIMULATED_DISTANCE_M = 50_000.0
"""Largest waypoint ``simulate --distance``: the simulator steps at 20 Hz for up to 3 s per metre."""

SAMPLE_MISSION_START = (45.5, -5.3)
"""Start of the default mission: the open Bay of Biscay, 160 km west of the Gironde (lat, lon degrees)."""

SAMPLE_MISSION_GOAL = (45.6, -5.6)
"""Goal of the default mission: 26 km west-north-west of its start, first upwind (lat, lon degrees)."""

SAMPLE_MISSION_VIA: tuple[tuple[float, float], ...] = ()
"""Via points of the default mission (none: its legs are the route's own)."""

SAMPLE_MISSION_DEPART = "2025-12-03T07:00"
"""Departure of the default mission, UTC: the sample's front passes during it, the wind backing
from north-west to west-south-west at 5-7 m/s (a close-hauled start that tacks, then freer)."""

_FORECAST_SUFFIXES = (".grb", ".grb2", ".grib", ".grib2", ".nc", ".nc4", ".netcdf")
_GRIB_MAGIC = b"GRIB"
_NETCDF_MAGICS = (b"CDF\x01", b"CDF\x02", b"CDF\x05", b"\x89HDF")


class UsageError(SailoptError, ValueError):
    """A command-line argument is malformed."""


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; returns the process exit code."""
    parser = _build_parser()
    args = parser.parse_args(argv)
    quiet = getattr(args, "quiet", False) and not args.verbose
    logging.basicConfig(
        level=logging.DEBUG if args.verbose else logging.ERROR if quiet else logging.WARNING,
        format="sailopt: %(levelname)s: %(message)s",
    )
    if quiet:
        warnings.simplefilter("ignore")
    try:
        code = args.handler(args)
        sys.stdout.flush()  # a reader that went away is found here, not at interpreter exit
        return code
    except SailoptError as error:
        print(f"sailopt: error: {error}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("sailopt: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # the reader went away (``sailopt info ... | head -1``): no traceback, and none at exit
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141


class _Parser(argparse.ArgumentParser):
    """argparse with its errors in one line: what is wrong, and where the usage is."""

    def error(self, message: str) -> NoReturn:
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="sailopt",
        description="Routing and course control of autonomous sailboats.",
    )
    parser.add_argument("--version", action="version", version=f"sailopt {__version__}")
    parser.add_argument("-v", "--verbose", action="store_true", help="log debug messages to stderr")
    common = _Parser(add_help=False)
    common.add_argument("--quiet", action="store_true", help="no progress and no warnings on stderr (errors only)")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    def command(name: str, *, nodes: int | None = None, **kwargs: Any) -> argparse.ArgumentParser:
        """A sub-command with the options every command has, and the routing options (``nodes`` by
        default) when ``nodes`` is given."""
        parents = [common] if nodes is None else [common, _routing_parser(nodes)]
        return commands.add_parser(name, parents=parents, **kwargs)

    info = command(
        "info",
        help="describe a forecast (GRIB/netCDF) or a boat polar",
        description="Describe a forecast (GRIB 1/2, netCDF, or several one-step files) or a polar table.",
    )
    info.add_argument("files", nargs="+", metavar="FILE", help="forecast file(s) or directory, or one polar file")
    info.add_argument("--tws", type=_non_negative, default=12.0, metavar="KN", help="true wind speed for beat/run angles of a polar (knots, default 12)")
    info.add_argument("--boat", metavar="KEY", help="record to pick from an ORC JSON file (sail number, type or name)")
    info.add_argument("--json", action="store_true", help="print one JSON object")
    info.set_defaults(handler=_cmd_info)

    wind = command(
        "wind",
        help="sample the 10 m wind of a forecast at a point and time",
        description="Sample the 10 m wind (bilinear in space, linear in time).",
    )
    wind.add_argument("files", nargs="+", metavar="GRIB", help="forecast file(s) or directory")
    wind.add_argument("--at", required=True, type=_lat_lon, metavar="LAT,LON", help="position in decimal degrees")
    wind.add_argument("--time", required=True, type=_utc_time, metavar="ISO8601", help="valid time (UTC unless an offset is given)")
    wind.add_argument("--json", action="store_true", help="print one JSON object")
    wind.set_defaults(handler=_cmd_wind)

    polar = command(
        "polar",
        help="boat speed from a polar table, or its diagram",
        description="Boat speed at a true wind speed and angle, and/or the polar diagram as an image.",
    )
    polar.add_argument("file", nargs="?", metavar="FILE", help="polar table (default: the shipped robotic sailboat polar)")
    polar.add_argument("--boat", metavar="KEY", help="record to pick from an ORC JSON file")
    polar.add_argument("--from-model", action="store_true", help="generate the polar from the 3-DOF boat model (steady states, best sail)")
    polar.add_argument("--params", type=Path, metavar="FILE", help="boat parameters (.toml/.json) for --from-model (default: the shipped robotic sailboat)")
    polar.add_argument("--out", type=Path, metavar="POL", help="write the polar as an OpenCPN table")
    polar.add_argument("--tws", type=_non_negative, metavar="KN", help="true wind speed (knots)")
    polar.add_argument("--twa", type=_finite, metavar="DEG", help="true wind angle (degrees, either tack)")
    polar.add_argument("--plot", type=Path, metavar="PNG", help="write the polar diagram (no-go zones shaded)")
    polar.add_argument("--json", action="store_true", help="print one JSON object")
    polar.set_defaults(handler=_cmd_polar)

    route = command(
        "route",
        nodes=DEFAULT_NODES,
        help="least-time route from a forecast and a polar (PRM roadmap + adjusted Dijkstra)",
        description=(
            "Compute the least-time route between two or more points, never crossing land or "
            "obstacles. With no arguments, routes a sample passage (Brittany to Galicia) on the "
            "shipped sample forecast with the shipped polar."
        ),
    )
    route.add_argument("--grib", nargs="+", type=Path, metavar="FILE", help="forecast file(s) or directory (default: the shipped sample)")
    route.add_argument("--polar", type=Path, metavar="FILE", help="polar table (default: the shipped robotic sailboat polar)")
    route.add_argument("--start", type=_lat_lon, metavar="LAT,LON", help="start position")
    route.add_argument("--goal", type=_lat_lon, metavar="LAT,LON", help="goal position")
    route.add_argument("--via", type=_lat_lon, action="append", default=[], metavar="LAT,LON", help="via point (repeat, in order)")
    route.add_argument("--depart", type=_utc_time, metavar="ISO8601", help="departure time, UTC (default: the forecast's first time)")
    route.add_argument("--out", type=Path, action="append", default=[], metavar="PATH", help="write the route: .gpx, .geojson or .csv (repeatable)")
    route.add_argument("--plot", type=Path, metavar="PNG", help="draw the route map")
    route.add_argument("--json", action="store_true", help="print one JSON object")
    route.set_defaults(handler=_cmd_route)

    sweep = command(
        "sweep",
        nodes=DEFAULT_NODES,
        help="route every departure time and ensemble member in parallel on dask.distributed",
        description=(
            "One route per (departure, member) on a shared roadmap, in parallel on dask.distributed "
            "(a LocalCluster by default, or an existing cluster with --scheduler). Prints the ETA "
            "against departure time (min/median/max across members) and names the best departure."
        ),
    )
    sweep.add_argument("--grib", nargs="+", required=True, type=Path, metavar="FILE", help="forecast file(s): the first member and the roadmap's grid")
    sweep.add_argument("--polar", required=True, type=Path, metavar="FILE", help="polar table")
    sweep.add_argument("--start", required=True, type=_lat_lon, metavar="LAT,LON", help="start position")
    sweep.add_argument("--goal", required=True, type=_lat_lon, metavar="LAT,LON", help="goal position")
    sweep.add_argument("--via", type=_lat_lon, action="append", default=[], metavar="LAT,LON", help="via point (repeat, in order)")
    sweep.add_argument("--depart-from", required=True, type=_utc_time, metavar="ISO8601", help="first departure, UTC")
    sweep.add_argument("--depart-to", required=True, type=_utc_time, metavar="ISO8601", help="last departure, UTC (included)")
    sweep.add_argument("--every", required=True, metavar="DURATION", help="departure spacing: 6h, 90min, PT6H, P1DT12H ...")
    sweep.add_argument("--members", nargs="+", type=Path, default=[], metavar="FILE", help="further ensemble members (one forecast file each, same grid)")
    sweep.add_argument("--scheduler", metavar="ADDRESS", help="an existing dask scheduler, e.g. tcp://127.0.0.1:8786")
    sweep.add_argument("--workers", type=_positive_int, metavar="N", help="local worker processes (default: the number of CPUs)")
    sweep.add_argument("--out", type=Path, metavar="FILE", help="the table of runs: .csv or .nc")
    sweep.add_argument("--plot", type=Path, metavar="PNG", help="ETA against departure time")
    sweep.add_argument("--json", action="store_true", help="print one JSON object")
    sweep.set_defaults(handler=_cmd_sweep)

    simulate = command(
        "simulate",
        help="run a scenario of the 3-DOF boat simulator",
        description=(
            "Run a simulator scenario. 'steady': the equilibrium at a fixed true wind angle with the "
            "best sail. 'fig6'/'fig7': the paper's simulations, a waypoint DISTANCE away steered by the "
            "potential-field planner and the compiled C course controller (fig7 adds N(0, 0.02) noise "
            "on the measured velocity)."
        ),
    )
    simulate.add_argument("--scenario", required=True, choices=["steady", "fig6", "fig7"], help="scenario to run")
    simulate.add_argument("--wind-speed", type=_non_negative, default=4.0, metavar="MS", help="true wind speed (m/s, default 4)")
    simulate.add_argument("--twa", type=_finite, default=60.0, metavar="DEG", help="true wind angle for 'steady' (degrees, + = wind over starboard; default 60)")
    simulate.add_argument("--params", type=Path, metavar="FILE", help="boat parameters (.toml/.json; default: the shipped robotic sailboat)")
    simulate.add_argument("--controller", default="all", choices=["course", "heading", "switching", "all"], help="controller of fig6/fig7 (default all: the scenario's set)")
    simulate.add_argument("--wind-from", type=_finite, default=270.0, metavar="DEG", help="true wind direction, from (degrees, default 270: the paper's westerly)")
    simulate.add_argument("--waypoint-bearing", type=_finite, default=None, metavar="DEG", help="compass bearing of the waypoint (default 345: a close reach in the westerly)")
    simulate.add_argument("--distance", type=float, default=5000.0, metavar="M", help="waypoint distance (m, default 5000)")
    simulate.add_argument("--noise", type=float, default=None, metavar="SIGMA", help="velocity noise sigma (m/s; default 0 for fig6, 0.02 for fig7)")
    simulate.add_argument("--vcrit", type=float, default=None, metavar="MS", help="override V_crit of the controller(s) (m/s; 'inf' = heading control)")
    simulate.add_argument(
        "--gains", type=Path, metavar="FILE",
        help="controller gains (.toml/.json) over the defaults (sailopt.control.ControllerGains: tau_blend = 5 s; "
        "0 = the paper's blend); j33, sigma_r, dt and v_crit always come from the boat and the scenario",
    )
    simulate.add_argument("--seed", type=_seed, default=0, metavar="N", help="sensor noise seed (default 0)")
    simulate.add_argument("--plot", type=Path, metavar="PNG", help="trajectories (Fig. 6) and course/heading/rudder time series (Fig. 7)")
    simulate.add_argument("--log", type=Path, metavar="CSV", help="control log replayable by the exported C demo (one file per controller: NAME-CONTROLLER.csv when several)")
    simulate.add_argument("--json", action="store_true", help="print one JSON object")
    simulate.set_defaults(handler=_cmd_simulate)

    mission = command(
        "mission",
        nodes=DEFAULT_MISSION_NODES,
        help="route on a forecast, then sail it: local planner + compiled controller + 3-DOF boat",
        description=(
            "The whole layered scheme: the global route, then the potential-field planner, the "
            "compiled C course controller and the 3-DOF boat sailing it in the forecast's "
            "time-varying wind. With no arguments: a short passage on the shipped sample."
        ),
    )
    mission.add_argument("--grib", nargs="+", type=Path, metavar="FILE", help="forecast file(s) or directory (default: the shipped sample)")
    mission.add_argument("--polar", type=Path, metavar="FILE", help="polar table for routing and the planner (default: the course polar of the simulated boat's model)")
    mission.add_argument("--params", type=Path, metavar="FILE", help="simulated boat parameters (default: the shipped robotic sailboat)")
    mission.add_argument("--start", type=_lat_lon, metavar="LAT,LON", help="start position")
    mission.add_argument("--goal", type=_lat_lon, metavar="LAT,LON", help="goal position")
    mission.add_argument("--via", type=_lat_lon, action="append", default=[], metavar="LAT,LON", help="via point (repeat, in order)")
    mission.add_argument("--depart", type=_utc_time, metavar="ISO8601", help="departure, UTC (default: the forecast's first time; the sample mission's own)")
    mission.add_argument(
        "--gains", type=Path, metavar="FILE",
        help="controller gains (.toml/.json) over the defaults (sailopt.control.ControllerGains); "
        "j33, sigma_r, dt and v_crit always come from the boat and the mission",
    )
    mission.add_argument("--out", type=Path, metavar="DIR", help="write route.gpx, track.gpx (sailed), control_log.csv (+ its gains), mission_map.png and mission_timeseries.png here")
    mission.add_argument("--json", action="store_true", help="print one JSON object")
    mission.set_defaults(handler=_cmd_mission)

    export = command(
        "export-controller",
        help="write the course controller as standalone C with a Makefile and a CSV demo",
        description=(
            "Write the generated C of the backstepping course controller, a small wrapper API "
            "(init/step), sailopt_gains.h and a Makefile whose default target builds "
            "DIR/controller_demo (CSV on stdin -> CSV with delta_r on stdout)."
        ),
    )
    export.add_argument("--out", required=True, type=Path, metavar="DIR", help="output folder (created if needed)")
    export.add_argument("--gains", type=Path, metavar="FILE", help="gains file (.toml or .json) compiled in as the defaults")
    export.add_argument("--json", action="store_true", help="print one JSON object")
    export.set_defaults(handler=_cmd_export_controller)
    return parser


def _routing_parser(nodes: int) -> argparse.ArgumentParser:
    """The options of :class:`~sailopt.routing.RoutingOptions`, ``--nodes`` defaulting to ``nodes``.

    Their defaults are None here: :func:`_routing_options` tells what the command line gives from
    what an ``--options`` file gives, and applies the defaults last.
    """
    routing = _Parser(add_help=False)
    routing.set_defaults(default_nodes=nodes)
    options = routing.add_argument_group("routing options (sailopt.routing.RoutingOptions)")
    options.add_argument("--options", type=Path, metavar="FILE.toml",
                         help="routing options file: keys named as the RoutingOptions and SailingConditions fields "
                              "(docs/cli.md); the command line overrides it")
    options.add_argument("--nodes", type=_nodes, metavar="N",
                         help="nodes of the coarse roadmap round the legs; the finer corridor roadmaps follow from it "
                              f"(default {nodes})")
    options.add_argument("--seed", type=_seed, metavar="N", help="roadmap sampler seed (default 0)")
    options.add_argument("--tack-time", type=_non_negative, metavar="S",
                         help=f"time lost per tack, s (default {DEFAULT_TACK_TIME_S:g})")
    options.add_argument("--gybe-time", type=_non_negative, metavar="S",
                         help=f"time lost per gybe, s (default {DEFAULT_GYBE_TIME_S:g})")
    options.add_argument("--obstacles", type=Path, metavar="FILE.geojson",
                         help="obstacles: Points with radius_m (circles), LineStrings, Polygons")
    options.add_argument("--land-margin", type=_non_negative, metavar="M", help="safety margin from land, m (default 0)")
    options.add_argument("--no-refine", action="store_const", const=True, dest="no_refine",
                         help="skip the continuous refinement of the graph route")
    water = routing.add_argument_group("currents (sailopt.routing.SailingConditions)")
    water.add_argument("--currents", nargs="+", type=Path, metavar="FILE",
                       help="surface currents: netCDF (CF or common names) or GRIB2 file(s), or a folder")
    water.add_argument("--currents-hold", action="store_const", const=True,
                       help="use the currents' nearest time step outside their time span (e.g. one analysis)")
    water.add_argument("--currents-gaps-still", action="store_const", const=True,
                       help="take land, gaps and points beyond the currents' area as still water (default: an error)")
    limits = routing.add_argument_group("limits, each a hard constraint reported by name when it blocks the route")
    limits.add_argument("--max-tws", type=_positive, metavar="KN", help="largest true wind over the water, knots")
    limits.add_argument("--max-gust", type=_positive, metavar="KN", help="largest forecast gust, knots (GRIB gust)")
    limits.add_argument("--max-wave", type=_positive, metavar="M", help="largest significant wave height, m (GRIB swh)")
    limits.add_argument("--max-lat", type=_finite, metavar="DEG", help="northernmost latitude, degrees")
    limits.add_argument("--min-lat", type=_finite, metavar="DEG", help="southernmost latitude, degrees")
    boat = routing.add_argument_group("boat realism")
    boat.add_argument("--efficiency", type=_positive, metavar="F", help="factor on every polar speed (default 1)")
    boat.add_argument("--efficiency-upwind", type=_positive, metavar="F",
                      help="further factor on the polar's rows below TWA 67.5 deg (default 1)")
    boat.add_argument("--efficiency-reach", type=_positive, metavar="F",
                      help="further factor on the rows from TWA 67.5 to 112.5 deg (default 1)")
    boat.add_argument("--efficiency-downwind", type=_positive, metavar="F",
                      help="further factor on the rows from TWA 112.5 deg (default 1)")
    boat.add_argument("--motor-below", type=_positive, metavar="KN",
                      help="motor where the sailing speed would be below this, knots (with --motor-speed)")
    boat.add_argument("--motor-speed", type=_positive, metavar="KN", help="speed through the water under engine, knots")
    return routing


_ROUTING_ARGS = {
    "nodes": "nodes", "seed": "seed", "tack_time": "tack_time_s", "gybe_time": "gybe_time_s",
    "land_margin": "land_margin_m", "max_tws": "max_tws_kn", "max_gust": "max_gust_kn", "max_wave": "max_wave_m",
    "max_lat": "max_lat", "min_lat": "min_lat", "efficiency": "efficiency", "efficiency_upwind": "efficiency_upwind",
    "efficiency_reach": "efficiency_reach", "efficiency_downwind": "efficiency_downwind",
    "motor_below": "motor_below_kn", "motor_speed": "motor_speed_kn",
}
"""Routing command-line options (argparse names) and the RoutingOptions / SailingConditions fields they set."""


# ----------------------------------------------------------------------------- argument types


def _lat_lon(text: str) -> tuple[float, float]:
    parts = text.split(",")
    try:
        lat, lon = (float(part) for part in parts)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected LAT,LON in decimal degrees, got {text!r}") from None
    if not (np.isfinite(lat) and np.isfinite(lon)) or not -90.0 <= lat <= 90.0 or not -180.0 <= lon <= 360.0:
        raise argparse.ArgumentTypeError(f"expected latitude within -90..90 and longitude within -180..360, got {text!r}")
    return lat, lon


def _finite(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not np.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return value


def _non_negative(text: str) -> float:
    value = _finite(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected a number >= 0, got {text!r}")
    return value


def _whole(text: str, low: int, high: int | None = None) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if value < low or (high is not None and value > high):
        bound = f"from {low} to {high}" if high is not None else f">= {low}"
        raise argparse.ArgumentTypeError(f"expected a whole number {bound}, got {text!r}")
    return value


def _nodes(text: str) -> int:
    return _whole(text, 10, MAX_NODES)


def _seed(text: str) -> int:
    return _whole(text, 0)


def _positive(text: str) -> float:
    value = _finite(text)
    if not value > 0:
        raise argparse.ArgumentTypeError(f"expected a number above 0, got {text!r}")
    return value


def _positive_int(text: str) -> int:
    return _whole(text, 1)


def _utc_time(text: str) -> np.datetime64:
    try:
        return parse_utc(text)
    except ValueError as error:
        raise argparse.ArgumentTypeError(str(error)) from None


# ----------------------------------------------------------------------------- commands


def _cmd_info(args: argparse.Namespace) -> int:
    paths = [Path(name) for name in args.files]
    if len(paths) == 1:
        kind = "polar" if args.boat is not None else _file_kind(paths[0])
        if kind == "polar":
            return _info_polar(args, paths[0])
        if kind == "binary":
            raise UsageError(f"{paths[0]}: neither a polar table nor a GRIB or netCDF forecast (a binary file)")
    return _info_forecast(args, paths)


def _info_forecast(args: argparse.Namespace, paths: list[Path]) -> int:
    from sailopt.weather import open_forecast

    field = open_forecast(paths)
    lat_min, lat_max, lon_min, lon_max = field.bounds
    start, end = field.time_span
    report: dict[str, Any] = {
        "kind": "grib",
        "centre": field.centre,
        "centre_description": field.centre_description,
        "model": field.model,
        "edition": field.edition,
        "run_time": format_utc(field.run_time) if field.run_time is not None else None,
        "steps": field.steps,
        "time_start": format_utc(start),
        "time_end": format_utc(end),
        "lat_min": float(lat_min),
        "lat_max": float(lat_max),
        "lon_min": float(lon_min),
        "lon_max": float(lon_max),
        "resolution_deg": float(field.resolution_deg),
        "grid": [int(field.lat.size), int(field.lon.size)],
        "max_tws_ms": float(field.max_speed_ms()),
        "files": list(field.sources),
    }
    if args.json:
        _print_json(report)
        return 0
    model = " ".join(part for part in (report["model"], f"({field.centre})" if field.centre else "") if part)
    lines = [
        f"forecast        {model or 'unknown centre'}"
        + (f", GRIB edition {field.edition}" if field.edition else ""),
        f"run time        {report['run_time'] or 'unknown'}",
        f"steps           {field.steps}, valid {report['time_start']} .. {report['time_end']}",
        f"latitude        {lat_min:.3f} .. {lat_max:.3f} ({field.lat.size} rows, {field.lat_step_deg:g} deg)",
        f"longitude       {lon_min:.3f} .. {lon_max:.3f} ({field.lon.size} columns, {field.lon_step_deg:g} deg)",
        f"max wind        {report['max_tws_ms']:.1f} m/s ({float(ms_to_kn(report['max_tws_ms'])):.1f} kn)",
    ]
    print("\n".join(lines))
    return 0


def _info_polar(args: argparse.Namespace, path: Path) -> int:
    polar = _load_polar(path, args.boat, boat_option=True)
    beat = float(polar.beat_angle_deg(args.tws))
    run = float(polar.run_angle_deg(args.tws))
    report = {
        "kind": "polar",
        "name": polar.name,
        "tws_kn": [float(x) for x in polar.tws_kn],
        "twa_deg": [float(x) for x in polar.twa_deg],
        "tws": float(args.tws),
        "beat_angle_deg": beat,
        "run_angle_deg": run,
        "max_speed_kn": float(np.max(polar.bsp_kn)),
    }
    if args.json:
        _print_json(report)
        return 0
    lines = [
        f"polar           {polar.name or path.name}",
        f"TWS             {polar.tws_kn[0]:g} .. {polar.tws_kn[-1]:g} kn ({polar.tws_kn.size} columns)",
        f"TWA             {polar.twa_deg[0]:g} .. {polar.twa_deg[-1]:g} deg ({polar.twa_deg.size} rows)",
        f"at {args.tws:g} kn        beat {beat:.1f} deg, run {run:.1f} deg",
        f"max speed       {report['max_speed_kn']:.2f} kn",
    ]
    print("\n".join(lines))
    return 0


def _cmd_wind(args: argparse.Namespace) -> int:
    from sailopt.weather import open_forecast

    field = open_forecast([Path(name) for name in args.files])
    lat, lon = args.at
    sample = field.sample(args.time, lat, lon)
    report = {
        "lat": lat,
        "lon": lon,
        "time": format_utc(args.time),
        "u_ms": float(sample.u),
        "v_ms": float(sample.v),
        "tws_ms": float(sample.tws),
        "twd_deg": float(sample.twd),
    }
    if args.json:
        _print_json(report)
    else:
        print(
            f"{report['time']} {lat:.4f},{lon:.4f}: wind from {report['twd_deg']:.0f} deg at "
            f"{report['tws_ms']:.2f} m/s ({float(ms_to_kn(report['tws_ms'])):.1f} kn); "
            f"u={report['u_ms']:.2f} v={report['v_ms']:.2f} m/s"
        )
    return 0


def _cmd_polar(args: argparse.Namespace) -> int:
    if (args.tws is None) != (args.twa is None):
        raise UsageError("give both --tws and --twa, or neither")
    if args.tws is None and args.plot is None and args.out is None:
        raise UsageError("nothing to do: give --tws KN --twa DEG, --plot PNG and/or --out POL")
    if args.from_model and (args.file is not None or args.boat is not None):
        raise UsageError("--from-model generates the polar: give --params FILE, not a polar FILE or --boat")
    if args.params is not None and not args.from_model:
        raise UsageError("--params is only used with --from-model")
    if args.out is not None:
        _check_output(args.out, (".pol", ".txt", ".csv"))
    _check_plot(args.plot)
    if args.from_model:
        from sailopt.sim.polar_from_model import polar_from_model

        polar = polar_from_model(_load_boat_params(args.params))
    elif args.file is None:
        from sailopt.boat import robotic_sailboat_polar

        polar = robotic_sailboat_polar()
    else:
        polar = _load_polar(Path(args.file), args.boat, boat_option=True)
    report: dict[str, Any] = {"name": polar.name}
    if args.tws is not None:
        report.update(tws_kn=args.tws, twa_deg=args.twa, speed_kn=float(polar.speed_kn(args.tws, args.twa)))
    try:
        with OutputGroup() as outputs:
            if args.out is not None:
                from sailopt.boat import write_opencpn

                write_opencpn(polar, outputs.path(args.out))
                report["out"] = str(args.out)
            if args.plot is not None:
                from sailopt.plotting import plot_polar, save_figure

                save_figure(plot_polar(polar), outputs.path(args.plot))
                report["plot"] = str(args.plot)
    except OSError as error:
        targets = " and ".join(str(path) for path in (args.out, args.plot) if path is not None)
        raise UsageError(f"cannot write {targets}: {error.strerror or error}") from None
    if args.json:
        _print_json(report)
    else:
        if "speed_kn" in report:
            print(f"{report['speed_kn']:.3f} kn at TWS {args.tws:g} kn, TWA {args.twa:g} deg")
        if "out" in report:
            print(f"polar table written to {report['out']}")
        if "plot" in report:
            print(f"polar diagram written to {report['plot']}")
    return 0


def _cmd_route(args: argparse.Namespace) -> int:
    from sailopt.boat import robotic_sailboat_polar
    from sailopt.routing.export import write_route
    from sailopt.routing.passage import check_points
    from sailopt.routing.planner import departure_seconds, plan_route
    from sailopt.weather import open_forecast

    for path in args.out:
        _check_output(path, ROUTE_FORMATS)
    _check_plot(args.plot)
    routing = _routing_options(args)
    gribs = args.grib or [_default_sample()]
    uses_sample = args.grib is None
    if args.start is None or args.goal is None:
        if not uses_sample:
            raise UsageError("give --start LAT,LON and --goal LAT,LON (the sample passage only applies to the shipped sample)")
        start, goal = args.start or SAMPLE_START, args.goal or SAMPLE_GOAL
    else:
        start, goal = args.start, args.goal
    points = [start, *args.via, goal]
    check_points(points)
    polar = _load_polar(args.polar, None) if args.polar else robotic_sailboat_polar()
    progress = _Progress(enabled=not args.quiet)
    progress.say("opening the forecast")
    wind = open_forecast(gribs)
    depart = args.depart if args.depart is not None else wind.time[0]
    departure_seconds(wind, depart)
    progress.say(f"building the roadmaps ({routing.nodes} coarse nodes, then corridors round the best route)")
    plan = plan_route(wind, polar, points, depart, routing, progress=progress.stage)
    route = plan.route
    with OutputGroup() as outputs:
        for path in args.out:
            write_route(route, outputs.path(path))
        if args.plot is not None:
            from sailopt.plotting import plot_route_map, save_figure

            save_figure(plot_route_map(route, wind=wind, currents=routing.conditions.currents, graph=plan.roadmap.graph),
                        outputs.path(args.plot))
    written = [str(path) for path in outputs.targets]
    progress.done()
    summary = route.to_dict()
    stats = plan.roadmap.stats
    report = {
        "duration_s": route.duration_s,
        "distance_m": route.distance_m,
        "great_circle_m": route.great_circle_m,
        "tacks": route.tacks,
        "gybes": route.gybes,
        "depart": summary["depart"],
        "arrive": summary["arrive"],
        "tack_time_s": routing.tack_time_s,
        "gybe_time_s": routing.gybe_time_s,
        "motor_s": route.motor_total_s,
        "polar": polar.name,
        "forecast": list(wind.sources),
        "conditions": _conditions_report(routing.conditions),
        "waypoints": summary["waypoints"],
        "graph_duration_s": plan.graph_route.duration_s,
        "refined_duration_s": plan.refinement.refined_duration_s if plan.refinement is not None else None,
        "refinement": plan.refinement.reason if plan.refinement is not None else "skipped (--no-refine)",
        "roadmap": {"nodes": stats.n_nodes, "edges": int(plan.roadmap.graph.n_edges), "mean_degree": stats.mean_degree},
        "stages": [dataclasses.asdict(stage) for stage in plan.stages],
        "timings_s": plan.timings_s,
        "files": written,
    }
    if args.json:
        _print_json(report)
        return 0
    hours = route.duration_s / 3600.0
    print(
        f"route {summary['depart']} -> {summary['arrive']}: {hours:.1f} h ({hours / 24:.2f} d), "
        f"{route.distance_m / 1852:.1f} nm sailed for {route.great_circle_m / 1852:.1f} nm great circle, "
        f"{route.tacks} tacks, {route.gybes} gybes, {route.n_waypoints} waypoints"
    )
    conditions = routing.conditions
    if conditions.currents is not None or conditions.limits() or conditions.motoring:
        parts = []
        if conditions.currents is not None:
            parts.append(f"currents from {len(conditions.currents.sources)} file(s)")
        parts += [f"{name} {value:g}" for name, value in conditions.limits().items()]
        if conditions.motoring:
            parts.append(f"{route.motor_total_s / 3600.0:.1f} h under engine")
        print("conditions: " + ", ".join(parts))
    stages = " -> ".join(f"{st.nodes} nodes ({st.duration_s / 3600:.2f} h)" for st in plan.stages)
    print(
        f"roadmaps {stages}; last {plan.roadmap.graph.n_edges} directed edges; "
        f"{plan.timings_s['roadmap']:.1f} s roadmaps, {plan.timings_s['search']:.1f} s search"
    )
    if plan.refinement is not None:
        print(f"refinement {plan.refinement.reason}")
    for path in written:
        print(f"wrote {path}")
    return 0


def _cmd_sweep(args: argparse.Namespace) -> int:
    from sailopt.routing.passage import check_points
    from sailopt.routing.sweep import ClusterLostError, parse_duration, run_sweep

    every = parse_duration(args.every)
    check_points([args.start, *args.via, args.goal])
    if args.out is not None:
        _check_output(args.out, (".csv", ".nc"))
    _check_plot(args.plot)
    routing = _routing_options(args)
    polar = _load_polar(args.polar, None)
    progress = _Progress(enabled=not args.quiet)
    try:
        result = run_sweep(
            args.grib,
            polar,
            [args.start, *args.via, args.goal],
            depart_from=args.depart_from,
            depart_to=args.depart_to,
            every=every,
            members=args.members,
            options=routing,
            scheduler=args.scheduler,
            workers=args.workers,
            progress=lambda done, total: progress.stage("routes", done, total),
        )
    except ClusterLostError as lost:  # the runs that finished are written, then the error said
        if args.out is None:
            raise
        raise ClusterLostError(f"{lost}; wrote the partial table to {lost.partial.write(args.out)}",
                               lost.partial) from None
    with OutputGroup() as outputs:
        if args.out is not None:
            result.write(outputs.path(args.out))
        if args.plot is not None:
            from sailopt.plotting import plot_sweep, save_figure

            save_figure(plot_sweep(result), outputs.path(args.plot))
    files = [str(path) for path in outputs.targets]
    progress.done()
    report = result.to_dict()
    report["files"] = files
    if args.json:
        _print_json(report)
        return 0
    print(result.by_departure().to_string())
    failed = result.runs[result.runs["error"].notna()]
    for _, row in failed.iterrows():
        print(f"failed: {row['member']} departing {row['depart']}: {row['error']}")
    best = result.best
    if best is None:
        print("no departure routed")
    else:
        print(f"best departure {format_utc(best.depart)}: median {best.duration_s / 3600:.1f} h "
              f"(min {best.min_duration_s / 3600:.1f} h, max {best.max_duration_s / 3600:.1f} h)")
    for path in files:
        print(f"wrote {path}")
    return 0


def _cmd_simulate(args: argparse.Namespace) -> int:
    if args.scenario != "steady":
        return _simulate_figure(args)
    if not args.wind_speed > 0:
        raise UsageError("--wind-speed must be above 0 for the steady scenario: a boat in no wind has no steady state")
    from sailopt.sim import steady_state

    state = steady_state(_load_boat_params(args.params), args.wind_speed, args.twa)
    report = {
        "scenario": "steady",
        "wind_speed_ms": args.wind_speed,
        "twa_deg": args.twa,
        "feasible": bool(state.feasible),
        "speed_ms": float(state.speed_ms),
        "leeway_deg": _finite_or_none(abs(state.leeway_deg)),
        "heel_deg": _finite_or_none(abs(state.heel_deg)),
        "rudder_deg": _finite_or_none(state.rudder_deg),
        "sail_deg": _finite_or_none(state.sail_deg),
    }
    if args.json:
        _print_json(report)
    elif not state.feasible:
        print(f"no steady sailing at TWA {args.twa:g} deg in {args.wind_speed:g} m/s: inside the no-go zone")
    else:
        print(
            f"steady at TWA {args.twa:g} deg, TWS {args.wind_speed:g} m/s: speed {state.speed_ms:.3f} m/s, "
            f"leeway {abs(state.leeway_deg):.1f} deg, heel {abs(state.heel_deg):.1f} deg, "
            f"rudder {state.rudder_deg:+.1f} deg, sail {state.sail_deg:.1f} deg"
        )
    return 0


def _simulate_figure(args: argparse.Namespace) -> int:
    from sailopt.closed_loop import DEFAULT_WAYPOINT_BEARING_DEG, SCENARIO_CONTROLLERS, run_scenario

    if args.controller != "all" and args.controller not in SCENARIO_CONTROLLERS[args.scenario]:
        known = ", ".join(SCENARIO_CONTROLLERS[args.scenario])
        raise UsageError(f"{args.scenario} has no controller {args.controller!r} (it has {known})")
    if not args.wind_speed > 0:
        raise UsageError(f"--wind-speed must be above 0 for {args.scenario}: a boat in no wind does not sail")
    if not (np.isfinite(args.distance) and args.distance > 0):
        raise UsageError("--distance must be a finite distance > 0 (m)")
    if args.distance > MAX_SIMULATED_DISTANCE_M:
        raise UsageError(f"--distance must be at most {MAX_SIMULATED_DISTANCE_M:g} m: the simulator steps at 20 Hz "
                         f"(sail longer passages with 'sailopt mission'), got {args.distance:g}")
    if args.vcrit is not None and (np.isnan(args.vcrit) or args.vcrit == -np.inf):
        raise UsageError(f"--vcrit must be a speed in m/s or inf (heading control), got {args.vcrit:g}")
    if args.noise is not None and not (np.isfinite(args.noise) and args.noise >= 0):
        raise UsageError("--noise must be a finite sigma >= 0 (m/s)")
    if args.log is not None:
        _check_output(args.log, (".csv",))
    _check_plot(args.plot)
    result = run_scenario(
        args.scenario,
        (args.controller,),
        wind_speed_ms=args.wind_speed,
        wind_from_deg=args.wind_from,
        waypoint_bearing_deg=DEFAULT_WAYPOINT_BEARING_DEG if args.waypoint_bearing is None else args.waypoint_bearing,
        distance_m=args.distance,
        noise_ms=args.noise,
        vcrit_ms=args.vcrit,
        seed=args.seed,
        params=_load_boat_params(args.params),
        gains=_load_gains(args.gains),
    )
    with OutputGroup() as outputs:
        if args.log is not None:
            _write_scenario_logs(result, args.log, outputs)
        if args.plot is not None:
            from sailopt.plotting import plot_scenario, save_figure

            save_figure(plot_scenario(result), outputs.path(args.plot))
    files = [str(path) for path in outputs.targets]
    report = result.to_dict()
    report["files"] = files
    if args.json:
        _print_json(report)
        return 0
    print(f"{args.scenario}: waypoint {args.distance:g} m at TWA {result.twa_deg:.0f} deg, wind {args.wind_speed:g} m/s")
    for name, run in report["controllers"].items():
        print(
            f"  {name:<9} V_crit {run['vcrit_ms']:>8.3g} m/s: max crosstrack {run['max_crosstrack_m']:7.1f} m, "
            f"final course error {run['final_course_err_deg']:+6.2f} deg, heading error "
            f"{run['final_heading_err_deg']:+6.2f} deg, rudder TV (t<5 s) {run['rudder_tv_first5s_rad']:.2f} rad, "
            f"{'reached' if run['reached'] else 'NOT reached'} in {run['duration_s']:.0f} s"
        )
    for path in files:
        print(f"wrote {path}")
    return 0


def _write_scenario_logs(result: Any, path: Path, outputs: OutputGroup) -> None:
    """One control log per controller, with exactly the exported demo's input columns and delta_r.

    Beside each log, ``<log>.gains.toml`` holds the gains the run used, for
    ``sailopt export-controller --gains`` so that the exported demo replays the log exactly.
    """
    from sailopt.control import CSV_LOG_COLUMNS, write_control_log

    for name, run in result.runs.items():
        ds = run.dataset
        columns = {"t": ds["control_time"].values}
        columns.update({key: ds[f"log_{key}"].values for key in CSV_LOG_COLUMNS if key != "t"})
        rows = [dict(zip(columns, values, strict=True)) for values in zip(*columns.values(), strict=True)]
        target = path if len(result.runs) == 1 else path.with_name(f"{path.stem}-{name}{path.suffix}")
        write_control_log(outputs.path(target), rows)
        run.gains.to_file(outputs.path(target.with_name(f"{target.stem}.gains.toml")))


def _cmd_mission(args: argparse.Namespace) -> int:
    from sailopt.closed_loop import run_mission
    from sailopt.routing.passage import check_points
    from sailopt.weather import open_forecast

    gribs = args.grib or [_default_sample()]
    if args.start is None or args.goal is None:
        if args.grib is not None or args.start is not None or args.goal is not None or args.via:
            raise UsageError("give --start LAT,LON and --goal LAT,LON (the sample mission only applies to the shipped "
                             "sample, as a whole)")
        start, goal, via = SAMPLE_MISSION_START, SAMPLE_MISSION_GOAL, list(SAMPLE_MISSION_VIA)
        depart = args.depart if args.depart is not None else SAMPLE_MISSION_DEPART
    else:
        start, goal, via, depart = args.start, args.goal, args.via, args.depart
    check_points([start, *via, goal])
    if args.out is not None and args.out.exists() and not args.out.is_dir():
        raise UsageError(f"--out {args.out} exists and is not a folder")
    routing = _routing_options(args)
    params = _load_boat_params(args.params)
    gains = _load_gains(args.gains)
    progress = _Progress(enabled=not (args.json or args.quiet))
    polar = _mission_polar(args, params, progress)
    progress.say("opening the forecast")
    wind = open_forecast(gribs)
    progress.say("planning the route, then sailing it")

    def sailing(simulated_s: float, planned_s: float) -> None:
        done = int(simulated_s // 60)
        progress.stage("sailing, simulated minutes", done, max(done + 1, math.ceil(planned_s / 60)))

    result = run_mission(
        wind,
        polar,
        start,
        goal,
        depart if depart is not None else wind.time[0],
        via=via,
        params=params,
        out_dir=args.out,
        routing=routing,
        gains=gains,
        progress=sailing,
    )
    progress.done()
    report = result.to_dict()
    if args.json:
        _print_json(report)
        return 0
    print(
        f"mission {'reached' if report['reached'] else 'NOT reached'}: planned {report['planned_duration_s'] / 3600:.2f} h, "
        f"sailed {report['sailed_duration_s'] / 3600:.2f} h ({100 * report['eta_error_fraction']:+.1f} %), "
        f"tacks planned {report['planned_tacks']} sailed {report['sailed_tacks']}, gybes planned "
        f"{report['planned_gybes']} sailed {report['sailed_gybes']}"
    )
    print(f"  route: {'refined' if report['refinement'] == 'accepted' else 'graph'} (graph route "
          f"{report['graph_duration_s'] / 3600:.2f} h; refinement {report['refinement']})")
    print(
        f"  crosstrack max {report['max_crosstrack_m']:.1f} m ({report['max_crosstrack_manoeuvring_m']:.1f} m in "
        f"manoeuvres), no-go {report['no_go_s']:.0f} s, longest stall {report['longest_stall_s']:.0f} s, rudder "
        f"rms {report['rudder_rms_deg']:.1f}° rate {report['rudder_rate_deg_s']:.2f}°/s, "
        f"{report['speedup']:.0f}x real time"
    )
    for leg in report["legs"]:
        print(
            f"  leg {leg['index']}: {leg['length_m'] / 1000:.2f} km, planned {leg['planned_duration_s']:.0f} s, "
            f"sailed {leg['sailed_duration_s']:.0f} s, crosstrack max {leg['max_crosstrack_m']:.1f} m, "
            f"rms {leg['rms_crosstrack_m']:.1f} m, tacks {leg['planned_tacks']}/{leg['sailed_tacks']} (planned/sailed)"
        )
    if report["invalid_samples"] or report["planner_holds"]:
        print(f"  bad measurements: {report['invalid_samples']} control periods rejected by the controller, "
              f"{report['planner_holds']} planner calls held the last direction")
    for path in report["files"].values():
        print(f"wrote {path}")
    return 0


def _mission_polar(args: argparse.Namespace, params: Any, progress: _Progress) -> Any:
    """The mission's polar: ``--polar``, else the course polar of ``--params``' model, else the shipped one."""
    from sailopt.boat import robotic_sailboat_course_polar

    if args.polar:
        return _load_polar(args.polar, None)
    if args.params is None:
        return robotic_sailboat_course_polar()
    from sailopt.sim.polar_from_model import polar_from_model

    progress.say("computing the boat's course polar from its model")
    return polar_from_model(params, angle="course", vmg_angles=True, workers=min(2, os.cpu_count() or 1))


def _cmd_export_controller(args: argparse.Namespace) -> int:
    from sailopt.control import export_controller

    gains = _load_gains(args.gains)
    try:
        written = export_controller(args.out, gains)
    except OSError as error:
        raise UsageError(f"cannot write {args.out}: {error.strerror or error}") from None
    if args.json:
        _print_json({"out": str(args.out), "files": [str(path) for path in written]})
    else:
        print(f"wrote {len(written)} files to {args.out}; build with: make -C {args.out}")
    return 0


# ----------------------------------------------------------------------------- helpers


def _file_kind(path: Path) -> str:
    """What ``info`` takes ``path`` for: "forecast" (no regular file, a forecast suffix, a GRIB or
    netCDF signature), "polar" (a text file, or one it cannot read) or "binary" (anything else)."""
    if not path.is_file() or path.suffix.lower() in _FORECAST_SUFFIXES:
        return "forecast"
    try:
        with path.open("rb") as stream:
            head = stream.read(4096)
    except OSError:
        return "polar"  # the polar reader says why it cannot be read
    if _GRIB_MAGIC in head or head.startswith(_NETCDF_MAGICS):
        return "forecast"
    binary = sum(byte < 9 or 13 < byte < 32 for byte in head)
    return "binary" if b"\0" in head or binary > max(2, len(head) // 100) else "polar"


def _load_polar(path: Path, boat: str | None, *, boat_option: bool = False):
    """The polar of ``path``; ``boat_option`` tells whether the command has ``--boat`` (for the hint)."""
    from sailopt.boat import read_orc, read_polar

    if boat is not None:
        return read_orc(path, boat)
    if path.suffix.lower() == ".json":
        hint = "pick one with --boat KEY" if boat_option else f"save one with: sailopt polar {path} --boat KEY --out BOAT.pol"
        raise UsageError(f"{path}: a JSON file holds ORC records of many boats, not one polar table: {hint} "
                         "(KEY: sail number, type or name)")
    return read_polar(path)


class _Progress:
    """Progress of a long run on stderr: one line per stage, updated in place on a terminal."""

    def __init__(self, enabled: bool) -> None:
        self.enabled = enabled
        self.tty = sys.stderr.isatty()
        self._last = ""
        self._start = time.perf_counter()

    def say(self, text: str) -> None:
        if self.enabled:
            self._emit(f"sailopt: {text}", final=True)

    def stage(self, name: str, done: int, total: int) -> None:
        if not self.enabled:
            return
        line = f"sailopt: {name} {done}/{total}" if total > 1 else f"sailopt: {name}"
        if self.tty:
            self._emit(line, final=done >= total)
        elif name != self._last:
            self._last = name
            self._emit(line, final=True)

    def done(self) -> None:
        self.say(f"done in {time.perf_counter() - self._start:.1f} s")

    def _emit(self, line: str, final: bool) -> None:
        if self.tty:
            sys.stderr.write("\r\033[K" + line + ("\n" if final else ""))
        else:
            sys.stderr.write(line + "\n")
        sys.stderr.flush()


ROUTE_FORMATS = (".gpx", ".geojson", ".json", ".csv")
"""Suffixes ``route --out`` writes."""


def _check_output(path: Path, suffixes: Sequence[str]) -> None:
    """Fail before any work when ``path`` cannot be written: unknown suffix, missing or read-only folder."""
    if path.suffix.lower() not in suffixes:
        raise UsageError(f"cannot tell the format of {path}: use {', '.join(suffixes)}")
    folder = path.parent
    if not folder.is_dir():
        raise UsageError(f"cannot write {path}: folder {folder} does not exist")
    if not os.access(folder, os.W_OK | os.X_OK) or (path.exists() and not os.access(path, os.W_OK)):
        raise UsageError(f"cannot write {path}: no permission")
    if path.is_dir():
        raise UsageError(f"cannot write {path}: it is a folder")


def _check_plot(path: Path | None) -> None:
    """:func:`_check_output` for an image, in a format matplotlib writes."""
    if path is not None:
        from sailopt.plotting.save import image_suffixes

        _check_output(path, image_suffixes())


def _default_sample() -> Path:
    for base in (Path(__file__).resolve().parents[1], Path.cwd()):
        candidate = base / SAMPLE_FORECAST
        if candidate.is_file():
            return candidate
    raise UsageError(f"the shipped sample {SAMPLE_FORECAST} was not found: give --grib FILE")


def _load_boat_params(path: Path | None):
    from sailopt.dynamics import BoatParams

    if path is None:
        return BoatParams.robotic_sailboat()
    _check_input(path, "boat parameter file")
    return BoatParams.from_file(path)


def _conditions_report(conditions: Any) -> dict[str, Any]:
    """The JSON description of a :class:`~sailopt.routing.conditions.SailingConditions`."""
    current = conditions.currents
    return {
        "currents": None if current is None else {"files": list(current.sources), "hold": current.hold,
                                                 "gaps_still": current.nan_as_zero},
        "limits": conditions.limits(),
        "efficiency": {name: getattr(conditions, name) for name in ("efficiency", "efficiency_upwind",
                                                                   "efficiency_reach", "efficiency_downwind")},
        "motor": None if not conditions.motoring else {"below_kn": conditions.motor_below_kn,
                                                      "speed_kn": conditions.motor_speed_kn},
    }


def _routing_options(args: argparse.Namespace):
    """The :class:`~sailopt.routing.RoutingOptions` of a routing command: its ``--options`` file, then its options.

    Files named on the command line (obstacles, currents) are read here.
    """
    from sailopt.routing.land import DEFAULT_DISTANCE_CAP_M
    from sailopt.routing.options import RoutingOptions, read_options_file

    settings: dict[str, Any] = {"nodes": args.default_nodes}
    if args.options is not None:
        _check_input(args.options, "routing options file")
        settings.update(read_options_file(args.options))
    settings.update({field: getattr(args, name) for name, field in _ROUTING_ARGS.items()
                     if getattr(args, name) is not None})
    if args.no_refine:
        settings["refine"] = False
    margin = settings.get("land_margin_m", 0.0)
    if isinstance(margin, int | float) and margin >= DEFAULT_DISTANCE_CAP_M:
        raise UsageError(f"--land-margin must be below {DEFAULT_DISTANCE_CAP_M:g} m (the reach of the land mask), "
                         f"got {margin:g}")
    if args.obstacles is not None:
        from sailopt.routing.obstacles import load_obstacles_geojson

        settings["obstacles"] = load_obstacles_geojson(args.obstacles)
    if args.currents is not None:
        from sailopt.weather import open_currents

        settings["currents"] = open_currents(args.currents, hold=bool(args.currents_hold),
                                             nan_as_zero=bool(args.currents_gaps_still))
    elif args.currents_hold or args.currents_gaps_still:
        current = settings.get("currents")
        if current is None:
            raise UsageError("--currents-hold and --currents-gaps-still need --currents (or currents in --options)")
        settings["currents"] = dataclasses.replace(current, hold=bool(args.currents_hold) or current.hold,
                                                   nan_as_zero=bool(args.currents_gaps_still) or current.nan_as_zero)
    return RoutingOptions().replace(**settings)


def _load_gains(path: Path | None, base: Any = None):
    """Controller gains read from ``path`` over ``base`` (the defaults when None); None without a file."""
    from sailopt.control import ControllerGains

    if path is None:
        return None
    _check_input(path, "gains file")
    try:
        return ControllerGains.from_file(path, base=base)
    except UnicodeDecodeError:
        raise UsageError(f"gains file {path}: not UTF-8 text") from None


def _check_input(path: Path, what: str) -> None:
    """Fail unless ``path`` is a regular file, saying what it is instead."""
    if path.is_dir():
        raise UsageError(f"{what} {path} is a folder, not a file")
    if not path.is_file():
        raise UsageError(f"{what} not found: {path}")
    if not os.access(path, os.R_OK):
        raise UsageError(f"cannot read {what} {path}: permission denied")


def _finite_or_none(value: float) -> float | None:
    return float(value) if np.isfinite(value) else None


def _print_json(report: dict[str, Any]) -> None:
    json.dump(report, sys.stdout, indent=2, allow_nan=False)
    sys.stdout.write("\n")


if __name__ == "__main__":
    sys.exit(main())
