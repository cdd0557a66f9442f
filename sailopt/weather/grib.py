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
5. Gusts (shortName ``gust``, ``i10fg`` or ``10fg``, the first found in that order) and significant
   wave height (``swh``: GRIB1 table 2 parameter 100, GRIB2 HTSGW 10/0/3) found by the same
   eccodes pass are decoded by eccodes directly (a second pass that decodes only those messages;
   cfgrib would re-scan the whole file for each). They become ``WindField.gust`` and
   ``WindField.wave_height`` when they are on the wind's grid: steps the wind has and they lack
   are NaN (logged); steps without wind are dropped; another grid, another ensemble layout or a
   repeated step leave them out with a warning saying why. Wind-only files give ``None``.

GRIB2 ocean currents (:func:`read_grib_currents`, for :func:`sailopt.weather.open_currents`) are
read by the same eccodes passes, selecting discipline 10, parameter category 1, numbers 2 (u,
UOGRD) and 3 (v, VOGRD) by number: eccodes 2.50 names them ``unknown``.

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
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import eccodes
import numpy as np
import xarray as xr

from sailopt.errors import WeatherDataError
from sailopt.timeutil import format_utc
from sailopt.units import KNOT_MS
from sailopt.weather.windfield import EXTRA_FIELDS, MAX_GUST_MS, MAX_WAVE_HEIGHT_M, WindField

logger = logging.getLogger(__name__)

PathArg = str | os.PathLike[str]

WIND_FILTER = {"typeOfLevel": "heightAboveGround", "level": 10}
"""cfgrib filter selecting 10 m wind (and other 10 m fields)."""

MAX_COMPONENT_MS = 150.0
"""Largest plausible magnitude of a wind component; beyond it the data are corrupt."""

GUST_SHORT_NAMES = ("gust", "i10fg", "10fg")
"""GRIB shortNames read as gusts (m/s), in order of preference: GFS's surface gust, ECMWF's
instantaneous and its maximum 10 m gust."""

WAVE_SHORT_NAMES = ("swh",)
"""GRIB shortNames read as significant wave height (m): combined wind waves and swell."""

CURRENT_PARAMETERS = {"UOGRD": (10, 1, 2), "VOGRD": (10, 1, 3)}
"""GRIB2 (discipline, parameterCategory, parameterNumber) of the eastward and northward current."""

_WIND_SHORT_NAMES = ("10u", "10v")
_EXTRA_SHORT_NAMES = {"gust": GUST_SHORT_NAMES, "wave_height": WAVE_SHORT_NAMES}
_EXTRA_TEXT = {"gust": ("gusts", "m/s", MAX_GUST_MS), "wave_height": ("wave heights", "m", MAX_WAVE_HEIGHT_M)}
_META_KEYS = ("edition", "centre", "centreDescription", "generatingProcessIdentifier")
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
    gust: np.ndarray | None = None
    wave_height: np.ndarray | None = None


# ---------------------------------------------------------------------- paths


def expand_paths(paths: PathArg | Sequence[PathArg], *, what: str = "data") -> list[Path]:
    """The files named by ``paths``, a directory standing for its regular files.

    Parameters
    ----------
    paths : str, PathLike or sequence of them
        Files and directories. A directory means its regular files, sorted, skipping ``*.idx``,
        ``PROVENANCE*`` and dotfiles.
    what : str
        What the files hold, for the error messages (``"forecast"``, ``"currents"``).

    Returns
    -------
    list of pathlib.Path
        The files, in the order given (each directory's sorted).

    Raises
    ------
    WeatherDataError
        No path given, a missing path, a path that is not a regular file, or a directory without
        any file.
    """
    items = [paths] if isinstance(paths, (str, os.PathLike)) else list(paths)
    if not items:
        raise WeatherDataError(f"no {what} file given")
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
                raise WeatherDataError(f"{path}: directory holds no {what} file")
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
    """Header keys of one selected GRIB message (``index``: its 1-based position, fields expanded)."""

    short_name: str
    valid_time: np.datetime64
    run_time: np.datetime64
    number: int | None
    grid: tuple[Any, ...]
    role: str = ""
    index: int = 0
    type_of_level: str = ""
    level: float = 0.0
    meta: tuple[Any, ...] = field(default=(), compare=False)


