"""The paper's Fig. 1 closed: global route -> local planner -> compiled course controller -> 3-DOF boat.

This is the one module wiring the layers together (``docs``: ARCHITECTURE.md):

* :class:`GuidedController` implements the simulator's controller protocol
  (:class:`sailopt.sim.simulator.Controller`). Every ``planner_period_s`` it runs the
  potential-field local planner (:class:`~sailopt.local.potential_field.PotentialFieldPlanner`,
  the paper's §II-B) on the measured position, heading and a true-wind estimate; every control
  period it calls the **compiled C** course controller
  (:class:`~sailopt.control.compiled.CompiledController`, §III) with the measured heading, yaw
  rate, GPS velocity and heel and the reference ``gamma_r``/``omega_r``. Between planner
  calls the reference is extrapolated along its rate, ``gamma_r(t) = gamma_r + omega_r (t -
  t_plan)``, so the feed-forward ``omega_r`` is consistent with the reference the controller
  sees. It records one row per control step with the columns of
  :data:`~sailopt.control.export.CSV_LOG_COLUMNS` (what the exported ``controller_demo``
  replays) plus :data:`LOG_EXTRA_COLUMNS`.
* :func:`run_scenario` reproduces §IV: Fig. 6 (course vs heading control, crosstrack error on
  a 5 km leg) and Fig. 7 (the same with noisy velocity: switching, pure course and heading
  controllers).
* :func:`run_mission` runs the whole chain on a forecast: :func:`~sailopt.routing.planner.plan_route`
  gives the waypoints, which are projected to a local NWU frame
  (:class:`~sailopt.geo.LocalProjection` + :func:`~sailopt.frames.enu_to_nwu`), and the boat
  sails them in the forecast's time-varying wind (:class:`~sailopt.sim.environment.ForecastWind`).

True wind. The planner needs the true wind; the boat measures the apparent wind (vane at the
mast, :attr:`sailopt.dynamics.BoatParams.mast_x_m` forward of G) and its GPS velocity, so the
controller estimates ``w = a + v_mast`` in the body frame (:func:`true_wind_estimate`), as a
real boat does. The estimate carries the velocity noise.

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
* No tacking corridor (:data:`PIPELINE_LOCAL_PARAMS` with ``corridor_half_width_m=None``): the reference is
  the potential field's minimiser, i.e. the live bearing to the waypoint on a reach, as in the
  paper (a 50 m corridor would cap the heading controller's crosstrack and hide the effect).
* Gains: :data:`PIPELINE_GAINS` (three changes from the defaults, justified there) with J33 and
  σ_r of the simulated boat and ``dt`` = the control period; only ``v_crit`` differs between
  controllers (:data:`SCENARIO_CONTROLLERS`). The switching controller of Fig. 7 uses
  V_crit = :data:`SWITCHING_VCRIT_FRACTION` x the polar speed sailed on the leg (at the beat
  or run angle when the waypoint lies in a no-go zone; 0.82 m/s in the default set-up), not
  the paper's 1.3 m/s: our boat sails 1.27 m/s at TWA 75° in 4 m/s of wind, so with 1.3 m/s
  it hardly leaves heading control (``vcrit_ms=1.3`` ends with a -2.9° course error against
  the heading controller's -4.4°). Scaling with the cruising speed keeps the boat below V_crit
  during the first seconds (the low-speed phase where the velocity's direction is noise) and
  fully in course control at cruise (the blend, λ = 10 s/m, is 88 % course 0.2 m/s above
  V_crit). With the paper's blend the switching controller's early rudder is not calmer than
  pure course control on close reaches from 5-6 m/s of wind; the lagged blend of
  :data:`PIPELINE_GAINS` (``tau_blend``) makes it so from 3 to 8 m/s (README, "Reproducing the
  paper", which gives the measured cause and table).
* Metrics: ``max_crosstrack_m`` is the largest distance of the true track from the line start
  -> waypoint; ``final_*_err_deg`` are the mean of ``course - gamma_r`` and ``psi - gamma_r``
  (true course and heading) over :data:`FINAL_WINDOW_S` before :data:`TRANSIENT_S` (near the
  end of Fig. 7's time axis; by then every controller is steady, while near the waypoint the
  live bearing turns fast); ``rudder_tv_first5s_rad`` is the total variation of the applied
  rudder over t < 5 s.

Beating. The boat tacks through the wind in 5-9 s at 3-6 m/s of true wind when the planner
switches ``gamma_r`` to the other tack (``tests/test_pipeline.py``), and a waypoint dead
upwind is reached by tacking inside the planner's corridor. (Before the hull's linear surge and
yaw damping were removed from the boat parameters, see ``data/robotic_sailboat_params.toml``,
every tack stopped head to wind in irons.) The polar's beat angle is a *heading* angle, while
the course controller tracks the *course*, which is the heading plus the leeway (6-9° close
hauled): :data:`PIPELINE_LOCAL_PARAMS` widens the planner's no-go margin by that much, or the
controller pinches up to a heading 8-10° inside the beat angle, where the boat is slow and
makes 2x the leeway (measured in 6 m/s of wind: 1.9x the polar's upwind time instead of 1.3x).
"""

