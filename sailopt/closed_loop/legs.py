"""The legs a boat sails from a route's waypoints: collinear and very short legs merged.

A refined route (:func:`sailopt.routing.refine.refine_route`) places its points densely where it
optimises (tens of metres apart at the start and the finish) and along straight stretches;
every point is a waypoint switch for the local planner, with a crosstrack line of its own and a
chance to tack. :func:`sailing_legs` keeps the points that shape the path: the Ramer-Douglas-
Peucker simplification (:func:`shapely.simplify`) with a tolerance in metres keeps every point
that lies further than it from the simplified line (every tack and gybe of a route, whose legs
are hundreds of metres at tens of degrees), then an interior point closer than ``min_leg_m`` to
the last kept one is dropped (a leg the planner would reach as it starts it). The first and last
points are always kept, and a kept point's planned time is the route's at that point, so the
planned time of a merged leg is the sum of its parts.
"""

from __future__ import annotations

import math

import numpy as np
import shapely
from numpy.typing import ArrayLike

from sailopt.errors import SailoptError

__all__ = ["MERGE_TOLERANCE_M", "MIN_LEG_M", "sailing_legs"]

MERGE_TOLERANCE_M = 5.0
"""Largest distance (m) of a dropped route point from the merged legs: a quarter of the
mission's 20 m crosstrack target, and 10 % of the local planner's 50 m corridor."""

MIN_LEG_M = 20.0
"""Shortest merged leg (m) but the last: twice the local planner's 10 m acceptance radius."""


def sailing_legs(points_m: ArrayLike, tolerance_m: float = MERGE_TOLERANCE_M,
                 min_leg_m: float = MIN_LEG_M) -> np.ndarray:
    """Indices of the route points a boat sails to, collinear and very short legs merged.

    Parameters
    ----------
    points_m : array_like, shape (n, 2)
        Route points in a local plane, m (e.g. NWU), n >= 2.
    tolerance_m : float
        Largest distance of a dropped point from the merged legs, m, >= 0 (0 drops only
        points exactly on a line).
    min_leg_m : float
        An interior point closer than this to the last kept point is dropped, m, >= 0.

    Returns
    -------
    np.ndarray of int
        Increasing indices into ``points_m``, the first (0) and the last (n - 1) included.

    Raises
    ------
    SailoptError
        On fewer than two points, non-finite points, or a negative or non-finite tolerance.
    """
    points = np.asarray(points_m, dtype=float)
    if points.ndim != 2 or points.shape[1] != 2 or points.shape[0] < 2:
        raise SailoptError(f"points_m must have shape (n >= 2, 2), got {points.shape}")
    if not np.all(np.isfinite(points)):
        raise SailoptError("points_m must be finite")
    for name, value in (("tolerance_m", tolerance_m), ("min_leg_m", min_leg_m)):
        if not (math.isfinite(value) and value >= 0):
            raise SailoptError(f"{name} must be finite and >= 0, got {value}")
    kept_xy = np.asarray(shapely.simplify(shapely.LineString(points), tolerance_m, preserve_topology=False).coords)
    indices = _indices_of(points, kept_xy)
    keep = [0]
    for i in indices[1:-1]:
        if math.dist(points[i], points[keep[-1]]) >= min_leg_m:
            keep.append(int(i))
    keep.append(points.shape[0] - 1)
    return np.array(keep, dtype=int)


def _indices_of(points: np.ndarray, kept_xy: np.ndarray) -> list[int]:
    """Indices in ``points`` of the simplified line's vertices (exact copies of points, in order), ends included."""
    indices, j, n = [0], 1, points.shape[0]
    for xy in kept_xy[1:-1]:
        while j < n - 1 and not (points[j, 0] == xy[0] and points[j, 1] == xy[1]):
            j += 1
        if j < n - 1:
            indices.append(j)
            j += 1
    return [*indices, n - 1]
