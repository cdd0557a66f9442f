"""OMPL adapter: roadmap growth (count, determinism, sampler order) and the sailing-time objective."""

from __future__ import annotations

import math
import subprocess
import sys
from typing import Any

import numpy as np
import pytest

from sailopt.boat import robotic_sailboat_polar
from sailopt.geo import LocalProjection, distance_m, initial_bearing_rad, intermediate_points
from sailopt.routing.ompl_adapter import grow_roadmap, solve_optimal
from sailopt.units import KNOT_MS
from sailopt.weather import WindField

BOUNDS = (0.0, 1e5, 0.0, 1e5)


def segment_time_s(
    lat1: Any, lon1: Any, lat2: Any, lon2: Any, *, wind: Any, polar: Any, time: Any
) -> np.ndarray:
    """Time to sail segments (s) in a wind frozen at ``time``: great-circle length / polar speed at the midpoint.

    The wind is sampled at the great-circle midpoint at ``time``; the true wind angle is the
    segment's initial bearing minus the direction the wind blows from. Infinite where the polar
    speed is 0 (the no-go zone, or calm).

    Parameters
    ----------
    lat1, lon1, lat2, lon2 : array_like
        Segment ends, degrees.
    wind : sailopt.weather.WindField
    polar : sailopt.boat.Polar
    time : np.datetime64 or float
        Reference time of the wind.

    Returns
    -------
    numpy.ndarray
        Seconds, of the broadcast shape.
    """
    length = distance_m(lat1, lon1, lat2, lon2)
    mid_lat, mid_lon = intermediate_points(lat1, lon1, lat2, lon2, 0.5)
    sample = wind.sample(time, mid_lat, mid_lon)
    twa = initial_bearing_rad(lat1, lon1, lat2, lon2) - np.radians(sample.twd)
    speed = polar.speed(sample.tws, twa)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(speed > 0, length / np.where(speed > 0, speed, 1.0), np.where(length > 0, np.inf, 0.0))



def _valid(x: float, y: float) -> bool:
    return (x - 5e4) ** 2 + (y - 5e4) ** 2 > 1e8


def _draw_factory(seed: int):
    rng = np.random.default_rng(seed)
    drawn: list[np.ndarray] = []

    def draw(n: int):
        x = rng.uniform(0, 1e5, 3 * n)
        y = rng.uniform(0, 1e5, 3 * n)
        ok = np.hypot(x - 5e4, y - 5e4) > 1e4
        xy = np.c_[x[ok], y[ok]][:n]
        drawn.append(xy)
        return xy[:, 0], xy[:, 1]

    return draw, drawn


def test_import_sailopt_does_not_import_ompl() -> None:
    code = "import sys, sailopt, sailopt.routing.roadmap, sailopt.routing.ompl_adapter; print('ompl' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_grow_roadmap_count_order_and_determinism() -> None:
    draw, drawn = _draw_factory(7)
    first = grow_roadmap(bounds=BOUNDS, is_valid=_valid, draw=draw, nodes=700)
    assert first.x.size == 700
    served = np.concatenate(drawn)
    assert np.array_equal(np.c_[first.x, first.y], served[:700])  # vertices in sampling order
    again = grow_roadmap(bounds=BOUNDS, is_valid=_valid, draw=_draw_factory(7)[0], nodes=700)
    assert np.array_equal(first.x, again.x) and np.array_equal(first.y, again.y)
    assert np.array_equal(first.edges, again.edges)
    other = grow_roadmap(bounds=BOUNDS, is_valid=_valid, draw=_draw_factory(8)[0], nodes=700)
    assert not np.array_equal(first.x, other.x)
    e = first.edges
    assert e.shape[0] > 700 and np.all(e[:, 0] < e[:, 1]) and e.max() < 700


def test_isolated_milestones_keep_their_place() -> None:
    # Milestones beyond PRM's connection range have no edge, and PRM's PlannerData leaves them
    # out; the roadmap must still hold every sampled node, in sampling order, with edges mapped
    # back to the right nodes.
    draw, drawn = _draw_factory(3)
    roadmap = grow_roadmap(bounds=BOUNDS, is_valid=_valid, draw=draw, nodes=400, check_step_m=500.0, max_neighbours=1)
    served = np.concatenate(drawn)
    assert np.array_equal(np.c_[roadmap.x, roadmap.y], served[:400])
    e = roadmap.edges
    assert e.size and np.all(e[:, 0] < e[:, 1]) and e.max() < 400
    lengths = np.hypot(roadmap.x[e[:, 0]] - roadmap.x[e[:, 1]], roadmap.y[e[:, 0]] - roadmap.y[e[:, 1]])
    assert np.all(lengths > 0)