from __future__ import annotations

import dataclasses
import logging
import math
import os
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from sailopt.boat import Polar, robotic_sailboat_polar
from sailopt.control import (
    CSV_LOG_COLUMNS,
    CompiledController,
    ControllerGains,
    ControlStatus,
    write_control_log,
)
from sailopt.dynamics import BoatParams
from sailopt.errors import SailoptError
from sailopt.fileio import OutputGroup, atomic_path
from sailopt.frames import compass_to_yaw, enu_to_nwu, nwu_to_enu
from sailopt.geo import LocalProjection
from sailopt.local.potential_field import LocalPlannerParams, PotentialFieldPlanner
from sailopt.sim.environment import ForecastWind, UniformWind, WindProvider
from sailopt.sim.sensors import FaultySensors, Measurement, SensorNoise, Sensors
from sailopt.sim.simulator import Simulator
from sailopt.timeutil import format_utc
from sailopt.units import ms_to_kn, wrap_pi

__all__ = [
    "DEFAULT_WAYPOINT_BEARING_DEG",
    "FINAL_WINDOW_S",
    "LOG_EXTRA_COLUMNS",
    "PIPELINE_GAINS",
    "PIPELINE_LOCAL_PARAMS",
    "SCENARIO_CONTROLLERS",
    "SWITCHING_VCRIT_FRACTION",
    "TRANSIENT_S",
    "ControllerRun",
    "GuidedController",
    "HeldWind",
    "LegStats",
    "MissionResult",
    "PipelineError",
    "ScenarioResult",
    "plot_mission",
    "plot_scenario",
    "run_mission",
    "run_scenario",
    "sailed_polar_speed_ms",
    "true_wind_estimate",
    "write_track_gpx",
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

LOG_EXTRA_COLUMNS: tuple[str, ...] = (
    "x",
    "y",
    "speed",
    "crosstrack",
    "waypoint_index",
    "mode_code",
    "gamma",
    "gamma_tilde",
    "chi",
    "c_hat",
    "lyapunov_v2",
    "status",
    "delta_s",
)
"""Columns of the control log beyond :data:`CSV_LOG_COLUMNS`: measured position (m, NWU) and
speed (m/s), the planner's crosstrack (m), waypoint index and mode (:data:`MODE_CODES`), the
controller's γ, γ̃ (rad), χ, ĉ (rad/s²), V_2, status bits, and the sheet command (rad)."""

MODE_CODES: Mapping[str, int] = {
    "direct": 0, "beat": 1, "run": 2, "corridor": 3, "avoid": 4, "tack": 5, "gybe": 6, "reached": 7, "hold": 8,
}
"""Numeric code of each :class:`~sailopt.local.potential_field.LocalCommand` mode in the log."""


class PipelineError(SailoptError, ValueError):
    """Invalid arguments to a pipeline function (unknown scenario or controller, bad period...)."""


def true_wind_estimate(measurement: Measurement, vane_x_m: float = 0.0) -> tuple[float, float]:
    """True wind (NWU, m/s, where the air goes) from the measured apparent wind and velocity.

    The vane measures the apparent wind ``a`` at the mast, ``vane_x_m`` forward of G, with the
    convention of :func:`sailopt.frames.apparent_wind_body` (``awa`` positive over starboard,
    ``a = (-aws cos awa, aws sin awa)`` in body axes). The true wind is ``a`` plus the velocity
    of the mast, ``(V_long, V_lat + omega vane_x_m)``, rotated to NWU.

    Parameters
    ----------
    measurement : Measurement
        Sensor reading.
    vane_x_m : float
        Position of the vane forward of the centre of mass, m.

    Returns
    -------
    tuple of float
        ``(w_x, w_y)``, m/s.
    """
    m = measurement
    c, s = math.cos(m.psi_rad), math.sin(m.psi_rad)
    v_long = c * m.vx_ms + s * m.vy_ms
    v_lat = -s * m.vx_ms + c * m.vy_ms + m.omega_rads * vane_x_m
    wb_x = -m.aws_ms * math.cos(m.awa_rad) + v_long
    wb_y = m.aws_ms * math.sin(m.awa_rad) + v_lat
    return c * wb_x - s * wb_y, s * wb_x + c * wb_y


class GuidedController:
    """Local planner + compiled course controller, as the simulator's controller.

    Parameters
    ----------
    planner : PotentialFieldPlanner
        Local planner over the waypoints (NWU metres).
    controller : CompiledController
        The course controller's generated C code; its ``gains.dt`` must equal the simulator's
        control period.
    planner_period_s : float
        Period of the local planner, s (> 0; rounded to whole control periods by the call
        times). Default 1 s. Between calls ``gamma_r`` is extrapolated along ``omega_r``.
    vane_x_m : float
        Position of the wind vane forward of G, m, for :func:`true_wind_estimate`.
    record : bool
        Keep one log row per control step (:attr:`rows`).

    A bad measurement (not finite, or beyond the plausibility limits of the planner and of the
    controller's gains) holds the planner's last direction and gives a neutral rudder for that
    control period; :attr:`invalid_samples` and ``planner.held_samples`` count them.

    Raises
    ------
    PipelineError
        If ``controller`` is not a :class:`CompiledController` or the period is not positive.
    """

    def __init__(
        self,
        planner: PotentialFieldPlanner,
        controller: CompiledController,
        *,
        planner_period_s: float = 1.0,
        vane_x_m: float = 0.0,
        record: bool = True,
    ) -> None:
        if not isinstance(controller, CompiledController):
            raise PipelineError(f"controller must be a CompiledController, got {type(controller).__name__}")
        if not (math.isfinite(planner_period_s) and planner_period_s > 0):
            raise PipelineError(f"planner_period_s must be finite and > 0, got {planner_period_s}")
        self.planner = planner
        self.controller = controller
        self.planner_period_s = float(planner_period_s)
        self.vane_x_m = float(vane_x_m)
        self.record = record
        self.rows: list[dict[str, float]] = []
        self.invalid_samples = 0
        """Control periods whose measurement the controller rejected (``INVALID_INPUT``)."""
        self._t_plan = -math.inf
        self._command: Any = None
        self._eps_t = 1e-9 * max(1.0, self.planner_period_s)

    @property
    def reached(self) -> bool:
        """Whether the planner has reached its last waypoint."""
        return self.planner.reached

    def stop(self, t_s: float, state: np.ndarray) -> bool:
        """``Simulator.run(stop=...)`` callback: end the run once the last waypoint is reached."""
        return self.planner.reached

    def step(self, t_s: float, measurement: Measurement) -> tuple[float, float]:
        """Rudder (rad) and sheet (rad) for one control period (the simulator's protocol)."""
        m = measurement
        if self._command is None or t_s - self._t_plan >= self.planner_period_s - self._eps_t:
            wind = true_wind_estimate(m, self.vane_x_m)
            self._command = self.planner.step(t_s, m.x_m, m.y_m, m.psi_rad, wind[0], wind[1],
                                              velocity_nwu=(m.vx_ms, m.vy_ms))
            self._t_plan = t_s
        cmd = self._command
        gamma_r = math.remainder(cmd.gamma_r_rad + cmd.omega_r_rad_s * (t_s - self._t_plan), math.tau)
        inputs = {
            "t": t_s,
            "psi": m.psi_rad,
            "omega": m.omega_rads,
            "v_north": m.vx_ms,
            "v_west": m.vy_ms,
            "phi": m.heel_rad,
            "gamma_r": gamma_r,
            "omega_r": cmd.omega_r_rad_s,
        }
        delta_r, status, diag = self.controller.step(inputs)
        if status & ControlStatus.INVALID_INPUT:
            self.invalid_samples += 1
        if self.record:
            inputs.update(
                delta_r=delta_r,
                x=m.x_m,
                y=m.y_m,
                speed=m.speed_ms,
                crosstrack=cmd.crosstrack_m,
                waypoint_index=float(cmd.waypoint_index),
                mode_code=float(MODE_CODES.get(cmd.mode, -1)),
                gamma=diag["gamma"],
                gamma_tilde=diag["gamma_tilde"],
                chi=diag["chi"],
                c_hat=diag["c_hat"],
                lyapunov_v2=diag["lyapunov_v2"],
                status=float(int(status)),
                delta_s=cmd.sail_angle_rad,
            )
            self.rows.append(inputs)
        return delta_r, cmd.sail_angle_rad

    def log_array(self) -> dict[str, np.ndarray]:
        """The recorded rows as arrays by column (:data:`CSV_LOG_COLUMNS` + :data:`LOG_EXTRA_COLUMNS`)."""
        columns = (*CSV_LOG_COLUMNS, *LOG_EXTRA_COLUMNS)
        return {c: np.array([row[c] for row in self.rows], dtype=float) for c in columns}

    def write_log(self, path: str | os.PathLike[str]) -> Path:
        """Write the recorded rows as a control-log CSV (replayable by ``controller_demo``)."""
        return write_control_log(path, self.rows, extra_columns=LOG_EXTRA_COLUMNS)


class HeldWind:
    """A wind provider sampled only every ``hold_s`` seconds (held in between).

    Sampling a forecast costs ~0.2 ms; the forecast's 0.25° / 3 h resolution makes a 10 s hold
    (20 m at 2 m/s) invisible.

    Parameters
    ----------
    provider : WindProvider
        The wind to sample.
    hold_s : float
        Hold time, s (> 0).
    """

    def __init__(self, provider: WindProvider, hold_s: float) -> None:
        if not (math.isfinite(hold_s) and hold_s > 0):
            raise PipelineError(f"hold_s must be finite and > 0, got {hold_s}")
        self.provider = provider
        self.hold_s = float(hold_s)
        self._t_next = -math.inf
        self._value = (0.0, 0.0)

    def true_wind_nwu(self, t_s: float, x_m: float, y_m: float) -> tuple[float, float]:
        """True wind in NWU (m/s), re-sampled when ``hold_s`` has elapsed since the last sample."""
        if t_s >= self._t_next:
            self._value = self.provider.true_wind_nwu(t_s, x_m, y_m)
            self._t_next = t_s + self.hold_s
        return self._value


PIPELINE_GAINS = ControllerGains(delta_max=math.radians(20.0), tau_dv=1.0, tau_blend=5.0)
"""Default gains of the closed loop: :class:`ControllerGains` defaults except

* ``delta_max`` = 20°: eq. (3)'s ``sin 2 delta_r`` holds to 3 % up to 20° on the simulated
  rudder, whose flow stalls at 40° angle of attack. A boat gathering way from rest drifts at
  20-25° (course vs heading at 0.3 m/s), which adds to the rudder angle: with the default 35°
  the rudder stalls, the boat rounds up into irons and never leaves them (measured at TWA 60°
  and 75° in 4 m/s of wind); with 20° it bears away and accelerates.
* ``tau_dv`` = 1 s: with Fig. 7's 0.02 m/s velocity noise the default 0.5 s filter leaves a
  9-12° standard deviation of rudder noise on the course controllers at cruise (and their drag
  costs 10-20 % of speed); 1 s halves it (4.6-5.1°) for 1 s of lag on V̇.
* ``tau_blend`` = 5 s (not in the paper, whose law is ``tau_blend = 0``): the blend weight rises
  towards sig(V_long − V_crit) with this time constant and drops with it at once. With the
  paper's instantaneous blend, a boat gathering way passes V_crit within a second, and the
  blend's feed-forward ω_γ turns the reference by the drift angle (12-16°) in that second: a
  full rudder swing, more rudder travel than pure course control's noise in 5-8 m/s of wind.
  5 s is just above the yaw loop's settling time (~4.3 s, poles at -0.94 ± 0.67j s⁻¹), so the
  reference moves no faster than the loop follows (README, "Reproducing the paper").

J33, σ_r, ``dt`` and V_crit are always set from the boat, the control period and the scenario."""


PIPELINE_LOCAL_PARAMS = LocalPlannerParams(no_go_margin_rad=math.radians(10.0))
"""Default local planner settings of :func:`run_mission`: the defaults (50 m tacking corridor)
with the no-go margin widened from 2° to 10°: the 2° wind-vane error plus the 6-9° of leeway
close hauled (``tests/test_steady.py``), because the planner's ``gamma_r`` is a course for the
course controller and the polar's beat angle a heading (module docstring, *Beating*)."""


def _gains_for(params: BoatParams, control_period_s: float, v_crit: float,
               gains: ControllerGains | None) -> ControllerGains:
    base = gains if gains is not None else PIPELINE_GAINS
    return dataclasses.replace(base, j33=params.j33, sigma_r=params.sigma_r, dt=control_period_s, v_crit=v_crit)


def _sensors(noise_ms: float, seed: int, faults: Mapping[float, Mapping[str, float]] | None) -> Sensors:
    """GPS velocity noise of ``noise_ms`` (m/s), with ``faults`` injected when given."""
    noise = SensorNoise(velocity_ms=noise_ms)
    return FaultySensors(faults, noise, seed) if faults else Sensors(noise, seed)


def _json_vcrit(v: float) -> float:
    return JSON_INF_VCRIT if v == math.inf else float(v)


@dataclass(frozen=True, eq=False)
class ControllerRun:
    """One controller's run of a scenario.

    Attributes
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
        """JSON-ready metrics (V_crit = inf written as :data:`JSON_INF_VCRIT`)."""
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

    Attributes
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
        """JSON-ready: the set-up and ``controllers``: name -> :meth:`ControllerRun.to_dict`."""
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


def _crosstrack(x: np.ndarray, y: np.ndarray, start: np.ndarray, end: np.ndarray) -> np.ndarray:
    """Signed distance (m, positive left) of points from the line start -> end."""
    leg = end - start
    normal = np.array([-leg[1], leg[0]]) / math.hypot(*leg)
    return (x - start[0]) * normal[0] + (y - start[1]) * normal[1]


def _attach_log(ds: xr.Dataset, log: Mapping[str, np.ndarray]) -> xr.Dataset:
    """Add the control log columns (``log_<name>``) on ``control_time``."""
    n = ds.sizes["control_time"]
    data = {f"log_{k}": ("control_time", v[:n]) for k, v in log.items() if k != "t"}
    return ds.assign(data)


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
    xte = _crosstrack(ds["x"].values, ds["y"].values, np.zeros(2), waypoint)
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
        raise PipelineError(
            f"unknown controller(s) {', '.join(unknown) or '(none)'} for {scenario} "
            f"(known: {', '.join(known)}, or all)"
        )
    return names


def sailed_polar_speed_ms(polar: Polar, tws_ms: float, twa_deg: float) -> float:
    """Polar speed at the true wind angle the boat sails towards a waypoint at ``twa_deg``, m/s.

    Inside a no-go zone the boat beats (runs) at the polar's best-VMG angle, so the speed is
    taken there: |TWA| clipped into [beat angle, run angle] at ``tws_ms`` (m/s).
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

    Raises
    ------
    PipelineError
        Unknown scenario or controller, or invalid distances and speeds.
    """
    if name not in SCENARIO_CONTROLLERS:
        raise PipelineError(f"unknown scenario {name!r} (known: {', '.join(SCENARIO_CONTROLLERS)})")
    names = _resolve_controllers(name, controllers)
    for label, value in (("wind_speed_ms", wind_speed_ms), ("distance_m", distance_m)):
        if not (math.isfinite(value) and value > 0):
            raise PipelineError(f"{label} must be finite and > 0, got {value}")
    if vcrit_ms is not None and (math.isnan(vcrit_ms) or vcrit_ms == -math.inf):
        raise PipelineError(f"vcrit_ms must be a number or +inf, got {vcrit_ms}")
    params = params if params is not None else BoatParams.robotic_sailboat()
    polar = polar if polar is not None else robotic_sailboat_polar()
    noise = SCENARIO_NOISE_MS[name] if noise_ms is None else float(noise_ms)
    duration = 3.0 * distance_m if max_duration_s is None else float(max_duration_s)
    yaw = float(compass_to_yaw(waypoint_bearing_deg))
    waypoint = np.array([distance_m * math.cos(yaw), distance_m * math.sin(yaw)])
    wind = UniformWind(wind_speed_ms, wind_from_deg)
    twa = float(np.degrees(wrap_pi(math.radians(wind_from_deg - waypoint_bearing_deg))))
    local = dataclasses.replace(PIPELINE_LOCAL_PARAMS, corridor_half_width_m=None)
    if log_dir is not None:
        Path(log_dir).mkdir(parents=True, exist_ok=True)
    runs: dict[str, ControllerRun] = {}
    for controller_name in names:
        v_crit = SCENARIO_CONTROLLERS[name][controller_name] if vcrit_ms is None else float(vcrit_ms)
        if v_crit is None:
            v_crit = SWITCHING_VCRIT_FRACTION * sailed_polar_speed_ms(polar, wind_speed_ms, twa)
        run_gains = _gains_for(params, control_period_s, v_crit, gains)
        guided = GuidedController(
            PotentialFieldPlanner(polar, local, [waypoint]),
            CompiledController(run_gains),
            planner_period_s=planner_period_s,
            vane_x_m=params.mast_x_m,
        )
        sensors = _sensors(noise, seed, sensor_faults)
        sim = Simulator(params, wind, guided, dt_s=dt_s, control_period_s=control_period_s, sensors=sensors)
        ds = sim.run([0.0, 0.0, yaw, 0.0, 0.0, 0.0], duration, stop=guided.stop)
        ds = _attach_log(ds, guided.log_array())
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


def _save_figure(fig: Any, path: str | os.PathLike[str]) -> Path:
    """Save a matplotlib Figure atomically (format from the suffix); returns the path."""
    path = Path(path)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110)
    return path


def plot_scenario(result: ScenarioResult, path: str | os.PathLike[str]) -> Path:
    """Draw a scenario like the paper's Figs. 6 and 7 and save it (format from the suffix).

    Panels: the trajectories (east/north, with the line to the waypoint), and over the first
    ``2 TRANSIENT_S`` seconds the course error, the heading error (both against ``gamma_r``)
    and the rudder angle of every controller.

    Parameters
    ----------
    result : ScenarioResult
        Output of :func:`run_scenario`.
    path : path-like
        Image file (``.png``, ``.pdf``, ``.svg``...).

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(13.0, 8.0))
    FigureCanvasAgg(fig)
    grid = fig.add_gridspec(3, 2, width_ratios=(1.0, 1.3))
    track = fig.add_subplot(grid[:, 0])
    ax_course, ax_heading, ax_rudder = (fig.add_subplot(grid[i, 1]) for i in range(3))
    we, wn = nwu_to_enu(*result.waypoint_nwu)
    track.plot([0.0, float(we)], [0.0, float(wn)], "k--", lw=0.8, label="line to waypoint")
    track.plot([float(we)], [float(wn)], "k*", ms=10)
    horizon = 2.0 * TRANSIENT_S
    for run in result.runs.values():
        ds = run.dataset
        east, north = nwu_to_enu(ds["x"].values, ds["y"].values)
        track.plot(east, north, label=f"{run.name} (max xte {run.max_crosstrack_m:.0f} m)")
        sub = round(ds.attrs["control_period_s"] / ds.attrs["dt_s"])
        t_c = ds["control_time"].values
        keep = t_c <= horizon
        idx = np.arange(t_c.size)[keep] * sub
        gamma_r = ds["log_gamma_r"].values[keep]
        ax_course.plot(t_c[keep], np.degrees(wrap_pi(ds["course"].values[idx] - gamma_r)), lw=0.9, label=run.name)
        ax_heading.plot(t_c[keep], np.degrees(wrap_pi(ds["psi"].values[idx] - gamma_r)), lw=0.9, label=run.name)
        ax_rudder.plot(t_c[keep], np.degrees(ds["log_delta_r"].values[keep]), lw=0.9, label=run.name)
    track.set_xlabel("east (m)")
    track.set_ylabel("north (m)")
    track.set_aspect("equal", adjustable="datalim")
    track.legend(fontsize=8)
    track.set_title(
        f"{result.scenario}: wind {result.wind_speed_ms:g} m/s from {result.wind_from_deg:g}°, "
        f"waypoint {result.distance_m:g} m at {result.waypoint_bearing_deg:g}° (TWA {result.twa_deg:.0f}°)",
        fontsize=9,
    )
    for ax, label in ((ax_course, "course − γ_r (deg)"), (ax_heading, "heading − γ_r (deg)"),
                      (ax_rudder, "rudder δ_r (deg)")):
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
        ax.axvline(RUDDER_TV_WINDOW_S, color="grey", lw=0.6, ls=":")
    ax_course.set_ylim(-15.0, 15.0)
    ax_heading.set_ylim(-15.0, 15.0)
    ax_course.legend(fontsize=8, loc="upper right")
    ax_rudder.set_xlabel("time (s)")
    fig.tight_layout()
    return _save_figure(fig, path)


