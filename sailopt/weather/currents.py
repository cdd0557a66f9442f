"""Ocean surface currents: opening netCDF files into a :class:`CurrentField` and sampling it.

A :class:`CurrentField` has the sampling contract of :class:`~sailopt.weather.windfield.WindField`
(regular lat/lon grid, bilinear in space, linear in time, any longitude convention) and is built on
one: the grid, axes and interpolation are WindField's. On top of it come the two things currents
need and wind does not:

* **gaps**: land and cells without coverage (HF radar) are NaN. A point whose interpolation needs a
  NaN cell is an error, unless ``nan_as_zero`` treats those cells as still water;
* **hold**: a file that does not cover the requested time (often a single analysis) may be used at
  its nearest time step.

Reading (:func:`open_currents`): in netCDF the eastward/northward pair is found by CF
``standard_name``, then by common variable names (:data:`CURRENT_NAMES`); a depth axis gives its
shallowest level; units (m/s, cm/s, knots) come from ``units`` or a trailing ``(unit)`` in
``long_name``. GRIB2 files are read by :func:`sailopt.weather.grib.read_grib_currents`
(discipline 10, category 1, parameters 2 and 3, in m/s). Curvilinear and staggered grids (ROMS)
are rejected with a message saying why.
"""

from __future__ import annotations

import dataclasses
import functools
import logging
import re
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr
from numpy.typing import ArrayLike

from sailopt.errors import OutOfDomainError, WeatherDataError
from sailopt.units import KNOT_MS, wrap_360
from sailopt.weather.grib import CURRENT_PARAMETERS, PathArg, expand_paths, read_grib_currents
from sailopt.weather.windfield import WindField, to_epoch_seconds

logger = logging.getLogger(__name__)

MAX_COMPONENT_MS = 10.0
"""Largest plausible magnitude of a current component; beyond it the units or the data are wrong."""

CURRENT_STANDARD_NAMES = (
    ("surface_eastward_sea_water_velocity", "surface_northward_sea_water_velocity"),
    ("eastward_sea_water_velocity", "northward_sea_water_velocity"),
    ("surface_geostrophic_eastward_sea_water_velocity", "surface_geostrophic_northward_sea_water_velocity"),
)
"""CF standard names of (eastward, northward) current components, in order of preference."""

CURRENT_NAMES = (
    ("uo", "vo"), ("utotal", "vtotal"), ("water_u", "water_v"), ("ugos", "vgos"), ("u", "v"),
    ("eastward_eulerian_current_velocity", "northward_eulerian_current_velocity"),
)
"""Variable names of (eastward, northward) components tried when no standard name matches."""

_KNOWN_STANDARD_NAMES = {name for pair in CURRENT_STANDARD_NAMES for name in pair}
_LAT_NAMES = ("lat", "latitude", "nav_lat")
_LON_NAMES = ("lon", "longitude", "nav_lon")
_TIME_NAMES = ("time", "valid_time", "ocean_time")
_DEPTH_NAMES = ("depth", "z", "lev", "level", "deptht", "depthu")
_SPEED_UNITS = re.compile(
    r"(?P<length>c?m|(?:centi)?met(?:er|re)s?)\s*"
    r"(?:/\s*(?:s|sec|seconds?)|[\s.]*(?:s|sec|seconds?)\s*(?:-1|\*\*-1|\^-1)|\s+per\s+(?:s|sec|second))"
)
_KNOT_UNITS = {"kt", "kts", "knot", "knots"}
_NETCDF_MAGIC = (b"CDF\x01", b"CDF\x02", b"CDF\x05", b"\x89HDF")


@dataclasses.dataclass(frozen=True)
class CurrentSample:
    """Current sampled at query points (all arrays share the broadcast shape of the query).

    Parameters
    ----------
    u, v : np.ndarray
        Eastward and northward components, m/s (NaN outside the domain or at gaps with ``mask=True``).
    speed : np.ndarray
        Current speed, m/s.
    direction : np.ndarray
        Direction the current flows *towards*, degrees clockwise from true north, in [0, 360)
        (oceanographic convention, the opposite of wind's "from").
    inside : np.ndarray of bool
        True where the point lies within the grid and time span (always in time with ``hold``).
    """

    u: np.ndarray
    v: np.ndarray
    speed: np.ndarray
    direction: np.ndarray
    inside: np.ndarray


