"""Fixed-step RK4 simulation of the 3-DOF model with a controller in the loop.

The integrator is generated from the one model :func:`sailopt.dynamics.dynamics_function`:
:func:`rk4_step_function` builds a CasADi function doing the RK4 sub-steps of one control
period (``mapaccum``) and the model outputs the sensors need at its end. For speed that
function is exported with ``CodeGenerator``, compiled into sailopt's one build cache
(:func:`sailopt.cbuild.build_shared_library`: ``$CC``, default ``cc``, into
``$SAILOPT_CACHE_DIR``, else ``$XDG_CACHE_HOME/sailopt``, else ``~/.cache/sailopt``) and called
through ``ctypes``; if it cannot be compiled or loaded (no compiler, say) a warning is logged
and the CasADi function itself is called (same numbers, ~7x slower: ``benchmarks/bench_simulator.py``).

Loop, once per control period ``T_c`` (a multiple of the step ``dt``):

1. the wind provider gives the true wind ``w`` at the boat and the optional current provider the
   current ``c`` (both over ground, held over the period; no provider: ``c = 0``);
2. the sensors measure the state (apparent wind and heel from the model; GPS velocity over
   ground, i.e. the water velocity rotated to NWU plus ``c``);
3. ``controller.step(t, measurement) -> (delta_r, delta_s or None)``; ``None`` sails with the
   simulator's trim law of the measured apparent wind angle; the rudder is clipped to
   ``rudder_max_deg`` and the sheet to ``[0, sail_max_deg]``;
4. ``T_c / dt`` RK4 steps with the inputs held and the wind over the water ``w - c``, then
   ``c tau`` added to the positions of the steps (``tau`` the time since the period's start);
5. an optional ``stop(t, state)`` callback ends the run early (goal reached).

Current. The state's body velocities ``(V_long, V_lat)`` are relative to the water: the hull
forces depend on them, the sail's on the apparent wind, i.e. the wind over the water minus the
boat's water velocity. The model is translation invariant (no force depends on ``X, Y``), so
integrating it in the water's frame (wind ``w - c``) and moving that frame with the water (step
4) is exact for a current held over the period. The positions ``x, y`` are over ground.
"""

from __future__ import annotations

import ctypes
import logging
import math
from collections.abc import Callable
from functools import lru_cache
from typing import Protocol

import casadi as ca
import numpy as np
import xarray as xr
from numpy.typing import ArrayLike

from sailopt.cbuild import build_shared_library
from sailopt.dynamics import (
    BoatParams,
    dynamics_function,
    evaluate_outputs,
    outputs_function,
)
from sailopt.errors import CodegenError
from sailopt.sail_trim import ardupilot_trim
from sailopt.sim.environment import CurrentProvider, WindProvider
from sailopt.sim.sensors import Measurement, SensorNoise, Sensors
from sailopt.units import wrap_pi

__all__ = [
    "TRACE_NAMES",
    "Controller",
    "HeadingHoldController",
    "Simulator",
    "rk4_step_function",
]

logger = logging.getLogger(__name__)


class Controller(Protocol):
    """A controller called once per control period."""

    # A Protocol is not instantiated: the (*args, **kwargs) numpydoc sees is typing's placeholder
    # __init__, not parameters of this class.
    # numpydoc ignore=PR01

    def step(self, t_s: float, measurement: Measurement) -> tuple[float, float | None]:
        """Rudder angle (rad) and sheet angle (rad, or None for the simulator's trim law).

        Parameters
        ----------
        t_s : float
            Simulation time of the control period's start, s.
        measurement : Measurement
            What the sensors report at ``t_s``.

        Returns
        -------
        delta_r : float
            Rudder angle, rad.
        delta_s : float or None
            Sheet (sail) angle, rad; None lets the simulator's sail-trim law choose it.
        """
        ...


