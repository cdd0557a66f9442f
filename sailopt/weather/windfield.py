"""Gridded 10 m wind forecast and fast vectorised sampling.

A :class:`WindField` holds ``u``/``v`` (m/s, eastward/northward) on a regular latitude/longitude
grid and a strictly increasing axis of valid times. Sampling is bilinear in space and linear in
time, using index arithmetic on the regular axes (no search per point).

Conventions
-----------
* Latitudes ascend. Longitudes ascend and are *continuous*: no jump at 0° or 180°, with
  ``lon[0]`` in [0, 360) ("0–360 storage"). A grid crossing 0° is stored e.g. as 341.25..360.25,
  one crossing the antimeridian as 130..250. Query longitudes may use any convention; they are
  wrapped onto the grid.
* A grid whose longitudes cover the full circle (``nlon * lon_step == 360``) is periodic: a point
  between the last column and 360° interpolates between the last and the first column.
* Times are valid times. A field with a single time step is valid only *at* that time (querying
  any other time is out of domain); use two steps with equal values (as :meth:`WindField.uniform`
  does) for a steady wind over a period.
* Gusts (m/s) and significant wave height (m) are optional (``None`` when the forecast has none),
  on the wind's grid and times, NaN where missing (land for waves, steps the file lacks). They are
  read with :meth:`WindField.sample_extra`, by the same bilinear/linear rules: a point whose
  interpolation reads a NaN cell gets NaN. The cells read are the 2×2 corners around the point at
  the two steps around its time, including those of weight 0 (a point on a node, or at a valid
  time, still reads its cell's other corners, or the next step), exactly as for ``u``/``v`` and
  in the routing kernels' ``wind_at``.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Any

import numpy as np
import xarray as xr
from numpy.typing import ArrayLike

from sailopt.errors import OutOfDomainError, WeatherDataError
from sailopt.units import wind_components, wind_speed_direction, wrap_360

_REL_TOL = 1e-6
"""Tolerance, in grid cells, for a query point on the border of the grid."""

_SPACING_TOL = 1e-3
"""Allowed relative deviation of grid spacing from regular."""

MAX_GUST_MS = 100.0
"""Largest plausible forecast gust, m/s (the record measured gust, in a 1996 tropical cyclone, is 113 m/s;
model gusts stay far below it)."""

MAX_WAVE_HEIGHT_M = 40.0
"""Largest plausible significant wave height, m (the largest recorded is about 19 m)."""

EXTRA_FIELDS = ("gust", "wave_height")
"""Optional :class:`WindField` arrays beside ``u``/``v``, in the shape of ``u``."""

_EXTRA_LIMITS = {"gust": ("gust", "m/s", MAX_GUST_MS), "wave_height": ("wave height", "m", MAX_WAVE_HEIGHT_M)}


@dataclass(frozen=True)
class WindSample:
    """Wind sampled at query points (all arrays share the broadcast shape of the query).

    Parameters
    ----------
    u, v : np.ndarray
        Eastward and northward components, m/s (NaN outside the domain with ``mask=True``).
    tws : np.ndarray
        True wind speed, m/s.
    twd : np.ndarray
        True wind direction, degrees "from", in [0, 360).
    inside : np.ndarray of bool
        True where the point lies within the grid and forecast span.
    """

    u: np.ndarray
    v: np.ndarray
    tws: np.ndarray
    twd: np.ndarray
    inside: np.ndarray


@dataclass(frozen=True)
class ExtraSample:
    """Gust and wave height sampled at query points (arrays share the broadcast shape of the query).

    Parameters
    ----------
    gust : np.ndarray or None
        Gust speed, m/s; None when the field has no gusts. NaN outside the domain (with
        ``mask=True``) and where the interpolation reads a missing cell.
    wave_height : np.ndarray or None
        Significant wave height, m; None when the field has no wave heights. NaN as for ``gust``
        (land cells are missing in wave models).
    inside : np.ndarray of bool
        True where the point lies within the grid and forecast span.
    """

    gust: np.ndarray | None
    wave_height: np.ndarray | None
    inside: np.ndarray


def to_epoch_seconds(time: Any) -> np.ndarray:
    """Convert datetime64 values (any unit), datetimes or float seconds to float seconds since 1970-01-01T00:00Z."""
    arr = np.asarray(time)
    if arr.dtype.kind in "fiu":
        return arr.astype(float)
    if arr.dtype.kind != "M":
        try:
            arr = arr.astype("datetime64[ns]")
        except (TypeError, ValueError) as exc:
            raise TypeError(f"time must be datetime64 or float seconds since 1970, got {arr.dtype}") from exc
    ns = arr.astype("datetime64[ns]")
    if np.any(np.isnat(ns)):
        raise ValueError("time contains NaT")
    return ns.astype(np.int64).astype(float) / 1e9


def _regular_axis(values: np.ndarray, name: str) -> np.ndarray:
    """Check a strictly ascending, regularly spaced axis and return it exactly regular."""
    if values.ndim != 1:
        raise WeatherDataError(f"{name} must be a 1-D axis, got {values.ndim} dimensions")
    if values.size < 2:
        raise WeatherDataError(f"{name} axis must hold at least 2 values, got {values.size}")
    if not np.all(np.isfinite(values)):
        raise WeatherDataError(f"{name} contains non-finite values")
    diffs = np.diff(values)
    step = (values[-1] - values[0]) / (values.size - 1)
    if step <= 0 or np.any(np.abs(diffs - step) > _SPACING_TOL * step):
        raise WeatherDataError(
            f"{name} must be strictly ascending and regularly spaced; spacing ranges "
            f"{diffs.min():g}..{diffs.max():g} degrees"
        )
    return values[0] + step * np.arange(values.size)


def _checked_extra(name: str, value: Any, shape: tuple[int, int, int]) -> np.ndarray:
    """``value`` as a read-only float array of ``shape`` within the plausible range of ``name`` (NaN allowed)."""
    label, unit, top = _EXTRA_LIMITS[name]
    arr = np.asarray(value)
    if arr.dtype not in (np.float32, np.float64):
        if arr.dtype.kind not in "iuf":
            raise WeatherDataError(f"{name} must hold numbers ({unit}), got dtype {arr.dtype}")
        arr = arr.astype(float)
    if arr.shape != shape:
        raise WeatherDataError(f"{name} must have the shape of u (ntime, nlat, nlon) = {shape}, got {arr.shape}")
    if np.any(np.isinf(arr)):
        raise WeatherDataError(f"{name} holds infinite values (missing values must be NaN)")
    if not np.all(np.isnan(arr)):
        low, high = float(np.nanmin(arr)), float(np.nanmax(arr))
        if low < 0.0 or high > top:
            bad = low if low < 0.0 else high
            raise WeatherDataError(f"implausible {label} {bad:g} {unit} (expected 0..{top:g} {unit}; wrong units or corrupt data?)")
    arr = arr.view()
    arr.flags.writeable = False
    return arr


def _continuous_lon_order(lon: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Column order and continuous longitudes (first in [0, 360)) for longitudes in any convention.

    The grid is taken to start just after the widest gap between consecutive longitudes on the
    circle, which handles grids stored crossing 0° or 180°, in -180..180 or 0..360, ascending,
    descending or rotated. Duplicated columns (0° and 360° both present) are dropped.
    """
    wrapped = wrap_360(lon)
    order = np.argsort(wrapped, kind="stable")
    ring = wrapped[order]
    keep = np.concatenate([[True], np.diff(ring) > 1e-9])
    order, ring = order[keep], ring[keep]
    gaps = np.diff(np.concatenate([ring, [ring[0] + 360.0]]))
    widest = gaps.max()
    # On a full circle every gap is equal: start at the smallest longitude.
    start = 0 if widest - gaps.min() <= _SPACING_TOL * widest else (int(np.argmax(gaps)) + 1) % ring.size
    order = np.roll(order, -start)
    ring = np.roll(ring, -start)
    continuous = ring[0] + np.concatenate([[0.0], np.cumsum(np.mod(np.diff(ring), 360.0))])
    return order, continuous


