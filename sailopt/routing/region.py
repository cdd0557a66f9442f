"""Where a passage's roadmap nodes are sampled: ellipses around its legs, corridors around a route.

A :class:`Region` is a union of shapes on the sphere, each tied to one great-circle segment
``A -> B`` of a polyline:

* an **ellipse** (:func:`passage_region`): the points ``p`` with ``d(A, p) + d(p, B) <=
  d(A, B) + slack`` — every point a boat could visit on a path from ``A`` to ``B`` at most
  ``slack`` longer than the great circle (the coarse roadmap of a passage);
* a **capsule** (:func:`corridor_region`): the points within ``half_width`` of the segment (the
  finer roadmap around the best route found so far).

:meth:`Region.sample` draws a Poisson sample of a given density (points per m²), uniform on the
sphere over the union: each shape's candidates are drawn uniformly in the spherical cap that
holds it, kept when inside the shape, then kept with probability 1 / (number of shapes holding
the point), so overlaps are not counted twice. Everything is in 3-D unit vectors, so a region
may straddle the antimeridian or come near a pole.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from sailopt.errors import ArgumentError
from sailopt.geo import EARTH_RADIUS_M

_CHUNK = 200_000
"""Candidate points tested against all the shapes at once."""


def unit_vectors(lat: np.ndarray, lon: np.ndarray) -> np.ndarray:
    """Unit vectors (n, 3) of positions in degrees."""
    phi, lmb = np.radians(np.asarray(lat, float)), np.radians(np.asarray(lon, float))
    return np.stack([np.cos(phi) * np.cos(lmb), np.cos(phi) * np.sin(lmb), np.sin(phi)], axis=-1)


def _angle(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Great-circle angle between unit vectors (broadcast over the last axis), rad."""
    cross = np.linalg.norm(np.cross(u, v), axis=-1)
    return np.arctan2(cross, np.sum(u * v, axis=-1))