class HeadingHoldController:
    """Heading hold: ``delta_r = sat(kp e + ki integral(e) + kd omega)`` with ``e = wrap(psi - psi_ref)``.

    A positive heading error (boat turned counter-clockwise of the reference) gives a positive
    rudder angle, whose moment ``-sigma_r |v|^2 sin 2 delta_r`` turns the boat back (eq. (3)).

    Parameters
    ----------
    heading_rad : float
        Reference yaw, rad (NWU, counter-clockwise from north).
    kp : float
        Proportional gain, rad of rudder per rad of error.
    kd : float
        Yaw-rate gain, rad per rad/s.
    ki : float
        Integral gain, rad per rad s (removes the steady error due to helm balance).
    rudder_max_rad : float
        Saturation, rad.
    sail : float or None
        Sheet angle to command, rad, or None to use the simulator's trim law.
    reverse_astern : bool
        With sternway (measured ``V_long < 0``) the flow reaches the rudder from behind and its
        moment changes sign (eq. (3) with ``V_long < 0``), so the command is reversed, as a
        helmsman does when backing out of irons. Default True.
    """

    def __init__(self, heading_rad: float, kp: float = 1.0, kd: float = 1.5, ki: float = 0.0,
                 rudder_max_rad: float = math.radians(35.0), sail: float | None = None,
                 reverse_astern: bool = True) -> None:
        self.heading_rad = float(heading_rad)
        self.kp, self.kd, self.ki = float(kp), float(kd), float(ki)
        self.rudder_max_rad = float(rudder_max_rad)
        self.sail = sail
        self.reverse_astern = bool(reverse_astern)
        self._integral = 0.0
        self._t_last: float | None = None

    def step(self, t_s: float, measurement: Measurement) -> tuple[float, float | None]:
        """Rudder command (rad) and the configured sheet (rad or None).

        Parameters
        ----------
        t_s : float
            Simulation time, s (the integral term integrates the error over it).
        measurement : Measurement
            The sensors' heading, yaw rate and velocity are used.

        Returns
        -------
        delta_r : float
            Rudder angle, rad, within ±``rudder_max_rad``.
        delta_s : float or None
            The configured ``sail``, rad, or None for the simulator's trim law.
        """
        error = (measurement.psi_rad - self.heading_rad + math.pi) % (2.0 * math.pi) - math.pi
        if self._t_last is not None:
            self._integral += error * (t_s - self._t_last)
        self._t_last = t_s
        command = self.kp * error + self.ki * self._integral + self.kd * measurement.omega_rads
        if self.reverse_astern and measurement.v_long_ms < 0.0:
            command = -command
        return max(-self.rudder_max_rad, min(self.rudder_max_rad, command)), self.sail


TRACE_NAMES = ("awa", "aws", "heel", "boom", "leeway", "course", "speed")
"""Model outputs that :func:`rk4_step_function` returns after every step (rows of ``Y``)."""


@lru_cache(maxsize=16)
def rk4_step_function(dt_s: float, substeps: int) -> ca.Function:
    """CasADi function ``(x, u, p) -> (X, Y)`` doing ``substeps`` RK4 steps of ``dt_s`` with ``u`` held.

    ``X`` (6 x substeps) holds the state after each step and ``Y`` (7 x substeps) the model
    outputs :data:`TRACE_NAMES` at those states (with the same ``u``).
    """
    f = dynamics_function()
    out = outputs_function()
    x = ca.SX.sym("x", 6)
    u = ca.SX.sym("u", 2)
    p = ca.SX.sym("p", f.size1_in(2))
    k1 = f(x, u, p)
    k2 = f(x + 0.5 * dt_s * k1, u, p)
    k3 = f(x + 0.5 * dt_s * k2, u, p)
    k4 = f(x + dt_s * k3, u, p)
    x_next = x + dt_s / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    named = dict(zip(out.name_out(), out(x_next, u, p), strict=True))
    one = ca.Function("rk4_one", [x, u, p], [x_next, ca.vertcat(*(named[k] for k in TRACE_NAMES))])
    states, trace = one.mapaccum("rk4_acc", substeps, [0], [0])(x, u, p)
    expand = ca.Function("rk4_expand", [x, u, p], [states, trace]).expand()
    return ca.Function("sailopt_rk4", [x, u, p], [ca.densify(e) for e in expand(x, u, p)], ["x", "u", "p"],
                       ["X", "Y"])


