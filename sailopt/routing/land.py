"""Land test for routing: a regional land raster with an optional safety margin.

The coastline comes from `global-land-mask <https://pypi.org/project/global-land-mask/>`_ (the
GLOBE 30 arc-second land mask, about 0.93 km per cell). :meth:`LandMask.from_globe` crops it to
a region, optionally adds user land polygons (rasterised onto the same grid) and a safety margin,
and then answers vectorised point and whole-segment queries.

Conventions
-----------
* Positions are (lat, lon) in degrees; longitudes may use any convention (they are taken
  modulo 360 relative to the raster's west edge).
* A segment is the straight line in (lat, lon) between its ends, tested in every raster cell
  it passes through (exact on the raster). Over the legs a router builds (tens of kilometres)
  this line and the great circle differ by a few tens of metres, far below the raster cell.
* Points outside the raster are reported as land (not navigable): the raster must cover the
  routing area (:meth:`LandMask.from_globe` pads the requested region by ``distance_cap_m``).
"""

from __future__ import annotations

import importlib.util
import logging
import os
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np
import shapely
from numpy.typing import ArrayLike
from scipy.ndimage import distance_transform_edt

from sailopt.errors import ArgumentError, SailoptError

_LOG = logging.getLogger(__name__)

M_PER_DEG_LAT = 111_200.0
"""Metres per degree of latitude (spherical earth), the conversion used for grid resolutions."""

GLOBE_STEP_DEG = 1.0 / 120.0
"""Cell size of the global-land-mask raster, degrees (30 arc-seconds)."""

DEFAULT_DISTANCE_CAP_M = 60_000.0
"""Default largest distance to land tracked by the raster, m; also the padding around a region."""

_BAND_ROWS = 240
"""Rows per latitude band of the distance transform (2° at 30 arc-seconds)."""

_CHUNK_SAMPLES = 4_000_000
"""Cuts processed at once by :meth:`LandMask.segments_on_land` (bounds memory to ~300 MB)."""


class LandDataError(SailoptError, ValueError):
    """The land mask cannot be built for the requested region or the land data is unreadable."""


def _cache_dir() -> Path:
    """Where derived data is cached: ``$SAILOPT_CACHE_DIR``, else ``$XDG_CACHE_HOME/sailopt`` or ``~/.cache/sailopt``."""
    if os.environ.get("SAILOPT_CACHE_DIR"):
        return Path(os.environ["SAILOPT_CACHE_DIR"])
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "sailopt"


@lru_cache(maxsize=1)
def _globe_packed() -> np.ndarray:
    """The global-land-mask raster as land bits, packed along longitude (117 MB; row 0 is 90°N).

    The package stores True for ocean; the bits here are True for land. Unpacking the package's
    file takes seconds and 1 GB, so the bits are kept in the cache folder (:func:`_cache_dir`)
    and memory-mapped from there: a process reads only the rows its regions need. Without a
    writable cache folder the bits stay in memory.
    """
    spec = importlib.util.find_spec("global_land_mask")
    if spec is None or not spec.submodule_search_locations:
        raise LandDataError("the global-land-mask package is not installed")
    path = Path(next(iter(spec.submodule_search_locations))) / "globe_combined_mask_compressed.npz"
    try:
        stat = path.stat()
    except OSError as exc:
        raise LandDataError(f"{path}: cannot read the global land mask: {exc}") from exc
    cached = _cache_dir() / f"globe-land-bits-{stat.st_size}-{int(stat.st_mtime)}.npy"
    try:
        bits = np.load(cached, mmap_mode="r")
        if bits.shape == (21600, 5400) and bits.dtype == np.uint8:
            return bits
    except (OSError, ValueError):
        pass
    try:
        with np.load(path) as data:
            mask = data["mask"]
    except (OSError, KeyError, ValueError) as exc:
        raise LandDataError(f"{path}: cannot read the global land mask: {exc}") from exc
    if mask.shape != (21600, 43200):
        raise LandDataError(f"{path}: unexpected land mask shape {mask.shape}")
    _LOG.debug("loaded global land mask from %s", path)
    bits = np.invert(np.packbits(mask, axis=1))
    del mask
    try:  # written whole, then renamed: a concurrent reader never sees half a file
        cached.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=cached.parent, suffix=".npy.part", delete=False) as tmp:
            np.save(tmp, bits)
        os.replace(tmp.name, cached)
    except OSError as exc:
        _LOG.debug("cannot cache the land bits in %s: %s", cached.parent, exc)
    return bits


