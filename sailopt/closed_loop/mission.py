"""A mission: plan a route on a forecast, then sail it through the local planner and the compiled controller.

:func:`run_mission` runs the whole chain on a forecast: :func:`~sailopt.routing.planner.plan_route`
gives the waypoints, which are projected to a local NWU frame
(:class:`~sailopt.geo.LocalProjection` + :func:`~sailopt.frames.enu_to_nwu`), and the boat
sails them with the :class:`~sailopt.closed_loop.guided.GuidedController` in the forecast's
time-varying wind (:class:`~sailopt.sim.environment.ForecastWind`, sampled every few seconds
through :class:`~sailopt.closed_loop.guided.HeldWind`). The result compares the planned and
sailed times per leg; with ``out_dir`` the route, the sailed track
(:func:`sailopt.routing.export.write_gpx_track`), the control log and two figures
(:func:`sailopt.plotting.plot_mission`, :func:`sailopt.plotting.plot_route_map`) are written,
all or none.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from sailopt.boat import Polar
from sailopt.closed_loop.guided import (
    CLOSED_LOOP_PLANNER_PARAMS,
    ClosedLoopError,
    GuidedController,
    HeldWind,
    attach_control_log,
    closed_loop_gains,
    closed_loop_sensors,
    crosstrack_m,
)
from sailopt.control import CompiledController, ControllerGains
from sailopt.dynamics import BoatParams
from sailopt.fileio import OutputGroup
from sailopt.frames import enu_to_nwu, nwu_to_enu
from sailopt.geo import LocalProjection
from sailopt.local.potential_field import LocalPlannerParams, PotentialFieldPlanner
from sailopt.routing.defaults import DEFAULT_MISSION_NODES
from sailopt.routing.options import RoutingOptions
from sailopt.sim.environment import ForecastWind
from sailopt.sim.simulator import Simulator
from sailopt.timeutil import format_utc

__all__ = ["LegStats", "MissionResult", "run_mission"]

logger = logging.getLogger(__name__)

@dataclass(frozen=True)
class LegStats:
    """Planned and sailed figures of one leg of a mission.

    Parameters
    ----------
    index : int
        Leg number (0 = start -> first waypoint).
    planned_duration_s, sailed_duration_s : float
        Time on the leg, s: the route's, and the time the planner spent on it.
    length_m : float
        Leg length in the local frame, m.
    max_crosstrack_m, rms_crosstrack_m : float
        Largest and RMS distance of the true track from the leg's line while on it, m.
    """

    index: int
    planned_duration_s: float
    sailed_duration_s: float
    length_m: float
    max_crosstrack_m: float
    rms_crosstrack_m: float

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict of the fields.

        Returns
        -------
        dict
            Field name -> value.
        """
        return dataclasses.asdict(self)