class _CompiledStep:
    """ctypes wrapper around the C code CasADi generates for :func:`rk4_step_function`."""

    def __init__(self, fun: ca.Function) -> None:
        name = fun.name()
        gen = ca.CodeGenerator(f"{name}.c", {"with_header": False, "casadi_int": "long long int"})
        gen.add(fun)
        lib_path = build_shared_library({f"{name}.c": gen.dump()}, name)
        lib = ctypes.CDLL(str(lib_path))
        self._lib = lib
        sizes = [ctypes.c_longlong() for _ in range(4)]
        getattr(lib, f"{name}_work")(*(ctypes.byref(s) for s in sizes))
        n_arg, n_res, n_iw, n_w = (s.value for s in sizes)
        self._inputs = [np.zeros(fun.nnz_in(i)) for i in range(fun.n_in())]
        self._outputs = [np.zeros(fun.nnz_out(i)) for i in range(fun.n_out())]
        dptr = ctypes.POINTER(ctypes.c_double)
        self._arg = (dptr * max(n_arg, 1))(*(a.ctypes.data_as(dptr) for a in self._inputs))
        self._res = (dptr * max(n_res, 1))(*(r.ctypes.data_as(dptr) for r in self._outputs))
        self._iw = (ctypes.c_longlong * max(n_iw, 1))()
        self._w = (ctypes.c_double * max(n_w, 1))()
        self._fn = getattr(lib, name)
        self._fn.restype = ctypes.c_int
        self._shapes = [(fun.size2_out(i), fun.size1_out(i)) for i in range(fun.n_out())]

    def __call__(self, x: np.ndarray, u: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        self._inputs[0][:] = x
        self._inputs[1][:] = u
        self._inputs[2][:] = p
        if self._fn(self._arg, self._res, self._iw, self._w, 0) != 0:
            raise RuntimeError("generated RK4 step failed")
        return self._outputs[0].reshape(self._shapes[0]), self._outputs[1].reshape(self._shapes[1])


def _casadi_step(fun: ca.Function) -> Callable[[np.ndarray, np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]:
    def call(x: np.ndarray, u: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        states, trace = fun(x, u, p)
        return np.asarray(states, dtype=float).T, np.asarray(trace, dtype=float).T

    return call


@lru_cache(maxsize=16)
def _stepper(dt_s: float, substeps: int, compiled: bool) -> Callable[..., tuple[np.ndarray, np.ndarray]]:
    fun = rk4_step_function(dt_s, substeps)
    if compiled:
        try:
            return _CompiledStep(fun)
        except (CodegenError, OSError) as exc:
            logger.warning("cannot compile the RK4 step (%s); using CasADi's evaluator", exc)
    return _casadi_step(fun)


class Simulator:
    """The 3-DOF boat in a wind field, driven by a controller.

    Parameters
    ----------
    params : BoatParams
        Boat parameters.
    wind : WindProvider
        True wind source (e.g. :class:`~sailopt.sim.environment.UniformWind`).
    controller : Controller
        Called every ``control_period_s``.
    dt_s : float
        RK4 step, s (<= 0.05, i.e. >= 20 Hz).
    control_period_s : float
        Controller period, s; a multiple of ``dt_s``.
    sensors : Sensors, optional
        Measurement model; default noise-free.
    sail_trim : callable, optional
        Sheet angle (rad) from the measured apparent wind angle (rad), used when the controller
        returns ``None`` for the sail; default :func:`~sailopt.sail_trim.ardupilot_trim`.
    compiled : bool
        Use the compiled C step (default) or CasADi's evaluator.
    current : CurrentProvider, optional
        Ocean current over ground (e.g. :class:`~sailopt.sim.environment.UniformCurrent`),
        sampled at the boat once per control period; None (default): still water.
    """

    def __init__(
        self,
        params: BoatParams,
        wind: WindProvider,
        controller: Controller,
        *,
        dt_s: float = 0.05,
        control_period_s: float = 0.1,
        sensors: Sensors | None = None,
        sail_trim: Callable[[float], float] | None = None,
        compiled: bool = True,
        current: CurrentProvider | None = None,
    ) -> None:
        if not 0 < dt_s <= 0.05 + 1e-12:
            raise ValueError(f"dt_s must be within (0, 0.05] s (>= 20 Hz), got {dt_s}")
        ratio = control_period_s / dt_s
        substeps = round(ratio)
        if substeps < 1 or abs(ratio - substeps) > 1e-9 * max(1.0, ratio):
            raise ValueError(f"control_period_s ({control_period_s}) must be a multiple of dt_s ({dt_s})")
        self.params = params
        self.wind = wind
        self.controller = controller
        self.current = current
        self.dt_s = float(dt_s)
        self.substeps = substeps
        self.control_period_s = substeps * self.dt_s
        self.sensors = sensors if sensors is not None else Sensors(SensorNoise(velocity_ms=0.0))
        self.sail_trim = sail_trim if sail_trim is not None else ardupilot_trim
        self._step = _stepper(self.dt_s, substeps, compiled)
        self._theta = params.to_vector()
        self._tau = self.dt_s * np.arange(1, substeps + 1)[:, None]

    def run(
        self,
        x0: ArrayLike,
        duration_s: float,
        u0: ArrayLike = (0.0, 0.0),
        stop: Callable[[float, np.ndarray], bool] | None = None,
    ) -> xr.Dataset:
        """Simulate from state ``x0`` for ``duration_s`` seconds, or until ``stop`` says so.

        Parameters
        ----------
        x0 : array_like, shape (6,)
            Initial state ``(X, Y, psi, V_long, V_lat, omega)`` (m, m, rad, m/s, m/s, rad/s).
        duration_s : float
            Simulated time, s (rounded down to whole control periods).
        u0 : array_like, shape (2,)
            Inputs assumed before the first control step (for the first heel measurement).
        stop : callable, optional
            ``stop(t_s, state) -> bool``, called after each control period with the time at its
            end (s) and the true state there (shape (6,)); when it returns True the run ends
            at that instant and the dataset holds only the simulated span (e.g. a guidance
            controller's "goal reached").

        Returns
        -------
        xarray.Dataset
            On ``time`` (every RK4 step, s): true state ``x, y, psi, v_long, v_lat, omega``
            (position over ground, velocities through the water), inputs ``delta_r, delta_s``
            (held from that instant), the model outputs ``boom, heel, leeway, awa, aws, course,
            speed`` (rad, m/s; at each instant with the input held up to it, so at a control
            instant with the previous command; ``leeway``, ``course`` and ``speed`` are through
            the water, ``awa, aws`` from the wind over the water), the true wind over ground
            ``wind_x, wind_y``, the current ``current_x, current_y`` (m/s NWU, zero without a
            current provider) and the course and speed over ground ``cog, sog`` (rad, m/s; equal
            to ``course, speed`` in still water up to rounding). On ``control_time`` (s): the
            measurements ``meas_*`` the controller saw.

        Raises
        ------
        ValueError
            The current provider returned a non-finite current.
        """
        n_ctrl = math.floor(duration_s / self.control_period_s + 1e-9)
        n = n_ctrl * self.substeps
        params = self.params
        rmax = math.radians(params.rudder_max_deg)
        smax = math.radians(params.sail_max_deg)
        states = np.empty((n + 1, 6))
        traces = np.empty((n + 1, len(TRACE_NAMES)))
        inputs = np.empty((n + 1, 2))
        winds = np.empty((n + 1, 2))
        currents = np.zeros((n + 1, 2))
        meas = np.empty((n_ctrl, 10))
        states[0] = np.asarray(x0, dtype=float)
        u = np.asarray(u0, dtype=float).copy()
        p = np.concatenate([[0.0, 0.0], self._theta])
        w = self.wind.true_wind_nwu(0.0, states[0, 0], states[0, 1])
        p[0], p[1] = w
        current = None if self.current is None else self._current_at
        if current is not None:
            c = current(0.0, states[0])
            p[0], p[1] = w[0] - c[0], w[1] - c[1]
        first = evaluate_outputs(params, states[0], u, p[:2])
        traces[0] = [first[k] for k in TRACE_NAMES]
        sub = self.substeps
        step = self._step
        measure = self.sensors.measure
        controller = self.controller
        true_wind = self.wind.true_wind_nwu
        trim = self.sail_trim
        tau = self._tau
        for k in range(n_ctrl):
            t = k * self.control_period_s
            i = k * sub
            x = states[i]
            w = true_wind(t, x[0], x[1])
            y = traces[i]
            if current is None:
                p[0], p[1] = w
                m = measure(t, x, y[0], y[1], y[2])
            else:
                c = current(t, x)
                p[0], p[1] = w[0] - c[0], w[1] - c[1]
                m = measure(t, x, y[0], y[1], y[2], c)
            meas[k] = (m.t_s, m.x_m, m.y_m, m.vx_ms, m.vy_ms, m.psi_rad, m.omega_rads, m.awa_rad, m.aws_ms,
                       m.heel_rad)
            rudder, sheet = controller.step(t, m)
            if sheet is None:
                sheet = float(trim(m.awa_rad))
            u[0] = min(rmax, max(-rmax, rudder))
            u[1] = min(smax, max(0.0, abs(sheet)))
            block, trace = step(x, u, p)
            states[i + 1:i + sub + 1] = block
            traces[i + 1:i + sub + 1] = trace
            inputs[i:i + sub] = u
            winds[i:i + sub] = w
            if current is not None:
                states[i + 1:i + sub + 1, :2] += tau * c
                currents[i:i + sub] = c
            if stop is not None and stop(t + self.control_period_s, states[i + sub]):
                n_ctrl, n = k + 1, i + sub
                break
        inputs[n] = u
        winds[n] = w
        if current is not None:
            currents[n] = c
        return self._dataset(states[:n + 1], traces[:n + 1], inputs[:n + 1], winds[:n + 1], currents[:n + 1],
                             meas[:n_ctrl])

    def _current_at(self, t_s: float, state: np.ndarray) -> tuple[float, float]:
        """The current provider's current at time ``t_s`` (s) and the position of ``state``, m/s NWU."""
        c_x, c_y = self.current.current_nwu(t_s, state[0], state[1])
        if not (math.isfinite(c_x) and math.isfinite(c_y)):
            raise ValueError(f"current provider gave ({c_x}, {c_y}) m/s at t = {t_s:g} s, x = {state[0]:g} m, "
                             f"y = {state[1]:g} m (NWU); a current must be finite")
        return float(c_x), float(c_y)

    def _dataset(self, states: np.ndarray, traces: np.ndarray, inputs: np.ndarray, winds: np.ndarray,
                 currents: np.ndarray, meas: np.ndarray) -> xr.Dataset:
        n = states.shape[0]
        time = np.arange(n) * self.dt_s
        out = {key: traces[:, j] for j, key in enumerate(TRACE_NAMES)}
        data = {name: ("time", states[:, j]) for j, name in enumerate(("x", "y", "psi", "v_long", "v_lat", "omega"))}
        data.update({
            "delta_r": ("time", inputs[:, 0]),
            "delta_s": ("time", inputs[:, 1]),
            "wind_x": ("time", winds[:, 0]),
            "wind_y": ("time", winds[:, 1]),
            "current_x": ("time", currents[:, 0]),
            "current_y": ("time", currents[:, 1]),
        })
        for key in ("boom", "heel", "leeway", "awa", "aws", "speed"):
            data[key] = ("time", out[key])
        data["course"] = ("time", wrap_pi(out["course"]))
        cos, sin = np.cos(states[:, 2]), np.sin(states[:, 2])
        ground_x = cos * states[:, 3] - sin * states[:, 4] + currents[:, 0]
        ground_y = sin * states[:, 3] + cos * states[:, 4] + currents[:, 1]
        data["sog"] = ("time", np.hypot(ground_x, ground_y))
        data["cog"] = ("time", np.arctan2(ground_y, ground_x))
        names = ("x", "y", "vx", "vy", "psi", "omega", "awa", "aws", "heel")
        for j, name in enumerate(names, start=1):
            data[f"meas_{name}"] = ("control_time", meas[:, j])
        ds = xr.Dataset(data, coords={"time": time, "control_time": meas[:, 0]})
        units = {"x": "m", "y": "m", "psi": "rad", "v_long": "m s-1", "v_lat": "m s-1", "omega": "rad s-1",
                 "delta_r": "rad", "delta_s": "rad", "wind_x": "m s-1", "wind_y": "m s-1", "boom": "rad",
                 "heel": "rad", "leeway": "rad", "awa": "rad", "aws": "m s-1", "speed": "m s-1", "course": "rad",
                 "current_x": "m s-1", "current_y": "m s-1", "sog": "m s-1", "cog": "rad"}
        for key, unit in units.items():
            ds[key].attrs["units"] = unit
        ds.attrs.update({"frame": "NWU (x north, y west, yaw counter-clockwise from north)",
                         "dt_s": self.dt_s, "control_period_s": self.control_period_s, "boat": self.params.name})
        return ds