_Select = Callable[[Any, str], "str | None"]
"""Role of a message (``handle``, ``shortName``) in what is read, or None to skip it."""


def _ns(time: np.datetime64) -> int:
    """``time`` as integer nanoseconds since 1970 (a hashable key that ignores the datetime64 unit)."""
    return int(np.datetime64(time, "ns").astype(np.int64))


def _datetime(date: int, hhmm: int) -> np.datetime64:
    text = f"{date:08d}"
    return np.datetime64(f"{text[:4]}-{text[4:6]}-{text[6:]}T{hhmm // 100:02d}:{hhmm % 100:02d}", "ns")


def _scan_grib(path: Path, select: _Select) -> tuple[list[_Message], set[str], int]:
    """List the messages of a GRIB file that ``select`` gives a role, with eccodes (headers only).

    Returns the selected messages in file order, the short names of all messages (for error
    messages) and the number of messages. Truncated or corrupt files fail here.
    """
    selected: list[_Message] = []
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
                        name = eccodes.codes_get(handle, "shortName")
                        names.add(name)
                        role = select(handle, name)
                        if role is not None:
                            selected.append(_message(handle, name, role, count))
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
    return selected, names, count


def _decode(path: Path, indices: set[int], dtype: type = np.float32) -> dict[int, np.ndarray]:
    """Values of the messages at ``indices`` (1-based, as :func:`_scan_grib` counts), ``(Nj, Ni)``, NaN where missing.

    Runs after :func:`_scan_grib` has checked the file, so the messages are known to be readable.
    """
    values: dict[int, np.ndarray] = {}
    if not indices:
        return values
    count = 0
    eccodes.codes_grib_multi_support_on()
    try:
        with open(path, "rb") as stream:
            try:
                while len(values) < len(indices) and (
                        handle := eccodes.codes_new_from_file(stream, eccodes.CODES_PRODUCT_GRIB)) is not None:
                    try:
                        count += 1
                        if count in indices:
                            data = np.asarray(eccodes.codes_get_values(handle), dtype=float)
                            if eccodes.codes_is_defined(handle, "bitmapPresent") and eccodes.codes_get(handle, "bitmapPresent"):
                                data[data == eccodes.codes_get_double(handle, "missingValue")] = np.nan
                            shape = (eccodes.codes_get(handle, "Nj"), eccodes.codes_get(handle, "Ni"))
                            values[count] = data.reshape(shape).astype(dtype)
                    finally:
                        eccodes.codes_release(handle)
            finally:
                eccodes.codes_grib_multi_support_reset_file(stream)
    except OSError as exc:
        raise WeatherDataError(f"{path}: cannot read: {exc.strerror or exc}") from exc
    except Exception as exc:  # eccodes raises GribInternalError subclasses
        logger.debug("%s: eccodes failed decoding message %d: %r", path, count, exc)
        raise WeatherDataError(f"{path}: cannot decode GRIB message {count} (corrupt data?)") from exc
    finally:
        eccodes.codes_grib_multi_support_off()
    if len(values) < len(indices):
        raise WeatherDataError(f"{path}: GRIB messages {sorted(indices - set(values))[:3]} vanished between two reads")
    return values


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


def _message(handle: Any, name: str, role: str, index: int) -> _Message:
    """The header keys of ``handle`` (selected as ``role``, message number ``index``).

    Keys a message does not define are None (a gust on a Gaussian grid has no ``Ni``): the grid
    checks then refuse the message instead of the whole file failing here.
    """
    def get(key: str) -> Any:
        return eccodes.codes_get(handle, key) if eccodes.codes_is_defined(handle, key) else None

    level = eccodes.codes_get_double(handle, "level") if eccodes.codes_is_defined(handle, "level") else np.nan
    return _Message(
        short_name=name,
        valid_time=_datetime(eccodes.codes_get(handle, "validityDate"), eccodes.codes_get(handle, "validityTime")),
        run_time=_datetime(eccodes.codes_get(handle, "dataDate"), eccodes.codes_get(handle, "dataTime")),
        number=get("number"),
        grid=tuple(get(key) for key in _GRID_KEYS),
        role=role,
        index=index,
        type_of_level=str(get("typeOfLevel")),
        level=float(level),
        meta=tuple(get(key) for key in _META_KEYS),
    )


