"""Course controllers with a state: the compiled C one for control loops, and its symbolic twin.

Both classes share one API::

    ctrl = CompiledController(ControllerGains())
    delta_r, status, diag = ctrl.step({"psi": ..., "omega": ..., "v_north": ..., ...})
    ctrl.reset()

``step`` takes the measurement either as a mapping with the keys of
:data:`~sailopt.control.symbolic.MEASUREMENT_NAMES` (extra keys are ignored, so a simulator
row can be passed as is) or as a sequence of 7 floats in that order. It returns the rudder
angle δ_r (rad), the :class:`~sailopt.control.symbolic.ControlStatus` bits and a dict of the
diagnostics (:data:`~sailopt.control.symbolic.DIAGNOSTIC_NAMES`). The integral and filter
state (:data:`~sailopt.control.symbolic.STATE_NAMES`) is carried inside the object.

:class:`CompiledController` calls the C library built by
:func:`sailopt.control.codegen.build_shared_library` through ctypes (measured here: ~6 µs per
``step`` including the Python packing, of which ~3 µs is the ctypes call and 0.26 µs the C
code); :class:`SymbolicController` evaluates the CasADi Function (~60 µs) and is meant for
notebooks and tests. Both compute the same expression graph (``benchmarks/bench_controller.py``).
"""

from __future__ import annotations

import ctypes
import functools
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from sailopt.control.codegen import build_shared_library
from sailopt.control.gains import GAIN_NAMES, ControllerGains
from sailopt.control.symbolic import (
    DIAGNOSTIC_NAMES,
    MEASUREMENT_NAMES,
    STATE_NAMES,
    ControlStatus,
    initial_state,
    step_function,
)

__all__ = ["CompiledController", "MeasurementLike", "StepResult", "SymbolicController"]

MeasurementLike = Mapping[str, float] | Sequence[float]
"""A measurement: a mapping by :data:`MEASUREMENT_NAMES`, or 7 floats in that order."""

StepResult = tuple[float, ControlStatus, dict[str, float]]
"""``(delta_r, status, diagnostics)`` returned by ``step``."""


def _measurement_values(measurement: MeasurementLike) -> list[float]:
    if isinstance(measurement, Mapping):
        missing = [n for n in MEASUREMENT_NAMES if n not in measurement]
        if missing:
            raise KeyError(f"measurement lacks {', '.join(missing)}")
        return [float(measurement[n]) for n in MEASUREMENT_NAMES]
    values = [float(v) for v in measurement]
    if len(values) != len(MEASUREMENT_NAMES):
        raise ValueError(
            f"measurement needs {len(MEASUREMENT_NAMES)} values "
            f"({', '.join(MEASUREMENT_NAMES)}), got {len(values)}"
        )
    return values


def _state_values(state: Sequence[float]) -> np.ndarray:
    arr = np.array(state, dtype=float).ravel()
    if arr.shape != (len(STATE_NAMES),):
        raise ValueError(f"state needs {len(STATE_NAMES)} values ({', '.join(STATE_NAMES)})")
    return arr


class _Gains(ctypes.Structure):
    _fields_ = [(n, ctypes.c_double) for n in GAIN_NAMES]


# sailopt_controller_inputs is a struct of doubles only: an array has the same layout.
_Inputs = ctypes.c_double * len(MEASUREMENT_NAMES)


class _Outputs(ctypes.Structure):
    _fields_ = (
        [("delta_r", ctypes.c_double)]
        + [(n, ctypes.c_double) for n in DIAGNOSTIC_NAMES]
        + [("status", ctypes.c_int)]
    )


_StateArray = ctypes.c_double * len(STATE_NAMES)


@functools.cache
def _load_library(path: Path) -> ctypes.CDLL:
    lib = ctypes.CDLL(str(path))
    lib.sailopt_controller_sizeof.restype = ctypes.c_size_t
    lib.sailopt_controller_sizeof.argtypes = []
    lib.sailopt_controller_init.restype = None
    lib.sailopt_controller_init.argtypes = [ctypes.c_void_p, ctypes.POINTER(_Gains)]
    lib.sailopt_controller_reset.restype = None
    lib.sailopt_controller_reset.argtypes = [ctypes.c_void_p]
    lib.sailopt_controller_step.restype = ctypes.c_int
    lib.sailopt_controller_step.argtypes = [
        ctypes.c_void_p,
        ctypes.POINTER(_Inputs),
        ctypes.POINTER(_Outputs),
    ]
    lib.sailopt_controller_get_state.restype = None
    lib.sailopt_controller_get_state.argtypes = [ctypes.c_void_p, ctypes.POINTER(_StateArray)]
    lib.sailopt_controller_set_state.restype = None
    lib.sailopt_controller_set_state.argtypes = [ctypes.c_void_p, ctypes.POINTER(_StateArray)]
    return lib


