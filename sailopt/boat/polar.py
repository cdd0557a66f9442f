"""Boat polar: boat speed as a function of true wind speed and true wind angle.

The table is kept in the units polar files use (knots, degrees); :meth:`Polar.speed` and
:meth:`Polar.best_vmg` take and return SI (m/s, rad).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from sailopt.errors import PolarError
from sailopt.units import KNOT_MS, kn_to_ms, ms_to_kn

_VMG_STEP_DEG = 0.1
"""Spacing of the TWA grid (degrees) over which :meth:`Polar.best_vmg` searches, table rows added."""

_ANGLE_DECIMALS = 6
"""Decimals (degrees) to which :meth:`Polar.without_dead_run` rounds its angle (float noise must
not make two rows of one angle)."""

_EDGE_DEG = 1e-3
"""Width (degrees) of the step from speed to none that :meth:`Polar.without_dead_run` adds."""

_VMG_CHUNK = 4096
"""Number of distinct TWS values processed at once by :meth:`Polar.best_vmg` (bounds memory)."""


@dataclass(frozen=True, eq=False)
class Polar:
    """Boat-speed table and its interpolation.

    Parameters
    ----------
    tws_kn : array_like, shape (m,)
        True wind speeds of the columns, knots; strictly increasing, >= 0.
    twa_deg : array_like, shape (n,)
        True wind angles of the rows, degrees; strictly increasing within [0, 180], n >= 2.
    bsp_kn : array_like, shape (n, m)
        Boat speed, knots; finite, >= 0.
    name : str
        Boat or table name.
    source : str or None
        File path or description of where the table came from.

    Notes
    -----
    Interpolation (:meth:`speed_kn`, :meth:`speed`):

    * TWA is symmetric: the table is looked up at ``|wrap_180(twa)|``, so -40° and 320° read
      like 40°.
    * Bilinear in (TWS, TWA) inside the table.
    * Below the first TWA row the speed is 0 (the no-go zone); above the last row (tables that
      stop at, e.g., 150°) it is held at the last row.
    * Between TWS 0 and the first column it falls linearly to 0 kn at TWS 0, unless the table has
      a 0 kn column, which is then used as is; above the last column it is held.
    * NaN or negative TWS, and NaN TWA, give NaN.

    Equality (``==``) compares the three tables exactly; ``name`` and ``source`` are metadata
    and do not take part. Arrays are stored as read-only float64 copies.
    """

    tws_kn: np.ndarray
    twa_deg: np.ndarray
    bsp_kn: np.ndarray
    name: str = ""
    source: str | None = None
    _tws_ext: np.ndarray = field(init=False, repr=False)
    _bsp_ext: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        where = f"{self.source}: " if self.source else ""
        tws, twa, bsp = (_frozen_array(a, where) for a in (self.tws_kn, self.twa_deg, self.bsp_kn))
        if tws.ndim != 1 or tws.size < 1:
            raise PolarError(f"{where}tws_kn must be a non-empty 1-D array, got shape {tws.shape}")
        if twa.ndim != 1 or twa.size < 2:
            raise PolarError(f"{where}twa_deg must be a 1-D array of >= 2 angles, got shape {twa.shape}")
        if not np.all(np.isfinite(tws)) or tws[0] < 0 or np.any(np.diff(tws) <= 0) or tws[-1] <= 0:
            raise PolarError(f"{where}tws_kn must be finite, >= 0, strictly increasing and not all 0: {tws}")
        if not np.all(np.isfinite(twa)) or twa[0] < 0 or twa[-1] > 180 or np.any(np.diff(twa) <= 0):
            raise PolarError(f"{where}twa_deg must be strictly increasing within [0, 180]: {twa}")
        if bsp.shape != (twa.size, tws.size):
            raise PolarError(f"{where}bsp_kn must have shape {(twa.size, tws.size)} (twa, tws), got {bsp.shape}")
        if not np.all(np.isfinite(bsp)) or np.any(bsp < 0):
            raise PolarError(f"{where}bsp_kn must be finite and >= 0")
        if not isinstance(self.name, str):
            raise PolarError(f"{where}name must be a str, got {type(self.name).__name__}")
        if self.source is not None and not isinstance(self.source, str | os.PathLike):
            raise PolarError(f"name {self.name!r}: source must be a str or None, got {type(self.source).__name__}")
        if tws[0] > 0:
            tws_ext = _readonly(np.concatenate([[0.0], tws]))
            bsp_ext = _readonly(np.hstack([np.zeros((twa.size, 1)), bsp]))
        else:
            tws_ext, bsp_ext = tws, bsp
        values = {"tws_kn": tws, "twa_deg": twa, "bsp_kn": bsp, "_tws_ext": tws_ext, "_bsp_ext": bsp_ext}
        for attr, value in values.items():
            object.__setattr__(self, attr, value)
        if self.source is not None:
            object.__setattr__(self, "source", os.fspath(self.source))

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Polar):
            return NotImplemented
        return (
            np.array_equal(self.tws_kn, other.tws_kn)
            and np.array_equal(self.twa_deg, other.twa_deg)
            and np.array_equal(self.bsp_kn, other.bsp_kn)
        )

    def speed_kn(self, tws_kn: ArrayLike, twa_deg: ArrayLike) -> np.ndarray:
        """Interpolated boat speed.

        Parameters
        ----------
        tws_kn : array_like
            True wind speed, knots.
        twa_deg : array_like
            True wind angle, degrees, any range and sign; broadcast against ``tws_kn``.

        Returns
        -------
        numpy.ndarray
            Boat speed, knots, of the broadcast shape (see the class notes for the rules).
        """
        tws, twa = np.broadcast_arrays(np.asarray(tws_kn, dtype=float), np.asarray(twa_deg, dtype=float))
        shape = tws.shape
        tws = tws.ravel()
        twa = np.fmod(np.abs(twa.ravel()), 360.0)  # |wrap_180(twa)|, exact for twa and -twa
        twa = np.where(twa > 180.0, 360.0 - twa, twa)
        rows, cols = self.twa_deg, self._tws_ext
        i = np.clip(np.searchsorted(rows, twa, side="right") - 1, 0, rows.size - 2)
        t = np.clip((twa - rows[i]) / (rows[i + 1] - rows[i]), 0.0, 1.0)
        j = np.clip(np.searchsorted(cols, tws, side="right") - 1, 0, cols.size - 2)
        u = np.clip((tws - cols[j]) / (cols[j + 1] - cols[j]), 0.0, 1.0)
        flat = self._bsp_ext.ravel()
        k = i * cols.size + j
        lower = flat[k] + u * (flat[k + 1] - flat[k])
        upper = flat[k + cols.size] + u * (flat[k + cols.size + 1] - flat[k + cols.size])
        out = lower + t * (upper - lower)
        out = np.where(twa < rows[0], 0.0, out)
        out = np.where(np.isnan(twa) | ~(tws >= 0), np.nan, out)
        return out.reshape(shape)

    def speed(self, tws_ms: ArrayLike, twa_rad: ArrayLike) -> np.ndarray:
        """Interpolated boat speed in SI.

        Parameters
        ----------
        tws_ms : array_like
            True wind speed, m/s.
        twa_rad : array_like
            True wind angle, radians, any range and sign; broadcast against ``tws_ms``.

        Returns
        -------
        numpy.ndarray
            Boat speed, m/s, of the broadcast shape.
        """
        return self.speed_kn(ms_to_kn(tws_ms), np.degrees(np.asarray(twa_rad, dtype=float))) * KNOT_MS

    def best_vmg(self, tws_ms: ArrayLike, upwind: bool = True) -> tuple[np.ndarray, np.ndarray]:
        """Best velocity made good towards (upwind) or away from (downwind) the wind.

        The interpolated polar is searched over TWA in [0°, 90°] (upwind) or [90°, 180°]
        (downwind) on a 0.1° grid that also contains every table row. Ties, including a polar
        that is zero at that TWS, resolve to the angle closest to the wind axis (0° upwind,
        180° downwind).

        Parameters
        ----------
        tws_ms : array_like
            True wind speed, m/s.
        upwind : bool
            Maximise ``speed * cos(twa)`` if true, ``-speed * cos(twa)`` otherwise.

        Returns
        -------
        twa_rad : numpy.ndarray
            Optimal true wind angle, radians, in [0, pi/2] (upwind) or [pi/2, pi] (downwind).
        vmg_ms : numpy.ndarray
            The VMG there, m/s, >= 0. Both have the shape of ``tws_ms``; NaN where it is NaN
            or negative.
        """
        tws_kn = ms_to_kn(tws_ms)
        shape = tws_kn.shape
        flat = tws_kn.ravel()
        valid = flat >= 0
        angles = np.full(flat.shape, np.nan)
        vmg_kn = np.full(flat.shape, np.nan)
        unique, inverse = np.unique(flat[valid], return_inverse=True)
        grid = self._vmg_grid(upwind)
        projection = np.cos(np.radians(grid)) * (1.0 if upwind else -1.0)
        best_angle = np.empty(unique.shape)
        best_vmg = np.empty(unique.shape)
        for start in range(0, unique.size, _VMG_CHUNK):
            chunk = unique[start : start + _VMG_CHUNK]
            vmg = self.speed_kn(chunk[:, None], grid[None, :]) * projection
            best = np.argmax(vmg, axis=1)
            best_angle[start : start + chunk.size] = grid[best]
            best_vmg[start : start + chunk.size] = vmg[np.arange(chunk.size), best]
        angles[valid] = best_angle[inverse]
        vmg_kn[valid] = np.maximum(best_vmg[inverse], 0.0)
        return np.radians(angles).reshape(shape), kn_to_ms(vmg_kn).reshape(shape)

    def beat_angle_deg(self, tws_kn: ArrayLike) -> np.ndarray:
        """Best upwind VMG angle, degrees in [0, 90], for TWS in knots.

        Parameters
        ----------
        tws_kn : array_like
            True wind speed, knots.

        Returns
        -------
        numpy.ndarray
            The TWA of the best upwind VMG (:meth:`best_vmg`), degrees; the shape of ``tws_kn``.
        """
        return np.degrees(self.best_vmg(kn_to_ms(tws_kn), upwind=True)[0])

    def run_angle_deg(self, tws_kn: ArrayLike) -> np.ndarray:
        """Best downwind VMG angle, degrees in [90, 180], for TWS in knots.

        Parameters
        ----------
        tws_kn : array_like
            True wind speed, knots.

        Returns
        -------
        numpy.ndarray
            The TWA of the best downwind VMG (:meth:`best_vmg`), degrees; the shape of ``tws_kn``.
        """
        return np.degrees(self.best_vmg(kn_to_ms(tws_kn), upwind=False)[0])

    def no_go_deg(self, tws_kn: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """Limits of the zones where tacking or gybing beats sailing straight, degrees.

        Parameters
        ----------
        tws_kn : array_like
            True wind speed, knots.

        Returns
        -------
        upwind_deg, downwind_deg : numpy.ndarray
            The beat angle and the run angle at ``tws_kn`` (knots): heading closer than
            ``upwind_deg`` to the wind, or further than ``downwind_deg`` from it, makes less VMG
            than sailing at that angle and tacking (gybing).
        """
        return self.beat_angle_deg(tws_kn), self.run_angle_deg(tws_kn)

    def sailing_range_deg(self, tws_kn: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """Smallest and largest |TWA| with speed: the edges of the zones where the boat cannot sail.

        Searched on a 0.1° grid that also contains every table row (per distinct wind speed, a
        few thousand at a time).

        Parameters
        ----------
        tws_kn : array_like
            True wind speed, knots.

        Returns
        -------
        lowest_deg, highest_deg : numpy.ndarray
            Degrees, the shape of ``tws_kn``; 180 and 0 where the polar has no speed at all.
        """
        tws = np.asarray(tws_kn, dtype=float)
        unique, inverse = np.unique(tws.ravel(), return_inverse=True)
        grid = np.unique(np.concatenate([np.arange(0.0, 1800.5) / 10.0, self.twa_deg]))
        lowest, highest = np.empty(unique.size), np.empty(unique.size)
        for start in range(0, unique.size, _VMG_CHUNK):
            part = slice(start, start + _VMG_CHUNK)
            moving = self.speed_kn(unique[part, None], grid[None, :]) > 0.0
            some = moving.any(axis=1)
            lowest[part] = np.where(some, grid[np.argmax(moving, axis=1)], 180.0)
            highest[part] = np.where(some, grid[grid.size - 1 - np.argmax(moving[:, ::-1], axis=1)], 0.0)
        return lowest[inverse].reshape(tws.shape), highest[inverse].reshape(tws.shape)

    def without_dead_run(self, margin_deg: float) -> Polar:
        """This polar with no speed within ``margin_deg`` of dead downwind.

        Dead downwind a boat's heading swings by the lee and its boom flips over (the simulated
        boat gybes unbidden there): a route it is to sail must stay clear. A row at
        ``180 - margin_deg`` is added (the columns interpolated there, which leaves their
        interpolation unchanged), and zero rows just beyond it (0.001°) and at 180°.

        Parameters
        ----------
        margin_deg : float
            Degrees, in [0, 90].

        Returns
        -------
        Polar
            The restricted table; name and source say so.

        Raises
        ------
        PolarError
            If ``margin_deg`` is outside [0, 90] or not finite.
        """
        if not (math.isfinite(margin_deg) and 0.0 <= margin_deg <= 90.0):
            raise PolarError(f"margin_deg must be within [0, 90], got {margin_deg}")
        limit = round(180.0 - margin_deg, _ANGLE_DECIMALS)
        edge = [limit, min(limit + _EDGE_DEG, 180.0), 180.0] if limit < 180.0 else [limit]
        rows = np.unique(np.round(np.concatenate([self.twa_deg, edge]), _ANGLE_DECIMALS))
        bsp = self.speed_kn(self.tws_kn[None, :], rows[:, None])
        return Polar(tws_kn=self.tws_kn, twa_deg=rows, bsp_kn=np.where(rows[:, None] > limit, 0.0, bsp),
                     name=f"{self.name} (not within {margin_deg:g}° of dead downwind)",
                     source=f"{self.source or self.name}, without {margin_deg:g}° of dead run")

    def _vmg_grid(self, upwind: bool) -> np.ndarray:
        """TWA search grid, degrees, ordered from the wind axis outwards (for tie-breaking)."""
        fine = np.arange(0, round(90 / _VMG_STEP_DEG) + 1) * _VMG_STEP_DEG
        if upwind:
            rows = self.twa_deg[self.twa_deg <= 90]
            return np.union1d(fine, rows)
        rows = self.twa_deg[self.twa_deg >= 90]
        return np.union1d(180.0 - fine, rows)[::-1]


def _frozen_array(values: ArrayLike, where: str) -> np.ndarray:
    try:
        array = np.array(values, dtype=float)
    except (TypeError, ValueError) as exc:
        raise PolarError(f"{where}polar table is not numeric: {exc}") from exc
    return _readonly(array)


def _readonly(array: np.ndarray) -> np.ndarray:
    array.flags.writeable = False
    return array
