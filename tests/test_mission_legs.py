"""Merging a route's points into the legs a boat sails (sailopt.closed_loop.legs)."""

import itertools
import math

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from sailopt.closed_loop import sailing_legs
from sailopt.closed_loop.legs import MERGE_TOLERANCE_M, MIN_LEG_M
from sailopt.errors import SailoptError


def _distance_to_polyline(point, polyline):
    return shapely.LineString(polyline).distance(shapely.Point(point))


def test_points_on_a_straight_line_merge_into_one_leg():
    t = np.sort(np.random.default_rng(1).uniform(0, 5000, 40))
    points = np.stack([t * math.cos(0.3), t * math.sin(0.3)], axis=1)
    points = np.vstack([[0.0, 0.0], points, [6000 * math.cos(0.3), 6000 * math.sin(0.3)]])
    assert sailing_legs(points).tolist() == [0, points.shape[0] - 1]


def test_every_tack_of_a_beat_is_kept_and_the_bunched_points_between_them_are_not():
    corners = np.array([[0, 0], [700, 700], [1400, 0], [2100, 700], [2800, 0]], dtype=float)
    points = [corners[0]]
    for a, b in itertools.pairwise(corners):
        points.extend(a + (b - a) * f for f in np.linspace(0.05, 1.0, 12))  # 11 points along each tack + the corner
    kept = sailing_legs(np.array(points))
    assert np.array(points)[kept].tolist() == corners.tolist()


def test_a_short_last_leg_is_kept_but_a_short_interior_one_is_not():
    points = np.array([[0, 0], [1000, 0], [1000, 15], [2000, 15], [2000, 20]], dtype=float)
    kept = sailing_legs(points, tolerance_m=1.0)
    assert kept.tolist() == [0, 1, 3, 4]  # (1000, 15) is 15 m past the kept (1000, 0): dropped


_metres = st.floats(-300, 300).map(lambda v: round(v, 2))  # route points to the centimetre
walks = st.lists(st.tuples(_metres, _metres), min_size=2, max_size=40)


@settings(max_examples=150, deadline=None)
@given(steps=walks, tolerance=st.floats(0.0, 50.0))
def test_no_dropped_point_is_further_than_the_tolerance_from_the_legs(steps, tolerance):
    points = np.cumsum(np.array(steps, dtype=float), axis=0)
    kept = sailing_legs(points, tolerance, min_leg_m=0.0)
    assert kept[0] == 0 and kept[-1] == len(points) - 1 and np.all(np.diff(kept) > 0)
    if len(kept) >= 2 and np.ptp(points[kept], axis=0).any():
        for i in np.setdiff1d(np.arange(len(points)), kept):
            assert _distance_to_polyline(points[i], points[kept]) <= tolerance + 1e-6


@settings(max_examples=100, deadline=None)
@given(steps=walks, min_leg=st.floats(0.0, 200.0))
def test_interior_legs_are_at_least_the_minimum_length(steps, min_leg):
    points = np.cumsum(np.array(steps, dtype=float), axis=0)
    kept = sailing_legs(points, MERGE_TOLERANCE_M, min_leg)
    lengths = np.hypot(*np.diff(points[kept], axis=0).T)
    assert np.all(lengths[:-1] >= min_leg)


def test_defaults_suit_the_local_planner():
    from sailopt.closed_loop import MISSION_PLANNER_PARAMS

    assert MIN_LEG_M >= 2 * MISSION_PLANNER_PARAMS.acceptance_radius_m
    assert MERGE_TOLERANCE_M < MISSION_PLANNER_PARAMS.corridor_half_width_m / 5


@pytest.mark.parametrize("points", [[[0.0, 0.0]], [[0.0, 0.0], [np.nan, 1.0]], [[1.0, 2.0, 3.0], [1.0, 2.0, 3.0]]])
def test_bad_points_are_refused(points):
    with pytest.raises(SailoptError):
        sailing_legs(points)


@pytest.mark.parametrize("kwargs", [{"tolerance_m": -1.0}, {"tolerance_m": math.inf}, {"min_leg_m": -0.1}])
def test_bad_tolerances_are_refused(kwargs):
    with pytest.raises(SailoptError):
        sailing_legs([[0.0, 0.0], [1.0, 1.0]], **kwargs)