@dataclass(frozen=True, eq=False)
class MissionResult:
    """Result of :func:`run_mission`.

    Parameters
    ----------
    route : sailopt.routing.route.Route
        The planned route.
    origin : tuple of float
        (lat, lon) of the local NWU frame's origin (the start), degrees.
    waypoints_nwu : np.ndarray, shape (n, 2)
        Route points in the local frame, m (the start at the origin).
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
    invalid_samples, planner_holds : int
        Control periods whose measurement the controller rejected, and planner calls that held
        the last direction for a bad sample (:class:`GuidedController`).
    track_lat, track_lon, track_time : np.ndarray
        Sailed track (every simulation step), degrees and datetime64.
    dataset : xarray.Dataset
        Simulator output with the control log (``log_*``).
    files : dict of str to pathlib.Path
        Files written into ``out_dir``: ``route_gpx``, ``track_gpx``, ``control_log``,
        ``plot``, ``route_map``.
    """

    route: Any
    origin: tuple[float, float]
    waypoints_nwu: np.ndarray
    reached: bool
    planned_duration_s: float
    sailed_duration_s: float
    planned_arrival: np.datetime64
    sailed_arrival: np.datetime64
    sailed_distance_m: float
    legs: tuple[LegStats, ...]
    invalid_samples: int
    planner_holds: int
    track_lat: np.ndarray = field(repr=False)
    track_lon: np.ndarray = field(repr=False)
    track_time: np.ndarray = field(repr=False)
    dataset: xr.Dataset = field(repr=False)
    files: dict[str, Path] = field(default_factory=dict)

    @property
    def eta_error_s(self) -> float:
        """Sailed minus planned duration, s (positive: late)."""
        return self.sailed_duration_s - self.planned_duration_s

    @property
    def max_crosstrack_m(self) -> float:
        """Largest crosstrack error over all legs, m."""
        return max((leg.max_crosstrack_m for leg in self.legs), default=0.0)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary.

        Returns
        -------
        dict
            Durations (s), arrivals (ISO 8601 UTC), distances and crosstrack (m), the legs
            (:meth:`LegStats.to_dict`), the bad-sample counts and the files (paths as strings).
        """
        return {
            "reached": bool(self.reached),
            "planned_duration_s": float(self.planned_duration_s),
            "sailed_duration_s": float(self.sailed_duration_s),
            "eta_error_s": float(self.eta_error_s),
            "planned_arrival": format_utc(self.planned_arrival),
            "sailed_arrival": format_utc(self.sailed_arrival),
            "route_distance_m": float(self.route.distance_m),
            "sailed_distance_m": float(self.sailed_distance_m),
            "max_crosstrack_m": float(self.max_crosstrack_m),
            "legs": [leg.to_dict() for leg in self.legs],
            "invalid_samples": self.invalid_samples,
            "planner_holds": self.planner_holds,
            "files": {k: str(v) for k, v in self.files.items()},
        }


def _leg_stats(route: Any, waypoints: np.ndarray, ds: xr.Dataset) -> tuple[LegStats, ...]:
    """Per-leg planned/sailed time and crosstrack of the true track (on control instants)."""
    sub = round(ds.attrs["control_period_s"] / ds.attrs["dt_s"])
    leg_of_step = ds["log_waypoint_index"].values.astype(int)
    idx = np.arange(leg_of_step.size) * sub
    x, y = ds["x"].values[idx], ds["y"].values[idx]
    period = float(ds.attrs["control_period_s"])
    planned = np.diff(np.asarray(route.elapsed_s, dtype=float))
    legs = []
    for i in range(waypoints.shape[0] - 1):
        on = leg_of_step == i
        length = float(math.hypot(*(waypoints[i + 1] - waypoints[i])))
        if np.any(on) and length > 0.0:
            xte = np.abs(crosstrack_m(x[on], y[on], waypoints[i], waypoints[i + 1]))
            worst, rms = float(xte.max()), float(math.sqrt(np.mean(xte**2)))
        else:
            worst = rms = 0.0
        legs.append(LegStats(i, float(planned[i]), float(np.count_nonzero(on) * period), length, worst, rms))
    return tuple(legs)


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
    dt_s: float = 0.05,
    control_period_s: float = 0.1,
    planner_period_s: float = 1.0,
    wind_hold_s: float = 10.0,
    time_limit_factor: float = 2.0,
    gpx_interval_s: float = 10.0,
    sensor_faults: Mapping[float, Mapping[str, float]] | None = None,
) -> MissionResult:
    """Plan a route on a forecast, then sail it with the local planner and the compiled controller.

    Parameters
    ----------
    wind_field : sailopt.weather.WindField
        Forecast (routing and the simulated wind).
    polar : Polar
        Boat polar (routing and the local planner's no-go sectors).
    start, goal : tuple of float
        (lat, lon), degrees.
    depart : numpy.datetime64, str or float
        Departure, UTC.
    params : BoatParams, optional
        Simulated boat; default :meth:`BoatParams.robotic_sailboat`.
    out_dir : path-like, optional
        Folder for ``route.gpx`` (planned), ``track.gpx`` (sailed), ``control_log.csv``,
        ``mission.png`` and ``route_map.png``; nothing is written when omitted.
    via : sequence of (lat, lon)
        Via points of the route.
    routing : RoutingOptions
        How the route is computed (:func:`~sailopt.routing.planner.plan_route`); default
        :data:`MISSION_ROUTING`. The simulator sails in still water without an engine, so its
        conditions may hold limits and efficiency but no currents and no motoring.
    gains : ControllerGains, optional
        Base controller gains (default ``ControllerGains()``).
    vcrit_ms : float
        V_crit of the course controller, m/s (default the switching controller's 0.7).
    noise_ms : float
        GPS velocity noise standard deviation, m/s.
    noise_seed : int
        Seed of the velocity noise.
    local_params : LocalPlannerParams, optional
        Local planner settings (default :data:`~sailopt.closed_loop.guided.CLOSED_LOOP_PLANNER_PARAMS`:
        50 m tacking corridor, 10° no-go margin).
    dt_s, control_period_s, planner_period_s : float
        RK4 step (<= 0.05 s), control period and planner period, s. Coarser values (e.g.
        ``control_period_s=0.2``) speed long missions up.
    wind_hold_s : float
        The forecast is sampled every ``wind_hold_s`` seconds (:class:`HeldWind`).
    time_limit_factor : float
        The simulation stops at ``time_limit_factor`` x the planned duration if the goal is
        not reached (> 1).
    gpx_interval_s : float
        Spacing of the sailed track's GPX points, s.
    sensor_faults : mapping, optional
        Faults injected into the measurements (:class:`~sailopt.sim.sensors.FaultySensors`):
        time since departure (s) -> {measurement field: value}.

    Returns
    -------
    MissionResult
        The route, the sailed track and dataset, per-leg figures and the files written.

    Raises
    ------
    ClosedLoopError
        On an invalid factor or interval, or routing conditions with currents or motoring (the
        simulator has neither).
    sailopt.errors.NoRouteError, sailopt.errors.OutOfDomainError
        From routing, or when the boat leaves the forecast.
    """
    from sailopt.routing.planner import plan_route

    if not (math.isfinite(time_limit_factor) and time_limit_factor > 1.0):
        raise ClosedLoopError(f"time_limit_factor must be > 1, got {time_limit_factor}")
    if not (math.isfinite(gpx_interval_s) and gpx_interval_s > 0):
        raise ClosedLoopError(f"gpx_interval_s must be > 0, got {gpx_interval_s}")
    if routing.conditions.currents is not None or routing.conditions.motoring:
        raise ClosedLoopError("the mission's simulator sails in still water without an engine: route it without "
                              "currents and motoring")
    params = params if params is not None else BoatParams.robotic_sailboat()
    plan = plan_route(wind_field, polar, [tuple(start), *map(tuple, via), tuple(goal)], depart, routing)
    route = plan.route
    lat0, lon0 = float(route.lat[0]), float(route.lon[0])
    projection = LocalProjection(lat0, lon0)
    east, north = projection.forward(route.lat, route.lon)
    wx, wy = enu_to_nwu(east, north)
    waypoints = np.stack([wx, wy], axis=1)
    planned = float(route.duration_s)
    logger.info("route: %d waypoints, %.1f km, %.2f h", route.n_waypoints, route.distance_m / 1e3, planned / 3600)

    local = local_params if local_params is not None else CLOSED_LOOP_PLANNER_PARAMS
    guided = GuidedController(
        PotentialFieldPlanner(polar, local, waypoints[1:]),
        CompiledController(closed_loop_gains(params, control_period_s, float(vcrit_ms), gains)),
        planner_period_s=planner_period_s,
        vane_x_m=params.mast_x_m,
    )
    wind = HeldWind(ForecastWind(wind_field, lat0, lon0, route.depart), wind_hold_s)
    first_leg = waypoints[1] - waypoints[0]
    yaw0 = math.atan2(first_leg[1], first_leg[0])
    sim = Simulator(params, wind, guided, dt_s=dt_s, control_period_s=control_period_s,
                    sensors=closed_loop_sensors(noise_ms, noise_seed, sensor_faults))
    ds = sim.run([0.0, 0.0, yaw0, 0.0, 0.0, 0.0], time_limit_factor * planned, stop=guided.stop)
    ds = attach_control_log(ds, guided.log_array())

    t = ds["time"].values
    sailed = float(t[-1])
    e, n = nwu_to_enu(ds["x"].values, ds["y"].values)
    track_lat, track_lon = projection.inverse(e, n)
    depart_ns = route.depart.astype("datetime64[ns]")
    track_time = depart_ns + np.round(t * 1e9).astype("timedelta64[ns]")
    steps = np.hypot(np.diff(ds["x"].values), np.diff(ds["y"].values))
    result = MissionResult(
        route=route,
        origin=(lat0, lon0),
        waypoints_nwu=waypoints,
        reached=guided.reached,
        planned_duration_s=planned,
        sailed_duration_s=sailed,
        planned_arrival=route.arrive,
        sailed_arrival=(depart_ns + np.timedelta64(round(sailed), "s")).astype("datetime64[s]"),
        sailed_distance_m=float(steps.sum()),
        legs=_leg_stats(route, waypoints, ds),
        invalid_samples=guided.invalid_samples,
        planner_holds=guided.planner.held_samples,
        track_lat=track_lat,
        track_lon=track_lon,
        track_time=track_time,
        dataset=ds,
    )
    logger.info("mission: %s", {k: v for k, v in result.to_dict().items() if k != "legs"})
    if out_dir is not None:
        out = Path(out_dir)
        created = not out.exists()
        out.mkdir(parents=True, exist_ok=True)
        every = max(1, round(gpx_interval_s / ds.attrs["dt_s"]))
        keep = np.r_[np.arange(0, t.size, every), t.size - 1] if (t.size - 1) % every else np.arange(0, t.size, every)
        try:
            from sailopt.plotting import plot_mission, plot_route_map, save_figure
            from sailopt.routing.export import write_gpx, write_gpx_track

            with OutputGroup() as outputs:  # all five files, or none
                write_gpx(route, outputs.path(out / "route.gpx"))
                write_gpx_track(track_lat[keep], track_lon[keep], track_time[keep], outputs.path(out / "track.gpx"))
                guided.write_log(outputs.path(out / "control_log.csv"))
                save_figure(plot_mission(result), outputs.path(out / "mission.png"))
                save_figure(plot_route_map(route, wind=wind_field, graph=plan.roadmap.graph),
                            outputs.path(out / "route_map.png"))
        except BaseException:
            if created:
                out.rmdir()
            raise
        result.files.update(zip(("route_gpx", "track_gpx", "control_log", "plot", "route_map"), outputs.targets,
                                strict=True))
    return result