class SymbolicController:
    """Course controller evaluating the CasADi Function of :func:`step_function`.

    Parameters
    ----------
    gains : ControllerGains, optional
        Gains and boat constants; the dataclass defaults when omitted.
    """

    def __init__(self, gains: ControllerGains | None = None) -> None:
        self._gains = gains if gains is not None else ControllerGains()
        self._p = np.array(self._gains.to_vector())
        self._function = step_function()
        self._state = initial_state()

    @property
    def gains(self) -> ControllerGains:
        """The gains this controller was built with."""
        return self._gains

    @property
    def state(self) -> np.ndarray:
        """Copy of the carried state, in :data:`STATE_NAMES` order."""
        return self._state.copy()

    @state.setter
    def state(self, value: Sequence[float]) -> None:
        self._state = _state_values(value)

    def reset(self) -> None:
        """Reset the state: ĉ = 0 and no previous velocity sample."""
        self._state = initial_state()

    def step(self, measurement: MeasurementLike) -> StepResult:
        """Run one control period.

        Parameters
        ----------
        measurement : mapping or sequence
            ψ (rad), ω (rad/s), v_north, v_west (m/s, NWU), φ (rad), γ_r (rad), ω_r (rad/s).

        Returns
        -------
        delta_r : float
            Rudder angle, rad, within ±``gains.delta_max``.
        status : ControlStatus
            Guard and saturation bits.
        diagnostics : dict of str to float
            :data:`DIAGNOSTIC_NAMES` → value.
        """
        x = np.concatenate([_measurement_values(measurement), self._state])
        delta_r, state_next, status, diag = self._function(x, self._p)
        self._state = np.array(state_next, dtype=float).ravel()
        diag_values = np.array(diag, dtype=float).ravel()
        return (
            float(delta_r),
            ControlStatus(int(float(status))),
            dict(zip(DIAGNOSTIC_NAMES, diag_values.tolist())),
        )


class CompiledController:
    """Course controller running the generated C code through ctypes.

    The shared library is compiled on first use and cached
    (:func:`~sailopt.control.codegen.build_shared_library`).

    Parameters
    ----------
    gains : ControllerGains, optional
        Gains and boat constants; the dataclass defaults when omitted.
    library : path-like, optional
        A prebuilt ``libsailopt_controller.so``; built/cached automatically when omitted.

    Raises
    ------
    CodegenError
        If the library has to be built and compiling fails.
    """

    def __init__(
        self, gains: ControllerGains | None = None, library: str | Path | None = None
    ) -> None:
        self._gains = gains if gains is not None else ControllerGains()
        path = Path(library) if library is not None else build_shared_library()
        self._lib = _load_library(path.resolve())
        size = self._lib.sailopt_controller_sizeof()
        # A double array keeps the struct 8-byte aligned.
        self._mem = (ctypes.c_double * ((size + 7) // 8))()
        self._c_gains = _Gains(*self._gains.to_vector())
        self._lib.sailopt_controller_init(self._mem, ctypes.byref(self._c_gains))
        self._inputs = _Inputs()
        self._outputs = _Outputs()
        # delta_r and the diagnostics are the leading doubles of the output struct.
        self._output_doubles = np.frombuffer(
            self._outputs, dtype=np.float64, count=1 + len(DIAGNOSTIC_NAMES)
        )
        self._step_c = functools.partial(
            self._lib.sailopt_controller_step,
            self._mem,
            ctypes.byref(self._inputs),
            ctypes.byref(self._outputs),
        )

    @property
    def gains(self) -> ControllerGains:
        """The gains this controller was built with."""
        return self._gains

    @property
    def state(self) -> np.ndarray:
        """Copy of the carried state, in :data:`STATE_NAMES` order."""
        buf = _StateArray()
        self._lib.sailopt_controller_get_state(self._mem, ctypes.byref(buf))
        return np.array(buf[:], dtype=float)

    @state.setter
    def state(self, value: Sequence[float]) -> None:
        buf = _StateArray(*_state_values(value).tolist())
        self._lib.sailopt_controller_set_state(self._mem, ctypes.byref(buf))

    def reset(self) -> None:
        """Reset the state: ĉ = 0 and no previous velocity sample."""
        self._lib.sailopt_controller_reset(self._mem)

    def step(self, measurement: MeasurementLike) -> StepResult:
        """Run one control period (same contract as :meth:`SymbolicController.step`).

        Parameters
        ----------
        measurement : mapping or sequence
            ψ (rad), ω (rad/s), v_north, v_west (m/s, NWU), φ (rad), γ_r (rad), ω_r (rad/s).

        Returns
        -------
        delta_r : float
            Rudder angle, rad, within ±``gains.delta_max``.
        status : ControlStatus
            Guard and saturation bits.
        diagnostics : dict of str to float
            :data:`DIAGNOSTIC_NAMES` → value.
        """
        self._inputs[:] = _measurement_values(measurement)
        status = self._step_c()
        values = self._output_doubles.tolist()
        return values[0], ControlStatus(status), dict(zip(DIAGNOSTIC_NAMES, values[1:]))
