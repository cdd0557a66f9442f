"""Known obstacles of the paper's §II-A: circles of horizon radius h_j, line obstacles, exclusion zones.

A roadmap segment is rejected when it meets the circle c_j of an obstacle (centre, radius h_j),
crosses a line obstacle, or enters an exclusion polygon. Every test is vectorised over arrays of
segments and runs in a :class:`~sailopt.geo.LocalProjection` centred on each obstacle, in which
segments are straight (the projection is affine in latitude and longitude, matching the
straight-line sampling of :mod:`sailopt.routing.land`).
"""

from __future__ import annotations

import json
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from sailopt.errors import SailoptError
from sailopt.geo import LocalProjection

_CHUNK_PAIRS = 2_000_000
"""Segment × obstacle-edge pairs tested at once (bounds memory)."""


class ObstacleError(SailoptError, ValueError):
    """An obstacle is malformed, or an obstacle file is unreadable; the message names file and feature."""


def _coords(values: ArrayLike, name: str, lat: bool) -> np.ndarray:
    arr = np.array(values, dtype=float).reshape(-1)
    if not np.all(np.isfinite(arr)):
        raise ObstacleError(f"{name} contains non-finite values")
    if lat and np.any(np.abs(arr) > 90.0):
        raise ObstacleError(f"{name} must lie within [-90, 90]")
    arr.setflags(write=False)
    return arr


def _ring_edges(x: np.ndarray, y: np.ndarray, closed: bool) -> np.ndarray:
    """Edges ``(x1, y1, x2, y2)`` of a polyline, or of a ring when ``closed``, shape (k, 4)."""
    if closed:
        return np.stack([x, y, np.roll(x, -1), np.roll(y, -1)], axis=1)
    return np.stack([x[:-1], y[:-1], x[1:], y[1:]], axis=1)


@dataclass(frozen=True)
class CircleObstacle:
    """A point obstacle with horizon radius: the disc of ``radius_m`` around it is forbidden.

    Parameters
    ----------
    lat, lon : float
        Centre, degrees.
    radius_m : float
        Horizon radius h_j, m (> 0).
    name : str
        Label for messages.
    """

    lat: float
    lon: float
    radius_m: float
    name: str = ""

    def __post_init__(self) -> None:
        if not (np.isfinite(self.lat) and abs(self.lat) <= 90.0 and np.isfinite(self.lon)):
            raise ObstacleError(f"circle obstacle {self.name!r}: bad centre ({self.lat}, {self.lon})")
        if not (np.isfinite(self.radius_m) and self.radius_m > 0):
            raise ObstacleError(f"circle obstacle {self.name!r}: radius_m must be positive, got {self.radius_m}")

    def projection(self) -> LocalProjection:
        """Local projection centred on the obstacle."""
        return LocalProjection(self.lat, self.lon)


@dataclass(frozen=True, eq=False)
class LineObstacle:
    """A polyline that may not be crossed (a breakwater, a cable, a traffic separation line).

    Parameters
    ----------
    lats, lons : array_like, shape (k,)
        Vertices, degrees, k >= 2.
    name : str
        Label for messages.
    """

    lats: np.ndarray
    lons: np.ndarray
    name: str = ""

    def __post_init__(self) -> None:
        lats = _coords(self.lats, f"line obstacle {self.name!r} lats", lat=True)
        lons = _coords(self.lons, f"line obstacle {self.name!r} lons", lat=False)
        if lats.size < 2 or lats.shape != lons.shape:
            raise ObstacleError(f"line obstacle {self.name!r} needs >= 2 vertices with as many lats as lons")
        object.__setattr__(self, "lats", lats)
        object.__setattr__(self, "lons", lons)

    def projection(self) -> LocalProjection:
        """Local projection centred on the mean vertex."""
        return LocalProjection(float(self.lats.mean()), float(self.lons[0]))

    def edges(self, proj: LocalProjection) -> np.ndarray:
        """Edges in the projection, m, shape (k - 1, 4)."""
        x, y = proj.forward(self.lats, self.lons)
        return _ring_edges(x, y, closed=False)