def _forecast_role(handle: Any, name: str) -> str | None:
    """``"10u"``/``"10v"`` for 10 m wind, ``"gust"``/``"wave_height"`` for those, else None."""
    if name in _WIND_SHORT_NAMES:
        if (eccodes.codes_get(handle, "typeOfLevel") == WIND_FILTER["typeOfLevel"]
                and eccodes.codes_get(handle, "level") == WIND_FILTER["level"]):
            return name
        return None
    return next((extra for extra, names in _EXTRA_SHORT_NAMES.items() if name in names), None)


def _check_messages(
    path: Path, messages: list[_Message], member: int | None, names: tuple[str, str] = _WIND_SHORT_NAMES,
    what: str = "wind",
) -> tuple[list[_Message], tuple[Any, ...]]:
    """Select the ensemble member and check that the two components ``names`` (roles) have the same
    steps on one regular grid."""
    numbers = sorted({m.number for m in messages if m.number is not None})
    if member is None and len(numbers) > 1:
        raise WeatherDataError(f"{path}: ensemble with members {numbers}; choose one with member=")
    if member is not None:
        if member not in numbers:
            raise WeatherDataError(f"{path}: member {member} not in file (members: {numbers or 'none, deterministic'})")
        messages = [m for m in messages if m.number == member]
    steps = {name: Counter(m.valid_time for m in messages if m.role == name) for name in names}
    for name, counter in steps.items():
        repeated = [str(t) for t, n in counter.items() if n > 1]
        if repeated:
            raise WeatherDataError(f"{path}: inconsistent steps: {name} appears more than once at {repeated[0]}")
    first, second = names
    if steps[first].keys() != steps[second].keys():
        only_u = sorted(set(steps[first]) - set(steps[second]))
        only_v = sorted(set(steps[second]) - set(steps[first]))
        raise WeatherDataError(
            f"{path}: inconsistent steps between u and v: {len(steps[first])} {first} and {len(steps[second])} "
            f"{second} messages; {first} only at {_times(only_u)}, {second} only at {_times(only_v)}"
        )
    grids = {m.grid for m in messages}
    if len(grids) > 1:
        raise WeatherDataError(f"{path}: inconsistent grid: {what} messages on {len(grids)} different grids")
    grid = grids.pop()
    if grid[0] != "regular_ll":
        raise WeatherDataError(f"{path}: unsupported grid type {grid[0]!r} (only regular_ll)")
    if grid[9]:
        raise WeatherDataError(f"{path}: unsupported scanning mode (j points consecutive)")
    return messages, grid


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
    messages, names, count = _scan_grib(path, _forecast_role)
    winds = [m for m in messages if m.role in _WIND_SHORT_NAMES]
    if not winds:
        raise WeatherDataError(
            f"{path}: no 10 m wind (10u/10v at heightAboveGround 10) among {count} message(s) "
            f"holding {', '.join(sorted(names))}"
        )
    meta = dict(zip(_META_KEYS, winds[0].meta, strict=True))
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
    extras = _read_extras(path, [m for m in messages if m.role in _EXTRA_SHORT_NAMES], member, grid, valid)
    return _Part(
        path=str(path), lat=lat, lon=lon, time=valid, u=u, v=v, run_time=runs[0], centre=centre,
        centre_description=str(meta["centreDescription"]),
        model=model_name(centre, int(process) if isinstance(process, (int, np.integer)) else None),
        edition=int(meta["edition"]), **extras,
    )


def _grid_text(grid: tuple[Any, ...]) -> str:
    """A grid's type, size and corners, for messages."""
    kind, ni, nj, lat_first, lon_first, lat_last, lon_last = grid[:7]
    if kind != "regular_ll" or None in (ni, nj, lat_first, lon_first, lat_last, lon_last):
        return f"{kind} grid"
    return f"{nj}×{ni} grid, lat {lat_first:g}..{lat_last:g}, lon {lon_first:g}..{lon_last:g}"


