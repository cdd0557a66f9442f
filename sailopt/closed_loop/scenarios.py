"""The paper's §IV scenarios: Fig. 6 (course vs heading control) and Fig. 7 (noisy velocity).

:func:`run_scenario` sails a 5 km leg with the :class:`~sailopt.closed_loop.guided.GuidedController`
for each controller of the scenario: Fig. 6 compares course and heading control (crosstrack
error on the leg), Fig. 7 the same with noisy velocity (switching, pure course and heading
controllers).

Scenario set-up (the paper gives no bearing, gains or initial state; our choices):

* Wind from 270° (west) at 4 m/s, waypoint 5000 m away on compass bearing
  :data:`DEFAULT_WAYPOINT_BEARING_DEG` = 345°, a close reach at TWA 75° (4.8° of leeway at
  4 m/s with the best sail, ``tests/test_steady.py``), kept clear of the no-go sector so that the heading
  controller's log spiral does not turn the line of sight into it (a tack would end the
  comparison). The log spiral of REFERENCE-NOTES.md predicts ``D sin b e^(-b cot b) = 141 m``
  for the b = 4.4° of leeway the boat has with the linear sail law (measured: 149 m); the
  paper's 256 m suggests ~8° of leeway on its boat.
* The boat starts at rest at the NWU origin, heading along the bearing to the waypoint, rudder
  and sheet at 0 (the paper's t < 5 s low-speed phase).
* No tacking corridor (:data:`~sailopt.closed_loop.guided.CLOSED_LOOP_PLANNER_PARAMS` with
  ``corridor_half_width_m=None``): the reference is the potential field's minimiser, i.e. the
  live bearing to the waypoint on a reach, as in the paper (a 50 m corridor would cap the
  heading controller's crosstrack and hide the effect).
* Gains: the defaults of :class:`~sailopt.control.ControllerGains` (justified there) with J33 and σ_r of the simulated boat and ``dt`` = the control period; only
  ``v_crit`` differs between controllers (:data:`SCENARIO_CONTROLLERS`). The switching
  controller of Fig. 7 uses V_crit = :data:`SWITCHING_VCRIT_FRACTION` x the polar speed sailed
  on the leg (at the beat or run angle when the waypoint lies in a no-go zone; 0.82 m/s in the
  default set-up), not the paper's 1.3 m/s: our boat sails 1.27 m/s at TWA 75° in 4 m/s of
  wind, so with 1.3 m/s it hardly leaves heading control (``vcrit_ms=1.3`` ends with a -3.1°
  course error against the heading controller's -4.4°). Scaling with the cruising speed keeps
  the boat below V_crit during the first seconds (the low-speed phase where the velocity's
  direction is noise) and fully in course control at cruise (the blend, λ = 10 s/m, is 88 %
  course 0.2 m/s above V_crit). With the paper's blend the switching controller's early rudder
  is not calmer than pure course control on close reaches from 5-6 m/s of wind; the lagged
  blend of the default gains (``tau_blend`` = 5 s) makes it so from 3 to 8 m/s (docs/paper.md
  gives the measured cause and table).
* Metrics: ``max_crosstrack_m`` is the largest distance of the true track from the line start
  -> waypoint; ``final_*_err_deg`` are the mean of ``course - gamma_r`` and ``psi - gamma_r``
  (true course and heading) over :data:`FINAL_WINDOW_S` before :data:`TRANSIENT_S` (near the
  end of Fig. 7's time axis; by then every controller is steady, while near the waypoint the
  live bearing turns fast); ``rudder_tv_first5s_rad`` is the total variation of the applied
  rudder over t < 5 s.

:func:`sailopt.plotting.plot_scenario` draws a result as the paper's figures.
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

from sailopt.boat import Polar, robotic_sailboat_polar
from sailopt.closed_loop.guided import (
    CLOSED_LOOP_PLANNER_PARAMS,
    ClosedLoopError,
    GuidedController,
    attach_control_log,
    closed_loop_gains,
    closed_loop_sensors,
    crosstrack_m,
)
from sailopt.control import CompiledController, ControllerGains
from sailopt.dynamics import BoatParams
from sailopt.frames import compass_to_yaw
from sailopt.local.potential_field import PotentialFieldPlanner
from sailopt.sim.environment import UniformWind
from sailopt.sim.simulator import Simulator
from sailopt.units import ms_to_kn, wrap_pi

__all__ = [
    "DEFAULT_WAYPOINT_BEARING_DEG",
    "FINAL_WINDOW_S",
    "JSON_INF_VCRIT",
    "RUDDER_TV_WINDOW_S",
    "SCENARIO_CONTROLLERS",
    "SCENARIO_NOISE_MS",
    "SWITCHING_VCRIT_FRACTION",
    "TRANSIENT_S",
    "VCRIT_HEADING_MS",
    "VCRIT_PURE_COURSE_MS",
    "ControllerRun",
    "ScenarioResult",
    "run_scenario",
    "sailed_polar_speed_ms",
]

logger = logging.getLogger(__name__)

VCRIT_HEADING_MS = math.inf
"""V_crit of the heading controller (§III-C: above any boat speed)."""

VCRIT_PURE_COURSE_MS = -1.0e3
"""V_crit of the pure course controller (§IV: V_crit ≪ 0)."""

SWITCHING_VCRIT_FRACTION = 0.65
"""V_crit of Fig. 7's switching controller as a fraction of the polar speed sailed on the leg
(:func:`sailed_polar_speed_ms`; see the module docstring): 0.82 m/s at TWA 75° in 4 m/s of wind."""

SCENARIO_CONTROLLERS: Mapping[str, Mapping[str, float | None]] = {
    "fig6": {"course": 0.5, "heading": VCRIT_HEADING_MS},
    "fig7": {"switching": None, "course": VCRIT_PURE_COURSE_MS, "heading": VCRIT_HEADING_MS},
}
"""Controllers of each scenario: name -> V_crit (m/s), from §IV; ``None``:
:data:`SWITCHING_VCRIT_FRACTION` x :func:`sailed_polar_speed_ms` on the leg."""

SCENARIO_NOISE_MS: Mapping[str, float] = {"fig6": 0.0, "fig7": 0.02}
"""Standard deviation of the velocity noise of each scenario, m/s (§IV: 0.02 for Fig. 7)."""

DEFAULT_WAYPOINT_BEARING_DEG = 345.0
"""Compass bearing of the scenario's waypoint: TWA 60° in a westerly (see the module docstring)."""

