"""Simulated sensors: GPS velocity with Gaussian noise, heading, yaw rate, wind vane, heel.

The paper (§IV) adds normally distributed noise of standard deviation 0.02 m/s to the linear
velocity measurements and none to the heading; :class:`SensorNoise` defaults to that. Noise is
drawn from a seeded :class:`numpy.random.Generator`, so the same seed gives the same series.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields, replace

import numpy as np

__all__ = ["BAD_SAMPLES", "FaultySensors", "Measurement", "SensorNoise", "Sensors"]

_BLOCK = 1024
"""Noise rows drawn from the generator at a time (the series depends only on the seed)."""


@dataclass(frozen=True, slots=True)
class Measurement:
    """What the controller sees at one instant (NWU frame, SI).

    Parameters
    ----------
    t_s : float
        Time, s.
    x_m, y_m : float
        GPS position, NWU, m.
    vx_ms, vy_ms : float
        GPS velocity over ground, NWU, m/s.
    psi_rad : float
        Heading (yaw), rad, counter-clockwise from north.
    omega_rads : float
        Yaw rate, rad/s.
    awa_rad : float
        Apparent wind angle, rad, positive over starboard.
    aws_ms : float
        Apparent wind speed, m/s.
    heel_rad : float
        Heel, rad, positive to starboard.
    """

    t_s: float
    x_m: float
    y_m: float
    vx_ms: float
    vy_ms: float
    psi_rad: float
    omega_rads: float
    awa_rad: float
    aws_ms: float
    heel_rad: float

    @property
    def speed_ms(self) -> float:
        """Speed over ground, m/s."""
        return math.hypot(self.vx_ms, self.vy_ms)

    @property
    def course_rad(self) -> float:
        """Course over ground (direction of the velocity), rad, NWU."""
        return math.atan2(self.vy_ms, self.vx_ms)

    @property
    def v_long_ms(self) -> float:
        """Measured velocity along the hull (forward), m/s."""
        return math.cos(self.psi_rad) * self.vx_ms + math.sin(self.psi_rad) * self.vy_ms

    @property
    def v_lat_ms(self) -> float:
        """Measured velocity across the hull (to port), m/s."""
        return -math.sin(self.psi_rad) * self.vx_ms + math.cos(self.psi_rad) * self.vy_ms


@dataclass(frozen=True)
class SensorNoise:
    """Standard deviations of the sensors' Gaussian noise (0 = perfect).

    Parameters
    ----------
    velocity_ms : float
        GPS velocity, per NWU component, m/s (paper: 0.02).
    position_m : float
        GPS position, per component, m.
    heading_rad : float
        Heading, rad (paper: 0).
    yaw_rate_rads : float
        Yaw rate, rad/s.
    wind_angle_rad : float
        Wind vane, rad.
    """

    velocity_ms: float = 0.02
    position_m: float = 0.0
    heading_rad: float = 0.0
    yaw_rate_rads: float = 0.0
    wind_angle_rad: float = 0.0

    def __post_init__(self) -> None:
        for name in ("velocity_ms", "position_m", "heading_rad", "yaw_rate_rads", "wind_angle_rad"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"{name} must be finite and >= 0, got {value}")


class Sensors:
    """Noisy measurements of the true state.

    Parameters
    ----------
    noise : SensorNoise
        Noise levels.
    seed : int, numpy.random.Generator or None
        Seed of (or) the random generator.
    """

    def __init__(self, noise: SensorNoise | None = None, seed: int | np.random.Generator | None = None) -> None:
        self.noise = SensorNoise() if noise is None else noise
        self.rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
        n = self.noise
        self._sigma = np.array([n.position_m, n.position_m, n.velocity_ms, n.velocity_ms, n.heading_rad,
                                n.yaw_rate_rads, n.wind_angle_rad])
        self._noise: list[list[float]] = []

    def _next_noise(self) -> list[float]:
        """Seven noise values (scaled), drawn from the generator in blocks of ``_BLOCK`` rows."""
        if not self._noise:
            self._noise = (self.rng.standard_normal((_BLOCK, 7)) * self._sigma).tolist()
            self._noise.reverse()
        return self._noise.pop()

    def measure(self, t_s: float, state: np.ndarray, awa_rad: float, aws_ms: float, heel_rad: float,
                current_nwu: tuple[float, float] | None = None) -> Measurement:
        """Measure a true state.

        Parameters
        ----------
        t_s : float
            Time, s.
        state : np.ndarray, shape (6,)
            True state ``(X, Y, psi, V_long, V_lat, omega)``: position over ground, body velocity
            through the water.
        awa_rad, aws_ms, heel_rad : float
            True apparent wind angle (rad), speed (m/s) and heel (rad).
        current_nwu : tuple of float, optional
            Velocity of the water over ground ``(c_x, c_y)``, NWU, m/s, added to the GPS velocity
            (which is over ground). None: still water.

        Returns
        -------
        Measurement
            The state with the noise of :attr:`noise` added (apparent wind speed and heel are
            passed through without noise).
        """
        x, y, psi, v_long, v_lat, omega = state.tolist()
        c, s = math.cos(psi), math.sin(psi)
        vx, vy = c * v_long - s * v_lat, s * v_long + c * v_lat
        if current_nwu is not None:
            vx += current_nwu[0]
            vy += current_nwu[1]
        e = self._next_noise()
        return Measurement(
            t_s=t_s,
            x_m=x + e[0],
            y_m=y + e[1],
            vx_ms=vx + e[2],
            vy_ms=vy + e[3],
            psi_rad=psi + e[4],
            omega_rads=omega + e[5],
            awa_rad=float(awa_rad) + e[6],
            aws_ms=float(aws_ms),
            heel_rad=float(heel_rad),
        )


BAD_SAMPLES: Mapping[str, Mapping[str, float]] = {
    "GPS spike 1e15 m/s": {"vx_ms": 1e15},
    "GPS 100 m/s + gyro 100 rad/s": {"vx_ms": 100.0, "omega_rads": 100.0},
    "NaN velocity": {"vx_ms": math.nan, "vy_ms": math.nan},
    "heading 1e17 rad": {"psi_rad": 1e17},
    "heading 3 rad": {"psi_rad": 3.0},
    "heel 3 rad": {"heel_rad": 3.0},
    "gyro 2.9 rad/s (plausible)": {"omega_rads": 2.9},
    "every field NaN": dict.fromkeys(
        ("x_m", "y_m", "vx_ms", "vy_ms", "psi_rad", "omega_rads", "awa_rad", "aws_ms", "heel_rad"), math.nan
    ),
}
"""One bad sample of each kind the course controller's guard is measured against (name ->
:class:`Measurement` fields replaced), for :class:`FaultySensors`: absurd, non-finite and
wrong-but-plausible values (``benchmarks/bench_controller_fuzz.py``)."""


class FaultySensors(Sensors):
    """:class:`Sensors` with injected faults: chosen fields replaced at chosen times.

    Parameters
    ----------
    faults : mapping of float to mapping of str to float
        Time (s) -> {:class:`Measurement` field: value}: the first measurement at or after each
        time gets those values (e.g. ``{20.0: {"vx_ms": 1e15}}``: one GPS spike at t = 20 s).
    noise : SensorNoise, optional
        Noise levels, as :class:`Sensors`; the :class:`SensorNoise` defaults when omitted.
    seed : int, numpy.random.Generator or None
        Seed of (or) the random generator, as :class:`Sensors`.

    Raises
    ------
    ValueError
        On a field that is not a measured quantity of :class:`Measurement`.
    """

    def __init__(self, faults: Mapping[float, Mapping[str, float]], noise: SensorNoise | None = None,
                 seed: int | np.random.Generator | None = None) -> None:
        super().__init__(noise, seed)
        known = {f.name for f in fields(Measurement)} - {"t_s"}
        for values in faults.values():
            unknown = set(values) - known
            if unknown:
                raise ValueError(f"unknown measurement field(s) {sorted(unknown)} (known: {sorted(known)})")
        self._pending = sorted((float(t), dict(v)) for t, v in faults.items())
        self.injected = 0
        """Faults injected so far."""

    def measure(self, t_s: float, state: np.ndarray, awa_rad: float, aws_ms: float, heel_rad: float,
                current_nwu: tuple[float, float] | None = None) -> Measurement:
        """As :meth:`Sensors.measure`, with the faults due by ``t_s`` applied.

        Parameters
        ----------
        t_s : float
            Time, s.
        state : np.ndarray, shape (6,)
            True state ``(X, Y, psi, V_long, V_lat, omega)``.
        awa_rad, aws_ms, heel_rad : float
            True apparent wind angle (rad), speed (m/s) and heel (rad).
        current_nwu : tuple of float, optional
            Velocity of the water over ground, NWU, m/s, or None for still water (as
            :meth:`Sensors.measure`).

        Returns
        -------
        Measurement
            The noisy measurement, with the values of every fault due at or before ``t_s`` (and
            not yet injected) in place of the measured ones.
        """
        m = super().measure(t_s, state, awa_rad, aws_ms, heel_rad, current_nwu)
        while self._pending and self._pending[0][0] <= t_s:
            m = replace(m, **self._pending.pop(0)[1])
            self.injected += 1
        return m