@dataclasses.dataclass(frozen=True, eq=False)
class CurrentField:
    """Surface current on a regular lat/lon grid over a sequence of valid times.

    Build with :meth:`from_arrays` or :func:`open_currents`; the constructor only validates (the
    axis rules are :class:`~sailopt.weather.windfield.WindField`'s).

    Parameters
    ----------
    lat, lon : np.ndarray
        Degrees, ascending, regular; ``lon`` continuous with ``lon[0]`` in [0, 360).
    time : np.ndarray
        Valid times, ``datetime64[ns]``, strictly increasing (at least one).
    u, v : np.ndarray
        Eastward and northward current, m/s, shape ``(ntime, nlat, nlon)``; NaN on land and gaps.
    hold : bool
        Default of :meth:`sample`'s ``hold``: a time outside the span uses the nearest time step.
    nan_as_zero : bool
        Default of :meth:`sample`'s ``nan_as_zero``: NaN cells count as zero current.
    sources : tuple of str
        Files the field was read from.
    variables : tuple of str
        Names of the eastward and northward variables in the files (``UOGRD``/``VOGRD`` for GRIB2;
        empty when built from arrays).
    depth_m : float or None
        Depth of the level read, m (positive down); None when the files have no depth axis.
    """

    lat: np.ndarray
    lon: np.ndarray
    time: np.ndarray
    u: np.ndarray
    v: np.ndarray
    hold: bool = False
    nan_as_zero: bool = False
    sources: tuple[str, ...] = ()
    variables: tuple[str, ...] = ()
    depth_m: float | None = None

    def __post_init__(self) -> None:
        grid = WindField(lat=self.lat, lon=self.lon, time=self.time, u=self.u, v=self.v)
        for name in ("lat", "lon", "time", "u", "v"):
            object.__setattr__(self, name, getattr(grid, name))
        object.__setattr__(self, "sources", tuple(str(s) for s in self.sources))
        object.__setattr__(self, "variables", tuple(self.variables))
        object.__setattr__(self, "_grid", grid)

    @classmethod
    def from_arrays(
        cls, lat: ArrayLike, lon: ArrayLike, time: ArrayLike, u: ArrayLike, v: ArrayLike, **meta: Any
    ) -> CurrentField:
        """Build a field from arrays in any axis order and longitude convention.

        Parameters
        ----------
        lat, lon : array_like
            1-D axes, degrees, any order and longitude convention (see ``WindField.from_arrays``).
        time : array_like
            Valid times (datetime64 or anything numpy converts); sorted here.
        u, v : array_like
            Eastward and northward current, m/s, shape ``(ntime, nlat, nlon)`` or ``(nlat, nlon)``.
        **meta
            Other :class:`CurrentField` attributes (``hold``, ``nan_as_zero``, ``sources``, ...).

        Raises
        ------
        WeatherDataError
            Irregular or inconsistent axes, duplicated times, wrong shapes.
        """
        grid = WindField.from_arrays(lat, lon, time, u, v)
        return cls(lat=grid.lat, lon=grid.lon, time=grid.time, u=grid.u, v=grid.v, **meta)

    # ------------------------------------------------------------------ description

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """``(lat_min, lat_max, lon_min, lon_max)``, degrees, ``lon_min`` in -180..180 (as ``WindField.bounds``)."""
        return self._grid.bounds

    @property
    def time_span(self) -> tuple[np.datetime64, np.datetime64]:
        """First and last valid time."""
        return self._grid.time_span

    @property
    def steps(self) -> int:
        """Number of valid times."""
        return self._grid.steps

    @property
    def resolution_deg(self) -> float:
        """Coarser of the two grid spacings, degrees."""
        return self._grid.resolution_deg

    @property
    def is_global(self) -> bool:
        """Whether the longitudes wrap round the globe (as ``WindField.is_global``)."""
        return self._grid.is_global

    @property
    def sampling_grid(self) -> WindField:
        """The grid :meth:`sample` reads with the field's ``nan_as_zero``: cells without data as zero
        current when it is set, as NaN otherwise (for the routers' own samplers)."""
        return self._filled if self.nan_as_zero else self._grid

    def max_speed_ms(self) -> float:
        """Largest current speed on the grid over all steps, NaN cells ignored, m/s.

        Returns
        -------
        float
            The largest ``hypot(u, v)`` over the grid and time steps, m/s.
        """
        return self._grid.max_speed_ms()

    def _domain_text(self) -> str:
        lat_min, lat_max, lon_min, lon_max = self.bounds
        source = f" of {', '.join(self.sources)}" if len(self.sources) == 1 else ""
        return (f"currents domain{source}: lat {lat_min:g}..{lat_max:g}, lon {lon_min:g}..{lon_max:g}, "
                f"time {self.time[0]}..{self.time[-1]}")

    # ------------------------------------------------------------------ sampling

    def _query_time(self, time: Any, hold: bool | None) -> np.ndarray:
        """Query times as epoch seconds, clamped to the span when holding."""
        t_s = to_epoch_seconds(time)
        if self.hold if hold is None else hold:
            first, last = to_epoch_seconds(self.time[[0, -1]])
            t_s = np.clip(t_s, first, last)
        return t_s

    def contains(self, time: Any, lat: ArrayLike, lon: ArrayLike, *, hold: bool | None = None) -> np.ndarray:
        """Boolean mask of query points inside the grid and time span (NaN cells count as inside).

        Parameters
        ----------
        time : np.datetime64, array of them, or float
            Valid time(s); floats are seconds since 1970-01-01T00:00Z.
        lat, lon : array_like
            Degrees; longitudes in any convention. ``time``, ``lat`` and ``lon`` broadcast together.
        hold : bool, optional
            Times outside the span count as inside (nearest time step; default: the field's ``hold``).

        Returns
        -------
        numpy.ndarray of bool
            True where the point is inside, in the broadcast shape of the query.
        """
        return self._grid.contains(self._query_time(time, hold), lat, lon)

    def sample(
        self, time: Any, lat: ArrayLike, lon: ArrayLike, *, mask: bool = False,
        hold: bool | None = None, nan_as_zero: bool | None = None,
    ) -> CurrentSample:
        """Current at query points: bilinear in space, linear in time.

        Parameters
        ----------
        time : np.datetime64, array of them, or float
            Valid time(s); floats are seconds since 1970-01-01T00:00Z.
        lat, lon : array_like
            Degrees; longitudes in any convention. ``time``, ``lat`` and ``lon`` broadcast together.
        mask : bool
            If True, points outside the domain or needing a NaN cell give NaN instead of raising.
        hold : bool, optional
            Use the nearest time step for times outside the span (default: the field's ``hold``).
        nan_as_zero : bool, optional
            Treat NaN cells (land, no coverage) as zero current (default: the field's ``nan_as_zero``).

        Returns
        -------
        CurrentSample
            Components, speed, direction and the inside mask at the query points.

        Raises
        ------
        OutOfDomainError
            A point is outside the grid or time span, or its interpolation needs a NaN cell (only
            when ``mask`` is False). The message names the point and the domain.
        """
        t_s = self._query_time(time, hold)
        filled = self.nan_as_zero if nan_as_zero is None else nan_as_zero
        wind = (self._filled if filled else self._grid).sample(t_s, lat, lon, mask=True)
        u, v, inside = wind.u, wind.v, wind.inside
        if not mask:
            query = np.broadcast_arrays(t_s, np.asarray(lat, dtype=float), np.asarray(lon, dtype=float))
            if not np.all(inside):  # off the grid first, then out of the time span (which hold fixes)
                self._check(~self._grid.contains(self.time[0], query[1], query[2]), query, "is outside the", "")
                self._check(~inside, query, "is outside the", "; pass hold=True to use the nearest time step")
            self._check(np.isnan(u) | np.isnan(v), query, "needs a grid cell without data (land or no coverage) in the",
                        "; pass nan_as_zero=True to take such cells as still water")
        speed = np.hypot(u, v)
        direction = np.where(np.isfinite(speed), wrap_360(np.degrees(np.arctan2(u, v))), np.nan)
        return CurrentSample(u=u, v=v, speed=speed, direction=direction, inside=inside)

    def _check(self, bad: np.ndarray, query: list[np.ndarray], why: str, hint: str) -> None:
        """Raise :class:`OutOfDomainError` naming the first query point where ``bad`` is True."""
        if np.any(bad):
            first = int(np.flatnonzero(bad.reshape(-1))[0])
            t_s, lat, lon = (a.reshape(-1)[first] for a in query)
            when = np.datetime64(round(t_s * 1e9), "ns") if np.isfinite(t_s) else "NaN"
            raise OutOfDomainError(f"point #{first} (time {when}, lat {lat:g}, lon {lon:g}) {why} {self._domain_text()}{hint}")

    @functools.cached_property
    def _filled(self) -> WindField:
        """The grid with NaN cells set to zero current."""
        return WindField(lat=self.lat, lon=self.lon, time=self.time, u=np.nan_to_num(self.u, nan=0.0),
                         v=np.nan_to_num(self.v, nan=0.0))