TRANSIENT_S = 100.0
"""End of the window of the ``final_*_err_deg`` metrics, s (Fig. 7's time span)."""

FINAL_WINDOW_S = 40.0
"""Length of that window, s (long enough to average the rudder noise of Fig. 7 out)."""

RUDDER_TV_WINDOW_S = 5.0
"""The early phase over which the rudder's total variation is measured, s (§IV: t < 5 s)."""

JSON_INF_VCRIT = 1.0e9
"""Stand-in for V_crit = +inf in JSON, m/s (JSON has no infinity)."""

def _json_vcrit(v: float) -> float:
    return JSON_INF_VCRIT if v == math.inf else float(v)


@dataclass(frozen=True, eq=False)
class ControllerRun:
    """One controller's run of a scenario.

    Parameters
    ----------
    name : str
        Controller name (``course``, ``heading``, ``switching``).
    vcrit_ms : float
        V_crit used, m/s (``inf`` for heading control).
    max_crosstrack_m : float
        Largest distance of the true track from the line start -> waypoint, m.
    final_course_err_deg, final_heading_err_deg : float
        Mean ``course - gamma_r`` and ``psi - gamma_r`` over the final window, degrees.
    rudder_tv_first5s_rad : float
        Total variation of the applied rudder over t < 5 s, rad.
    reached : bool
        Whether the waypoint was reached.
    duration_s : float
        Simulated time, s.
    invalid_samples, planner_holds : int
        Bad measurements: control periods the controller rejected, planner calls that held
        (:class:`GuidedController`).
    gains : ControllerGains
        The gains the compiled controller ran with (what ``export_controller`` needs to replay
        the log).
    dataset : xarray.Dataset
        The simulator's output with the control log added on ``control_time`` (``log_*``).
    """

    name: str
    vcrit_ms: float
    max_crosstrack_m: float
    final_course_err_deg: float
    final_heading_err_deg: float
    rudder_tv_first5s_rad: float
    reached: bool
    duration_s: float
    invalid_samples: int
    planner_holds: int
    gains: ControllerGains = field(repr=False)
    dataset: xr.Dataset = field(repr=False)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready metrics.

        Returns
        -------
        dict
            The fields but ``name``, ``gains`` and ``dataset``, as plain numbers (V_crit = inf
            written as :data:`JSON_INF_VCRIT`).
        """
        return {
            "vcrit_ms": _json_vcrit(self.vcrit_ms),
            "max_crosstrack_m": float(self.max_crosstrack_m),
            "final_course_err_deg": float(self.final_course_err_deg),
            "final_heading_err_deg": float(self.final_heading_err_deg),
            "rudder_tv_first5s_rad": float(self.rudder_tv_first5s_rad),
            "reached": bool(self.reached),
            "duration_s": float(self.duration_s),
            "invalid_samples": self.invalid_samples,
            "planner_holds": self.planner_holds,
        }


@dataclass(frozen=True, eq=False)
class ScenarioResult:
    """Result of :func:`run_scenario`.

    Parameters
    ----------
    scenario : str
        ``"fig6"`` or ``"fig7"``.
    wind_speed_ms, wind_from_deg : float
        True wind, m/s and meteorological degrees.
    waypoint_bearing_deg, distance_m : float
        Waypoint compass bearing (degrees) and distance (m) from the start.
    twa_deg : float
        Signed true wind angle of the bearing, degrees (positive: wind over starboard).
    noise_ms : float
        Velocity noise standard deviation, m/s.
    seed : int
        Sensor noise seed.
    waypoint_nwu : tuple of float
        The waypoint, NWU metres.
    runs : dict of str to ControllerRun
        Per controller, in the order run.
    """

    scenario: str
    wind_speed_ms: float
    wind_from_deg: float
    waypoint_bearing_deg: float
    distance_m: float
    twa_deg: float
    noise_ms: float
    seed: int
    waypoint_nwu: tuple[float, float]
    runs: dict[str, ControllerRun]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary.

        Returns
        -------
        dict
            The set-up fields and ``controllers``: name -> :meth:`ControllerRun.to_dict`.
        """
        return {
            "scenario": self.scenario,
            "wind_speed_ms": self.wind_speed_ms,
            "wind_from_deg": self.wind_from_deg,
            "waypoint_bearing_deg": self.waypoint_bearing_deg,
            "distance_m": self.distance_m,
            "twa_deg": self.twa_deg,
            "noise_ms": self.noise_ms,
            "seed": self.seed,
            "controllers": {name: run.to_dict() for name, run in self.runs.items()},
        }


