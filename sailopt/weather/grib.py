"""Opening forecast files (GRIB 1/2 and netCDF) into a :class:`~sailopt.weather.windfield.WindField`.

Every GRIB quirk is handled here, at one boundary where every cfgrib/eccodes/xarray exception
becomes a :class:`~sailopt.errors.WeatherDataError` naming the file.

How a GRIB file is read
-----------------------
1. An eccodes pass over every message (multi-field messages expanded) lists the ``10u``/``10v``
   messages at 10 m above ground with their valid time, ensemble number and grid keys. Truncated
   or corrupt files fail here.
2. cfgrib opens the file filtered on ``{"typeOfLevel": "heightAboveGround", "level": 10}``
   (unfiltered, a mixed file silently drops fields) without writing an index (``indexpath=""``:
   the data folder may be read-only, and an index only pays off when a file is reopened).
3. What cfgrib returns must hold exactly the valid times eccodes counted, with no NaN-only step;
   ``u`` and ``v`` must have the same steps.
4. The axes are rebuilt from the grid keys (first/last grid point, scanning mode) rather than taken
   from cfgrib, whose longitudes are wrong for grids crossing 0° or 180° in some files.

Decisions
---------
* Time axis: valid time (reference time + step). Files of several runs may be combined as long as
  no valid time repeats; ``run_time`` is then the earliest run and a warning is logged.
* Ensembles: several ``number`` values need ``member=``; asking a member of a deterministic file is
  an error.
* Model name (:func:`model_name`): centre ``kwbc`` with generating process 81, 82 or 96 is
  ``"GFS"``; ``ecmf`` is ``"IFS"``; ``lfpw`` with process 204 is ``"AROME"``; anything else ``""``.
* Single values may be missing (a bitmap; logged as a warning, sampling gives NaN there), but a step
  that is entirely missing is an error. Components beyond 150 m/s mean corrupt data.
"""

from __future__ import annotations

import importlib.util
import logging
import mmap
import os
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import eccodes
import numpy as np
import xarray as xr

from sailopt.errors import WeatherDataError
from sailopt.timeutil import format_utc
from sailopt.units import KNOT_MS
from sailopt.weather.windfield import WindField

logger = logging.getLogger(__name__)

PathArg = str | os.PathLike[str]

WIND_FILTER = {"typeOfLevel": "heightAboveGround", "level": 10}
"""cfgrib filter selecting 10 m wind (and other 10 m fields)."""

MAX_COMPONENT_MS = 150.0
"""Largest plausible magnitude of a wind component; beyond it the data are corrupt."""

_WIND_SHORT_NAMES = ("10u", "10v")
_GRID_KEYS = (
    "gridType", "Ni", "Nj", "latitudeOfFirstGridPointInDegrees", "longitudeOfFirstGridPointInDegrees",
    "latitudeOfLastGridPointInDegrees", "longitudeOfLastGridPointInDegrees", "iScansNegatively",
    "jScansPositively", "jPointsAreConsecutive",
)
_GFS_PROCESSES = {81, 82, 96}
_NETCDF_MAGIC = (b"CDF\x01", b"CDF\x02", b"CDF\x05", b"\x89HDF")
_MS_UNITS = {"m s-1", "m s**-1", "m/s", "m.s-1", "meter second-1", "metre second-1", "m sec-1"}
_KNOT_UNITS = {"kt", "kts", "knot", "knots"}


def model_name(centre: str, generating_process: int | None) -> str:
    """Best-effort model name from the GRIB centre and ``generatingProcessIdentifier``.

    ``kwbc`` + 81/82/96 → ``"GFS"``, ``ecmf`` → ``"IFS"``, ``lfpw`` + 204 → ``"AROME"``, else ``""``.
    """
    if centre == "kwbc" and generating_process in _GFS_PROCESSES:
        return "GFS"
    if centre == "ecmf":
        return "IFS"
    if centre == "lfpw" and generating_process == 204:
        return "AROME"
    return ""