@dataclass(frozen=True)
class LegStats:
    """Planned and sailed figures of one leg of a mission.

    Attributes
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
        """JSON-ready dict of the fields."""
        return dataclasses.asdict(self)


@dataclass(frozen=True, eq=False)
class MissionResult:
    """Result of :func:`run_mission`.

    Attributes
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
        """JSON-ready summary (times as ISO 8601 UTC, paths as strings)."""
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


def write_track_gpx(path: str | os.PathLike[str], lat: np.ndarray, lon: np.ndarray, time: np.ndarray,
                    name: str = "sailopt sailed track") -> Path:
    """Write a sailed track as a GPX 1.1 ``<trk>`` (one ``<trkpt>`` per point, atomically).

    Parameters
    ----------
    path : path-like
        Destination ``.gpx``.
    lat, lon : np.ndarray
        Positions, degrees (longitudes written in [-180, 180)).
    time : np.ndarray of datetime64
        UTC time of each point.
    name : str
        Track name.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    ns = "http://www.topografix.com/GPX/1/1"
    ET.register_namespace("", ns)
    root = ET.Element(f"{{{ns}}}gpx", {"version": "1.1", "creator": "sailopt"})
    trk = ET.SubElement(root, f"{{{ns}}}trk")
    ET.SubElement(trk, f"{{{ns}}}name").text = name
    seg = ET.SubElement(trk, f"{{{ns}}}trkseg")
    for la, lo, t in zip(np.asarray(lat, float), np.asarray(lon, float), np.asarray(time), strict=True):
        pt = ET.SubElement(seg, f"{{{ns}}}trkpt", {"lat": f"{la:.7f}", "lon": f"{(lo + 180.0) % 360.0 - 180.0:.7f}"})
        ET.SubElement(pt, f"{{{ns}}}time").text = format_utc(t)
    path = Path(path)
    with atomic_path(path) as tmp:
        ET.ElementTree(root).write(tmp, encoding="utf-8", xml_declaration=True)
    return path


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
            xte = np.abs(_crosstrack(x[on], y[on], waypoints[i], waypoints[i + 1]))
            worst, rms = float(xte.max()), float(math.sqrt(np.mean(xte**2)))
        else:
            worst = rms = 0.0
        legs.append(LegStats(i, float(planned[i]), float(np.count_nonzero(on) * period), length, worst, rms))
    return tuple(legs)


def plot_mission(result: MissionResult, path: str | os.PathLike[str]) -> Path:
    """Draw the planned route against the sailed track, the crosstrack error and the speeds.

    Parameters
    ----------
    result : MissionResult
        Output of :func:`run_mission`.
    path : path-like
        Image file (format from the suffix).

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    ds = result.dataset
    fig = Figure(figsize=(13.0, 6.5))
    FigureCanvasAgg(fig)
    grid = fig.add_gridspec(2, 2, width_ratios=(1.0, 1.3))
    ax_map = fig.add_subplot(grid[:, 0])
    ax_xte = fig.add_subplot(grid[0, 1])
    ax_speed = fig.add_subplot(grid[1, 1], sharex=ax_xte)
    route = result.route
    ax_map.plot(route.lon, route.lat, "o--", color="k", ms=4, lw=0.8, label="planned route")
    ax_map.plot(result.track_lon, result.track_lat, color="C0", lw=1.0, label="sailed track")
    ax_map.set_aspect(1.0 / math.cos(math.radians(float(np.mean(route.lat)))), adjustable="datalim")
    ax_map.set_xlabel("longitude (°)")
    ax_map.set_ylabel("latitude (°)")
    ax_map.legend(fontsize=8)
    ax_map.set_title(
        f"planned {result.planned_duration_s / 3600:.2f} h, sailed {result.sailed_duration_s / 3600:.2f} h"
        f"{'' if result.reached else ' (not reached)'}",
        fontsize=9,
    )
    t_h = ds["control_time"].values / 3600.0
    ax_xte.plot(t_h, ds["log_crosstrack"].values, lw=0.8)
    ax_xte.set_ylabel("crosstrack (m)")
    ax_speed.plot(ds["time"].values / 3600.0, ds["speed"].values, lw=0.6, label="boat speed")
    ax_speed.plot(ds["time"].values / 3600.0, np.hypot(ds["wind_x"].values, ds["wind_y"].values), lw=0.8,
                  label="true wind speed")
    ax_speed.set_ylabel("m/s")
    ax_speed.set_xlabel("time since departure (h)")
    ax_speed.legend(fontsize=8)
    for ax in (ax_xte, ax_speed):
        ax.grid(True, alpha=0.3)
    fig.tight_layout()
    return _save_figure(fig, path)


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
    nodes: int = 1000,
    seed: int = 0,
    gains: ControllerGains | None = None,
    vcrit_ms: float = 0.7,
    noise_ms: float = 0.0,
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
    nodes, seed : int
        Roadmap size and sampler seed of :func:`~sailopt.routing.planner.plan_route`.
    gains : ControllerGains, optional
        Base controller gains (default :data:`PIPELINE_GAINS`).
    vcrit_ms : float
        V_crit of the course controller, m/s (default the switching controller's 0.7).
    noise_ms : float
        GPS velocity noise standard deviation, m/s.
    local_params : LocalPlannerParams, optional
        Local planner settings (default :data:`PIPELINE_LOCAL_PARAMS`: 50 m tacking corridor,
        10° no-go margin).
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

    Raises
    ------
    PipelineError
        On an invalid factor or interval.
    sailopt.errors.NoRouteError, sailopt.errors.OutOfDomainError
        From routing, or when the boat leaves the forecast.
    """
    from sailopt.plotting_route import plot_route_map
    from sailopt.routing.export import write_gpx
    from sailopt.routing.planner import plan_route

    if not (math.isfinite(time_limit_factor) and time_limit_factor > 1.0):
        raise PipelineError(f"time_limit_factor must be > 1, got {time_limit_factor}")
    if not (math.isfinite(gpx_interval_s) and gpx_interval_s > 0):
        raise PipelineError(f"gpx_interval_s must be > 0, got {gpx_interval_s}")
    params = params if params is not None else BoatParams.robotic_sailboat()
    plan = plan_route(wind_field, polar, [tuple(start), *map(tuple, via), tuple(goal)], depart, nodes=nodes, seed=seed)
    route = plan.route
    lat0, lon0 = float(route.lat[0]), float(route.lon[0])
    projection = LocalProjection(lat0, lon0)
    east, north = projection.forward(route.lat, route.lon)
    wx, wy = enu_to_nwu(east, north)
    waypoints = np.stack([wx, wy], axis=1)
    planned = float(route.duration_s)
    logger.info("route: %d waypoints, %.1f km, %.2f h", route.n_waypoints, route.distance_m / 1e3, planned / 3600)

    local = local_params if local_params is not None else PIPELINE_LOCAL_PARAMS
    guided = GuidedController(
        PotentialFieldPlanner(polar, local, waypoints[1:]),
        CompiledController(_gains_for(params, control_period_s, float(vcrit_ms), gains)),
        planner_period_s=planner_period_s,
        vane_x_m=params.mast_x_m,
    )
    wind = HeldWind(ForecastWind(wind_field, lat0, lon0, route.depart), wind_hold_s)
    first_leg = waypoints[1] - waypoints[0]
    yaw0 = math.atan2(first_leg[1], first_leg[0])
    sim = Simulator(params, wind, guided, dt_s=dt_s, control_period_s=control_period_s,
                    sensors=_sensors(noise_ms, seed, sensor_faults))
    ds = sim.run([0.0, 0.0, yaw0, 0.0, 0.0, 0.0], time_limit_factor * planned, stop=guided.stop)
    ds = _attach_log(ds, guided.log_array())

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
            with OutputGroup() as outputs:  # all five files, or none
                write_gpx(route, outputs.path(out / "route.gpx"))
                write_track_gpx(outputs.path(out / "track.gpx"), track_lat[keep], track_lon[keep], track_time[keep])
                guided.write_log(outputs.path(out / "control_log.csv"))
                plot_mission(result, outputs.path(out / "mission.png"))
                plot_route_map(route, outputs.path(out / "route_map.png"), wind=wind_field, graph=plan.roadmap.graph)
        except BaseException:
            if created:
                out.rmdir()
            raise
        result.files.update(zip(("route_gpx", "track_gpx", "control_log", "plot", "route_map"), outputs.targets,
                                strict=True))
    return result