# ---------------------------------------------------------------------- reading


def _speed_scale(units: str) -> float | None:
    """m/s per unit of ``units`` (m/s, cm/s, knots in their usual spellings), None if unknown."""
    text = units.strip().lower()
    if text in _KNOT_UNITS:
        return KNOT_MS
    match = _SPEED_UNITS.fullmatch(text)
    if match is None:
        return None
    return 0.01 if match["length"].startswith("c") else 1.0


def _units(path: Path, var: xr.DataArray, default_units: str | None) -> float:
    """Scale to m/s of ``var`` from ``units``, a trailing ``(unit)`` in ``long_name``, or ``default_units``."""
    units = var.attrs.get("units")
    if units is None:
        found = re.search(r"\(([^()]+)\)\s*$", str(var.attrs.get("long_name", "")))
        units = found[1] if found else default_units
    if units is None:
        raise WeatherDataError(f"{path}: {var.name} states no units; pass default_units (e.g. 'm/s')")
    scale = _speed_scale(str(units))
    if scale is None:
        raise WeatherDataError(f"{path}: {var.name} has unsupported units {units!r} (m/s, cm/s or knots)")
    return scale


def _find_pair(path: Path, ds: xr.Dataset) -> tuple[str, str]:
    """Names of the eastward and northward current variables of ``ds``."""
    roms = sorted(str(d) for d in ds.dims if str(d).startswith(("xi_", "eta_")))
    if roms:
        raise WeatherDataError(
            f"{path}: ROMS curvilinear, staggered grid (dimensions {', '.join(roms)}) is not supported: its "
            f"velocities are along the grid axes on Arakawa-C u- and v-points, with 2-D latitude/longitude; "
            f"regrid it to a regular latitude/longitude grid with eastward/northward components first"
        )
    for east, north in CURRENT_STANDARD_NAMES:
        us = [str(n) for n, var in ds.data_vars.items() if var.attrs.get("standard_name") == east]
        vs = [str(n) for n, var in ds.data_vars.items() if var.attrs.get("standard_name") == north]
        if us and vs:
            return us[0], vs[0]
    for east, north in CURRENT_NAMES:
        # a u/v with a standard name that is not a current's (e.g. eastward_wind) is not a current
        if east in ds.data_vars and north in ds.data_vars and all(
                ds[n].attrs.get("standard_name") in _KNOWN_STANDARD_NAMES | {None} for n in (east, north)):
            return east, north
    raise WeatherDataError(
        f"{path}: no ocean current variables (standard_name eastward_sea_water_velocity or the like, or "
        f"{', '.join('/'.join(p) for p in CURRENT_NAMES)}) among {sorted(map(str, ds.data_vars))}"
    )