@dataclass(frozen=True)
class _Part:
    """One file's wind on its native axes (not yet normalised)."""

    path: str
    lat: np.ndarray
    lon: np.ndarray
    time: np.ndarray
    u: np.ndarray
    v: np.ndarray
    run_time: np.datetime64 | None
    centre: str = ""
    centre_description: str = ""
    model: str = ""
    edition: int | None = None


# ---------------------------------------------------------------------- paths


def _expand_paths(paths: PathArg | Sequence[PathArg]) -> list[Path]:
    """Files named by ``paths``; a directory means its regular files (sorted, no index/provenance/dotfiles)."""
    items = [paths] if isinstance(paths, (str, os.PathLike)) else list(paths)
    if not items:
        raise WeatherDataError("no forecast file given")
    files: list[Path] = []
    for item in items:
        path = Path(item)
        if path.is_dir():
            found = sorted(
                p for p in path.iterdir()
                if p.is_file() and not p.name.startswith(".") and p.suffix != ".idx"
                and not p.name.startswith("PROVENANCE")
            )
            if not found:
                raise WeatherDataError(f"{path}: directory holds no forecast file")
            files.extend(found)
        elif path.is_file():
            files.append(path)
        elif path.exists():
            raise WeatherDataError(f"{path}: not a regular file")
        else:
            raise WeatherDataError(f"{path}: no such file")
    return files


# ---------------------------------------------------------------------- GRIB


@dataclass(frozen=True)
class _Message:
    short_name: str
    valid_time: np.datetime64
    run_time: np.datetime64
    number: int | None
    grid: tuple[Any, ...]


def _datetime(date: int, hhmm: int) -> np.datetime64:
    text = f"{date:08d}"
    return np.datetime64(f"{text[:4]}-{text[4:6]}-{text[6:]}T{hhmm // 100:02d}:{hhmm % 100:02d}", "ns")


def _scan_grib(path: Path) -> tuple[list[_Message], dict[str, Any], set[str]]:
    """List the 10 m wind messages of a GRIB file with eccodes.

    Returns the wind messages, the metadata keys of the first one, and the short names of all
    messages (for error messages).
    """
    winds: list[_Message] = []
    meta: dict[str, Any] = {}
    names: set[str] = set()
    spans: set[tuple[int, int]] = set()
    count = 0
    _check_grib2_sections(path)
    eccodes.codes_grib_multi_support_on()
    try:
        with open(path, "rb") as stream:
            try:
                while (handle := eccodes.codes_new_from_file(
                        stream, eccodes.CODES_PRODUCT_GRIB, headers_only=True)) is not None:
                    try:
                        count += 1
                        spans.add((int(eccodes.codes_get(handle, "offset")), int(eccodes.codes_get(handle, "totalLength"))))
                        _wind_message(handle, winds, meta, names)
                    finally:
                        eccodes.codes_release(handle)
            finally:
                # multi-field mode keeps per-stream state that would otherwise leak into the next file
                eccodes.codes_grib_multi_support_reset_file(stream)
    except OSError as exc:
        raise WeatherDataError(f"{path}: cannot read: {exc.strerror or exc}") from exc
    except Exception as exc:  # eccodes raises GribInternalError subclasses, EOFError...
        logger.debug("%s: eccodes stopped after %d message(s): %r", path, count, exc)
        raise WeatherDataError(
            f"{path}: corrupt or truncated GRIB: message {count + 1} is unreadable ({exc}) "
            f"after {count} readable message(s)"
        ) from exc
    finally:
        eccodes.codes_grib_multi_support_off()
    if count == 0:
        raise WeatherDataError(f"{path}: not a GRIB or netCDF file (no GRIB message found)")
    _check_coverage(path, spans, count)
    if not winds:
        raise WeatherDataError(
            f"{path}: no 10 m wind (10u/10v at heightAboveGround 10) among {count} message(s) "
            f"holding {', '.join(sorted(names))}"
        )
    return winds, meta, names