def test_grow_roadmap_with_a_python_objective_and_prmstar() -> None:
    calls = []

    def cost(x1, y1, x2, y2):
        calls.append(1)
        return math.hypot(x2 - x1, y2 - y1) / 3.0

    roadmap = grow_roadmap(bounds=BOUNDS, is_valid=_valid, draw=_draw_factory(1)[0], nodes=300,
                           motion_cost=cost, planner="PRMstar")
    assert roadmap.x.size == 300 and roadmap.planner == "PRMstar"
    assert calls  # PRM weighed its edges with the Python objective (growRoadmap does not hang)
    with pytest.raises(ValueError):
        grow_roadmap(bounds=BOUNDS, is_valid=_valid, draw=_draw_factory(1)[0], nodes=10, planner="LazyPRM")


@pytest.fixture(scope="module")
def sailing_problem():
    wind = WindField.uniform(6.0, 0.0, lat_range=(44, 48), lon_range=(350, 360), resolution_deg=0.25)
    polar = robotic_sailboat_polar()
    proj = LocalProjection(46.0, -5.0)
    top_speed = float(np.max(polar.bsp_kn)) * KNOT_MS

    def to_deg(x, y):
        lat, lon = proj.inverse(x, y)
        return float(lat), float(lon)

    def motion_cost(x1, y1, x2, y2):
        (la1, lo1), (la2, lo2) = to_deg(x1, y1), to_deg(x2, y2)
        return float(segment_time_s(la1, lo1, la2, lo2, wind=wind, polar=polar, time=wind.time[0]))

    def heuristic(x1, y1, x2, y2):
        (la1, lo1), (la2, lo2) = to_deg(x1, y1), to_deg(x2, y2)
        return float(distance_m(la1, lo1, la2, lo2)) / top_speed

    return wind, polar, proj, motion_cost, heuristic


def test_segment_time_matches_direct_computation(sailing_problem) -> None:
    wind, polar, _, _, _ = sailing_problem
    rng = np.random.default_rng(0)
    lat1, lon1 = rng.uniform(45, 47, 500), rng.uniform(-6, -4, 500)
    lat2, lon2 = lat1 + rng.uniform(-0.2, 0.2, 500), lon1 + rng.uniform(-0.2, 0.2, 500)
    got = segment_time_s(lat1, lon1, lat2, lon2, wind=wind, polar=polar, time=wind.time[0])
    # Uniform northerly: TWS 6 m/s, TWA = bearing.
    speed = polar.speed(6.0, initial_bearing_rad(lat1, lon1, lat2, lon2))
    expected = np.where(speed > 0, distance_m(lat1, lon1, lat2, lon2) / np.maximum(speed, 1e-300), np.inf)
    assert np.allclose(got, expected, rtol=1e-9)
    assert np.isinf(got).any() and np.isfinite(got).any()  # the no-go zone is infinite
    assert segment_time_s(46.0, -5.0, 46.0, -5.0, wind=wind, polar=polar, time=wind.time[0]) == 0.0


@pytest.mark.parametrize(
    ("planner", "goal", "upwind"),
    [("BITstar", (20e3, -10e3), False),  # a reach
     ("BITstar", (0.0, 20e3), True)],  # dead upwind: the straight line is in the no-go zone
)
def test_optimal_planner_with_time_objective(sailing_problem, planner, goal, upwind) -> None:
    wind, polar, proj, motion_cost, heuristic = sailing_problem
    start = (0.0, -20e3)
    assert math.isinf(motion_cost(*start, *goal)) == upwind
    path, cost = solve_optimal(bounds=(-30e3, 30e3, -30e3, 30e3), is_valid=lambda x, y: True, start=start,
                               goal=goal, motion_cost=motion_cost, heuristic=heuristic, planner=planner,
                               seconds=1.5, goal_radius_m=1.0, range_m=5e3)
    assert math.isfinite(cost) and cost > 0
    assert np.allclose(path[0], start) and np.hypot(*(path[-1] - goal)) <= 1.0
    lat, lon = proj.inverse(path[:, 0], path[:, 1])
    direct = segment_time_s(lat[:-1], lon[:-1], lat[1:], lon[1:], wind=wind, polar=polar, time=wind.time[0])
    assert cost == pytest.approx(float(direct.sum()), rel=1e-9)
    if upwind:
        assert len(path) >= 3  # it had to tack
        _, vmg = polar.best_vmg(6.0, upwind=True)
        assert cost >= 40e3 / float(vmg) * 0.99  # 40 km at the best upwind VMG at most
    else:
        assert cost >= heuristic(*start, *goal)
