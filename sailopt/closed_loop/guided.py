"""The guided controller: the potential-field local planner feeding the compiled C course controller.

:class:`GuidedController` implements the simulator's controller protocol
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

True wind. The planner needs the true wind; the boat measures the apparent wind (vane at the
mast, :attr:`sailopt.dynamics.BoatParams.mast_x_m` forward of G) and its GPS velocity, so the
controller estimates ``w = a + v_mast`` in the body frame (:func:`true_wind_estimate`), as a
real boat does. The estimate carries the velocity noise.

Beating. The boat tacks through the wind in 5-9 s at 3-6 m/s of true wind when the planner
switches ``gamma_r`` to the other tack (``tests/test_closed_loop.py``), and a waypoint dead
upwind is reached by tacking inside the planner's corridor. (Before the hull's linear surge and
yaw damping were removed from the boat parameters, see ``data/robotic_sailboat_params.toml``,
every tack stopped head to wind in irons.) The polar's beat angle is a *heading* angle, while
the course controller tracks the *course*, which is the heading plus the leeway (6-9° close
hauled): :data:`CLOSED_LOOP_PLANNER_PARAMS` widens the planner's no-go margin by that much, or the
controller pinches up to a heading 8-10° inside the beat angle, where the boat is slow and
makes 2x the leeway (measured in 6 m/s of wind: 1.9x the polar's upwind time instead of 1.3x).

The closed-loop planner settings (:data:`CLOSED_LOOP_PLANNER_PARAMS`) and the
helpers shared by :mod:`sailopt.closed_loop.scenarios` and :mod:`sailopt.closed_loop.mission`
(:func:`closed_loop_gains`, :func:`closed_loop_sensors`, :func:`attach_control_log`,
:func:`crosstrack_m`) live here too.
"""

from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from sailopt.control import (
    CSV_LOG_COLUMNS,
    CompiledController,
    ControllerGains,
    ControlStatus,
    write_control_log,
)
from sailopt.dynamics import BoatParams
from sailopt.errors import SailoptError
from sailopt.local.potential_field import LocalPlannerParams, PotentialFieldPlanner
from sailopt.sim.environment import CurrentProvider, WindProvider
from sailopt.sim.sensors import FaultySensors, Measurement, SensorNoise, Sensors

__all__ = [
    "CLOSED_LOOP_PLANNER_PARAMS",
    "LOG_EXTRA_COLUMNS",
    "MODE_CODES",
    "ClosedLoopError",
    "GuidedController",
    "HeldCurrent",
    "HeldWind",
    "attach_control_log",
    "closed_loop_gains",
    "closed_loop_sensors",
    "crosstrack_m",
    "true_wind_estimate",
]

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