def _read_extras(
    path: Path, messages: list[_Message], member: int | None, grid: tuple[Any, ...], valid: np.ndarray,
) -> dict[str, np.ndarray | None]:
    """Gusts and wave heights on the wind's grid and valid times ``valid``, NaN at steps they lack.

    Each is None when the file has none, or (with a warning saying why) when they are on another
    grid, in another ensemble layout, repeat a step, or have no step at the wind's times.
    """
    chosen = {extra: _extra_messages(path, extra, [m for m in messages if m.role == extra], member, grid, valid)
              for extra in EXTRA_FIELDS}
    values = _decode(path, {m.index for picked in chosen.values() for m in picked})
    position = {_ns(t): k for k, t in enumerate(valid)}
    out: dict[str, np.ndarray | None] = {}
    for extra, picked in chosen.items():
        if not picked:
            out[extra] = None
            continue
        cube = np.full((valid.size, grid[2], grid[1]), np.nan, dtype=np.float32)
        for m in picked:
            cube[position[_ns(m.valid_time)]] = values[m.index]
        out[extra] = _check_extra(path, extra, picked[0].short_name, cube)
    return out


def _check_extra(path: Path, extra: str, name: str, cube: np.ndarray) -> np.ndarray:
    """``cube`` if its values (NaN allowed) are plausible gusts or wave heights, else WeatherDataError."""
    what, unit, top = _EXTRA_TEXT[extra]
    if np.any(np.isinf(cube)):
        raise WeatherDataError(f"{path}: {name} holds infinite values (corrupt data?)")
    if not np.all(np.isnan(cube)):
        low, high = float(np.nanmin(cube)), float(np.nanmax(cube))
        if low < 0.0 or high > top:
            raise WeatherDataError(f"{path}: implausible {name} {low if low < 0.0 else high:g} {unit} "
                                   f"({what} must be 0..{top:g} {unit}; corrupt data?)")
    return cube


def _extra_messages(
    path: Path, extra: str, found: list[_Message], member: int | None, grid: tuple[Any, ...], valid: np.ndarray,
) -> list[_Message]:
    """The messages of ``extra`` (``"gust"``/``"wave_height"``) to read, at the wind's times; [] to read none."""
    if not found:
        return []
    what = _EXTRA_TEXT[extra][0]
    preference = _EXTRA_SHORT_NAMES[extra]
    groups: dict[tuple[str, str, float], list[_Message]] = {}
    for m in sorted(found, key=lambda m: preference.index(m.short_name)):  # stable: file order within a name
        groups.setdefault((m.short_name, m.type_of_level, m.level), []).append(m)
    (name, level_type, level), picked = next(iter(groups.items()))
    label = f"{name} at {level_type} {level:g}"
    if len(groups) > 1:
        others = ", ".join(f"{n} at {t} {x:g}" for n, t, x in list(groups)[1:])
        logger.info("%s: %s read from %s (also in the file: %s)", path, what, label, others)
    numbers = sorted({m.number for m in picked if m.number is not None})
    if member is not None:
        picked = [m for m in picked if m.number == member]
        if not picked:
            logger.warning("%s: %s not read: %s has no message for member %d", path, what, label, member)
            return []
    elif len(numbers) > 1:
        logger.warning("%s: %s not read: %s has ensemble members %s, the wind does not", path, what, label, numbers)
        return []
    other = next((m.grid for m in picked if m.grid != grid), None)
    if other is not None:
        logger.warning("%s: %s not read: %s is on a %s, not on the wind's %s (regrid it onto the wind grid first)",
                       path, what, label, _grid_text(other), _grid_text(grid))
        return []
    counts = Counter(m.valid_time for m in picked)
    repeated = [t for t, n in counts.items() if n > 1]
    if repeated:
        logger.warning("%s: %s not read: %s appears more than once at %s", path, what, label, format_utc(repeated[0]))
        return []
    wind_times = {_ns(t) for t in valid}
    inside = [m for m in picked if _ns(m.valid_time) in wind_times]
    if len(inside) < len(picked):
        logger.info("%s: %d %s step(s) at times without 10 m wind ignored", path, len(picked) - len(inside), label)
    if not inside:
        logger.warning("%s: %s not read: %s has no step at the wind's valid times", path, what, label)
        return []
    have = {_ns(m.valid_time) for m in inside}
    missing = [t for t in valid if _ns(t) not in have]
    if missing:
        logger.warning("%s: %s (%s) missing at %d of %d wind step(s) (%s): NaN there", path, what, label,
                       len(missing), valid.size, _times(missing))
    return inside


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