def _axis(ds: xr.Dataset, dims: Sequence[str], names: tuple[str, ...], standard_name: str, units: str) -> str | None:
    """The dimension of ``dims`` that is the latitude/longitude axis (by name, standard name or units)."""
    for dim in dims:
        attrs = ds[dim].attrs if dim in ds.variables else {}
        if dim.lower() in names or attrs.get("standard_name") == standard_name or attrs.get("units") == units:
            return dim
    return None


@dataclasses.dataclass(frozen=True)
class _Part:
    """One file's currents on its native axes."""

    path: str
    lat: np.ndarray
    lon: np.ndarray
    time: np.ndarray
    u: np.ndarray
    v: np.ndarray
    variables: tuple[str, str]
    depth_m: float | None


def _read_cube(path: Path, ds: xr.Dataset, name: str, default_units: str | None) -> tuple[np.ndarray, ...]:
    """``ds[name]`` as a ``(time, lat, lon)`` array in m/s at its shallowest level.

    Returns the values, the latitudes, longitudes and times of their axes, and the depth read (m, NaN if none).
    """
    var = ds[name]
    dims = [str(d) for d in var.dims]
    lat = _axis(ds, dims, _LAT_NAMES, "latitude", "degrees_north")
    lon = _axis(ds, dims, _LON_NAMES, "longitude", "degrees_east")
    if lat is None or lon is None:
        curvilinear = [str(c) for c, coord in var.coords.items() if coord.ndim == 2]
        why = (f"a curvilinear grid (2-D coordinates {', '.join(curvilinear)})" if curvilinear
               else f"dimensions {', '.join(dims)}")
        raise WeatherDataError(
            f"{path}: {name} is on {why}; only regular latitude/longitude grids (1-D lat and lon axes) are supported")
    time = next((d for d in dims if d.lower() in _TIME_NAMES or ds[d].dtype.kind == "M"), None)
    time_name = time or next((n for n in _TIME_NAMES if n in ds.variables and ds[n].ndim == 0), None)
    if time_name is None or ds[time_name].dtype.kind != "M":
        raise WeatherDataError(f"{path}: no decodable time coordinate for {name}")
    if time is None:
        var = var.expand_dims("time")
        time = "time"
    depth_m = np.nan
    for dim in (d for d in dims if d not in (lat, lon, time)):
        attrs = ds[dim].attrs if dim in ds.variables else {}
        if dim in ds.variables and (dim.lower() in _DEPTH_NAMES or attrs.get("axis") == "Z"
                                    or attrs.get("standard_name") == "depth"):
            levels = np.abs(np.asarray(ds[dim].values, dtype=float))
            level = int(np.nanargmin(levels))
            depth_m = float(levels[level])
            var = var.isel({dim: level})
        elif var.sizes[dim] == 1:
            var = var.isel({dim: 0})
        else:
            raise WeatherDataError(f"{path}: {name} has an unexpected dimension {dim} of size {var.sizes[dim]}")
    values = np.asarray(var.transpose(time, lat, lon).values, dtype=float) * _units(path, var, default_units)
    _check_component(path, name, values)
    times = np.atleast_1d(np.asarray(ds[time_name].values)).astype("datetime64[ns]")
    return values, np.asarray(ds[lat].values, dtype=float), np.asarray(ds[lon].values, dtype=float), times, depth_m