def _globe_index(lat: np.ndarray, lon: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Row (from 90°N) and column (from 180°W) of the global raster cell holding each point."""
    row = np.clip(np.floor((90.0 - lat) / GLOBE_STEP_DEG), 0, 21599).astype(np.intp)
    col = np.floor(np.mod(lon + 180.0, 360.0) / GLOBE_STEP_DEG).astype(np.intp) % 43200
    return row, col


def globe_is_land(lat: ArrayLike, lon: ArrayLike) -> np.ndarray:
    """Whether points are on land according to global-land-mask (no margin, no user polygons).

    Parameters
    ----------
    lat, lon : array_like
        Degrees; longitudes in any convention; broadcast together.

    Returns
    -------
    numpy.ndarray of bool
        True on land, of the broadcast shape.
    """
    lat_a, lon_a = np.broadcast_arrays(np.asarray(lat, dtype=float), np.asarray(lon, dtype=float))
    if np.any(np.abs(lat_a) > 90.0):
        raise ArgumentError("latitudes must lie within [-90, 90]")
    row, col = _globe_index(lat_a, lon_a)
    packed = _globe_packed()
    bits = packed[row, col >> 3] >> (7 - (col & 7)).astype(np.uint8)
    return (bits & 1).astype(bool)


def _distance_to_land_m(land: np.ndarray, lat_south_deg: float, step_deg: float, cap_m: float) -> np.ndarray:
    """Distance from each cell centre to the nearest land cell centre (m, float32, capped at ``cap_m``).

    Computed by latitude bands, each with the east-west cell size of its most poleward row (so
    distances are never overestimated) and padded by ``cap_m`` north and south.
    """
    n_rows = land.shape[0]
    dy = step_deg * M_PER_DEG_LAT
    pad = int(np.ceil(cap_m / dy)) + 1
    out = np.full(land.shape, cap_m, dtype=np.float32)
    for r0 in range(0, n_rows, _BAND_ROWS):
        r1 = min(r0 + _BAND_ROWS, n_rows)
        a0, a1 = max(0, r0 - pad), min(n_rows, r1 + pad)
        sub = land[a0:a1]
        if not sub.any():
            continue
        lat_edges = lat_south_deg + step_deg * np.array([r0, r1])
        dx = dy * max(np.cos(np.radians(np.max(np.abs(lat_edges)))), 1e-6)
        dist = distance_transform_edt(~sub, sampling=(dy, dx))
        out[r0:r1] = np.minimum(dist[r0 - a0 : r1 - a0], cap_m)
    return out


@dataclass(frozen=True, eq=False)
class LandMask:
    """Land raster of a region, with a safety margin, answering vectorised point and segment tests.

    Build it with :meth:`from_globe`; the constructor only validates.

    Parameters
    ----------
    land : numpy.ndarray of bool, shape (n_rows, n_cols)
        True where a cell is land (coastline and user land polygons, before the margin). Row 0 is
        the southernmost row, column 0 the westernmost.
    lat0_deg : float
        Latitude of the south edge of row 0, degrees.
    lon0_deg : float
        Longitude of the west edge of column 0, degrees (any convention).
    step_deg : float
        Cell size, degrees, in latitude and longitude.
    distance_m : numpy.ndarray of float32, shape (n_rows, n_cols)
        Distance from each cell centre to the nearest land cell centre, m, capped at
        ``distance_cap_m`` (0 on land).
    margin_m : float
        Safety margin, m: cells whose distance to land is at most this are treated as land.
    distance_cap_m : float
        Largest distance tracked in ``distance_m``, m (> ``margin_m``).
    """

    land: np.ndarray
    lat0_deg: float
    lon0_deg: float
    step_deg: float
    distance_m: np.ndarray
    margin_m: float = 0.0
    distance_cap_m: float = DEFAULT_DISTANCE_CAP_M

    def __post_init__(self) -> None:
        if self.land.ndim != 2 or self.land.dtype != bool or min(self.land.shape) < 1:
            raise LandDataError(f"land must be a non-empty 2-D bool raster, got {self.land.dtype} {self.land.shape}")
        if self.distance_m.shape != self.land.shape:
            raise LandDataError(f"distance_m shape {self.distance_m.shape} differs from land {self.land.shape}")
        if not self.step_deg > 0:
            raise LandDataError(f"step_deg must be positive, got {self.step_deg}")
        if not -90.0 <= self.lat0_deg <= 90.0 - self.step_deg * self.land.shape[0] + 1e-9:
            raise LandDataError(f"raster rows starting at {self.lat0_deg}° leave [-90, 90]")
        if not 0.0 <= self.margin_m < self.distance_cap_m:
            raise LandDataError(f"margin_m must be in [0, distance_cap_m={self.distance_cap_m}), got {self.margin_m}")
        blocked = self.distance_m <= self.margin_m if self.margin_m > 0 else self.land
        object.__setattr__(self, "_blocked", np.ascontiguousarray(blocked))

    # ------------------------------------------------------------------ construction

    @classmethod
    def from_globe(
        cls,
        lat_min: float,
        lat_max: float,
        lon_min: float,
        lon_max: float,
        *,
        margin_m: float = 0.0,
        land_polygons: Sequence[shapely.Geometry] = (),
        distance_cap_m: float = DEFAULT_DISTANCE_CAP_M,
    ) -> LandMask:
        """Crop global-land-mask to a region padded by ``distance_cap_m``.

        Parameters
        ----------
        lat_min, lat_max : float
            Latitude range of the region, degrees.
        lon_min, lon_max : float
            Longitude range, degrees, with ``lon_min <= lon_max`` in one continuous convention
            (e.g. -10..5 or 350..365); at most 360° wide.
        margin_m : float
            Safety margin from land, m.
        land_polygons : sequence of shapely geometries
            Extra land (e.g. a breakwater or an island missing from the raster) as polygons in
            (lon, lat) degrees, in the same longitude convention as ``lon_min``; rasterised onto
            the grid (cells whose centre lies inside).
        distance_cap_m : float
            Largest distance to land tracked, m; the region is padded by it on every side.

        Returns
        -------
        LandMask
        """
        if not (-90.0 <= lat_min < lat_max <= 90.0):
            raise LandDataError(f"bad latitude range {lat_min}..{lat_max}")
        if not (lon_min < lon_max <= lon_min + 360.0):
            raise LandDataError(f"bad longitude range {lon_min}..{lon_max}")
        if not 0.0 <= margin_m < distance_cap_m:
            raise LandDataError(f"margin_m must be in [0, {distance_cap_m}), got {margin_m}")
        pad_lat = distance_cap_m / M_PER_DEG_LAT
        south = max(-90.0, lat_min - pad_lat)
        north = min(90.0, lat_max + pad_lat)
        coslat = max(np.cos(np.radians(max(abs(south), abs(north)))), 1e-3)
        pad_lon = min(pad_lat / coslat, 90.0)
        west, east = lon_min - pad_lon, min(lon_max + pad_lon, lon_min - pad_lon + 360.0)

        row_n = int(np.clip(np.floor((90.0 - north) / GLOBE_STEP_DEG), 0, 21599))
        row_s = int(np.clip(np.floor((90.0 - south) / GLOBE_STEP_DEG), 0, 21599))
        col_w = int(np.floor((west + 180.0) / GLOBE_STEP_DEG))
        n_cols = int(np.floor((east + 180.0) / GLOBE_STEP_DEG)) - col_w + 1
        cols = np.arange(col_w, col_w + n_cols) % 43200
        packed = np.asarray(_globe_packed()[row_n : row_s + 1][:, np.unique(cols >> 3)])
        byte = np.searchsorted(np.unique(cols >> 3), cols >> 3)
        land = ((packed[:, byte] >> (7 - (cols & 7)).astype(np.uint8)) & 1).astype(bool)[::-1]
        lat0 = 90.0 - (row_s + 1) * GLOBE_STEP_DEG
        lon0 = -180.0 + col_w * GLOBE_STEP_DEG
        land = np.ascontiguousarray(land)
        for polygon in land_polygons:
            _rasterise_into(land, polygon, lat0, lon0, GLOBE_STEP_DEG)
        distance = _distance_to_land_m(land, lat0, GLOBE_STEP_DEG, distance_cap_m)
        _LOG.debug("land raster %s cells, lat from %.4f, lon from %.4f", land.shape, lat0, lon0)
        return cls(land, lat0, lon0, GLOBE_STEP_DEG, distance, float(margin_m), float(distance_cap_m))

    # ------------------------------------------------------------------ queries

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """``(lat_min, lat_max, lon_min, lon_max)`` of the raster, degrees (lon continuous from ``lon0_deg``)."""
        n_rows, n_cols = self.land.shape
        return (self.lat0_deg, self.lat0_deg + n_rows * self.step_deg,
                self.lon0_deg, self.lon0_deg + n_cols * self.step_deg)

    def _fractional_index(self, lat: np.ndarray, lon: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Fractional (row, column) of points; longitudes taken modulo 360 from the west edge."""
        fy = (lat - self.lat0_deg) / self.step_deg
        fx = np.mod(lon - self.lon0_deg, 360.0) / self.step_deg
        return fy, fx

    def _lookup(self, raster: np.ndarray, fy: np.ndarray, fx: np.ndarray, outside: float | bool) -> np.ndarray:
        n_rows, n_cols = raster.shape
        row = np.floor(fy)
        col = np.floor(fx)
        inside = (row >= 0) & (row < n_rows) & (col >= 0) & (col < n_cols)
        flat = np.where(inside, row * n_cols + col, 0).astype(np.intp)
        return np.where(inside, raster.reshape(-1)[flat], outside)

    def is_land(self, lat: ArrayLike, lon: ArrayLike) -> np.ndarray:
        """Whether points are land, within the margin of land, or outside the raster.

        Parameters
        ----------
        lat, lon : array_like
            Degrees; broadcast together.

        Returns
        -------
        numpy.ndarray of bool
        """
        lat_a, lon_a = np.broadcast_arrays(np.asarray(lat, dtype=float), np.asarray(lon, dtype=float))
        fy, fx = self._fractional_index(lat_a, lon_a)
        return self._lookup(self._blocked, fy, fx, True).astype(bool)

    def blocked_bytes(self) -> bytes:
        """The not-navigable raster (land or margin) as row-major bytes, for fast scalar lookups."""
        return self._blocked.tobytes()

    def distance_to_land_m(self, lat: ArrayLike, lon: ArrayLike) -> np.ndarray:
        """Distance from the centre of each point's cell to the nearest land cell centre, m.

        Capped at ``distance_cap_m``; 0 on land and outside the raster. The margin is not
        subtracted.
        """
        lat_a, lon_a = np.broadcast_arrays(np.asarray(lat, dtype=float), np.asarray(lon, dtype=float))
        fy, fx = self._fractional_index(lat_a, lon_a)
        return self._lookup(self.distance_m, fy, fx, 0.0).astype(float)

    def segments_on_land(
        self,
        lat1: ArrayLike,
        lon1: ArrayLike,
        lat2: ArrayLike,
        lon2: ArrayLike,
    ) -> np.ndarray:
        """Whether any point of each segment is land (or within the margin, or outside the raster).

        Exact on the raster: the segment is tested once in every cell it passes through (at the
        middle of each stretch between its crossings of the raster's rows and columns), so even
        a corner it clips by a metre is found. Segments whose midpoint is farther from land than
        half their length plus the margin and three cells cannot touch land and are accepted
        without a test.

        Parameters
        ----------
        lat1, lon1, lat2, lon2 : array_like, shape (m,)
            Segment ends, degrees; ``lon2`` is taken in the convention of ``lon1`` (the shorter
            way round).

        Returns
        -------
        numpy.ndarray of bool, shape (m,)
            True where the segment touches land.
        """
        la1, lo1, la2, lo2 = (np.asarray(a, dtype=float).reshape(-1) for a in np.broadcast_arrays(lat1, lon1, lat2, lon2))
        lo2 = lo1 + (np.mod(lo2 - lo1 + 180.0, 360.0) - 180.0)
        fy1, fx1 = self._fractional_index(la1, lo1)
        fy2 = (la2 - self.lat0_deg) / self.step_deg
        fx2 = fx1 + (lo2 - lo1) / self.step_deg
        coslat = np.cos(np.radians(0.5 * (la1 + la2)))
        length = self.step_deg * M_PER_DEG_LAT * np.hypot(fy2 - fy1, (fx2 - fx1) * coslat)

        on_land = np.zeros(la1.shape, dtype=bool)
        cell_m = self.step_deg * M_PER_DEG_LAT
        mid_dist = self._lookup(self.distance_m, 0.5 * (fy1 + fy2), 0.5 * (fx1 + fx2), 0.0)
        clear = mid_dist > 0.5 * length + self.margin_m + 3.0 * cell_m
        todo = np.flatnonzero(~clear)
        y0, x0 = np.floor(np.minimum(fy1, fy2)[todo]), np.floor(np.minimum(fx1, fx2)[todo])
        ny = (np.floor(np.maximum(fy1, fy2)[todo]) - y0).astype(np.int64)  # row lines crossed
        nx = (np.floor(np.maximum(fx1, fx2)[todo]) - x0).astype(np.int64)  # column lines crossed
        n_cuts = ny + nx + 2  # the crossings and both ends
        ends = np.cumsum(n_cuts)
        start = 0
        while start < todo.size:
            stop = int(np.searchsorted(ends, (ends[start - 1] if start else 0) + _CHUNK_SAMPLES, side="right"))
            stop = max(stop, start + 1)
            idx = todo[start:stop]
            hit = self._cells_hit(fy1[idx], fx1[idx], fy2[idx], fx2[idx], y0[start:stop], x0[start:stop],
                                  ny[start:stop], nx[start:stop])
            on_land[idx] = hit
            start = stop
        return on_land

    def _cells_hit(self, fy1, fx1, fy2, fx2, y0, x0, ny, nx) -> np.ndarray:
        """For segments in fractional (row, column) space, whether a blocked cell lies on them.

        Each segment's cuts are its parameters ``t`` in [0, 1] at both ends and where it crosses
        the row lines ``y0 + 1 .. y0 + ny`` and column lines ``x0 + 1 .. x0 + nx``; the middle of
        every stretch between consecutive cuts lies inside one of the cells it passes through.
        """
        counts = ny + nx + 2
        seg = np.repeat(np.arange(counts.size), counts)
        pos = np.arange(seg.size) - np.repeat(np.cumsum(counts) - counts, counts)
        dy, dx = fy2 - fy1, fx2 - fx1
        ny_s, nx_s = ny[seg], nx[seg]
        with np.errstate(divide="ignore", invalid="ignore"):
            t_row = (y0[seg] + pos - fy1[seg]) / dy[seg]
            t_col = (x0[seg] + (pos - ny_s) - fx1[seg]) / dx[seg]
        t = np.where(pos == 0, 0.0, np.where(pos <= ny_s, t_row, np.where(pos <= ny_s + nx_s, t_col, 1.0)))
        t = np.clip(t, 0.0, 1.0)
        order = np.argsort(2.0 * seg + t, kind="stable")  # by segment, then t (one float key sorts faster)
        t, seg = t[order], seg[order]
        same = seg[1:] == seg[:-1]
        mid, owner = (0.5 * (t[1:] + t[:-1]))[same], seg[1:][same]
        sy = fy1[owner] + mid * dy[owner]
        sx = fx1[owner] + mid * dx[owner]
        blocked = self._lookup(self._blocked, sy, sx, True).astype(bool)
        return np.bincount(owner, weights=blocked, minlength=counts.size) > 0

    def coast_points(self, lat_min: float, lat_max: float, lon_min: float, lon_max: float) -> tuple[np.ndarray, np.ndarray]:
        """Centres of the navigable cells next to land (or to the margin) inside a box, degrees.

        A cell is a coast cell when it is navigable and one of its four neighbours is not.
        ``lon_min..lon_max`` is a continuous range; longitudes come back in that convention.
        """
        blocked = self._blocked
        edge = np.zeros(blocked.shape, dtype=bool)
        edge[1:] |= blocked[:-1]
        edge[:-1] |= blocked[1:]
        edge[:, 1:] |= blocked[:, :-1]
        edge[:, :-1] |= blocked[:, 1:]
        rows, cols = np.nonzero(edge & ~blocked)
        lat = self.lat0_deg + (rows + 0.5) * self.step_deg
        lon = self.lon0_deg + (cols + 0.5) * self.step_deg
        lon = lon_min + np.mod(lon - lon_min, 360.0)
        keep = (lat >= lat_min) & (lat <= lat_max) & (lon <= lon_max)
        return lat[keep], lon[keep]


def _rasterise_into(land: np.ndarray, polygon: shapely.Geometry, lat0: float, lon0: float, step: float) -> None:
    """Mark the cells of ``land`` whose centre lies inside ``polygon`` ((lon, lat) degrees) as land."""
    if not isinstance(polygon, shapely.Geometry) or shapely.get_dimensions(polygon) != 2:
        raise LandDataError(f"land polygons must be shapely polygons, got {type(polygon).__name__}")
    x_min, y_min, x_max, y_max = polygon.bounds
    r0 = max(int(np.floor((y_min - lat0) / step)), 0)
    r1 = min(int(np.ceil((y_max - lat0) / step)), land.shape[0])
    c0 = max(int(np.floor((x_min - lon0) / step)), 0)
    c1 = min(int(np.ceil((x_max - lon0) / step)), land.shape[1])
    if r0 >= r1 or c0 >= c1:
        return
    yy, xx = np.meshgrid(lat0 + (np.arange(r0, r1) + 0.5) * step, lon0 + (np.arange(c0, c1) + 0.5) * step, indexing="ij")
    shapely.prepare(polygon)
    land[r0:r1, c0:c1] |= shapely.contains_xy(polygon, xx, yy)