_MAX_PACKED_BITS = 64
"""Largest number of bits per packed value (section 5, octet 20) eccodes decodes; above it, it aborts."""


def _check_grib2_sections(path: Path) -> None:
    """Fail on a GRIB2 message whose sections do not add up to its length, that is cut short, or
    whose values are packed in more bits than eccodes can decode.

    In multi-field mode eccodes kills the interpreter (a segmentation fault, not an exception)
    when it releases such a message, so this walk over the section lengths comes first. It stops
    at the first GRIB1 message (which has no multi-field form) and leaves bytes between messages
    to :func:`_check_coverage`.
    """
    try:
        with open(path, "rb") as stream:
            if os.fstat(stream.fileno()).st_size == 0:
                return
            with mmap.mmap(stream.fileno(), 0, access=mmap.ACCESS_READ) as data:
                start, index = data.find(b"GRIB"), 0
                while start >= 0:
                    index += 1
                    if start + 16 > len(data) or data[start + 7] != 2:
                        return  # cut inside section 0, or not GRIB2: eccodes tells
                    end = start + int.from_bytes(data[start + 8:start + 16], "big")
                    if end > len(data):
                        raise WeatherDataError(f"{path}: corrupt or truncated GRIB: message {index} (at byte {start}) "
                                               f"is cut short, after {index - 1} complete message(s)")
                    position = start + 16
                    while position < end - 4:
                        length = int.from_bytes(data[position:position + 4], "big")
                        if length < 5:
                            break
                        if data[position + 4] == 5 and length >= 20 and data[position + 19] > _MAX_PACKED_BITS:
                            raise WeatherDataError(f"{path}: corrupt GRIB: message {index} (at byte {start}) packs "
                                                   f"its values in {data[position + 19]} bits (at most "
                                                   f"{_MAX_PACKED_BITS})")
                        position += length
                    if position != end - 4 or data[end - 4:end] != b"7777":
                        raise WeatherDataError(f"{path}: corrupt GRIB: the sections of message {index} (at byte "
                                               f"{start}) do not add up to its length")
                    start = data.find(b"GRIB", end)
    except OSError as exc:
        raise WeatherDataError(f"{path}: cannot read: {exc.strerror or exc}") from exc


def _check_coverage(path: Path, spans: set[tuple[int, int]], count: int) -> None:
    """Fail if bytes eccodes did not read hold a GRIB marker: in multi-field mode eccodes stops
    silently at a corrupt message, as if the file ended there."""
    with open(path, "rb") as stream, mmap.mmap(stream.fileno(), 0, access=mmap.ACCESS_READ) as data:
        position = 0
        for offset, length in sorted(spans) + [(len(data), 0)]:
            if offset > position and data.find(b"GRIB", position, offset) >= 0:
                raise WeatherDataError(
                    f"{path}: corrupt GRIB: unreadable message at byte {data.find(b'GRIB', position, offset)} "
                    f"(after {count} readable message(s))"
                )
            position = max(position, offset + length)


def _wind_message(handle: Any, winds: list[_Message], meta: dict[str, Any], names: set[str]) -> None:
    """Record ``handle`` in ``winds`` (and its keys in ``meta`` if first) when it is 10 m wind."""
    name = eccodes.codes_get(handle, "shortName")
    names.add(name)
    if (name not in _WIND_SHORT_NAMES
            or eccodes.codes_get(handle, "typeOfLevel") != WIND_FILTER["typeOfLevel"]
            or eccodes.codes_get(handle, "level") != WIND_FILTER["level"]):
        return
    winds.append(_Message(
        short_name=name,
        valid_time=_datetime(eccodes.codes_get(handle, "validityDate"), eccodes.codes_get(handle, "validityTime")),
        run_time=_datetime(eccodes.codes_get(handle, "dataDate"), eccodes.codes_get(handle, "dataTime")),
        number=eccodes.codes_get(handle, "number") if eccodes.codes_is_defined(handle, "number") else None,
        grid=tuple(eccodes.codes_get(handle, key) for key in _GRID_KEYS),
    ))
    if not meta:
        meta.update({key: eccodes.codes_get(handle, key) for key in
                     ("edition", "centre", "centreDescription", "generatingProcessIdentifier")})