def _check_component(path: Path, name: str, values: np.ndarray) -> None:
    """Refuse a current component without data or with implausible values (m/s)."""
    if np.all(np.isnan(values)):
        raise WeatherDataError(f"{path}: {name} holds no data (all NaN)")
    peak = float(np.nanmax(np.abs(values)))
    if peak > MAX_COMPONENT_MS:
        raise WeatherDataError(f"{path}: implausible {name} component {peak:g} m/s (wrong units?)")


def _open_dataset(path: Path, head: bytes) -> xr.Dataset:
    """The netCDF file (first bytes ``head``) decoded by xarray, fixing the non-CF ``Unit`` attribute (GlobCurrent daily files)."""
    if not head.startswith(_NETCDF_MAGIC):
        raise WeatherDataError(f"{path}: not a netCDF or GRIB file")
    options: dict[str, Any] = {"engine": "h5netcdf"} if head == _NETCDF_MAGIC[-1] else {"engine": "scipy", "mmap": False}
    try:
        with xr.open_dataset(path, decode_cf=False, **options) as raw:
            raw = raw.load()
        for var in raw.variables.values():
            if "units" not in var.attrs and "Unit" in var.attrs:
                var.attrs["units"] = var.attrs.pop("Unit")
        return xr.decode_cf(raw, decode_timedelta=True)
    except Exception as exc:  # backends raise assorted types, with messages about their internals
        logger.debug("%s: netCDF backend failed: %r", path, exc)
        raise WeatherDataError(f"{path}: unreadable netCDF (corrupt or truncated?)") from exc