# ---------------------------------------------------------------------- GRIB2 currents


@dataclass(frozen=True)
class GribCurrents:
    """Ocean current of one GRIB2 file on its native axes (rows and columns in the file's scanning order).

    Parameters
    ----------
    path : str
        The file.
    lat, lon : np.ndarray
        Latitudes of the rows and longitudes of the columns, degrees, as the file scans them (any
        order and longitude convention).
    time : np.ndarray
        Valid times, ``datetime64[ns]``, ascending.
    u, v : np.ndarray
        Eastward and northward current, m/s, shape ``(ntime, nlat, nlon)``; NaN where missing (land).
    depth_m : float or None
        Depth of the level read, m (0 at the surface); None for a level type that is not a depth.
    """

    path: str
    lat: np.ndarray
    lon: np.ndarray
    time: np.ndarray
    u: np.ndarray
    v: np.ndarray
    depth_m: float | None


_CURRENT_ROLES = {parameter: name for name, parameter in CURRENT_PARAMETERS.items()}
_DEPTH_LEVELS = {"surface": False, "oceanSurface": False, "depthBelowSea": True}
"""Level types of currents with a known depth: the surface (0 m; eccodes calls a depth below the sea
of 0 m ``oceanSurface``) and a depth below the sea surface (``level``, m)."""


def _current_role(handle: Any, name: str) -> str | None:
    """``"UOGRD"``/``"VOGRD"`` for GRIB2 current components (discipline 10, category 1, 2/3), else None."""
    keys = ("discipline", "parameterCategory", "parameterNumber")
    if not all(eccodes.codes_is_defined(handle, key) for key in keys):
        return None  # GRIB1
    return _CURRENT_ROLES.get(tuple(int(eccodes.codes_get(handle, key)) for key in keys))


def _depth(type_of_level: str, level: float) -> float | None:
    """Depth below the sea surface, m, of a level (None when the level type is not a depth)."""
    if type_of_level not in _DEPTH_LEVELS:
        return None
    return float(level) if _DEPTH_LEVELS[type_of_level] else 0.0


def read_grib_currents(path: PathArg) -> GribCurrents:
    """Read the ocean current of a GRIB2 file: discipline 10, category 1, parameters 2 and 3.

    The messages are selected by number (NCEP ``UOGRD``/``VOGRD``; eccodes 2.50 names them
    ``unknown``). With several levels, the shallowest is read (``surface``, ``oceanSurface`` or
    ``depthBelowSea``).

    Parameters
    ----------
    path : str or PathLike
        A GRIB2 file.

    Returns
    -------
    GribCurrents
        Eastward and northward current, m/s, on the file's grid and valid times.

    Raises
    ------
    WeatherDataError
        Unreadable, truncated or corrupt GRIB; no current messages; currents at several levels
        that are not all depths, or two at the shallowest depth; an ensemble; u and v on different steps or grids; a grid that is
        not regular latitude/longitude. The message names the file.
    """
    path = Path(path)
    messages, names, count = _scan_grib(path, _current_role)
    if not messages:
        raise WeatherDataError(
            f"{path}: no ocean current (GRIB2 discipline 10, parameter category 1, numbers 2 and 3: "
            f"UOGRD/VOGRD) among {count} message(s) holding {', '.join(sorted(names))}"
        )
    levels: dict[tuple[str, float], list[_Message]] = {}
    for m in messages:
        levels.setdefault((m.type_of_level, m.level), []).append(m)
    key = next(iter(levels))
    if len(levels) > 1:
        shown = ", ".join(f"{t} {x:g}" for t, x in levels)
        if any(_depth(*level) is None for level in levels):
            raise WeatherDataError(f"{path}: currents at several levels ({shown}), not all of them depths below "
                                   f"the sea surface: cannot tell which is the surface")
        key = min(levels, key=lambda level: _depth(*level))
        if sum(_depth(*level) == _depth(*key) for level in levels) > 1:
            raise WeatherDataError(f"{path}: currents at several levels ({shown}), two of them at the shallowest "
                                   f"depth ({_depth(*key):g} m): cannot tell which to read")
        logger.info("%s: currents at %d levels (%s); reading the shallowest, %s %g", path, len(levels), shown, *key)
    chosen = levels[key]
    numbers = sorted({m.number for m in chosen if m.number is not None})
    if len(numbers) > 1:
        raise WeatherDataError(f"{path}: ensemble currents (members {numbers}) are not supported")
    chosen, grid = _check_messages(path, chosen, None, names=("UOGRD", "VOGRD"), what="current")
    times = np.array(sorted({m.valid_time for m in chosen}), dtype="datetime64[ns]")
    values = _decode(path, {m.index for m in chosen}, dtype=np.float64)
    position = {_ns(t): k for k, t in enumerate(times)}
    cubes = {name: np.full((times.size, grid[2], grid[1]), np.nan) for name in CURRENT_PARAMETERS}
    for m in chosen:
        cubes[m.role][position[_ns(m.valid_time)]] = values[m.index]
    lat, lon = _grid_axes(grid)
    return GribCurrents(path=str(path), lat=lat, lon=lon, time=times, u=cubes["UOGRD"], v=cubes["VOGRD"],
                        depth_m=_depth(*key))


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


