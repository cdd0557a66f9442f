"""Route points are checked before any work: positions, and consecutive points apart."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sailopt.geo import distance_m
from sailopt.routing.passage import MIN_LEG_M, check_points
from sailopt.routing.roadmap import InvalidPointError

lat = st.floats(-89.0, 89.0)
lon = st.floats(-180.0, 360.0)


near = st.floats(-2e-5, 2e-5)  # degrees: up to ~2 m, either side of the minimum


@settings(max_examples=300, deadline=None)
@given(a_lat=lat, a_lon=lon, b_lat=lat, b_lon=lon, d_lat=near, d_lon=near, close=st.booleans())
def test_points_are_refused_exactly_when_closer_than_the_minimum(a_lat, a_lon, b_lat, b_lon, d_lat, d_lon, close):
    if close:
        b_lat, b_lon = a_lat + d_lat, a_lon + d_lon
    gap = float(distance_m(a_lat, a_lon, b_lat, b_lon))
    if gap < MIN_LEG_M:
        with pytest.raises(InvalidPointError, match="same position"):
            check_points([(a_lat, a_lon), (b_lat, b_lon)])
    else:
        np.testing.assert_array_equal(check_points([(a_lat, a_lon), (b_lat, b_lon)]), [[a_lat, a_lon], [b_lat, b_lon]])


@pytest.mark.parametrize("points", [
    5, "ab", [(46.0, -5.0)], [(46.0, -5.0, 0.0), (47.0, -5.0, 0.0)], [(95.0, 0.0), (46.0, -5.0)],
    [(np.nan, 0.0), (46.0, -5.0)], [(46.0, np.inf), (46.0, -5.0)],
    [(46.0, -5.0), (47.0, -5.0), (47.0, -5.0)],  # a via point on the goal
    [(46.0, -5.0), (46.0, 355.0)],  # the same place, east longitude
])
def test_malformed_points_are_refused(points):
    with pytest.raises(InvalidPointError):
        check_points(points)