def _scenario_metrics(ds: xr.Dataset, waypoint: np.ndarray) -> dict[str, float]:
    sub = round(ds.attrs["control_period_s"] / ds.attrs["dt_s"])
    t_c = ds["control_time"].values
    idx = np.arange(t_c.size) * sub
    gamma_r = ds["log_gamma_r"].values
    course_err = np.degrees(wrap_pi(ds["course"].values[idx] - gamma_r))
    heading_err = np.degrees(wrap_pi(ds["psi"].values[idx] - gamma_r))
    end = min(TRANSIENT_S, t_c[-1])
    window = (t_c >= end - FINAL_WINDOW_S) & (t_c <= end)
    rudder = ds["log_delta_r"].values
    early = rudder[t_c < RUDDER_TV_WINDOW_S]
    xte = crosstrack_m(ds["x"].values, ds["y"].values, np.zeros(2), waypoint)
    return {
        "max_crosstrack_m": float(np.max(np.abs(xte))),
        "final_course_err_deg": float(np.mean(course_err[window])),
        "final_heading_err_deg": float(np.mean(heading_err[window])),
        "rudder_tv_first5s_rad": float(np.sum(np.abs(np.diff(early)))),
    }


def _resolve_controllers(scenario: str, controllers: Sequence[str] | str) -> list[str]:
    known = SCENARIO_CONTROLLERS[scenario]
    names = [controllers] if isinstance(controllers, str) else list(controllers)
    if "all" in names:
        return list(known)
    unknown = [n for n in names if n not in known]
    if unknown or not names:
        raise ClosedLoopError(
            f"unknown controller(s) {', '.join(unknown) or '(none)'} for {scenario} "
            f"(known: {', '.join(known)}, or all)"
        )
    return names