def _read_file(path: Path, default_units: str | None) -> _Part:
    try:
        with open(path, "rb") as stream:
            head = stream.read(4)
    except OSError as exc:
        raise WeatherDataError(f"{path}: cannot read: {exc.strerror or exc}") from exc
    if head == b"GRIB":
        return _read_grib(path)
    ds = _open_dataset(path, head)
    u_name, v_name = _find_pair(path, ds)
    if ds[u_name].dims != ds[v_name].dims:
        raise WeatherDataError(f"{path}: {u_name} and {v_name} are on different (staggered?) grids: "
                               f"{ds[u_name].dims} and {ds[v_name].dims}")
    u, lat, lon, time, depth_m = _read_cube(path, ds, u_name, default_units)
    v = _read_cube(path, ds, v_name, default_units)[0]
    return _Part(str(path), lat, lon, time, u, v, (u_name, v_name), None if np.isnan(depth_m) else float(depth_m))


def _read_grib(path: Path) -> _Part:
    """A GRIB2 file's currents (m/s by the GRIB definition of UOGRD/VOGRD)."""
    grib = read_grib_currents(path)
    names = tuple(CURRENT_PARAMETERS)
    for name, values in zip(names, (grib.u, grib.v), strict=True):
        _check_component(path, name, values)
    return _Part(str(path), grib.lat, grib.lon, grib.time, grib.u, grib.v, names, grib.depth_m)


def open_currents(
    paths: PathArg | Sequence[PathArg], *, hold: bool = False, nan_as_zero: bool = False,
    default_units: str | None = None,
) -> CurrentField:
    """Open netCDF or GRIB2 surface-current files as one :class:`CurrentField`.

    Parameters
    ----------
    paths : str, PathLike or sequence of them
        One file, several files of one product on the same grid (e.g. one per hour), or a directory
        standing for its regular files (sorted, skipping ``*.idx``, ``PROVENANCE*`` and dotfiles).
        GRIB2 files need messages of discipline 10, category 1, parameters 2 and 3 (UOGRD/VOGRD).
    hold : bool
        Sample times outside the files' span at the nearest time step (e.g. a single analysis used
        for a whole passage) instead of raising :class:`~sailopt.errors.OutOfDomainError`.
    nan_as_zero : bool
        Treat land and no-coverage (NaN) cells as zero current instead of raising when sampled.
    default_units : str, optional
        Units to assume for components whose attributes state none (e.g. ``"m/s"``).

    Returns
    -------
    CurrentField
        Eastward/northward components in m/s; times ascending; longitudes in 0–360 storage.

    Raises
    ------
    WeatherDataError
        Missing or unreadable file; no current variables (or GRIB messages); a curvilinear or
        staggered grid; unknown or missing units; implausible values; files on different grids or
        repeating times. The message names the file.
    """
    parts = [_read_file(path, default_units) for path in expand_paths(paths, what="currents")]
    first = parts[0]
    for part in parts[1:]:
        if (part.lat.shape != first.lat.shape or part.lon.shape != first.lon.shape
                or not np.allclose(part.lat, first.lat, atol=1e-6) or not np.allclose(part.lon, first.lon, atol=1e-6)):
            raise WeatherDataError(f"inconsistent grid: {part.path} differs from {first.path}")
    try:
        return CurrentField.from_arrays(
            first.lat, first.lon, np.concatenate([p.time for p in parts]),
            np.concatenate([p.u for p in parts]), np.concatenate([p.v for p in parts]),
            hold=hold, nan_as_zero=nan_as_zero, sources=tuple(p.path for p in parts),
            variables=first.variables, depth_m=first.depth_m,
        )
    except WeatherDataError as exc:
        files = first.path if len(parts) == 1 else f"{first.path} .. {parts[-1].path} ({len(parts)} files)"
        raise WeatherDataError(f"{files}: {exc}") from None
