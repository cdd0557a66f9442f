"""A mission: plan a route on a forecast, then sail it through the local planner and the compiled controller.

:func:`run_mission` runs the whole chain on a forecast: :func:`~sailopt.routing.planner.plan_route`
gives the route, whose points are projected to a local NWU frame
(:class:`~sailopt.geo.LocalProjection` + :func:`~sailopt.frames.enu_to_nwu`) and merged into the
legs a boat sails (:func:`~sailopt.closed_loop.legs.sailing_legs`); the boat starts at rest and
sails them with the :class:`~sailopt.closed_loop.guided.GuidedController` (local planner +
compiled C course controller) in the forecast's time-varying wind
(:class:`~sailopt.sim.environment.ForecastWind`, sampled every few seconds through
:class:`~sailopt.closed_loop.guided.HeldWind`). The result compares the planned and sailed times,
crosstrack and manoeuvres per leg (:mod:`sailopt.closed_loop.mission_stats`); with ``out_dir``
the route, the sailed track (:func:`sailopt.routing.export.write_gpx_track`), the control log
with the gains that replay it, and two figures (:func:`sailopt.plotting.plot_mission_map`,
:func:`sailopt.plotting.plot_mission_timeseries`) are written, all or none.

The plan is sailable by the simulated boat when it is made with the boat's own course polar
(the model's steady states with the best sail, indexed by the course over ground, leeway
included), the boat trims its sail as those steady states do
(:class:`~sailopt.sail_trim.OptimalSailTrim` of the model: ArduPilot's law sheets 4-5° too
tight close hauled, where the boat then cannot hold the polar's course) and the local planner
follows the legs as planned (:data:`MISSION_PLANNER_PARAMS`).
"""

from __future__ import annotations

import dataclasses
import itertools
import logging
import math
import os
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from sailopt.boat import Polar
from sailopt.closed_loop.guided import (
    ClosedLoopError,
    GuidedController,
    HeldCurrent,
    HeldWind,
    attach_control_log,
    closed_loop_gains,
    closed_loop_sensors,
)
from sailopt.closed_loop.legs import MERGE_TOLERANCE_M, sailing_legs
from sailopt.closed_loop.mission_stats import (
    LegStats,
    Manoeuvre,
    SailingStats,
    leg_stats,
    sailed_manoeuvres,
    sailing_stats,
)
from sailopt.control import CompiledController, ControllerGains
from sailopt.dynamics import BoatParams
from sailopt.fileio import OutputGroup
from sailopt.frames import enu_to_nwu, nwu_to_enu
from sailopt.geo import LocalProjection
from sailopt.local.potential_field import LocalPlannerParams, PotentialFieldPlanner
from sailopt.routing.defaults import DEFAULT_MISSION_NODES
from sailopt.routing.options import RoutingOptions
from sailopt.sail_trim import OptimalSailTrim
from sailopt.sim.environment import ForecastCurrent, ForecastWind
from sailopt.sim.simulator import Simulator
from sailopt.timeutil import format_utc
from sailopt.units import wrap_180

__all__ = [
    "MISSION_PLANNER_PARAMS",
    "MISSION_ROUTING",
    "PROGRESS_EVERY_S",
    "LegStats",
    "Manoeuvre",
    "MissionResult",
    "SailingStats",
    "run_mission",
]

logger = logging.getLogger(__name__)

DEAD_RUN_MARGIN_DEG = 5.0
"""The mission neither routes nor sails within this (degrees) of dead downwind
(:meth:`~sailopt.boat.Polar.without_dead_run`): there the simulated boat's heading swings by the
lee and its boom flips over (measured on a 3.3 h run at the course polar's 178° run angle: 24
gybes sailed for 4 planned; 1 for 1 with the margin)."""