def _check_messages(path: Path, winds: list[_Message], member: int | None) -> tuple[list[_Message], tuple[Any, ...]]:
    """Select the ensemble member and check that u and v have the same steps on one grid."""
    numbers = sorted({m.number for m in winds if m.number is not None})
    if member is None and len(numbers) > 1:
        raise WeatherDataError(f"{path}: ensemble with members {numbers}; choose one with member=")
    if member is not None:
        if member not in numbers:
            raise WeatherDataError(f"{path}: member {member} not in file (members: {numbers or 'none, deterministic'})")
        winds = [m for m in winds if m.number == member]
    steps = {name: Counter(m.valid_time for m in winds if m.short_name == name) for name in _WIND_SHORT_NAMES}
    for name, counter in steps.items():
        repeated = [str(t) for t, n in counter.items() if n > 1]
        if repeated:
            raise WeatherDataError(f"{path}: inconsistent steps: {name} appears more than once at {repeated[0]}")
    if steps["10u"].keys() != steps["10v"].keys():
        only_u = sorted(set(steps["10u"]) - set(steps["10v"]))
        only_v = sorted(set(steps["10v"]) - set(steps["10u"]))
        raise WeatherDataError(
            f"{path}: inconsistent steps between u and v: {len(steps['10u'])} 10u and {len(steps['10v'])} 10v "
            f"messages; 10u only at {_times(only_u)}, 10v only at {_times(only_v)}"
        )
    grids = {m.grid for m in winds}
    if len(grids) > 1:
        raise WeatherDataError(f"{path}: inconsistent grid: wind messages on {len(grids)} different grids")
    grid = grids.pop()
    if grid[0] != "regular_ll":
        raise WeatherDataError(f"{path}: unsupported grid type {grid[0]!r} (only regular_ll)")
    if grid[9]:
        raise WeatherDataError(f"{path}: unsupported scanning mode (j points consecutive)")
    return winds, grid


def _times(times: Sequence[np.datetime64]) -> str:
    """The first few of ``times`` for a message."""
    shown = ", ".join(format_utc(t) for t in times[:3])
    return (shown + (", ..." if len(times) > 3 else "")) or "none"


def _grid_axes(grid: tuple[Any, ...]) -> tuple[np.ndarray, np.ndarray]:
    """Latitudes and longitudes of the rows and columns, in the message's scanning order."""
    _, ni, nj, lat_first, lon_first, lat_last, lon_last, i_negative, _, _ = grid
    lat = np.linspace(lat_first, lat_last, nj)
    sign = -1.0 if i_negative else 1.0
    span = np.mod(sign * (lon_last - lon_first), 360.0)
    if span == 0.0:  # full circle with a duplicated column
        span = 360.0
    lon = lon_first + sign * span / (ni - 1) * np.arange(ni)
    return lat, lon


