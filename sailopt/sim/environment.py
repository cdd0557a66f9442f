"""True wind and ocean current for the simulator, in the paper's NWU frame, and the apparent wind.

A wind provider answers ``true_wind_nwu(t_s, x_m, y_m) -> (w_x, w_y)``: the true wind velocity
(m/s, where the air goes, over ground) in NWU at simulation time ``t_s`` (s) and NWU position (m).
:class:`UniformWind` serves scenarios; :class:`ForecastWind` samples a
:class:`sailopt.weather.windfield.WindField` (a forecast) at the boat's position, placing the
NWU origin at a geographic point and ``t_s = 0`` at a UTC start time.

A current provider answers ``current_nwu(t_s, x_m, y_m) -> (c_x, c_y)``: the velocity of the
surface water over ground (m/s, where the water goes: the oceanographers' "towards", the opposite
of wind's "from") in NWU. :class:`UniformCurrent` serves scenarios; :class:`ForecastCurrent`
samples a :class:`sailopt.weather.currents.CurrentField` as :class:`ForecastWind` samples a wind.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from sailopt.frames import (
    apparent_wind_body,
    compass_to_yaw,
    enu_to_nwu,
    nwu_to_enu,
    nwu_to_wind,
    wind_from_twa,
    wind_to_nwu,
    wind_uv_to_nwu,
)
from sailopt.geo import LocalProjection
from sailopt.weather.currents import CurrentField
from sailopt.weather.windfield import WindField, to_epoch_seconds

__all__ = [
    "CurrentProvider",
    "ForecastCurrent",
    "ForecastWind",
    "UniformCurrent",
    "UniformWind",
    "WindProvider",
    "apparent_wind_body",
]


class WindProvider(Protocol):
    """Anything giving the true wind in NWU at a time and position."""

    # A Protocol is not instantiated: the (*args, **kwargs) numpydoc sees is typing's placeholder
    # __init__, not parameters of this class.
    # numpydoc ignore=PR01

    def true_wind_nwu(self, t_s: float, x_m: float, y_m: float) -> tuple[float, float]:
        """True wind velocity ``(w_x, w_y)`` in NWU, m/s, at time ``t_s`` (s) and NWU position (m).

        Parameters
        ----------
        t_s : float
            Simulation time, s.
        x_m : float
            North position, m (NWU).
        y_m : float
            West position, m (NWU).

        Returns
        -------
        w_x : float
            North component of the velocity of the air (where the wind blows to), m/s.
        w_y : float
            West component, m/s.
        """
        ...


@dataclass(frozen=True)
class UniformWind:
    """A steady wind, the same everywhere.

    Parameters
    ----------
    speed_ms : float
        Wind speed, m/s (>= 0).
    direction_deg : float
        Meteorological direction the wind comes from, degrees clockwise from north.
    """

    speed_ms: float
    direction_deg: float
    _nwu: tuple[float, float] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not (math.isfinite(self.speed_ms) and self.speed_ms >= 0):
            raise ValueError(f"speed_ms must be finite and >= 0, got {self.speed_ms}")
        if not math.isfinite(self.direction_deg):
            raise ValueError(f"direction_deg must be finite, got {self.direction_deg}")
        w_x, w_y = wind_to_nwu(self.speed_ms, self.direction_deg)
        object.__setattr__(self, "_nwu", (float(w_x), float(w_y)))

    @classmethod
    def at_twa(cls, speed_ms: float, twa_deg: float, heading_deg: float = 0.0) -> UniformWind:
        """The wind a boat on compass ``heading_deg`` sees at signed true wind angle ``twa_deg``.

        Parameters
        ----------
        speed_ms : float
            True wind speed, m/s (>= 0).
        twa_deg : float
            Signed true wind angle, degrees, positive over starboard.
        heading_deg : float
            Compass heading of the boat, degrees clockwise from north.

        Returns
        -------
        UniformWind
            That wind, with its meteorological "from" direction.
        """
        w = wind_from_twa(speed_ms, math.radians(twa_deg), float(compass_to_yaw(heading_deg)))
        _, direction = nwu_to_wind(*w)
        return cls(float(speed_ms), float(direction))

    def true_wind_nwu(self, t_s: float, x_m: float, y_m: float) -> tuple[float, float]:
        """True wind in NWU (m/s); independent of time and position.

        Parameters
        ----------
        t_s : float
            Simulation time, s (unused).
        x_m : float
            North position, m (NWU; unused).
        y_m : float
            West position, m (NWU; unused).

        Returns
        -------
        w_x : float
            North component of the velocity of the air (where the wind blows to), m/s.
        w_y : float
            West component, m/s.
        """
        return self._nwu


class _FieldSampler:
    """A gridded field's ``(u east, v north)`` at the boat: NWU origin at a point, ``t_s = 0`` at a UTC time."""

    def __init__(self, field: WindField | CurrentField, origin_lat: float, origin_lon: float, start_time: Any) -> None:
        self.field = field
        self.projection = LocalProjection(origin_lat, origin_lon)
        self.start_epoch_s = float(to_epoch_seconds(start_time))

    def _uv(self, t_s: float, x_m: float, y_m: float) -> tuple[np.ndarray, np.ndarray]:
        """The field's eastward and northward components (m/s) at time ``t_s`` (s) and NWU position (m)."""
        east, north = nwu_to_enu(x_m, y_m)
        lat, lon = self.projection.inverse(east, north)
        sample = self.field.sample(np.asarray(self.start_epoch_s + t_s), lat, lon)
        return sample.u, sample.v