_NETCDF_EXTRAS = {
    "gust": ("wind_speed_of_gust", ("gust", "i10fg", "fg10", "10fg")),
    "wave_height": ("sea_surface_wave_significant_height", ("swh", "VHM0", "hs")),
}
"""netCDF standard name and variable names of gusts and wave heights, in order of preference."""

_METRE_UNITS = {"m", "meter", "meters", "metre", "metres"}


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
    axes = (time_name, lat_name, lon_name)
    arrays = []
    for name in ("u10", "v10"):
        values, units = _netcdf_cube(path, ds, name, member, axes)
        units = (units or "m s-1").strip()
        scale = 1.0 if units in _MS_UNITS else KNOT_MS if units.lower() in _KNOT_UNITS else None
        if scale is None:
            raise WeatherDataError(f"{path}: {name} has unsupported units {units!r}")
        arrays.append(values * scale)
    time = np.atleast_1d(np.asarray(ds[time_name].values)).astype("datetime64[ns]")
    u, v = arrays
    _check_values(str(path), time, u, v)
    extras = {extra: _netcdf_extra(path, ds, extra, member, axes) for extra in EXTRA_FIELDS}
    run_text = ds.attrs.get("run_time")
    run_time = np.datetime64(run_text, "ns") if run_text else None
    edition = ds.attrs.get("edition")
    return _Part(
        path=str(path), lat=np.asarray(ds[lat_name].values, dtype=float), lon=np.asarray(ds[lon_name].values, dtype=float),
        time=time, u=u, v=v, run_time=run_time, centre=str(ds.attrs.get("centre", ds.attrs.get("GRIB_centre", ""))),
        centre_description=str(ds.attrs.get("centre_description", ds.attrs.get("GRIB_centreDescription", ""))),
        model=str(ds.attrs.get("model", "")), edition=int(edition) if edition is not None else None, **extras,
    )


def _netcdf_cube(
    path: Path, ds: xr.Dataset, name: str, member: int | None, axes: tuple[str, str, str],
) -> tuple[np.ndarray, str | None]:
    """``ds[name]`` as ``(time, lat, lon)`` values (for ``member`` of an ensemble) and its ``units``."""
    time_name = axes[0]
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
    var = var.squeeze([d for d in var.dims if d not in axes])
    if set(var.dims) != set(axes):
        raise WeatherDataError(
            f"{path}: {name} has dimensions {', '.join(map(str, var.dims))}, expected time, latitude, longitude")
    units = var.attrs.get("units")
    return np.asarray(var.transpose(*axes).values), None if units is None else str(units)