def _read_grib(path: Path, member: int | None) -> _Part:
    winds, meta, _ = _scan_grib(path)
    winds, grid = _check_messages(path, winds, member)
    expected = np.array(sorted({m.valid_time for m in winds}), dtype="datetime64[ns]")
    keys: dict[str, Any] = dict(WIND_FILTER)
    if member is not None:
        keys["number"] = member
    try:
        with xr.open_dataset(
            path, engine="cfgrib", decode_timedelta=True,
            backend_kwargs={"filter_by_keys": keys, "indexpath": ""},
        ) as ds:
            missing = [short for short, name in (("10u", "u10"), ("10v", "v10")) if name not in ds.data_vars]
            if missing:
                raise WeatherDataError(
                    f"{path}: inconsistent steps or grid: the {' and '.join(missing)} messages do not "
                    f"form one time series on one grid"
                )
            u, valid = _cube(ds["u10"], ds)
            v, _ = _cube(ds["v10"], ds)
    except WeatherDataError:
        raise
    except Exception as exc:  # cfgrib/eccodes/xarray raise assorted types
        logger.debug("%s: cfgrib failed: %r", path, exc)
        raise WeatherDataError(f"{path}: cannot decode the 10 m wind messages (corrupt GRIB data?)") from exc
    nj, ni = grid[2], grid[1]
    if u.shape[1:] != (nj, ni):
        raise WeatherDataError(f"{path}: inconsistent grid: cfgrib shape {u.shape[1:]}, GRIB keys Nj×Ni = {nj}×{ni}")
    order = np.argsort(valid, kind="stable")
    valid, u, v = valid[order], u[order], v[order]
    if valid.shape != expected.shape or np.any(valid != expected):
        raise WeatherDataError(
            f"{path}: inconsistent steps: the file lists {expected.size} 10 m wind steps "
            f"but {valid.size} could be decoded"
        )
    _check_values(str(path), valid, u, v)
    runs = sorted({m.run_time for m in winds})
    if len(runs) > 1:
        logger.warning("%s holds %d runs (%s..%s); run_time is the earliest", path, len(runs), runs[0], runs[-1])
    lat, lon = _grid_axes(grid)
    centre = str(meta["centre"])
    process = meta["generatingProcessIdentifier"]
    return _Part(
        path=str(path), lat=lat, lon=lon, time=valid, u=u, v=v, run_time=runs[0], centre=centre,
        centre_description=str(meta["centreDescription"]),
        model=model_name(centre, int(process) if isinstance(process, (int, np.integer)) else None),
        edition=int(meta["edition"]),
    )


def _cube(var: xr.DataArray, ds: xr.Dataset) -> tuple[np.ndarray, np.ndarray]:
    """Values as (nsteps, nlat, nlon) and their valid times, from cfgrib's (time?, step?, lat, lon)."""
    extra = [d for d in var.dims if d not in ("time", "step", "latitude", "longitude")]
    if extra:
        sizes = {d: var.sizes[d] for d in extra}
        if any(n > 1 for n in sizes.values()):
            raise ValueError(f"unexpected dimensions {sizes}")
        var = var.isel({d: 0 for d in extra})
    lead = [d for d in ("time", "step") if d in var.dims]
    var = var.transpose(*lead, "latitude", "longitude")
    valid = ds["valid_time"].broadcast_like(var.isel(latitude=0, longitude=0, drop=True)).transpose(*lead)
    values = np.asarray(var.values)
    return values.reshape(-1, *values.shape[-2:]), np.asarray(valid.values, dtype="datetime64[ns]").reshape(-1)


def _check_values(source: str, time: np.ndarray, u: np.ndarray, v: np.ndarray) -> None:
    """Reject NaN-only steps and implausible components; log partly missing steps."""
    for name, arr in (("u", u), ("v", v)):
        missing = np.isnan(arr).reshape(arr.shape[0], -1)
        empty = np.flatnonzero(missing.all(axis=1))
        if empty.size:
            raise WeatherDataError(f"{source}: {name} wind is missing (NaN-only) at {format_utc(time[empty[0]])}")
        if missing.any():
            logger.warning("%s: %s has %d missing values", source, name, int(missing.sum()))
        peak = float(np.nanmax(np.abs(arr)))
        if peak > MAX_COMPONENT_MS:
            raise WeatherDataError(f"{source}: implausible {name} component {peak:g} m/s (corrupt data?)")


# ---------------------------------------------------------------------- netCDF


def _read_netcdf(path: Path, member: int | None, hdf5: bool) -> _Part:
    # netCDF3 is read by scipy without memory-mapping, so nothing refers to the file once closed
    options: dict[str, Any] = {} if hdf5 else {"engine": "scipy", "mmap": False}
    try:
        with xr.open_dataset(path, decode_timedelta=True, **options) as ds:
            return _netcdf_part(path, ds.load(), member)
    except WeatherDataError:
        raise
    except Exception as exc:  # backends raise assorted types, with messages about their internals
        logger.debug("%s: netCDF backend failed: %r", path, exc)
        missing_backend = hdf5 and not any(importlib.util.find_spec(name) for name in ("h5netcdf", "netCDF4"))
        hint = ": netCDF4/HDF5 files need the h5netcdf or netCDF4 package" if missing_backend else " (corrupt or truncated?)"
        raise WeatherDataError(f"{path}: unreadable netCDF{hint}") from exc