class ClosedLoopError(SailoptError, ValueError):
    """Invalid arguments to a closed-loop function (unknown scenario or controller, bad period...)."""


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

    A bad measurement (not finite, or beyond the plausibility limits of the planner and of the
    controller's gains) holds the planner's last direction and gives a neutral rudder for that
    control period; :attr:`invalid_samples` and ``planner.held_samples`` count them.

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
    current : CurrentProvider, optional
        The current the planner reckons with (e.g. a forecast's, :class:`HeldCurrent`), sampled
        at each planner call: ``gamma_r`` is then a course over ground whose heading keeps out
        of the no-go zones of the wind over the water.

    Raises
    ------
    ClosedLoopError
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
        current: CurrentProvider | None = None,
    ) -> None:
        if not isinstance(controller, CompiledController):
            raise ClosedLoopError(f"controller must be a CompiledController, got {type(controller).__name__}")
        if not (math.isfinite(planner_period_s) and planner_period_s > 0):
            raise ClosedLoopError(f"planner_period_s must be finite and > 0, got {planner_period_s}")
        self.planner = planner
        self.controller = controller
        self.planner_period_s = float(planner_period_s)
        self.vane_x_m = float(vane_x_m)
        self.record = record
        self.current = current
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
        """``Simulator.run(stop=...)`` callback: end the run once the last waypoint is reached.

        Parameters
        ----------
        t_s : float
            Simulated time, s (unused).
        state : np.ndarray
            Boat state (unused).

        Returns
        -------
        bool
            Whether the planner has reached its last waypoint.
        """
        return self.planner.reached

    def step(self, t_s: float, measurement: Measurement) -> tuple[float, float]:
        """Rudder and sheet commands for one control period (the simulator's protocol).

        Parameters
        ----------
        t_s : float
            Simulated time, s.
        measurement : Measurement
            The sensors' reading at ``t_s``.

        Returns
        -------
        tuple of float
            ``(delta_r, delta_s)``: rudder and sheet angles, rad.
        """
        m = measurement
        if self._command is None or t_s - self._t_plan >= self.planner_period_s - self._eps_t:
            wind = true_wind_estimate(m, self.vane_x_m)
            current = None if self.current is None else self.current.current_nwu(t_s, m.x_m, m.y_m)
            self._command = self.planner.step(t_s, m.x_m, m.y_m, m.psi_rad, wind[0], wind[1],
                                              velocity_nwu=(m.vx_ms, m.vy_ms), current_nwu=current)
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
        """The recorded rows as arrays by column.

        Returns
        -------
        dict of str to np.ndarray
            One float array per column of :data:`CSV_LOG_COLUMNS` and :data:`LOG_EXTRA_COLUMNS`,
            one value per control step.
        """
        columns = (*CSV_LOG_COLUMNS, *LOG_EXTRA_COLUMNS)
        return {c: np.array([row[c] for row in self.rows], dtype=float) for c in columns}

    def write_log(self, path: str | os.PathLike[str]) -> Path:
        """Write the recorded rows as a control-log CSV (replayable by ``controller_demo``).

        Parameters
        ----------
        path : str or os.PathLike
            Destination ``.csv`` (written atomically).

        Returns
        -------
        pathlib.Path
            The written file.
        """
        return write_control_log(path, self.rows, extra_columns=LOG_EXTRA_COLUMNS)


class _Held:
    """A sample of ``sample(t, x, y)`` re-taken only when ``hold_s`` seconds have elapsed since the last one."""

    def __init__(self, sample: Any, hold_s: float) -> None:
        if not (math.isfinite(hold_s) and hold_s > 0):
            raise ClosedLoopError(f"hold_s must be finite and > 0, got {hold_s}")
        self.sample = sample
        self.hold_s = float(hold_s)
        self._t_next = -math.inf
        self._value = (0.0, 0.0)

    def __call__(self, t_s: float, x_m: float, y_m: float) -> tuple[float, float]:
        if t_s >= self._t_next:
            self._value = self.sample(t_s, x_m, y_m)
            self._t_next = t_s + self.hold_s
        return self._value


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
        self.provider = provider
        self._held = _Held(provider.true_wind_nwu, hold_s)
        self.hold_s = self._held.hold_s

    def true_wind_nwu(self, t_s: float, x_m: float, y_m: float) -> tuple[float, float]:
        """True wind in NWU, re-sampled when ``hold_s`` has elapsed since the last sample.

        Parameters
        ----------
        t_s : float
            Simulated time, s.
        x_m, y_m : float
            Position in the local NWU frame, m.

        Returns
        -------
        tuple of float
            ``(w_x, w_y)``, m/s (where the air goes).
        """
        return self._held(t_s, x_m, y_m)


class HeldCurrent:
    """A current provider sampled only every ``hold_s`` seconds (held in between), as :class:`HeldWind`.

    Parameters
    ----------
    provider : CurrentProvider
        The current to sample (e.g. :class:`~sailopt.sim.environment.ForecastCurrent`).
    hold_s : float
        Hold time, s (> 0).
    """

    def __init__(self, provider: CurrentProvider, hold_s: float) -> None:
        self.provider = provider
        self._held = _Held(provider.current_nwu, hold_s)
        self.hold_s = self._held.hold_s

    def current_nwu(self, t_s: float, x_m: float, y_m: float) -> tuple[float, float]:
        """Current in NWU, re-sampled when ``hold_s`` has elapsed since the last sample.

        Parameters
        ----------
        t_s : float
            Simulated time, s.
        x_m, y_m : float
            Position in the local NWU frame, m.

        Returns
        -------
        tuple of float
            ``(c_x, c_y)``, m/s (where the water goes).
        """
        return self._held(t_s, x_m, y_m)


CLOSED_LOOP_PLANNER_PARAMS = LocalPlannerParams(no_go_margin_rad=math.radians(10.0))
"""Local planner settings of the scenarios (:mod:`sailopt.closed_loop.scenarios`), which steer with
the heading polar: the defaults (50 m tacking corridor) with the no-go margin widened from 2° to 10°: the 2° wind-vane error plus
the 6-9° of leeway close hauled (``tests/test_steady.py``), because the planner's ``gamma_r`` is a
course for the course controller and the polar's beat angle a heading (module docstring,
*Beating*). The mission routes and steers with the course polar instead
(:data:`~sailopt.closed_loop.mission.MISSION_PLANNER_PARAMS`)."""


def closed_loop_gains(params: BoatParams, control_period_s: float, v_crit: float,
                      gains: ControllerGains | None = None) -> ControllerGains:
    """The gains a closed-loop run compiles: ``gains`` with the boat's constants, period and V_crit.

    Parameters
    ----------
    params : BoatParams
        The simulated boat; its ``j33`` and ``sigma_r`` are copied.
    control_period_s : float
        Control period, s (the gains' ``dt``).
    v_crit : float
        V_crit, m/s (``math.inf`` for heading control).
    gains : ControllerGains, optional
        Base gains; default ``ControllerGains()``, sailopt's one default set (its fields' docs
        justify each value).

    Returns
    -------
    ControllerGains
        ``gains`` with ``j33``, ``sigma_r``, ``dt`` and ``v_crit`` replaced.
    """
    base = gains if gains is not None else ControllerGains()
    return dataclasses.replace(base, j33=params.j33, sigma_r=params.sigma_r, dt=control_period_s, v_crit=v_crit)


def closed_loop_sensors(noise_ms: float, seed: int,
                        faults: Mapping[float, Mapping[str, float]] | None = None) -> Sensors:
    """Sensors with a GPS velocity noise of ``noise_ms`` (m/s), with ``faults`` injected when given
    (:class:`~sailopt.sim.sensors.FaultySensors`: time, s -> {measurement field: value})."""
    noise = SensorNoise(velocity_ms=noise_ms)
    return FaultySensors(faults, noise, seed) if faults else Sensors(noise, seed)


def attach_control_log(ds: xr.Dataset, log: Mapping[str, np.ndarray]) -> xr.Dataset:
    """Add the control log columns (:meth:`GuidedController.log_array`) as ``log_<name>`` on ``control_time``."""
    n = ds.sizes["control_time"]
    data = {f"log_{k}": ("control_time", v[:n]) for k, v in log.items() if k != "t"}
    return ds.assign(data)


def crosstrack_m(x: np.ndarray, y: np.ndarray, start: np.ndarray, end: np.ndarray) -> np.ndarray:
    """Signed distance (m, positive left) of points ``(x, y)`` (m) from the line ``start -> end``."""
    leg = end - start
    normal = np.array([-leg[1], leg[0]]) / math.hypot(*leg)
    return (x - start[0]) * normal[0] + (y - start[1]) * normal[1]