class ForecastWind(_FieldSampler):
    """True wind from a forecast :class:`WindField`, bilinear in space and linear in time.

    Parameters
    ----------
    field : WindField
        The forecast (u eastward, v northward, m/s).
    origin_lat, origin_lon : float
        Geographic position of the NWU origin, degrees.
    start_time : np.datetime64 or float
        UTC time of ``t_s = 0`` (datetime64, or seconds since 1970).
    """

    def true_wind_nwu(self, t_s: float, x_m: float, y_m: float) -> tuple[float, float]:
        """True wind in NWU (m/s) at simulation time ``t_s`` (s) and NWU position (m).

        Parameters
        ----------
        t_s : float
            Simulation time, s after ``start_time``.
        x_m : float
            North position, m from the NWU origin.
        y_m : float
            West position, m from the NWU origin.

        Returns
        -------
        w_x : float
            North component of the velocity of the air (where the wind blows to), m/s.
        w_y : float
            West component, m/s.

        Raises
        ------
        sailopt.errors.OutOfDomainError
            The boat has left the forecast's grid or time span.
        """
        w_x, w_y = wind_uv_to_nwu(*self._uv(t_s, x_m, y_m))
        return float(w_x), float(w_y)


class CurrentProvider(Protocol):
    """Anything giving the surface current in NWU at a time and position."""

    # A Protocol is not instantiated: the (*args, **kwargs) numpydoc sees is typing's placeholder
    # __init__, not parameters of this class.
    # numpydoc ignore=PR01

    def current_nwu(self, t_s: float, x_m: float, y_m: float) -> tuple[float, float]:
        """Current ``(c_x, c_y)`` in NWU, m/s, at time ``t_s`` (s) and NWU position (m).

        Parameters
        ----------
        t_s : float
            Simulation time, s.
        x_m : float
            North position, m (NWU).
        y_m : float
            West position, m (NWU).

        Returns
        -------
        c_x : float
            North component of the velocity of the water over ground (where it goes), m/s.
        c_y : float
            West component, m/s.
        """
        ...


@dataclass(frozen=True)
class UniformCurrent:
    """A steady current, the same everywhere.

    Parameters
    ----------
    speed_ms : float
        Current speed, m/s (>= 0).
    toward_deg : float
        Direction the water flows *towards*, degrees clockwise from north (oceanographic
        convention: a current of 90° sets to the east, i.e. towards ``-y``).
    """

    speed_ms: float
    toward_deg: float
    _nwu: tuple[float, float] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not (math.isfinite(self.speed_ms) and self.speed_ms >= 0):
            raise ValueError(f"speed_ms must be finite and >= 0, got {self.speed_ms}")
        if not math.isfinite(self.toward_deg):
            raise ValueError(f"toward_deg must be finite, got {self.toward_deg}")
        toward = math.radians(self.toward_deg)
        c_x, c_y = enu_to_nwu(self.speed_ms * math.sin(toward), self.speed_ms * math.cos(toward))
        object.__setattr__(self, "_nwu", (float(c_x), float(c_y)))

    def current_nwu(self, t_s: float, x_m: float, y_m: float) -> tuple[float, float]:
        """Current in NWU (m/s); independent of time and position.

        Parameters
        ----------
        t_s : float
            Simulation time, s (unused).
        x_m : float
            North position, m (NWU; unused).
        y_m : float
            West position, m (NWU; unused).

        Returns
        -------
        c_x : float
            North component of the velocity of the water (where it goes), m/s.
        c_y : float
            West component, m/s.
        """
        return self._nwu


class ForecastCurrent(_FieldSampler):
    """Current from a :class:`~sailopt.weather.currents.CurrentField`, bilinear in space and linear in time.

    The field's own ``hold`` (nearest time step outside its span) and ``nan_as_zero`` (land and
    no-coverage cells as still water) settings apply.

    Parameters
    ----------
    field : CurrentField
        The currents (u eastward, v northward, m/s), e.g. from
        :func:`~sailopt.weather.currents.open_currents`.
    origin_lat, origin_lon : float
        Geographic position of the NWU origin, degrees.
    start_time : np.datetime64 or float
        UTC time of ``t_s = 0`` (datetime64, or seconds since 1970).
    """

    def current_nwu(self, t_s: float, x_m: float, y_m: float) -> tuple[float, float]:
        """Current in NWU (m/s) at simulation time ``t_s`` (s) and NWU position (m).

        Parameters
        ----------
        t_s : float
            Simulation time, s after ``start_time``.
        x_m : float
            North position, m from the NWU origin.
        y_m : float
            West position, m from the NWU origin.

        Returns
        -------
        c_x : float
            North component of the velocity of the water (where it goes), m/s.
        c_y : float
            West component, m/s.

        Raises
        ------
        sailopt.errors.OutOfDomainError
            The boat has left the currents' grid or time span, or the interpolation needs a cell
            without data (land, no coverage) and the field does not take those as still water.
        """
        c_x, c_y = enu_to_nwu(*self._uv(t_s, x_m, y_m))
        return float(c_x), float(c_y)