@dataclass(frozen=True, eq=False)
class WindField:
    """10 m wind on a regular lat/lon grid over a sequence of valid times.

    Build with :meth:`from_arrays` (which normalises axes) or :func:`sailopt.weather.open_forecast`;
    the constructor only validates.

    Parameters
    ----------
    lat : np.ndarray
        Latitudes, degrees, strictly ascending, regular.
    lon : np.ndarray
        Longitudes, degrees, strictly ascending, regular, continuous, ``lon[0]`` in [0, 360).
    time : np.ndarray
        Valid times, ``datetime64[ns]``, strictly increasing (at least one).
    u, v : np.ndarray
        Eastward and northward wind, m/s, shape ``(ntime, nlat, nlon)``.
    run_time : np.datetime64 or None
        Analysis (reference) time of the forecast run.
    centre, centre_description : str
        GRIB centre short name (``"kwbc"``, ``"ecmf"``, ``"lfpw"``) and its description.
    model : str
        ``"GFS"``, ``"IFS"``, ``"AROME"`` or ``""`` (see :func:`sailopt.weather.grib.model_name`).
    edition : int or None
        GRIB edition, None if not GRIB or mixed.
    sources : tuple of str
        Files the field was read from.
    gust : np.ndarray or None
        Wind gust speed, m/s, shape of ``u``, NaN where missing; None when the forecast has none.
    wave_height : np.ndarray or None
        Significant wave height (wind waves and swell), m, shape of ``u``, NaN where missing
        (land); None when the forecast has none.
    """

    lat: np.ndarray
    lon: np.ndarray
    time: np.ndarray
    u: np.ndarray
    v: np.ndarray
    run_time: np.datetime64 | None = None
    centre: str = ""
    centre_description: str = ""
    model: str = ""
    edition: int | None = None
    sources: tuple[str, ...] = ()
    gust: np.ndarray | None = None
    wave_height: np.ndarray | None = None

    def __post_init__(self) -> None:
        lat = _regular_axis(np.asarray(self.lat, dtype=float), "lat")
        lon = _regular_axis(np.asarray(self.lon, dtype=float), "lon")
        if not 0.0 <= lon[0] < 360.0:
            raise WeatherDataError(f"lon[0] must be in [0, 360), got {lon[0]:g}")
        step = lon[1] - lon[0]
        if lon.size * step > 360.0 * (1 + _SPACING_TOL):
            raise WeatherDataError(f"lon spans more than 360 degrees ({lon[0]:g}..{lon[-1]:g})")
        if lat[0] < -90.0 - 1e-6 or lat[-1] > 90.0 + 1e-6:
            raise WeatherDataError(f"lat outside -90..90 ({lat[0]:g}..{lat[-1]:g})")
        try:
            time = np.asarray(self.time).astype("datetime64[ns]").reshape(-1)
        except (TypeError, ValueError) as exc:
            raise WeatherDataError(f"time must be datetime64 values: {exc}") from exc
        if time.size < 1 or np.any(np.isnat(time)) or np.any(np.diff(time) <= np.timedelta64(0, "ns")):
            raise WeatherDataError("time must hold at least one valid time, strictly increasing")
        shape = (time.size, lat.size, lon.size)
        arrays = {}
        for name in ("u", "v"):
            arr = np.asarray(getattr(self, name))
            if arr.dtype not in (np.float32, np.float64):
                arr = arr.astype(float)
            if arr.shape != shape:
                raise WeatherDataError(f"{name} must have shape (ntime, nlat, nlon) = {shape}, got {arr.shape}")
            arr = arr.view()
            arr.flags.writeable = False
            arrays[name] = arr
        for name, value in (("lat", lat), ("lon", lon), ("time", time)):
            value = value.view()
            value.flags.writeable = False
            object.__setattr__(self, name, value)
        object.__setattr__(self, "u", arrays["u"])
        object.__setattr__(self, "v", arrays["v"])
        for name in EXTRA_FIELDS:
            if getattr(self, name) is not None:
                object.__setattr__(self, name, _checked_extra(name, getattr(self, name), shape))
        if self.run_time is not None:
            object.__setattr__(self, "run_time", np.datetime64(self.run_time, "ns"))
        object.__setattr__(self, "sources", tuple(str(s) for s in self.sources))
        object.__setattr__(self, "_time_s", time.astype(np.int64).astype(float) / 1e9)

    # ------------------------------------------------------------------ construction

    @classmethod
    def from_arrays(
        cls, lat: ArrayLike, lon: ArrayLike, time: ArrayLike, u: ArrayLike, v: ArrayLike, *,
        gust: ArrayLike | None = None, wave_height: ArrayLike | None = None, **meta: Any
    ) -> WindField:
        """Build a field from arrays in any axis order and longitude convention.

        Parameters
        ----------
        lat, lon : array_like
            1-D axes, degrees; latitudes ascending or descending; longitudes in any convention
            (-180..180, 0..360, crossing 0° or 180°, descending, or with a duplicated 360° column).
        time : array_like
            Valid times (datetime64 or anything numpy converts); sorted here.
        u, v : array_like
            m/s, shape ``(ntime, nlat, nlon)`` (or ``(nlat, nlon)`` for a single time).
        gust : array_like, optional
            Gust speed, m/s, in the shape of ``u``; NaN where missing. Re-ordered with ``u``.
        wave_height : array_like, optional
            Significant wave height, m, in the shape of ``u``; NaN where missing. Re-ordered with ``u``.
        **meta
            Other :class:`WindField` attributes (``run_time``, ``centre``, ...).

        Returns
        -------
        WindField
            The field on ascending latitudes, continuous longitudes and ascending times.

        Raises
        ------
        WeatherDataError
            Irregular or inconsistent axes, duplicated times, wrong shapes, gusts or wave heights
            out of their plausible range.
        """
        lat = np.asarray(lat, dtype=float).reshape(-1)
        lon = np.asarray(lon, dtype=float).reshape(-1)
        time = np.asarray(time).astype("datetime64[ns]").reshape(-1)
        u = np.asarray(u)
        v = np.asarray(v)
        if u.ndim == 2:
            u, v = u[None], v[None]
        expected = (time.size, lat.size, lon.size)
        if u.shape != expected or v.shape != expected:
            raise WeatherDataError(f"u and v must have shape (ntime, nlat, nlon) = {expected}, got {u.shape} and {v.shape}")
        extras = {}
        for name, value in (("gust", gust), ("wave_height", wave_height)):
            if value is not None:
                arr = np.asarray(value)
                arr = arr[None] if arr.ndim == 2 else arr
                if arr.shape != expected:
                    raise WeatherDataError(f"{name} must have the shape of u {expected}, got {arr.shape}")
                extras[name] = arr
        t_order = np.argsort(time, kind="stable")
        time = time[t_order]
        if np.any(np.diff(time) == np.timedelta64(0, "ns")):
            dup = time[1:][np.diff(time) == np.timedelta64(0, "ns")][0]
            raise WeatherDataError(f"inconsistent steps: duplicated valid time {dup}")
        lat_order = np.argsort(lat, kind="stable")
        lon_order, lon_cont = _continuous_lon_order(lon)
        def reorder(arr: np.ndarray) -> np.ndarray:
            return arr[t_order][:, lat_order][:, :, lon_order]

        extras = {name: reorder(arr) for name, arr in extras.items()}
        return cls(lat=lat[lat_order], lon=lon_cont, time=time, u=reorder(u), v=reorder(v), **extras, **meta)

    @classmethod
    def uniform(
        cls,
        speed_ms: float,
        direction_deg: float,
        lat_range: tuple[float, float] = (-80, 80),
        lon_range: tuple[float, float] = (0, 360),
        time_range: tuple[np.datetime64, np.datetime64] = (np.datetime64("2000-01-01"), np.datetime64("2100-01-01")),
        resolution_deg: float = 0.5,
    ) -> WindField:
        """A steady, uniform wind: two time steps at the ends of ``time_range`` with equal values.

        Parameters
        ----------
        speed_ms : float
            Wind speed, m/s.
        direction_deg : float
            Direction the wind blows from, degrees.
        lat_range, lon_range : tuple of float
            Grid extent, degrees; a ``lon_range`` of 360° gives a periodic global grid.
        time_range : tuple of np.datetime64
            First and last valid time.
        resolution_deg : float
            Grid spacing, degrees.
        """
        if resolution_deg <= 0:
            raise ValueError(f"resolution_deg must be positive, got {resolution_deg}")
        n_lat = round((lat_range[1] - lat_range[0]) / resolution_deg) + 1
        lon_span = lon_range[1] - lon_range[0]
        n_lon = round(lon_span / resolution_deg)
        if lon_span < 360.0:
            n_lon += 1
        lat = lat_range[0] + resolution_deg * np.arange(n_lat)
        lon = lon_range[0] + resolution_deg * np.arange(n_lon)
        time = np.array([np.datetime64(time_range[0], "ns"), np.datetime64(time_range[1], "ns")])
        u0, v0 = wind_components(speed_ms, direction_deg)
        shape = (2, n_lat, n_lon)
        return cls.from_arrays(lat, lon, time, np.full(shape, float(u0)), np.full(shape, float(v0)))

    # ------------------------------------------------------------------ description

    @property
    def lat_step_deg(self) -> float:
        """Latitude spacing, degrees."""
        return float(self.lat[1] - self.lat[0])

    @property
    def lon_step_deg(self) -> float:
        """Longitude spacing, degrees."""
        return float(self.lon[1] - self.lon[0])

    @property
    def resolution_deg(self) -> float:
        """Coarser of the two grid spacings, degrees."""
        return max(self.lat_step_deg, self.lon_step_deg)

    @property
    def is_global(self) -> bool:
        """True when the longitudes cover the full circle (periodic grid)."""
        return abs(self.lon.size * self.lon_step_deg - 360.0) <= _SPACING_TOL * self.lon_step_deg

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """``(lat_min, lat_max, lon_min, lon_max)`` in degrees, for display.

        ``lon_min`` is in -180..180 and ``lon_max = lon_min + span``, so ``lon_max > 180`` only when
        the grid crosses the antimeridian (e.g. 130..250, or 0..359 for a global grid).
        """
        lon_min = float(self.lon[0] - 360.0 if self.lon[0] >= 180.0 else self.lon[0])
        return float(self.lat[0]), float(self.lat[-1]), lon_min, lon_min + float(self.lon[-1] - self.lon[0])

    @property
    def time_span(self) -> tuple[np.datetime64, np.datetime64]:
        """First and last valid time."""
        return self.time[0], self.time[-1]

    @property
    def steps(self) -> int:
        """Number of valid times."""
        return int(self.time.size)

    def max_speed_ms(self) -> float:
        """Largest wind speed on the grid over all steps, m/s.

        Returns
        -------
        float
            The largest ``hypot(u, v)`` over the grid and time steps (NaN cells ignored), m/s.
        """
        return float(np.nanmax(np.hypot(self.u, self.v)))

    def _domain_text(self) -> str:
        lat_min, lat_max, lon_min, lon_max = self.bounds
        return (
            f"lat {lat_min:g}..{lat_max:g}, lon {lon_min:g}..{lon_max:g}, "
            f"time {self.time[0]}..{self.time[-1]}"
        )

    # ------------------------------------------------------------------ sampling

    def _locate(self, time: Any, lat: ArrayLike, lon: ArrayLike) -> dict[str, np.ndarray]:
        """Broadcast query points; corner indices, weights and the inside mask."""
        t_s, lat_q, lon_q = np.broadcast_arrays(
            to_epoch_seconds(time), np.asarray(lat, dtype=float), np.asarray(lon, dtype=float)
        )
        ts = self._time_s
        n_t, n_lat, n_lon = self.u.shape
        if n_t == 1:
            k = np.zeros(t_s.shape, dtype=np.intp)
            wt = np.zeros(t_s.shape)
            inside = t_s == ts[0]
        else:
            k = np.clip(np.searchsorted(ts, t_s, side="right") - 1, 0, n_t - 2)
            wt = (t_s - ts[k]) / (ts[k + 1] - ts[k])
            inside = (t_s >= ts[0]) & (t_s <= ts[-1])

        fy = (lat_q - self.lat[0]) / self.lat_step_deg
        inside &= (fy >= -_REL_TOL) & (fy <= n_lat - 1 + _REL_TOL)
        j = np.clip(np.floor(fy), 0, n_lat - 2).astype(np.intp)
        wy = np.clip(fy - j, 0.0, 1.0)

        step = self.lon_step_deg
        fx = np.mod(lon_q - self.lon[0], 360.0) / step
        period = 360.0 / step
        if self.is_global:
            i = np.floor(fx).astype(np.intp)
            wx = np.clip(fx - i, 0.0, 1.0)
            i = np.mod(i, n_lon)
            i1 = np.mod(i + 1, n_lon)
        else:
            fx = np.where(fx >= period - _REL_TOL, fx - period, fx)  # just west of lon[0] by rounding
            inside &= (fx >= -_REL_TOL) & (fx <= n_lon - 1 + _REL_TOL)
            i = np.clip(np.floor(fx), 0, n_lon - 2).astype(np.intp)
            wx = np.clip(fx - i, 0.0, 1.0)
            i1 = i + 1
        inside &= np.isfinite(t_s) & np.isfinite(lat_q) & np.isfinite(lon_q)
        return {"k": k, "wt": wt, "j": j, "wy": wy, "i": i, "i1": i1, "wx": wx, "inside": inside,
                "t": t_s, "lat": lat_q, "lon": lon_q}

    def contains(self, time: Any, lat: ArrayLike, lon: ArrayLike) -> np.ndarray:
        """Boolean mask of query points inside the grid and the forecast span (same rules as :meth:`sample`).

        Parameters
        ----------
        time : np.datetime64, array of them, or float
            Valid time(s); floats are seconds since 1970-01-01T00:00Z.
        lat, lon : array_like
            Degrees; longitudes in any convention. ``time``, ``lat`` and ``lon`` broadcast together.

        Returns
        -------
        numpy.ndarray of bool
            True where the point is inside, in the broadcast shape of the query.
        """
        return self._locate(time, lat, lon)["inside"]

    def sample(self, time: Any, lat: ArrayLike, lon: ArrayLike, *, mask: bool = False) -> WindSample:
        """Wind at query points: bilinear in space, linear in time.

        Parameters
        ----------
        time : np.datetime64, array of them, or float
            Valid time(s); floats are seconds since 1970-01-01T00:00Z.
        lat, lon : array_like
            Degrees; longitudes in any convention. ``time``, ``lat`` and ``lon`` broadcast together.
        mask : bool
            If True, points outside the domain give NaN and ``inside`` is False there instead of
            raising.

        Returns
        -------
        WindSample
            Components, true wind speed and direction, and the inside mask at the query points.

        Raises
        ------
        OutOfDomainError
            A point is outside the grid or forecast span (only when ``mask`` is False).
        """
        loc = self._located(time, lat, lon, mask)
        inside = loc["inside"]
        total = self._interpolate(self._uv, loc)
        u, v = total.real.copy(), total.imag.copy()
        tws, twd = wind_speed_direction(u, v)
        twd = np.where(inside, twd, np.nan)
        return WindSample(u=u, v=v, tws=tws, twd=twd, inside=inside)

    def sample_extra(self, time: Any, lat: ArrayLike, lon: ArrayLike, *, mask: bool = False) -> ExtraSample:
        """Gust and significant wave height at query points: bilinear in space, linear in time.

        The rules are :meth:`sample`'s; a point whose interpolation reads a missing (NaN) cell,
        such as a land cell of a wave model or a step the file lacks, gets NaN, even when that
        cell's weight is 0 (see the module notes).

        Parameters
        ----------
        time : np.datetime64, array of them, or float
            Valid time(s); floats are seconds since 1970-01-01T00:00Z.
        lat, lon : array_like
            Degrees; longitudes in any convention. ``time``, ``lat`` and ``lon`` broadcast together.
        mask : bool
            If True, points outside the domain give NaN and ``inside`` is False there instead of
            raising.

        Returns
        -------
        ExtraSample
            Gust (m/s) and wave height (m) at the query points, each None when the field has
            none, and the inside mask.

        Raises
        ------
        OutOfDomainError
            A point is outside the grid or forecast span (only when ``mask`` is False).
        """
        loc = self._located(time, lat, lon, mask)
        values = {name: None if getattr(self, name) is None else self._interpolate(self._flat(name), loc)
                  for name in EXTRA_FIELDS}
        return ExtraSample(gust=values["gust"], wave_height=values["wave_height"], inside=loc["inside"])

    def _located(self, time: Any, lat: ArrayLike, lon: ArrayLike, mask: bool) -> dict[str, np.ndarray]:
        """:meth:`_locate`, raising :class:`OutOfDomainError` for the first point outside unless ``mask``."""
        loc = self._locate(time, lat, lon)
        inside = loc["inside"]
        if not mask and not np.all(inside):
            first = int(np.flatnonzero(~inside.reshape(-1))[0])
            t_s, lat_q, lon_q = (loc[key].reshape(-1)[first] for key in ("t", "lat", "lon"))
            when = np.datetime64(round(t_s * 1e9), "ns") if np.isfinite(t_s) else "NaN"
            raise OutOfDomainError(
                f"point #{first} (time {when}, lat {lat_q:g}, lon {lon_q:g}) is outside the forecast "
                f"domain ({self._domain_text()})"
            )
        return loc

    def _interpolate(self, flat: np.ndarray, loc: dict[str, np.ndarray]) -> np.ndarray:
        """Bilinear-in-space, linear-in-time interpolation of the flattened cube ``flat`` (NaN outside)."""
        inside = loc["inside"]
        n_lat, n_lon = self.u.shape[1:]
        plane = n_lat * n_lon
        row0 = loc["k"] * plane + loc["j"] * n_lon
        wx, wy, wt = loc["wx"], loc["wy"], loc["wt"]
        corners = ((row0 + loc["i"], (1 - wx) * (1 - wy)), (row0 + loc["i1"], wx * (1 - wy)),
                   (row0 + n_lon + loc["i"], (1 - wx) * wy), (row0 + n_lon + loc["i1"], wx * wy))
        total = np.zeros(inside.shape, dtype=np.complex128 if flat.dtype.kind == "c" else np.float64)
        for index, weight in corners:
            total += flat.take(index) * (weight * (1 - wt))
            if self.u.shape[0] > 1:
                total += flat.take(index + plane) * (weight * wt)
        total[~inside] = complex(np.nan, np.nan) if flat.dtype.kind == "c" else np.nan
        return total

    def _flat(self, name: str) -> np.ndarray:
        """The optional array ``name`` flattened (a view, no copy)."""
        return np.asarray(getattr(self, name)).reshape(-1)

    @functools.cached_property
    def _uv(self) -> np.ndarray:
        """``u + i v`` flattened: one gather fetches both components of a corner."""
        return (self.u + 1j * self.v).reshape(-1)

    # ------------------------------------------------------------------ export

    def to_dataset(self) -> xr.Dataset:
        """The field as an :class:`xarray.Dataset` with ``u10``/``v10`` (m s-1) on ``time``, ``latitude``, ``longitude``.

        Gusts and wave heights, when present, are ``gust`` (m s-1) and ``swh`` (m).

        Metadata go to attributes (``run_time`` as ISO text, absent when unknown); the result can be
        written to netCDF and read back with :func:`sailopt.weather.open_forecast`.

        Returns
        -------
        xarray.Dataset
            ``u10`` and ``v10`` (m s-1) (and ``gust``, ``swh`` when present), shape ``(time,
            latitude, longitude)``, coordinates in degrees, and the metadata as attributes.
        """
        attrs: dict[str, Any] = {
            "centre": self.centre,
            "centre_description": self.centre_description,
            "model": self.model,
            "sources": "\n".join(self.sources),
        }
        if self.run_time is not None:
            attrs["run_time"] = str(self.run_time)
        if self.edition is not None:
            attrs["edition"] = self.edition
        dims = ("time", "latitude", "longitude")
        variables = {
            "u10": (dims, np.asarray(self.u), {"units": "m s-1", "long_name": "10 metre U wind component"}),
            "v10": (dims, np.asarray(self.v), {"units": "m s-1", "long_name": "10 metre V wind component"}),
        }
        if self.gust is not None:
            variables["gust"] = (dims, np.asarray(self.gust), {
                "units": "m s-1", "long_name": "Wind speed (gust)", "standard_name": "wind_speed_of_gust"})
        if self.wave_height is not None:
            variables["swh"] = (dims, np.asarray(self.wave_height), {
                "units": "m", "long_name": "Significant height of combined wind waves and swell",
                "standard_name": "sea_surface_wave_significant_height"})
        return xr.Dataset(
            variables,
            coords={
                "time": ("time", np.asarray(self.time)),
                "latitude": ("latitude", np.asarray(self.lat), {"units": "degrees_north"}),
                "longitude": ("longitude", np.asarray(self.lon), {"units": "degrees_east"}),
            },
            attrs=attrs,
        )