MISSION_PLANNER_PARAMS = LocalPlannerParams(no_go_margin_rad=0.0, no_go_band_gain=0.0, follow_sailable_legs=True)
"""Local planner settings of :func:`run_mission`: the defaults (50 m tacking corridor) with no
no-go margin or shoulder, following sailable legs. The route's beat and run legs lie on the
polar's best-VMG angles (course angles with the course polar), sometimes inside them where the
router pinches to fetch a point: a margin, a shoulder, or a sector at the beat angle would turn
each of them into a short-tacking beat along its corridor. The simulated wind vane has no error
by default, so a margin has nothing to absorb."""


@dataclass(frozen=True, eq=False)
class MissionResult:
    """Result of :func:`run_mission`.

    Parameters
    ----------
    route : sailopt.routing.route.Route
        The planned route: the refinement's when it was accepted, else the graph route.
    graph_duration_s : float
        The graph route's ETA, s.
    refinement : str
        ``"accepted"``, or why the graph route is sailed (the refinement's reason; ``"off"``
        when the routing options turn it off).
    origin : tuple of float
        (lat, lon) of the local NWU frame's origin (the start), degrees.
    leg_points : np.ndarray of int
        Indices of the route points the boat sailed to (:func:`~sailopt.closed_loop.legs.sailing_legs`).
    waypoints_nwu : np.ndarray, shape (k, 2)
        Those points in the local frame, m (the start at the origin).
    reached : bool
        Whether the boat reached the goal.
    planned_duration_s, sailed_duration_s : float
        Route's ETA and simulated time to the goal (or to the time limit), s.
    planned_arrival, sailed_arrival : numpy.datetime64
        The corresponding UTC times.
    sailed_distance_m : float
        Length of the sailed track, m.
    legs : tuple of LegStats
        Per leg.
    manoeuvres : tuple of Manoeuvre
        The tacks and gybes sailed (:func:`~sailopt.closed_loop.mission_stats.sailed_manoeuvres`).
    sailing : SailingStats
        No-go time, longest stall, rudder activity.
    invalid_samples, planner_holds : int
        Control periods whose measurement the controller rejected, and planner calls that held
        the last direction for a bad sample (:class:`GuidedController`).
    wall_s : float
        Wall-clock time of the simulation, s.
    track_lat, track_lon, track_time : np.ndarray
        Sailed track (every simulation step), degrees (longitudes in [-180, 180)) and datetime64.
    dataset : xarray.Dataset
        Simulator output with the control log (``log_*``).
    gains : ControllerGains
        The gains the compiled controller ran with (``export-controller --gains`` of them
        replays the control log).
    files : dict of str to pathlib.Path
        Files written into ``out_dir``: ``route_gpx``, ``track_gpx``, ``control_log``,
        ``gains``, ``map``, ``timeseries``.
    """

    route: Any
    graph_duration_s: float
    refinement: str
    origin: tuple[float, float]
    leg_points: np.ndarray
    waypoints_nwu: np.ndarray
    reached: bool
    planned_duration_s: float
    sailed_duration_s: float
    planned_arrival: np.datetime64
    sailed_arrival: np.datetime64
    sailed_distance_m: float
    legs: tuple[LegStats, ...]
    manoeuvres: tuple[Manoeuvre, ...]
    sailing: SailingStats
    invalid_samples: int
    planner_holds: int
    wall_s: float
    track_lat: np.ndarray = field(repr=False)
    track_lon: np.ndarray = field(repr=False)
    track_time: np.ndarray = field(repr=False)
    dataset: xr.Dataset = field(repr=False)
    gains: ControllerGains | None = None
    files: dict[str, Path] = field(default_factory=dict)

    @property
    def eta_error_s(self) -> float:
        """Sailed minus planned duration, s (positive: late)."""
        return self.sailed_duration_s - self.planned_duration_s

    @property
    def eta_error_fraction(self) -> float:
        """Sailed over planned duration, minus 1 (positive: late)."""
        return self.sailed_duration_s / self.planned_duration_s - 1.0

    @property
    def max_crosstrack_m(self) -> float:
        """Largest crosstrack error over all legs outside manoeuvres, m."""
        return max((leg.max_crosstrack_m for leg in self.legs), default=0.0)

    @property
    def max_crosstrack_manoeuvring_m(self) -> float:
        """Largest crosstrack error over all legs during manoeuvres, m."""
        return max((leg.max_crosstrack_manoeuvring_m for leg in self.legs), default=0.0)

    @property
    def speedup(self) -> float:
        """Simulated seconds per wall-clock second."""
        return self.sailed_duration_s / self.wall_s if self.wall_s > 0 else math.inf

    def manoeuvre_lat_lon(self) -> tuple[np.ndarray, np.ndarray]:
        """Positions of the sailed manoeuvres.

        Returns
        -------
        lat, lon : np.ndarray
            Degrees, longitudes in [-180, 180), in :attr:`manoeuvres` order.
        """
        x = np.array([m.x_m for m in self.manoeuvres])
        y = np.array([m.y_m for m in self.manoeuvres])
        east, north = nwu_to_enu(x, y)
        lat, lon = LocalProjection(*self.origin).inverse(east, north)
        return np.asarray(lat, dtype=float), wrap_180(np.asarray(lon, dtype=float))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary.

        Returns
        -------
        dict
            Durations (s; the graph route's too, and ``refinement``: which route is sailed),
            arrivals (ISO 8601 UTC), distances and crosstrack (m), tacks and
            gybes planned and sailed, the legs (:meth:`LegStats.to_dict`), the sailing figures
            (:meth:`SailingStats.to_dict`), the bad-sample counts, the speed-up and the files
            (paths as strings).
        """
        kinds = [m.kind for m in self.manoeuvres]
        return {
            "reached": bool(self.reached),
            "planned_duration_s": float(self.planned_duration_s),
            "sailed_duration_s": float(self.sailed_duration_s),
            "eta_error_s": float(self.eta_error_s),
            "eta_error_fraction": float(self.eta_error_fraction),
            "graph_duration_s": float(self.graph_duration_s),
            "refinement": self.refinement,
            "planned_arrival": format_utc(self.planned_arrival),
            "sailed_arrival": format_utc(self.sailed_arrival),
            "route_distance_m": float(self.route.distance_m),
            "sailed_distance_m": float(self.sailed_distance_m),
            "max_crosstrack_m": float(self.max_crosstrack_m),
            "max_crosstrack_manoeuvring_m": float(self.max_crosstrack_manoeuvring_m),
            "planned_tacks": int(self.route.tacks),
            "planned_gybes": int(self.route.gybes),
            "sailed_tacks": kinds.count("tack"),
            "sailed_gybes": kinds.count("gybe"),
            "manoeuvres": [dataclasses.asdict(m) for m in self.manoeuvres],
            **self.sailing.to_dict(),
            "legs": [leg.to_dict() for leg in self.legs],
            "invalid_samples": self.invalid_samples,
            "planner_holds": self.planner_holds,
            "wall_s": float(self.wall_s),
            "speedup": float(self.speedup),
            "files": {k: str(v) for k, v in self.files.items()},
        }


def _refinement(plan: Any) -> str:
    """``"accepted"`` when ``plan`` sails its refined route, else the reason it does not (``"off"``: not run)."""
    if plan.refinement is None:
        return "off"
    return "accepted" if plan.refinement.improved else plan.refinement.reason


def _planned_manoeuvres(route: Any, kept: np.ndarray) -> np.ndarray:
    """Per merged leg, the route's manoeuvres at its start and along it, comma-joined."""
    names = np.asarray(route.manoeuvres, dtype=str)
    return np.array([",".join(n for n in names[a:b] if n) for a, b in itertools.pairwise(kept)])


MISSION_ROUTING = RoutingOptions(nodes=DEFAULT_MISSION_NODES)
"""Routing settings of :func:`run_mission` by default: :class:`~sailopt.routing.options.RoutingOptions`
with :data:`~sailopt.routing.defaults.DEFAULT_MISSION_NODES` coarse nodes."""


def run_mission(
    wind_field: Any,
    polar: Polar,
    start: tuple[float, float],
    goal: tuple[float, float],
    depart: Any,
    *,
    params: BoatParams | None = None,
    out_dir: str | os.PathLike[str] | None = None,
    via: Sequence[tuple[float, float]] = (),
    routing: RoutingOptions = MISSION_ROUTING,
    gains: ControllerGains | None = None,
    vcrit_ms: float = 0.7,
    noise_ms: float = 0.0,
    noise_seed: int = 0,
    local_params: LocalPlannerParams | None = None,
    merge_tolerance_m: float = MERGE_TOLERANCE_M,
    dt_s: float = 0.05,
    control_period_s: float = 0.1,
    planner_period_s: float = 1.0,
    wind_hold_s: float = 10.0,
    time_limit_factor: float = 2.0,
    gpx_interval_s: float = 10.0,
    sensor_faults: Mapping[float, Mapping[str, float]] | None = None,
    progress: Callable[[float, float], None] | None = None,
) -> MissionResult:
    """Plan a route on a forecast, then sail it with the local planner and the compiled controller.

    Parameters
    ----------
    wind_field : sailopt.weather.WindField
        Forecast (routing and the simulated wind).
    polar : Polar
        Polar of the route and of the local planner's no-go sectors: for a plan the simulated
        boat can sail, the model's own course polar
        (:func:`~sailopt.boat.robotic_sailboat_course_polar`, or
        :func:`~sailopt.sim.polar_from_model.polar_from_model` with ``angle="course"``).
    start, goal : tuple of float
        (lat, lon), degrees.
    depart : numpy.datetime64, str or float
        Departure, UTC. The boat starts at rest, heading along the first leg.
    params : BoatParams, optional
        Simulated boat; default :meth:`BoatParams.robotic_sailboat`.
    out_dir : path-like, optional
        Folder for ``route.gpx`` (planned), ``track.gpx`` (sailed), ``control_log.csv`` with its
        ``control_log.gains.toml``, ``mission_map.png`` and ``mission_timeseries.png``; nothing
        is written when omitted.
    via : sequence of (lat, lon)
        Via points of the route.
    routing : RoutingOptions
        How the route is computed (:func:`~sailopt.routing.planner.plan_route`); default
        :data:`MISSION_ROUTING`. Its conditions' currents are sailed too (sampled every
        ``wind_hold_s``); the simulated boat has no engine, so they must not motor.
    gains : ControllerGains, optional
        Base controller gains (default ``ControllerGains()``).
    vcrit_ms : float
        V_crit of the course controller, m/s (default the switching controller's 0.7).
    noise_ms : float
        GPS velocity noise standard deviation, m/s.
    noise_seed : int
        Seed of the velocity noise.
    local_params : LocalPlannerParams, optional
        Local planner settings (default :data:`MISSION_PLANNER_PARAMS`).
    merge_tolerance_m : float
        Route points closer than this (m) to the line of their neighbours are merged into one
        leg (:func:`~sailopt.closed_loop.legs.sailing_legs`).
    dt_s, control_period_s, planner_period_s : float
        RK4 step (<= 0.05 s), control period and planner period, s.
    wind_hold_s : float
        The forecast (and the currents) are sampled every ``wind_hold_s`` seconds
        (:class:`HeldWind`, :class:`HeldCurrent`).
    time_limit_factor : float
        The simulation stops at ``time_limit_factor`` x the planned duration if the goal is
        not reached (> 1).
    gpx_interval_s : float
        Spacing of the sailed track's GPX points, s.
    sensor_faults : mapping, optional
        Faults injected into the measurements (:class:`~sailopt.sim.sensors.FaultySensors`):
        time since departure (s) -> {measurement field: value}.
    progress : callable, optional
        ``progress(simulated_s, planned_s)``, called every :data:`PROGRESS_EVERY_S` simulated
        seconds while sailing.

    Returns
    -------
    MissionResult
        The route, the sailed track and dataset, per-leg and whole-mission figures, the files.

    Raises
    ------
    ClosedLoopError
        On an invalid factor, interval or tolerance, or routing conditions that motor.
    sailopt.errors.NoRouteError, sailopt.errors.OutOfDomainError
        From routing, or when the boat leaves the forecast.
    """
    from sailopt.routing.planner import plan_route

    if not (math.isfinite(time_limit_factor) and time_limit_factor > 1.0):
        raise ClosedLoopError(f"time_limit_factor must be > 1, got {time_limit_factor}")
    if not (math.isfinite(gpx_interval_s) and gpx_interval_s > 0):
        raise ClosedLoopError(f"gpx_interval_s must be > 0, got {gpx_interval_s}")
    if not (math.isfinite(merge_tolerance_m) and merge_tolerance_m >= 0):
        raise ClosedLoopError(f"merge_tolerance_m must be finite and >= 0, got {merge_tolerance_m}")
    if routing.conditions.motoring:
        raise ClosedLoopError("the mission's simulated boat has no engine: route it without motoring")
    params = params if params is not None else BoatParams.robotic_sailboat()
    polar = polar.without_dead_run(DEAD_RUN_MARGIN_DEG)
    plan = plan_route(wind_field, polar, [tuple(start), *map(tuple, via), tuple(goal)], depart, routing)
    route = plan.route
    lat0, lon0 = float(route.lat[0]), float(route.lon[0])
    projection = LocalProjection(lat0, lon0)
    east, north = projection.forward(route.lat, route.lon)
    kept = sailing_legs(np.stack(enu_to_nwu(east, north), axis=1), merge_tolerance_m)
    wx, wy = enu_to_nwu(east[kept], north[kept])
    waypoints = np.stack([wx, wy], axis=1)
    planned = float(route.duration_s)
    logger.info("route: %d waypoints sailed as %d legs, %.1f km, %.2f h", route.n_waypoints, kept.size - 1,
                route.distance_m / 1e3, planned / 3600)

    local = local_params if local_params is not None else MISSION_PLANNER_PARAMS
    run_gains = closed_loop_gains(params, control_period_s, float(vcrit_ms), gains)
    currents = routing.conditions.currents
    current_at = None if currents is None else ForecastCurrent(currents, lat0, lon0, route.depart)
    guided = GuidedController(
        PotentialFieldPlanner(polar, local, waypoints[1:], trim=OptimalSailTrim.from_model(params)),
        CompiledController(run_gains),
        planner_period_s=planner_period_s,
        vane_x_m=params.mast_x_m,
        current=None if current_at is None else HeldCurrent(current_at, wind_hold_s),
    )
    wind = HeldWind(ForecastWind(wind_field, lat0, lon0, route.depart), wind_hold_s)
    current = None if current_at is None else HeldCurrent(current_at, wind_hold_s)
    first_leg = waypoints[1] - waypoints[0]
    yaw0 = math.atan2(first_leg[1], first_leg[0])
    sim = Simulator(params, wind, guided, dt_s=dt_s, control_period_s=control_period_s, current=current,
                    sensors=closed_loop_sensors(noise_ms, noise_seed, sensor_faults))
    clock = time.perf_counter()
    ds = sim.run([0.0, 0.0, yaw0, 0.0, 0.0, 0.0], time_limit_factor * planned,
                 stop=_with_progress(guided.stop, progress, planned))
    wall = time.perf_counter() - clock
    ds = attach_control_log(ds, guided.log_array())

    t = ds["time"].values
    sailed = float(t[-1])
    e, n = nwu_to_enu(ds["x"].values, ds["y"].values)
    track_lat, track_lon = projection.inverse(e, n)
    depart_ns = route.depart.astype("datetime64[ns]")
    track_time = depart_ns + np.round(t * 1e9).astype("timedelta64[ns]")
    steps = np.hypot(np.diff(ds["x"].values), np.diff(ds["y"].values))
    manoeuvres = sailed_manoeuvres(ds)
    result = MissionResult(
        route=route,
        graph_duration_s=float(plan.graph_route.duration_s),
        refinement=_refinement(plan),
        origin=(lat0, lon0),
        leg_points=kept,
        waypoints_nwu=waypoints,
        reached=guided.reached,
        planned_duration_s=planned,
        sailed_duration_s=sailed,
        planned_arrival=route.arrive,
        sailed_arrival=(depart_ns + np.timedelta64(round(sailed), "s")).astype("datetime64[s]"),
        sailed_distance_m=float(steps.sum()),
        legs=leg_stats(waypoints, np.asarray(route.elapsed_s, dtype=float)[kept], _planned_manoeuvres(route, kept),
                       ds, manoeuvres),
        manoeuvres=tuple(manoeuvres),
        sailing=sailing_stats(ds, polar),
        invalid_samples=guided.invalid_samples,
        planner_holds=guided.planner.held_samples,
        wall_s=wall,
        track_lat=track_lat,
        track_lon=wrap_180(track_lon),
        track_time=track_time,
        dataset=ds,
        gains=run_gains,
    )
    logger.info("mission: %s", {k: v for k, v in result.to_dict().items() if k not in ("legs", "manoeuvres")})
    if out_dir is not None:
        _write_outputs(result, guided, wind_field, polar, Path(out_dir), gpx_interval_s)
    return result


PROGRESS_EVERY_S = 60.0
"""Simulated time between two calls of :func:`run_mission`'s ``progress``, s."""


def _with_progress(stop: Callable[[float, np.ndarray], bool], progress: Callable[[float, float], None] | None,
                   planned_s: float) -> Callable[[float, np.ndarray], bool]:
    """``stop`` that also calls ``progress(t, planned_s)`` every :data:`PROGRESS_EVERY_S` simulated seconds."""
    if progress is None:
        return stop
    next_call = [PROGRESS_EVERY_S]

    def stop_and_report(t_s: float, state: np.ndarray) -> bool:
        if t_s >= next_call[0]:
            next_call[0] += PROGRESS_EVERY_S
            progress(t_s, planned_s)
        return stop(t_s, state)

    return stop_and_report


def _write_outputs(result: MissionResult, guided: GuidedController, wind_field: Any, polar: Polar, out: Path,
                   gpx_interval_s: float) -> None:
    """Write the mission's files into ``out`` (all or none) and record them in ``result.files``."""
    from sailopt.plotting import plot_mission_map, plot_mission_timeseries, save_figure
    from sailopt.routing.export import write_gpx, write_gpx_track

    ds = result.dataset
    t = ds["time"].values
    every = max(1, round(gpx_interval_s / ds.attrs["dt_s"]))
    keep = np.unique(np.r_[np.arange(0, t.size, every), t.size - 1])
    created = not out.exists()
    out.mkdir(parents=True, exist_ok=True)
    try:
        with OutputGroup() as outputs:  # every file, or none
            write_gpx(result.route, outputs.path(out / "route.gpx"))
            write_gpx_track(result.track_lat[keep], result.track_lon[keep], result.track_time[keep],
                            outputs.path(out / "track.gpx"))
            guided.write_log(outputs.path(out / "control_log.csv"))
            result.gains.to_file(outputs.path(out / "control_log.gains.toml"))
            save_figure(plot_mission_map(result, wind=wind_field), outputs.path(out / "mission_map.png"))
            save_figure(plot_mission_timeseries(result, polar=polar), outputs.path(out / "mission_timeseries.png"))
    except BaseException:
        if created:
            out.rmdir()
        raise
    result.files.update(zip(("route_gpx", "track_gpx", "control_log", "gains", "map", "timeseries"),
                            outputs.targets, strict=True))