def _netcdf_extra(
    path: Path, ds: xr.Dataset, extra: str, member: int | None, axes: tuple[str, str, str],
) -> np.ndarray | None:
    """Gusts (m/s) or wave heights (m) of a netCDF forecast on the wind's axes; None when absent or unusable."""
    standard_name, candidates = _NETCDF_EXTRAS[extra]
    by_standard = [str(n) for n, var in ds.data_vars.items() if var.attrs.get("standard_name") == standard_name]
    name = next(iter(by_standard), None) or next((n for n in candidates if n in ds.data_vars), None)
    if name is None:
        return None
    what = _EXTRA_TEXT[extra][0]
    try:
        values, units = _netcdf_cube(path, ds, name, member, axes)
    except WeatherDataError as exc:
        logger.warning("%s: %s not read: %s", path, what, str(exc).removeprefix(f"{path}: "))
        return None
    text = (units or ("m s-1" if extra == "gust" else "m")).strip()
    if extra == "gust":
        scale = 1.0 if text in _MS_UNITS else KNOT_MS if text.lower() in _KNOT_UNITS else None
    else:
        scale = 1.0 if text.lower() in _METRE_UNITS else None
    if scale is None:
        logger.warning("%s: %s not read: %s has unsupported units %r", path, what, name, text)
        return None
    return _check_extra(path, extra, name, values * scale)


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
    extras: dict[str, np.ndarray] = {}
    for extra in EXTRA_FIELDS:
        lacking = [p.path for p in parts if getattr(p, extra) is None]
        if len(lacking) == len(parts):
            continue
        if lacking:
            logger.warning("%s missing in %d of %d files (%s%s): NaN at their steps", _EXTRA_TEXT[extra][0],
                           len(lacking), len(parts), ", ".join(lacking[:3]), ", ..." if len(lacking) > 3 else "")
        extras[extra] = np.concatenate([
            np.full(p.u.shape, np.nan, dtype=np.float32) if getattr(p, extra) is None else getattr(p, extra)
            for p in parts])
    try:
        return WindField.from_arrays(
            first.lat, first.lon,
            np.concatenate([p.time for p in parts]),
            np.concatenate([p.u for p in parts]),
            np.concatenate([p.v for p in parts]),
            **extras,
            run_time=runs[0] if runs else None,
            centre=first.centre, centre_description=first.centre_description, model=first.model,
            edition=editions.pop() if len(editions) == 1 else None,
            sources=tuple(p.path for p in parts),
        )
    except WeatherDataError as exc:  # the axes are the first file's (the others match them)
        raise WeatherDataError(f"{first.path}: {exc}") from None


def open_forecast(paths: PathArg | Sequence[PathArg], *, member: int | None = None) -> WindField:
    """Open GRIB (edition 1 or 2) or netCDF forecast files as one :class:`WindField` of 10 m wind.

    Gusts and significant wave height in the same files, on the wind's grid, become
    ``WindField.gust`` (m/s) and ``WindField.wave_height`` (m): GRIB shortNames ``gust``,
    ``i10fg`` or ``10fg`` and ``swh``; netCDF standard names ``wind_speed_of_gust`` and
    ``sea_surface_wave_significant_height`` or the variables ``gust``/``i10fg``/``fg10`` and
    ``swh``/``VHM0``/``hs``. Wind steps they lack are NaN; on another grid they are left out with a
    warning; without them the attributes are None.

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
        Valid times ascending, latitudes ascending, longitudes continuous in 0–360 storage; with
        ``gust`` and ``wave_height`` when the files hold them.

    Raises
    ------
    WeatherDataError
        Missing, unreadable, truncated or corrupt file, no 10 m wind, NaN-only steps, u/v steps that
        differ, valid times repeated across files, files on different grids, an unchosen ensemble,
        implausible gusts (over 100 m/s) or wave heights (over 40 m). The message names the file.
    """
    files = expand_paths(paths, what="forecast")
    parts = [_read_file(path, member) for path in files]
    for part in parts:
        logger.debug("read %s: %d step(s) %s..%s", part.path, part.time.size, part.time[0], part.time[-1])
    return _combine(parts)