def _pick(names: Sequence[str], candidates: tuple[str, ...], path: Path, what: str) -> str:
    for name in candidates:
        if name in names:
            return name
    raise WeatherDataError(f"{path}: no {what} ({' or '.join(candidates)}) among {sorted(names)}")


def _netcdf_part(path: Path, ds: xr.Dataset, member: int | None) -> _Part:
    for name in ("u10", "v10"):
        if name not in ds.data_vars:
            raise WeatherDataError(f"{path}: no variable {name!r} (variables: {sorted(ds.data_vars)})")
    if "step" in ds.dims and "valid_time" in ds.coords and ds["valid_time"].dims == ("step",):
        ds = ds.swap_dims({"step": "valid_time"})  # a cfgrib dataset written to netCDF
    names = list(ds.variables)
    lat_name = _pick(names, ("latitude", "lat"), path, "latitude")
    lon_name = _pick(names, ("longitude", "lon"), path, "longitude")
    time_name = next((n for n in ("valid_time", "time") if n in ds.dims), None) or _pick(
        names, ("valid_time", "time"), path, "time")
    arrays = []
    for name in ("u10", "v10"):
        var = ds[name]
        if "number" in var.dims and var.sizes["number"] > 1:
            if member is None:
                raise WeatherDataError(f"{path}: ensemble with {var.sizes['number']} members; choose one with member=")
            if member not in var["number"].values:
                raise WeatherDataError(f"{path}: member {member} not in file (members: {var['number'].values.tolist()})")
            var = var.sel(number=member)
        elif member is not None:
            raise WeatherDataError(f"{path}: member {member} requested but the file is not an ensemble")
        if time_name not in var.dims:
            var = var.expand_dims(time_name)
        var = var.squeeze([d for d in var.dims if d not in (time_name, lat_name, lon_name)])
        if set(var.dims) != {time_name, lat_name, lon_name}:
            raise WeatherDataError(
                f"{path}: {name} has dimensions {', '.join(map(str, var.dims))}, expected time, latitude, longitude")
        units = str(var.attrs.get("units", "m s-1")).strip()
        scale = 1.0 if units in _MS_UNITS else KNOT_MS if units.lower() in _KNOT_UNITS else None
        if scale is None:
            raise WeatherDataError(f"{path}: {name} has unsupported units {units!r}")
        arrays.append(np.asarray(var.transpose(time_name, lat_name, lon_name).values) * scale)
    time = np.atleast_1d(np.asarray(ds[time_name].values)).astype("datetime64[ns]")
    u, v = arrays
    _check_values(str(path), time, u, v)
    run_text = ds.attrs.get("run_time")
    run_time = np.datetime64(run_text, "ns") if run_text else None
    edition = ds.attrs.get("edition")
    return _Part(
        path=str(path), lat=np.asarray(ds[lat_name].values, dtype=float), lon=np.asarray(ds[lon_name].values, dtype=float),
        time=time, u=u, v=v, run_time=run_time, centre=str(ds.attrs.get("centre", ds.attrs.get("GRIB_centre", ""))),
        centre_description=str(ds.attrs.get("centre_description", ds.attrs.get("GRIB_centreDescription", ""))),
        model=str(ds.attrs.get("model", "")), edition=int(edition) if edition is not None else None,
    )


# ---------------------------------------------------------------------- public


def _read_file(path: Path, member: int | None) -> _Part:
    try:
        with open(path, "rb") as stream:
            head = stream.read(4)
    except OSError as exc:
        raise WeatherDataError(f"{path}: cannot read: {exc.strerror or exc}") from exc
    if head.startswith(_NETCDF_MAGIC):
        return _read_netcdf(path, member, hdf5=head == _NETCDF_MAGIC[-1])
    return _read_grib(path, member)