@dataclass(frozen=True, eq=False)
class PolygonObstacle:
    """An exclusion zone: a polygon (with optional holes) that may be neither entered nor crossed.

    Parameters
    ----------
    lats, lons : array_like, shape (k,)
        Exterior ring vertices, degrees, k >= 3 (a repeated closing vertex is allowed).
    holes : tuple of (lats, lons) pairs
        Interior rings, degrees.
    name : str
        Label for messages.
    """

    lats: np.ndarray
    lons: np.ndarray
    holes: tuple[tuple[np.ndarray, np.ndarray], ...] = ()
    name: str = ""

    def __post_init__(self) -> None:
        rings = []
        for k, (la, lo) in enumerate([(self.lats, self.lons), *self.holes]):
            what = f"polygon obstacle {self.name!r} ring {k}"
            la_a, lo_a = _coords(la, f"{what} lats", lat=True), _coords(lo, f"{what} lons", lat=False)
            if la_a.shape != lo_a.shape:
                raise ObstacleError(f"{what}: as many lats as lons needed")
            if la_a.size > 1 and la_a[0] == la_a[-1] and lo_a[0] == lo_a[-1]:
                la_a, lo_a = la_a[:-1], lo_a[:-1]
            if la_a.size < 3:
                raise ObstacleError(f"{what}: needs >= 3 distinct vertices")
            rings.append((la_a, lo_a))
        object.__setattr__(self, "lats", rings[0][0])
        object.__setattr__(self, "lons", rings[0][1])
        object.__setattr__(self, "holes", tuple(rings[1:]))

    def rings(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """Exterior then interior rings (lats, lons), without closing vertex."""
        return [(self.lats, self.lons), *self.holes]

    def projection(self) -> LocalProjection:
        """Local projection centred on the mean exterior vertex."""
        return LocalProjection(float(self.lats.mean()), float(self.lons[0]))

    def edges(self, proj: LocalProjection) -> np.ndarray:
        """Edges of all rings in the projection, m, shape (k, 4)."""
        parts = []
        for la, lo in self.rings():
            x, y = proj.forward(la, lo)
            parts.append(_ring_edges(x, y, closed=True))
        return np.concatenate(parts)


def _point_in_edges(px: np.ndarray, py: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """Even-odd point-in-polygon test of points against polygon edges (crossing number), vectorised."""
    inside = np.zeros(px.shape, dtype=bool)
    step = max(1, _CHUNK_PAIRS // max(edges.shape[0], 1))
    x1, y1, x2, y2 = (edges[:, k][None, :] for k in range(4))
    for s in range(0, px.size, step):
        x = px[s : s + step, None]
        y = py[s : s + step, None]
        straddle = (y1 > y) != (y2 > y)
        with np.errstate(divide="ignore", invalid="ignore"):
            x_cross = x1 + (y - y1) * (x2 - x1) / (y2 - y1)
        inside[s : s + step] = np.count_nonzero(straddle & (x < x_cross), axis=1) % 2 == 1
    return inside


def _segments_cross_edges(ax, ay, bx, by, edges: np.ndarray) -> np.ndarray:
    """Whether each segment a-b meets (touches or crosses) any of the edges, vectorised."""
    hit = np.zeros(ax.shape, dtype=bool)
    step = max(1, _CHUNK_PAIRS // max(edges.shape[0], 1))
    cx, cy, dx, dy = (edges[:, k][None, :] for k in range(4))
    for s in range(0, ax.size, step):
        sl = slice(s, s + step)
        px, py, qx, qy = ax[sl, None], ay[sl, None], bx[sl, None], by[sl, None]
        d1 = (dx - cx) * (py - cy) - (dy - cy) * (px - cx)
        d2 = (dx - cx) * (qy - cy) - (dy - cy) * (qx - cx)
        d3 = (qx - px) * (cy - py) - (qy - py) * (cx - px)
        d4 = (qx - px) * (dy - py) - (qy - py) * (dx - px)
        proper = (np.sign(d1) * np.sign(d2) <= 0) & (np.sign(d3) * np.sign(d4) <= 0)
        # Collinear pairs pass the sign test without overlapping: require overlapping boxes too.
        boxes = ((np.minimum(px, qx) <= np.maximum(cx, dx)) & (np.minimum(cx, dx) <= np.maximum(px, qx))
                 & (np.minimum(py, qy) <= np.maximum(cy, dy)) & (np.minimum(cy, dy) <= np.maximum(py, qy)))
        hit[sl] = np.any(proper & boxes, axis=1)
    return hit


def segment_circle_distance_m(ax, ay, bx, by, cx: float, cy: float) -> np.ndarray:
    """Closest approach of segments a-b to a point c in a plane (all in m), vectorised."""
    ex, ey = bx - ax, by - ay
    length2 = ex * ex + ey * ey
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(length2 > 0, ((cx - ax) * ex + (cy - ay) * ey) / length2, 0.0)
    t = np.clip(t, 0.0, 1.0)
    return np.hypot(ax + t * ex - cx, ay + t * ey - cy)


@dataclass(frozen=True, eq=False)
class Obstacles:
    """A collection of obstacles with vectorised point and segment tests.

    Parameters
    ----------
    circles : tuple of CircleObstacle
        Point obstacles, each forbidding the disc of its radius.
    lines : tuple of LineObstacle
        Polylines that may not be crossed.
    polygons : tuple of PolygonObstacle
        Exclusion zones that may be neither entered nor crossed.
    """

    circles: tuple[CircleObstacle, ...] = ()
    lines: tuple[LineObstacle, ...] = ()
    polygons: tuple[PolygonObstacle, ...] = ()

    def __post_init__(self) -> None:
        for name, kind in (("circles", CircleObstacle), ("lines", LineObstacle), ("polygons", PolygonObstacle)):
            items = tuple(getattr(self, name))
            if not all(isinstance(o, kind) for o in items):
                raise ObstacleError(f"Obstacles.{name} must hold only {kind.__name__}")
            object.__setattr__(self, name, items)
        shapes = [(o.projection(), None) for o in self.circles]
        shapes += [(proj, o.edges(proj)) for o in (*self.lines, *self.polygons) for proj in [o.projection()]]
        object.__setattr__(self, "_shapes", tuple(shapes))

    def __len__(self) -> int:
        return len(self.circles) + len(self.lines) + len(self.polygons)

    def __iter__(self) -> Iterator[CircleObstacle | LineObstacle | PolygonObstacle]:
        return iter((*self.circles, *self.lines, *self.polygons))

    def _projected(self) -> Iterator[tuple[object, LocalProjection, np.ndarray | None]]:
        return ((o, proj, edges) for o, (proj, edges) in zip(self, self._shapes))

    def contains(self, lat: ArrayLike, lon: ArrayLike) -> np.ndarray:
        """Whether points lie strictly inside a circle or inside an exclusion polygon.

        Parameters
        ----------
        lat, lon : array_like
            Degrees; broadcast together.

        Returns
        -------
        numpy.ndarray of bool
            True where the point is inside an obstacle; the broadcast shape of ``lat`` and ``lon``.
        """
        lat_a, lon_a = np.broadcast_arrays(np.asarray(lat, dtype=float), np.asarray(lon, dtype=float))
        shape = lat_a.shape
        lat_a, lon_a = lat_a.reshape(-1), lon_a.reshape(-1)
        out = np.zeros(lat_a.shape, dtype=bool)
        for obstacle, proj, edges in self._projected():
            x, y = proj.forward(lat_a, lon_a)
            if isinstance(obstacle, CircleObstacle):
                out |= np.hypot(x, y) < obstacle.radius_m
            elif isinstance(obstacle, PolygonObstacle):
                out |= _point_in_edges(x, y, edges)
        return out.reshape(shape)

    def segments_blocked(self, lat1: ArrayLike, lon1: ArrayLike, lat2: ArrayLike, lon2: ArrayLike) -> np.ndarray:
        """Whether each segment meets an obstacle.

        A segment is blocked when its closest approach to a circle's centre is below the radius,
        when it touches a line obstacle, or when it touches or lies inside an exclusion polygon.

        Parameters
        ----------
        lat1, lon1, lat2, lon2 : array_like, shape (m,)
            Segment ends, degrees.

        Returns
        -------
        numpy.ndarray of bool, shape (m,)
            True where the segment is blocked.
        """
        la1, lo1, la2, lo2 = (np.asarray(a, dtype=float).reshape(-1) for a in np.broadcast_arrays(lat1, lon1, lat2, lon2))
        blocked = np.zeros(la1.shape, dtype=bool)
        for obstacle, proj, edges in self._projected():
            ax, ay = proj.forward(la1, lo1)
            bx, by = proj.forward(la2, lo2)
            if isinstance(obstacle, CircleObstacle):
                r = obstacle.radius_m
                near = ((np.minimum(ax, bx) < r) & (np.maximum(ax, bx) > -r)
                        & (np.minimum(ay, by) < r) & (np.maximum(ay, by) > -r))
                idx = np.flatnonzero(near & ~blocked)
                blocked[idx] = segment_circle_distance_m(ax[idx], ay[idx], bx[idx], by[idx], 0.0, 0.0) < r
                continue
            near = ((np.minimum(ax, bx) <= edges[:, [0, 2]].max()) & (np.maximum(ax, bx) >= edges[:, [0, 2]].min())
                    & (np.minimum(ay, by) <= edges[:, [1, 3]].max()) & (np.maximum(ay, by) >= edges[:, [1, 3]].min()))
            idx = np.flatnonzero(near & ~blocked)
            hit = _segments_cross_edges(ax[idx], ay[idx], bx[idx], by[idx], edges)
            if isinstance(obstacle, PolygonObstacle):
                rest = ~hit
                hit[rest] = _point_in_edges(ax[idx][rest], ay[idx][rest], edges)
            blocked[idx] = hit
        return blocked

    def boundary_points(self, step_m: float) -> tuple[np.ndarray, np.ndarray]:
        """Points along every circle, line and polygon ring, at most ``step_m`` apart, degrees.

        Used to bias roadmap sampling towards obstacles.

        Parameters
        ----------
        step_m : float
            Largest spacing of the points along each outline, m (> 0); a circle gets at least 8.

        Returns
        -------
        lat : numpy.ndarray, shape (k,)
            Latitudes of the points, degrees; empty when there is no obstacle.
        lon : numpy.ndarray, shape (k,)
            Their longitudes, degrees.
        """
        lats, lons = [np.empty(0)], [np.empty(0)]
        for obstacle, proj, edges in self._projected():
            if isinstance(obstacle, CircleObstacle):
                n = max(8, int(np.ceil(2 * np.pi * obstacle.radius_m / step_m)))
                ang = 2 * np.pi * np.arange(n) / n
                x, y = obstacle.radius_m * np.cos(ang), obstacle.radius_m * np.sin(ang)
            else:
                length = np.hypot(edges[:, 2] - edges[:, 0], edges[:, 3] - edges[:, 1])
                counts = np.maximum(np.ceil(length / step_m).astype(int), 1)
                e = np.repeat(np.arange(edges.shape[0]), counts)
                t = (np.arange(e.size) - np.repeat(np.cumsum(counts) - counts, counts)) / np.repeat(counts, counts)
                x = edges[e, 0] + t * (edges[e, 2] - edges[e, 0])
                y = edges[e, 1] + t * (edges[e, 3] - edges[e, 1])
            la, lo = proj.inverse(x, y)
            lats.append(la)
            lons.append(lo)
        return np.concatenate(lats), np.concatenate(lons)


def _ring_from_geojson(ring: object, where: str) -> tuple[np.ndarray, np.ndarray]:
    arr = np.asarray(ring, dtype=float)
    if arr.ndim != 2 or arr.shape[1] < 2:
        raise ObstacleError(f"{where}: coordinates must be a list of [lon, lat] positions")
    return arr[:, 1], arr[:, 0]


def _features(doc: object, where: str) -> list[dict]:
    if not isinstance(doc, dict):
        raise ObstacleError(f"{where}: not a GeoJSON object")
    kind = doc.get("type")
    if kind == "FeatureCollection":
        features = doc.get("features")
        if not isinstance(features, list):
            raise ObstacleError(f"{where}: FeatureCollection without a 'features' list")
        return features
    if kind == "Feature":
        return [doc]
    raise ObstacleError(f"{where}: expected a FeatureCollection or Feature, got type {kind!r}")


def load_obstacles_geojson(path: str | Path) -> Obstacles:
    """Read obstacles from a GeoJSON file.

    * ``Point`` / ``MultiPoint`` features with a positive ``radius_m`` property → circles;
    * ``LineString`` / ``MultiLineString`` → line obstacles;
    * ``Polygon`` / ``MultiPolygon`` → exclusion zones (holes kept).

    A feature's ``name`` property, if any, labels the obstacle.

    Parameters
    ----------
    path : str or Path
        GeoJSON file (coordinates [lon, lat] in degrees, RFC 7946).

    Returns
    -------
    Obstacles
        The file's circles, lines and polygons, each kind in file order.

    Raises
    ------
    ObstacleError
        The file cannot be read or parsed, or a feature is unsupported or malformed; the message
        names the file and the feature index.
    """
    path = Path(path)
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise ObstacleError(f"{path}: cannot read obstacle file: {exc.strerror or exc}") from exc
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ObstacleError(f"{path}: not valid JSON: {exc}") from exc
    circles: list[CircleObstacle] = []
    lines: list[LineObstacle] = []
    polygons: list[PolygonObstacle] = []
    for index, feature in enumerate(_features(doc, str(path))):
        where = f"{path}: feature {index}"
        if not isinstance(feature, dict) or not isinstance(feature.get("geometry"), dict):
            raise ObstacleError(f"{where}: not a Feature with a geometry")
        props = feature.get("properties") or {}
        if not isinstance(props, dict):
            raise ObstacleError(f"{where}: properties must be an object")
        geom = feature["geometry"]
        kind, coords = geom.get("type"), geom.get("coordinates")
        name = str(props.get("name", f"feature {index}"))
        try:
            if kind in ("Point", "MultiPoint"):
                radius = props.get("radius_m")
                if isinstance(radius, bool) or not isinstance(radius, (int, float)):
                    raise ObstacleError(f"{where}: a {kind} needs a numeric 'radius_m' property")
                for point in [coords] if kind == "Point" else coords:
                    lon, lat = (float(c) for c in point[:2])
                    circles.append(CircleObstacle(lat, lon, float(radius), name))
            elif kind in ("LineString", "MultiLineString"):
                for part in [coords] if kind == "LineString" else coords:
                    lats, lons = _ring_from_geojson(part, where)
                    lines.append(LineObstacle(lats, lons, name))
            elif kind in ("Polygon", "MultiPolygon"):
                for poly in [coords] if kind == "Polygon" else coords:
                    if not isinstance(poly, list) or not poly:
                        raise ObstacleError(f"{where}: a polygon needs at least an exterior ring")
                    lats, lons = _ring_from_geojson(poly[0], where)
                    holes = tuple(_ring_from_geojson(r, where) for r in poly[1:])
                    polygons.append(PolygonObstacle(lats, lons, holes, name))
            else:
                raise ObstacleError(f"{where}: unsupported geometry type {kind!r}")
        except ObstacleError as exc:
            if str(exc).startswith(str(path)):
                raise
            raise ObstacleError(f"{where}: {exc}") from exc
        except (TypeError, ValueError, IndexError) as exc:
            raise ObstacleError(f"{where}: malformed {kind} coordinates: {exc}") from exc
    return Obstacles(tuple(circles), tuple(lines), tuple(polygons))