def sailed_polar_speed_ms(polar: Polar, tws_ms: float, twa_deg: float) -> float:
    """Polar speed at the true wind angle the boat sails towards a waypoint at ``twa_deg``, m/s.

    Inside a no-go zone the boat beats (runs) at the polar's best-VMG angle, so the speed is
    taken there: |TWA| clipped into [beat angle, run angle] at ``tws_ms``.

    Parameters
    ----------
    polar : Polar
        The boat's polar.
    tws_ms : float
        True wind speed, m/s.
    twa_deg : float
        Signed true wind angle of the bearing to the waypoint, degrees.

    Returns
    -------
    float
        Polar boat speed, m/s.
    """
    beat, run = (float(a) for a in polar.no_go_deg(ms_to_kn(tws_ms)))
    sailed = min(max(abs(twa_deg), beat), run)
    return float(polar.speed(tws_ms, math.radians(sailed)))


def run_scenario(
    name: str,
    controllers: Sequence[str] | str = ("all",),
    *,
    wind_speed_ms: float = 4.0,
    wind_from_deg: float = 270.0,
    waypoint_bearing_deg: float = DEFAULT_WAYPOINT_BEARING_DEG,
    distance_m: float = 5000.0,
    noise_ms: float | None = None,
    vcrit_ms: float | None = None,
    seed: int = 0,
    log_dir: str | os.PathLike[str] | None = None,
    max_duration_s: float | None = None,
    params: BoatParams | None = None,
    polar: Polar | None = None,
    gains: ControllerGains | None = None,
    dt_s: float = 0.05,
    control_period_s: float = 0.1,
    planner_period_s: float = 1.0,
    sensor_faults: Mapping[float, Mapping[str, float]] | None = None,
) -> ScenarioResult:
    """Run the paper's Fig. 6 or Fig. 7 scenario for a set of controllers.

    Parameters
    ----------
    name : {"fig6", "fig7"}
        Scenario: Fig. 6 (``course`` V_crit = 0.5 m/s, ``heading`` V_crit = inf, no noise) or
        Fig. 7 (``switching`` :data:`SWITCHING_VCRIT_FRACTION` x the polar speed, ``course``
        -1e3 m/s, ``heading`` inf, velocity noise).
    controllers : str or sequence of str
        Controller names of the scenario, or ``"all"``.
    wind_speed_ms : float
        True wind speed, m/s (> 0).
    wind_from_deg : float
        Meteorological direction the wind comes from, degrees.
    waypoint_bearing_deg : float
        Compass bearing of the waypoint from the start, degrees.
    distance_m : float
        Distance of the waypoint, m (> 0).
    noise_ms : float, optional
        Standard deviation of the velocity noise, m/s; default 0 (fig6) / 0.02 (fig7).
    vcrit_ms : float, optional
        Override V_crit of every controller run, m/s (``math.inf`` allowed).
    seed : int
        Sensor noise seed (the same for every controller).
    log_dir : path-like, optional
        Folder receiving one control log per controller, ``<name>-<controller>.csv``.
    max_duration_s : float, optional
        Simulated time limit, s; default ``3 distance_m`` seconds (an average of 1/3 m/s).
        The run stops earlier when the waypoint is reached.
    params : BoatParams, optional
        Boat; default :meth:`BoatParams.robotic_sailboat`.
    polar : Polar, optional
        Polar of the local planner; default :func:`sailopt.boat.robotic_sailboat_polar`.
    gains : ControllerGains, optional
        Base gains; J33, σ_r, dt and V_crit are always replaced.
    dt_s, control_period_s, planner_period_s : float
        RK4 step, control period and local planner period, s.
    sensor_faults : mapping, optional
        Faults injected into every run's measurements
        (:class:`~sailopt.sim.sensors.FaultySensors`): time (s) -> {measurement field: value}.

    Returns
    -------
    ScenarioResult
        The set-up and one :class:`ControllerRun` per controller, in the order run.

    Raises
    ------
    ClosedLoopError
        Unknown scenario or controller, or invalid distances and speeds.
    """
    if name not in SCENARIO_CONTROLLERS:
        raise ClosedLoopError(f"unknown scenario {name!r} (known: {', '.join(SCENARIO_CONTROLLERS)})")
    names = _resolve_controllers(name, controllers)
    for label, value in (("wind_speed_ms", wind_speed_ms), ("distance_m", distance_m)):
        if not (math.isfinite(value) and value > 0):
            raise ClosedLoopError(f"{label} must be finite and > 0, got {value}")
    if vcrit_ms is not None and (math.isnan(vcrit_ms) or vcrit_ms == -math.inf):
        raise ClosedLoopError(f"vcrit_ms must be a number or +inf, got {vcrit_ms}")
    params = params if params is not None else BoatParams.robotic_sailboat()
    polar = polar if polar is not None else robotic_sailboat_polar()
    noise = SCENARIO_NOISE_MS[name] if noise_ms is None else float(noise_ms)
    duration = 3.0 * distance_m if max_duration_s is None else float(max_duration_s)
    yaw = float(compass_to_yaw(waypoint_bearing_deg))
    waypoint = np.array([distance_m * math.cos(yaw), distance_m * math.sin(yaw)])
    wind = UniformWind(wind_speed_ms, wind_from_deg)
    twa = float(np.degrees(wrap_pi(math.radians(wind_from_deg - waypoint_bearing_deg))))
    local = dataclasses.replace(CLOSED_LOOP_PLANNER_PARAMS, corridor_half_width_m=None)
    if log_dir is not None:
        Path(log_dir).mkdir(parents=True, exist_ok=True)
    runs: dict[str, ControllerRun] = {}
    for controller_name in names:
        v_crit = SCENARIO_CONTROLLERS[name][controller_name] if vcrit_ms is None else float(vcrit_ms)
        if v_crit is None:
            v_crit = SWITCHING_VCRIT_FRACTION * sailed_polar_speed_ms(polar, wind_speed_ms, twa)
        run_gains = closed_loop_gains(params, control_period_s, v_crit, gains)
        guided = GuidedController(
            PotentialFieldPlanner(polar, local, [waypoint]),
            CompiledController(run_gains),
            planner_period_s=planner_period_s,
            vane_x_m=params.mast_x_m,
        )
        sensors = closed_loop_sensors(noise, seed, sensor_faults)
        sim = Simulator(params, wind, guided, dt_s=dt_s, control_period_s=control_period_s, sensors=sensors)
        ds = sim.run([0.0, 0.0, yaw, 0.0, 0.0, 0.0], duration, stop=guided.stop)
        ds = attach_control_log(ds, guided.log_array())
        metrics = _scenario_metrics(ds, waypoint)
        run = ControllerRun(
            name=controller_name,
            vcrit_ms=v_crit,
            reached=guided.reached,
            duration_s=float(ds["time"].values[-1]),
            invalid_samples=guided.invalid_samples,
            planner_holds=guided.planner.held_samples,
            gains=run_gains,
            dataset=ds,
            **metrics,
        )
        runs[controller_name] = run
        logger.info("%s %s: %s", name, controller_name, run.to_dict())
        if log_dir is not None:
            guided.write_log(Path(log_dir) / f"{name}-{controller_name}.csv")
    return ScenarioResult(
        scenario=name,
        wind_speed_ms=float(wind_speed_ms),
        wind_from_deg=float(wind_from_deg),
        waypoint_bearing_deg=float(waypoint_bearing_deg),
        distance_m=float(distance_m),
        twa_deg=twa,
        noise_ms=noise,
        seed=int(seed),
        waypoint_nwu=(float(waypoint[0]), float(waypoint[1])),
        runs=runs,
    )