@dataclass(frozen=True, eq=False)
class Region:
    """A union of ellipses or capsules around the segments of a polyline.

    Parameters
    ----------
    lat, lon : ndarray, shape (k + 1,)
        Polyline vertices, degrees.
    size_m : ndarray, shape (k,)
        Per segment: the ellipse's slack (extra path length, m) or the capsule's half-width, m.
    kind : {"ellipse", "capsule"}
    """

    lat: np.ndarray
    lon: np.ndarray
    size_m: np.ndarray
    kind: str

    def __post_init__(self) -> None:
        if self.kind not in ("ellipse", "capsule"):
            raise ArgumentError(f"kind must be 'ellipse' or 'capsule', got {self.kind!r}")
        if self.lat.shape != self.lon.shape or self.lat.ndim != 1 or self.lat.size < 2:
            raise ArgumentError("a region needs a polyline of at least two (lat, lon) vertices")
        if self.size_m.shape != (self.lat.size - 1,) or not np.all(self.size_m > 0):
            raise ArgumentError("a region needs one positive size per segment")

    @property
    def n_shapes(self) -> int:
        """Number of shapes (segments)."""
        return int(self.size_m.size)

    @cached_property
    def _geometry(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Segment ends ``a``, ``b`` (k, 3), lengths (rad), sizes (rad), and each cap's centre and radius (rad)."""
        xyz = unit_vectors(self.lat, self.lon)
        a, b = xyz[:-1], xyz[1:]
        length = _angle(a, b)
        size = self.size_m / EARTH_RADIUS_M
        mid = a + b
        norm = np.linalg.norm(mid, axis=1, keepdims=True)
        centre = np.where(norm > 1e-12, mid / np.maximum(norm, 1e-300), a)
        if self.kind == "ellipse":
            radius = 0.5 * (length + size)  # the semi-major axis: every point is within it of the centre
        else:
            radius = 0.5 * length + size
        return a, b, length, size, np.concatenate([centre, np.minimum(radius, math.pi)[:, None]], axis=1)

    def count_containing(self, xyz: np.ndarray) -> np.ndarray:
        """How many shapes hold each unit vector of ``xyz`` (n, 3)."""
        a, b, length, size, _ = self._geometry
        count = np.zeros(xyz.shape[0], dtype=np.int64)
        for k in range(a.shape[0]):
            if self.kind == "ellipse":
                inside = _angle(xyz, a[k]) + _angle(xyz, b[k]) <= length[k] + size[k]
            else:
                inside = _segment_distance(xyz, a[k], b[k], length[k]) <= size[k]
            count += inside
        return count

    def contains(self, lat: np.ndarray, lon: np.ndarray) -> np.ndarray:
        """Whether each position (degrees) is in the region."""
        xyz = unit_vectors(np.atleast_1d(lat), np.atleast_1d(lon))
        return self.count_containing(xyz.reshape(-1, 3)).reshape(np.shape(np.atleast_1d(lat))) > 0

    def sample(self, density_per_m2: float, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """A Poisson sample of the region with ``density_per_m2`` points per m², uniform on the sphere.

        Returns latitudes and longitudes, degrees (longitudes in [-180, 180]).
        """
        if not (density_per_m2 > 0 and math.isfinite(density_per_m2)):
            raise ArgumentError(f"density must be positive, got {density_per_m2}")
        *_, caps = self._geometry
        cap_area = 2.0 * math.pi * (1.0 - np.cos(caps[:, 3])) * EARTH_RADIUS_M**2
        counts = rng.poisson(cap_area * density_per_m2)
        kept = []
        for k in np.flatnonzero(counts):
            for start in range(0, int(counts[k]), _CHUNK):
                xyz = _cap_points(caps[k, :3], caps[k, 3], min(_CHUNK, int(counts[k]) - start), rng)
                holders = self.count_containing(xyz)
                mine = self._holds(k, xyz)
                keep = mine & (rng.random(xyz.shape[0]) * np.maximum(holders, 1) < 1.0)
                kept.append(xyz[keep])
        xyz = np.concatenate(kept) if kept else np.empty((0, 3))
        lat = np.degrees(np.arcsin(np.clip(xyz[:, 2], -1.0, 1.0)))
        lon = np.degrees(np.arctan2(xyz[:, 1], xyz[:, 0]))
        return lat, lon

    def _holds(self, k: int, xyz: np.ndarray) -> np.ndarray:
        a, b, length, size, _ = self._geometry
        if self.kind == "ellipse":
            return _angle(xyz, a[k]) + _angle(xyz, b[k]) <= length[k] + size[k]
        return _segment_distance(xyz, a[k], b[k], length[k]) <= size[k]

    @property
    def cap_area_m2(self) -> float:
        """Summed area of the spherical caps holding the shapes, m² (at least the region's area)."""
        *_, caps = self._geometry
        return float(np.sum(2.0 * math.pi * (1.0 - np.cos(caps[:, 3]))) * EARTH_RADIUS_M**2)

    def area_m2(self, rng: np.random.Generator, n: int = 100_000) -> float:
        """Area of the union, m², estimated from ``n`` points (relative error about 1 / sqrt(n))."""
        lat, _ = self.sample(n / self.cap_area_m2, rng)
        return float(lat.size / n * self.cap_area_m2)


def _segment_distance(xyz: np.ndarray, a: np.ndarray, b: np.ndarray, length: float) -> np.ndarray:
    """Great-circle distance (rad) from each unit vector to the minor arc ``a -> b`` of ``length`` rad."""
    end = np.minimum(_angle(xyz, a), _angle(xyz, b))
    normal = np.cross(a, b)
    n_norm = float(np.linalg.norm(normal))
    if length < 1e-12 or n_norm < 1e-12:
        return end
    normal /= n_norm
    cross_track = np.arcsin(np.clip(xyz @ normal, -1.0, 1.0))
    # the foot of the perpendicular lies on the arc when it is between a and b
    foot = xyz - np.outer(xyz @ normal, normal)
    on_arc = (np.cross(a, foot) @ normal >= 0) & (np.cross(foot, b) @ normal >= 0)
    return np.where(on_arc, np.abs(cross_track), end)


def _cap_points(centre: np.ndarray, radius: float, n: int, rng: np.random.Generator) -> np.ndarray:
    """``n`` unit vectors uniform on the spherical cap of angular ``radius`` (rad) around ``centre``."""
    helper = np.array([0.0, 0.0, 1.0]) if abs(centre[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    e1 = np.cross(centre, helper)
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(centre, e1)
    z = 1.0 - rng.random(n) * (1.0 - math.cos(radius))
    phi = rng.random(n) * 2.0 * math.pi
    s = np.sqrt(np.maximum(0.0, 1.0 - z * z))
    return (s * np.cos(phi))[:, None] * e1 + (s * np.sin(phi))[:, None] * e2 + z[:, None] * centre


def passage_region(lat: np.ndarray, lon: np.ndarray, detour: float, min_slack_m: float) -> Region:
    """Ellipses around each leg between route points: paths up to ``detour`` × the leg longer.

    Parameters
    ----------
    lat, lon : ndarray
        Route points (start, via points, goal), degrees.
    detour : float
        Extra path length allowed per leg, as a fraction of its great-circle length (0.5: paths up
        to 1.5 × the leg).
    min_slack_m : float
        Least extra length, m (short legs still get room around headlands).
    """
    lat, lon = np.asarray(lat, float), np.asarray(lon, float)
    xyz = unit_vectors(lat, lon)
    length_m = _angle(xyz[:-1], xyz[1:]) * EARTH_RADIUS_M
    return Region(lat, lon, np.maximum(detour * length_m, min_slack_m), "ellipse")


def corridor_region(lat: np.ndarray, lon: np.ndarray, half_width_m: float) -> Region:
    """Capsules of ``half_width_m`` around each segment of a route's polyline (degrees)."""
    lat, lon = np.asarray(lat, float), np.asarray(lon, float)
    return Region(lat, lon, np.full(lat.size - 1, float(half_width_m)), "capsule")
