"""What besides the wind and the polar sets a route: the water under the boat and the crew's limits.

A :class:`SailingConditions` is one validated value holding the currents, the hard limits, the
polar efficiency and the motoring rule. The route physics (:mod:`sailopt.routing.kernels`), the
fine-step check (:mod:`sailopt.routing.sailcheck`) and the refinement all take it, so a route is
searched, timed, polished and checked under the same conditions.

Conventions (docs/currents.md gives the reasoning):

* **Current triangle.** On a leg of course over ground ``c`` the boat steers the heading through
  the water ``h`` whose track, with the current added, is ``c``: ``s(h) sin(h - c) + b = 0`` with
  ``s`` the boat's speed through the water and ``b`` the current's component to the right of the
  course; of the headings that solve it, the one closest to ``c``. The speed over ground is
  ``s(h) cos(h - c) + a`` (``a`` the current along the course). No heading solving it, or a speed
  over ground <= 0, makes the piece unsailable (the current is too strong against it).
* **Wind over the water.** The polar is measured in the wind relative to the water the boat sails
  in, so the true wind the polar is read at is the forecast's wind (over the ground) minus the
  current. TWA, tack side and the limits on the wind use it; gusts are taken as forecast.
* **Motoring.** Where the polar's speed at the heading is below ``motor_below_kn`` (the no-go zone
  and calms included), the boat motors at ``motor_speed_kn`` through the water instead.
* **Efficiency.** The polar's rows are scaled: ``efficiency`` times the band factor of the row's
  TWA (upwind below 67.5°, downwind from 112.5°, reaching between); see :meth:`boat_polar`.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from sailopt.errors import ArgumentError

if TYPE_CHECKING:
    from sailopt.boat import Polar
    from sailopt.weather import CurrentField, WindField

UPWIND_BELOW_DEG = 67.5
"""Polar rows with a TWA below this (degrees) take ``efficiency_upwind``."""

DOWNWIND_FROM_DEG = 112.5
"""Polar rows with a TWA from this up (degrees) take ``efficiency_downwind``; between, ``efficiency_reach``."""

LIMIT_FIELDS = ("max_tws_kn", "max_gust_kn", "max_wave_m", "max_lat", "min_lat")
"""The hard limits, by field name (each reported by that name when it blocks a route)."""


@dataclass(frozen=True)
class SailingConditions:
    """Currents, hard limits, polar efficiency and motoring of a route computation.

    Parameters
    ----------
    currents : CurrentField or None
        Surface current; None for still water. Its ``hold`` and ``nan_as_zero`` settings apply:
        with ``nan_as_zero`` land, gaps and points beyond the field's area count as still water,
        otherwise a piece needing them is unsailable.
    max_tws_kn : float or None
        Largest true wind speed (over the water) the crew sails in, knots.
    max_gust_kn : float or None
        Largest forecast gust, knots; needs gusts in the forecast (GRIB ``gust``).
    max_wave_m : float or None
        Largest significant wave height, m; needs waves in the forecast (GRIB ``swh``).
    max_lat, min_lat : float or None
        Northern and southern bounds of the route, degrees.
    efficiency : float
        Factor on every boat speed of the polar, in (0, 2].
    efficiency_upwind, efficiency_reach, efficiency_downwind : float
        Further factors on the polar's upwind, reaching and downwind rows (see the module notes),
        each in (0, 2].
    motor_below_kn : float or None
        Motor where the sailing speed through the water would be below this, knots (> 0).
    motor_speed_kn : float or None
        Speed through the water under engine, knots (> 0); given with ``motor_below_kn`` or not at all.

    Raises
    ------
    sailopt.errors.ArgumentError
        A field of the wrong type or out of its range, ``min_lat >= max_lat``, or only one of the
        two motoring fields.
    """

    currents: CurrentField | None = None
    max_tws_kn: float | None = None
    max_gust_kn: float | None = None
    max_wave_m: float | None = None
    max_lat: float | None = None
    min_lat: float | None = None
    efficiency: float = 1.0
    efficiency_upwind: float = 1.0
    efficiency_reach: float = 1.0
    efficiency_downwind: float = 1.0
    motor_below_kn: float | None = None
    motor_speed_kn: float | None = None

    def __post_init__(self) -> None:
        from sailopt.weather import CurrentField

        if self.currents is not None and not isinstance(self.currents, CurrentField):
            raise ArgumentError(f"currents must be a CurrentField or None, got {type(self.currents).__name__}")
        for name in ("max_tws_kn", "max_gust_kn", "max_wave_m", "motor_below_kn", "motor_speed_kn"):
            _optional(self, name, 0.0, math.inf, open_low=True)
        for name in ("max_lat", "min_lat"):
            _optional(self, name, -90.0, 90.0, open_low=False)
        if self.max_lat is not None and self.min_lat is not None and not self.min_lat < self.max_lat:
            raise ArgumentError(f"min_lat ({self.min_lat:g}) must be below max_lat ({self.max_lat:g})")
        for name in ("efficiency", "efficiency_upwind", "efficiency_reach", "efficiency_downwind"):
            value = _real(self, name)
            if not 0.0 < value <= 2.0:
                raise ArgumentError(f"{name} must be a factor in (0, 2], got {value!r}")
        if (self.motor_below_kn is None) != (self.motor_speed_kn is None):
            raise ArgumentError("motor_below_kn and motor_speed_kn go together: give both or neither")

    # ------------------------------------------------------------------ description

    @property
    def motoring(self) -> bool:
        """Whether the boat may motor."""
        return self.motor_below_kn is not None

    @property
    def still_water(self) -> bool:
        """Whether there is no current."""
        return self.currents is None

    def limits(self) -> dict[str, float]:
        """The limits that are set, by field name.

        Returns
        -------
        dict of str to float
            Field name (one of :data:`LIMIT_FIELDS`) to its value, for the limits not None.
        """
        return {name: getattr(self, name) for name in LIMIT_FIELDS if getattr(self, name) is not None}

    def replace(self, **changes: Any) -> SailingConditions:
        """A copy with ``changes`` (field names as keywords), validated like a new one.

        Parameters
        ----------
        **changes
            New values of fields, by name.

        Returns
        -------
        SailingConditions
            The copy (``self`` when there are no changes).

        Raises
        ------
        sailopt.errors.ArgumentError
            An unknown field name, or a value out of its range.
        """
        unknown = sorted(set(changes) - set(condition_fields()))
        if unknown:
            raise ArgumentError(f"unknown sailing condition(s) {', '.join(unknown)} "
                                f"(the conditions are: {', '.join(condition_fields())})")
        return dataclasses.replace(self, **changes) if changes else self

    # ------------------------------------------------------------------ use

    def efficiency_factors(self, twa_deg: Any) -> np.ndarray:
        """The factor on the polar's speed at each TWA: ``efficiency`` times the TWA's band factor.

        Parameters
        ----------
        twa_deg : array_like
            |TWA| of polar rows, degrees in [0, 180].

        Returns
        -------
        numpy.ndarray
            Factors, of the shape of ``twa_deg``.
        """
        twa = np.abs(np.asarray(twa_deg, dtype=float))
        band = np.where(twa < UPWIND_BELOW_DEG, self.efficiency_upwind,
                        np.where(twa >= DOWNWIND_FROM_DEG, self.efficiency_downwind, self.efficiency_reach))
        return self.efficiency * band

    def boat_polar(self, polar: Polar) -> Polar:
        """The polar the boat sails with: each row scaled by :meth:`efficiency_factors` of its TWA.

        Parameters
        ----------
        polar : sailopt.boat.Polar
            The boat's polar as measured.

        Returns
        -------
        sailopt.boat.Polar
            ``polar`` itself when every factor is 1, else the scaled table (same rows and columns).
        """
        factors = self.efficiency_factors(polar.twa_deg)
        if np.all(factors == 1.0):
            return polar
        from sailopt.boat import Polar

        name = f"{polar.name} x efficiency" if polar.name else "efficiency-scaled polar"
        return Polar(tws_kn=polar.tws_kn, twa_deg=polar.twa_deg, bsp_kn=polar.bsp_kn * factors[:, None], name=name,
                     source=polar.source)

    def check_forecast(self, wind: WindField) -> None:
        """Raise when a limit needs data the forecast does not have (gusts, waves).

        Parameters
        ----------
        wind : sailopt.weather.WindField
            The forecast the route is computed in.

        Raises
        ------
        sailopt.errors.ArgumentError
            ``max_gust_kn`` without gusts or ``max_wave_m`` without wave heights in the forecast.
        """
        if self.max_gust_kn is not None and getattr(wind, "gust", None) is None:
            raise ArgumentError("max_gust_kn needs gusts in the forecast (GRIB 'gust'); this forecast has none")
        if self.max_wave_m is not None and getattr(wind, "wave_height", None) is None:
            raise ArgumentError("max_wave_m needs wave heights in the forecast (GRIB 'swh'); this forecast has none")

    def check_points(self, points: Any) -> None:
        """Raise when a route point lies beyond ``max_lat`` or ``min_lat``.

        Parameters
        ----------
        points : sequence of (lat, lon)
            Start, via points and goal, degrees.

        Raises
        ------
        sailopt.errors.ArgumentError
            A point north of ``max_lat`` or south of ``min_lat`` (the message names it and the limit).
        """
        if self.max_lat is None and self.min_lat is None:
            return
        names = ["start", *(f"via point {k}" for k in range(1, len(points) - 1)), "goal"]
        for name, point in zip(names, points, strict=True):
            try:
                lat, lon = (float(x) for x in point)
            except (TypeError, ValueError):
                continue  # not a position: the roadmap's own check names it
            if self.max_lat is not None and lat > self.max_lat:
                raise ArgumentError(f"the {name} ({lat:g}, {lon:g}) is north of max_lat ({self.max_lat:g})")
            if self.min_lat is not None and lat < self.min_lat:
                raise ArgumentError(f"the {name} ({lat:g}, {lon:g}) is south of min_lat ({self.min_lat:g})")


def condition_fields() -> tuple[str, ...]:
    """Names of the fields of :class:`SailingConditions`.

    Returns
    -------
    tuple of str
        Field names, in declaration order.
    """
    return tuple(f.name for f in dataclasses.fields(SailingConditions))


def _real(conditions: SailingConditions, name: str) -> float:
    """Field ``name`` as a float; ArgumentError when it is not a real number."""
    value = getattr(conditions, name)
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value):
        raise ArgumentError(f"{name} must be a finite number, got {value!r}")
    object.__setattr__(conditions, name, float(value))
    return float(value)


def _optional(conditions: SailingConditions, name: str, low: float, high: float, *, open_low: bool) -> None:
    """Check the optional field ``name`` is None or a real number in its range, and store it as a float."""
    if getattr(conditions, name) is None:
        return
    value = _real(conditions, name)
    if (value <= low if open_low else value < low) or value > high:
        bound = f"above {low:g}" if open_low else f"from {low:g} to {high:g}"
        raise ArgumentError(f"{name} must be a number {bound}, got {value!r}")


STILL_WATER = SailingConditions()
"""No current, no limits, the polar as measured, no engine."""
