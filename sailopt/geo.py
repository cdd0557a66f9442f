"""Spherical-earth geometry: great-circle distances, bearings, interpolation, a local projection.

Positions are (lat, lon) in degrees; bearings are compass bearings in radians (0 = north,
clockwise). The earth is a sphere of the IUGG mean radius: over the legs a router builds (a few
tens of kilometres) the difference to the WGS84 ellipsoid is below 0.5 %.

One great-circle geometry, three forms
--------------------------------------
The router computes the same great-circle quantities in three arithmetics; all of them live
here, side by side, and ``tests/test_greatcircle.py`` checks that they agree:

* distance (m): :func:`distance_m` (numpy), :func:`chord_length_m` (scalar),
  :func:`distance_m_casadi` (CasADi);
* initial bearing (rad): :func:`initial_bearing_rad`, :func:`point_and_course` at ``f = 0``,
  :func:`leg_point_casadi` at ``f = 0`` (sine and cosine);
* point at a fraction of a leg (degrees), and the course there: :func:`intermediate_points`,
  :func:`point_and_course`, :func:`leg_point_casadi`.

* The numpy forms serve the graph, the evaluator and the refinement's bookkeeping.
* The scalar forms are plain ``math`` code that :mod:`sailopt.routing.kernels` compiles with
  numba (the route physics: search and evaluator); this module imports neither numba nor
  CasADi. numba's cache does not notice edits here: ``kernels.GEOMETRY_DIGEST`` must be
  updated with them (the kernels compile without their cache until it is, and a test says so).
* The CasADi forms build expressions of the refinement's program; CasADi is imported when one
  is called. They are smooth where the others branch: ``1e-30`` under the square roots and
  ``sin(delta)`` held at 1e-12 or more.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

EARTH_RADIUS_M = 6_371_008.8
"""IUGG mean earth radius (m)."""

_DEG = math.pi / 180.0
_RAD2DEG = 180.0 / math.pi  # multiplied, as numpy.degrees does

# --------------------------------------------------------------------------- numpy forms


def distance_m(lat1: ArrayLike, lon1: ArrayLike, lat2: ArrayLike, lon2: ArrayLike) -> np.ndarray:
    """Great-circle distance (m) between points in degrees (haversine; broadcasts)."""
    phi1, phi2 = np.radians(lat1), np.radians(lat2)
    dphi = phi2 - phi1
    dlmb = np.radians(np.asarray(lon2, dtype=float) - np.asarray(lon1, dtype=float))
    h = np.sin(dphi / 2.0) ** 2 + np.cos(phi1) * np.cos(phi2) * np.sin(dlmb / 2.0) ** 2
    return 2.0 * EARTH_RADIUS_M * np.arcsin(np.sqrt(np.clip(h, 0.0, 1.0)))


def initial_bearing_rad(lat1: ArrayLike, lon1: ArrayLike, lat2: ArrayLike, lon2: ArrayLike) -> np.ndarray:
    """Initial great-circle bearing (rad, 0 = north, clockwise, in [0, 2π]) from point 1 to point 2.

    2π itself only by round-off, for a bearing a hair west of north.
    """
    phi1, phi2 = np.radians(lat1), np.radians(lat2)
    dlmb = np.radians(np.asarray(lon2, dtype=float) - np.asarray(lon1, dtype=float))
    y = np.sin(dlmb) * np.cos(phi2)
    x = np.cos(phi1) * np.sin(phi2) - np.sin(phi1) * np.cos(phi2) * np.cos(dlmb)
    return np.mod(np.arctan2(y, x), 2.0 * np.pi)


def intermediate_points(
    lat1: ArrayLike, lon1: ArrayLike, lat2: ArrayLike, lon2: ArrayLike, fraction: ArrayLike
) -> tuple[np.ndarray, np.ndarray]:
    """Points at ``fraction`` (0..1) of the great circle from point 1 to point 2 (degrees; broadcasts).

    Longitudes come back continuous with ``lon1`` (no wrap to ±180).
    """
    phi1, lmb1 = np.radians(lat1), np.radians(lon1)
    phi2, lmb2 = np.radians(lat2), np.radians(lon2)
    f = np.asarray(fraction, dtype=float)
    delta = distance_m(lat1, lon1, lat2, lon2) / EARTH_RADIUS_M
    sin_delta = np.sin(delta)
    safe = np.where(sin_delta > 1e-12, sin_delta, 1.0)
    a = np.where(sin_delta > 1e-12, np.sin((1.0 - f) * delta) / safe, 1.0 - f)
    b = np.where(sin_delta > 1e-12, np.sin(f * delta) / safe, f)
    x = a * np.cos(phi1) * np.cos(lmb1) + b * np.cos(phi2) * np.cos(lmb2)
    y = a * np.cos(phi1) * np.sin(lmb1) + b * np.cos(phi2) * np.sin(lmb2)
    z = a * np.sin(phi1) + b * np.sin(phi2)
    lat = np.degrees(np.arctan2(z, np.hypot(x, y)))
    lon = np.degrees(np.arctan2(y, x))
    lon = lon + 360.0 * np.round((np.asarray(lon1, dtype=float) - lon) / 360.0)
    return lat, lon


# --------------------------------------------------------------------------- scalar forms (numba, in kernels)


def unit_vector(lat: float, lon: float) -> tuple[float, float, float]:
    """Unit vector (x, y, z) of a point given in degrees (earth-centred, z to the north pole)."""
    phi = lat * _DEG
    lmb = lon * _DEG
    c = math.cos(phi)
    return c * math.cos(lmb), c * math.sin(lmb), math.sin(phi)


def chord_length_m(x1: float, y1: float, z1: float, x2: float, y2: float, z2: float) -> float:
    """Great-circle length (m) between two unit vectors (the haversine of :func:`distance_m`).

    The half chord is the haversine's ``sqrt(h)``, so this is :func:`distance_m` computed from
    the points' unit vectors.
    """
    dx = x2 - x1
    dy = y2 - y1
    dz = z2 - z1
    half = 0.5 * math.sqrt(dx * dx + dy * dy + dz * dz)
    return 2.0 * EARTH_RADIUS_M * math.asin(min(half, 1.0))


def point_and_course(f: float, delta: float, x1: float, y1: float, z1: float, x2: float, y2: float,
                     z2: float) -> tuple[float, float, float]:
    """The point at fraction ``f`` of a great circle and the circle's course there.

    Parameters
    ----------
    f : float
        Fraction of the leg (0 at its first point, 1 at its last).
    delta : float
        The circle's angle between the unit vectors (rad): its length over :data:`EARTH_RADIUS_M`.
    x1, y1, z1, x2, y2, z2 : float
        Unit vectors of the leg's ends (:func:`unit_vector`).

    Returns
    -------
    lat, lon : float
        The point, degrees (longitude in [-180, 180]).
    course : float
        Compass course of the circle there, rad in [0, 2π] (2π by round-off just west of north, as
        :func:`initial_bearing_rad`; at a pole: along the meridian of the circle's tangent).
    """
    sd = math.sin(delta)
    if sd > 1e-12:
        a = math.sin((1.0 - f) * delta) / sd
        b = math.sin(f * delta) / sd
        ta = -math.cos((1.0 - f) * delta)
        tb = math.cos(f * delta)
    else:
        a = 1.0 - f
        b = f
        ta = -1.0
        tb = 1.0
    x = a * x1 + b * x2
    y = a * y1 + b * y2
    z = a * z1 + b * z2
    tx = ta * x1 + tb * x2
    ty = ta * y1 + tb * y2
    tz = ta * z1 + tb * z2
    rho = math.sqrt(x * x + y * y)
    lat = math.atan2(z, rho) * _RAD2DEG
    lon = math.atan2(y, x) * _RAD2DEG
    if rho > 1e-12:
        east = (x * ty - y * tx) / rho
        north = tz * rho - z * (x * tx + y * ty) / rho
    else:  # at a pole every course is south (north pole) or north: take the meridian of the tangent
        east = ty
        north = -tx if z > 0 else tx
    course = math.atan2(east, north) % (2.0 * math.pi)
    return lat, lon, course


# --------------------------------------------------------------------------- CasADi forms (symbolic)


def distance_m_casadi(lat1: Any, lon1: Any, lat2: Any, lon2: Any) -> Any:
    """Great-circle distance (m, haversine) between points in degrees, as a CasADi expression.

    ``1e-30`` under the root keeps it differentiable between equal points (where it gives
    ``2 R 1e-15``, about 1.3e-8 m).
    """
    return _haversine_casadi(lat1 * _DEG, lat2 * _DEG, (lon2 - lon1) * _DEG)


def _haversine_casadi(phi1: Any, phi2: Any, dlmb: Any) -> Any:
    """Haversine length (m) between latitudes ``phi1``, ``phi2`` (rad) ``dlmb`` (rad) apart, symbolically."""
    import casadi as ca

    h = ca.sin(0.5 * (phi2 - phi1)) ** 2 + ca.cos(phi1) * ca.cos(phi2) * ca.sin(0.5 * dlmb) ** 2
    return 2.0 * EARTH_RADIUS_M * ca.asin(ca.sqrt(h + 1e-30))


def leg_point_casadi(lat1: Any, lon1: Any, lat2: Any, lon2: Any, f: Any) -> tuple[Any, Any, Any, Any, Any]:
    """A great-circle leg's length, and its point and course at fraction ``f``, as CasADi expressions.

    The geometry of :func:`point_and_course`, computed with point 1 on the meridian 0 (so the
    longitudes stay continuous with ``lon1``) and without branches: ``sin(delta)`` is held at
    1e-12 or more (legs of the program are >= 50 m: it only keeps an infeasible iterate finite)
    and ``1e-30`` regularises the roots at the poles and of the course's norm.

    Parameters
    ----------
    lat1, lon1, lat2, lon2 : casadi.MX or casadi.SX or float
        The leg's ends, degrees.
    f : casadi.MX or casadi.SX or float
        Fraction of the leg.

    Returns
    -------
    length : expression
        Great-circle length, m (:func:`distance_m_casadi`).
    lat, lon : expression
        The point at ``f``, degrees (longitude continuous with ``lon1``).
    sin_course, cos_course : expression
        Sine and cosine of the compass course there (east and north components of the unit tangent).
    """
    import casadi as ca

    phi1, phi2 = lat1 * _DEG, lat2 * _DEG
    dlmb = (lon2 - lon1) * _DEG
    length = _haversine_casadi(phi1, phi2, dlmb)
    # unit vectors with point 1 on the meridian 0 (longitudes relative to it stay continuous)
    p1 = ca.vertcat(ca.cos(phi1), 0.0, ca.sin(phi1))
    p2 = ca.vertcat(ca.cos(phi2) * ca.cos(dlmb), ca.cos(phi2) * ca.sin(dlmb), ca.sin(phi2))
    delta = length / EARTH_RADIUS_M
    sin_delta = ca.fmax(ca.sin(delta), 1e-12)
    xyz = (ca.sin((1.0 - f) * delta) * p1 + ca.sin(f * delta) * p2) / sin_delta
    tangent = -ca.cos((1.0 - f) * delta) * p1 + ca.cos(f * delta) * p2
    x, y, z = xyz[0], xyz[1], xyz[2]
    rho = ca.sqrt(x * x + y * y + 1e-30)
    east = (x * tangent[1] - y * tangent[0]) / rho
    north = tangent[2] * rho - z * (x * tangent[0] + y * tangent[1]) / rho
    norm = ca.sqrt(east * east + north * north + 1e-30)
    lat = ca.atan2(z, rho) / _DEG
    lon = lon1 + ca.atan2(y, x) / _DEG
    return length, lat, lon, east / norm, north / norm


# --------------------------------------------------------------------------- local projection


class LocalProjection:
    """Equirectangular projection about a reference point: (lat, lon) degrees <-> (x east, y north) metres.

    Accurate to well under 1 % within a few hundred kilometres of the reference latitude; used for
    neighbour searches and obstacle geometry, never for segment lengths (those are great-circle).
    """

    def __init__(self, lat0_deg: float, lon0_deg: float) -> None:
        self.lat0_deg = float(lat0_deg)
        self.lon0_deg = float(lon0_deg)
        self._kx = np.radians(1.0) * EARTH_RADIUS_M * np.cos(np.radians(self.lat0_deg))
        self._ky = np.radians(1.0) * EARTH_RADIUS_M

    def forward(self, lat: ArrayLike, lon: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """Metres east and north of the reference point."""
        dlon = (np.asarray(lon, dtype=float) - self.lon0_deg + 180.0) % 360.0 - 180.0
        return dlon * self._kx, (np.asarray(lat, dtype=float) - self.lat0_deg) * self._ky

    def inverse(self, x_m: ArrayLike, y_m: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """(lat, lon) degrees of points given in metres east and north (lon continuous with lon0)."""
        return (
            self.lat0_deg + np.asarray(y_m, dtype=float) / self._ky,
            self.lon0_deg + np.asarray(x_m, dtype=float) / self._kx,
        )