def _combine(parts: list[_Part]) -> WindField:
    first = parts[0]
    for part in parts[1:]:
        same = (part.lat.shape == first.lat.shape and part.lon.shape == first.lon.shape
                and np.allclose(part.lat, first.lat, atol=1e-6)
                and np.allclose(np.mod(part.lon - first.lon + 180.0, 360.0) - 180.0, 0.0, atol=1e-6))
        if not same:
            raise WeatherDataError(
                f"inconsistent grid: {part.path} ({part.lat.size}×{part.lon.size}, lat {part.lat[0]:g}..{part.lat[-1]:g}, "
                f"lon {part.lon[0]:g}..{part.lon[-1]:g}) differs from {first.path} ({first.lat.size}×{first.lon.size}, "
                f"lat {first.lat[0]:g}..{first.lat[-1]:g}, lon {first.lon[0]:g}..{first.lon[-1]:g})"
            )
    owner: dict[np.datetime64, str] = {}
    for part in parts:
        for t in part.time:
            if t in owner and owner[t] == part.path:
                raise WeatherDataError(f"{part.path}: inconsistent steps: valid time {format_utc(t)} appears twice")
            if t in owner:
                raise WeatherDataError(
                    f"inconsistent steps: valid time {format_utc(t)} in both {owner[t]} and {part.path}")
            owner[t] = part.path
    runs = sorted({p.run_time for p in parts if p.run_time is not None})
    if len(runs) > 1:
        logger.warning("combining %d forecast runs (%s..%s); run_time is the earliest", len(runs), runs[0], runs[-1])
    for attr in ("centre", "model", "edition"):
        values = {getattr(p, attr) for p in parts}
        if len(values) > 1:
            logger.warning("files differ in %s: %s; keeping %r", attr, sorted(map(str, values)), getattr(first, attr))
    editions = {p.edition for p in parts}
    try:
        return WindField.from_arrays(
            first.lat, first.lon,
            np.concatenate([p.time for p in parts]),
            np.concatenate([p.u for p in parts]),
            np.concatenate([p.v for p in parts]),
            run_time=runs[0] if runs else None,
            centre=first.centre, centre_description=first.centre_description, model=first.model,
            edition=editions.pop() if len(editions) == 1 else None,
            sources=tuple(p.path for p in parts),
        )
    except WeatherDataError as exc:  # the axes are the first file's (the others match them)
        raise WeatherDataError(f"{first.path}: {exc}") from None


def open_forecast(paths: PathArg | Sequence[PathArg], *, member: int | None = None) -> WindField:
    """Open GRIB (edition 1 or 2) or netCDF forecast files as one :class:`WindField` of 10 m wind.

    Parameters
    ----------
    paths : str, PathLike or sequence of them
        Files of one forecast: one multi-step file, several multi-step files, or one file per step
        (NOMADS layout). A directory stands for its regular files, sorted, skipping ``*.idx``,
        ``PROVENANCE*`` and dotfiles. netCDF files need ``u10``/``v10`` (m/s or knots) on
        ``time|valid_time``, ``latitude|lat``, ``longitude|lon``.
    member : int, optional
        Ensemble member (GRIB ``number``) to read; required when a file holds several.

    Returns
    -------
    WindField
        Valid times ascending, latitudes ascending, longitudes continuous in 0–360 storage.

    Raises
    ------
    WeatherDataError
        Missing, unreadable, truncated or corrupt file, no 10 m wind, NaN-only steps, u/v steps that
        differ, valid times repeated across files, files on different grids, an unchosen ensemble.
        The message names the file.
    """
    files = _expand_paths(paths)
    parts = [_read_file(path, member) for path in files]
    for part in parts:
        logger.debug("read %s: %d step(s) %s..%s", part.path, part.time.size, part.time[0], part.time[-1])
    return _combine(parts)
