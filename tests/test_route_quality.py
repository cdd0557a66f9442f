"""Route quality on analytic cases: uniform wind over open sea, where the least time is known.

In a steady, uniform wind the fastest way to a goal dead upwind is to sail at the best upwind
VMG on both tacks (at least one tack), so no route can take less than ``distance / VMG`` (plus
one tack's time); dead downwind likewise with the downwind VMG (or straight at 180° when that
is better), and a beam reach cannot beat ``distance / polar speed`` when the polar is convex
there. The router must come within a small gap of these bounds and must never beat them.

The passages sit in the mid-Atlantic around 33-35N 36W (no land within the sampling box), on
meridians for the up/downwind cases so the bound is exact on the sphere.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely

from sailopt.boat import robotic_sailboat_polar
from sailopt.geo import distance_m
from sailopt.routing.obstacles import CircleObstacle, LineObstacle, Obstacles
from sailopt.routing.planner import plan_route
from sailopt.weather import WindField

NM = 1852.0
M_PER_DEG = math.pi * 6_371_008.8 / 180.0
DEPART = "2026-01-10T00:00:00Z"
TWS_MS = 6.0
START = (33.0, -36.0)
NODES = 2000
"""Nodes that reach the bounds with a margin (1,000 already gives < 1% on all cases here)."""

UP = (START[0] + 100 * NM / M_PER_DEG, START[1])
DOWN = (START[0] - 100 * NM / M_PER_DEG, START[1])
REACH = (START[0], START[1] + 100 * NM / (M_PER_DEG * math.cos(math.radians(START[0]))))
LOWER_TOL = 1e-4
"""Relative slack below a bound (discretised cost model on the sphere), far below any real gap."""


@pytest.fixture(scope="module")
def wind() -> WindField:
    """Steady 6 m/s (11.7 kn) wind from the north over 28-42N, 40-25W."""
    return WindField.uniform(TWS_MS, 0.0, lat_range=(28.0, 42.0), lon_range=(320.0, 335.0),
                             time_range=(np.datetime64("2026-01-01"), np.datetime64("2026-03-01")))


@pytest.fixture(scope="module")
def polar(both_polars):
    return both_polars


def _route(wind, polar, points, *, tack=0.0, gybe=0.0, nodes=NODES, seed=0, obstacles=None):
    return plan_route(wind, polar, points, DEPART, nodes=nodes, seed=seed, obstacles=obstacles,
                      tack_time_s=tack, gybe_time_s=gybe).route


def analytic_time_s(polar, goal, tack: float, gybe: float) -> float:
    """The least time to ``goal`` from ``START`` in the uniform north wind, s."""
    d = float(distance_m(*START, *goal))
    if goal is UP:
        return d / float(polar.best_vmg(TWS_MS, upwind=True)[1]) + tack
    if goal is DOWN:
        straight = float(polar.speed(TWS_MS, math.pi))
        vmg = float(polar.best_vmg(TWS_MS, upwind=False)[1])
        return min(d / straight if straight > 0 else math.inf, d / vmg + gybe)
    return d / float(polar.speed(TWS_MS, math.pi / 2))


@pytest.mark.parametrize(
    ("case", "tack", "gybe", "max_gap"),
    [
        ("upwind", 0.0, 0.0, 0.01),
        ("upwind", 60.0, 40.0, 0.01),
        ("downwind", 0.0, 0.0, 0.01),
        ("downwind", 60.0, 40.0, 0.01),
        ("reach", 60.0, 40.0, 0.005),
    ],
)
def test_uniform_wind_reaches_the_analytic_optimum(wind, polar, case, tack, gybe, max_gap):
    goal = {"upwind": UP, "downwind": DOWN, "reach": REACH}[case]
    best = analytic_time_s(polar, goal, tack, gybe)
    route = _route(wind, polar, [START, goal], tack=tack, gybe=gybe)
    gap = route.duration_s / best - 1.0
    assert gap >= -LOWER_TOL, f"{case}: {route.duration_s:.1f} s beats the analytic optimum {best:.1f} s"
    assert gap <= max_gap, f"{case}: {100 * gap:.3f}% above the analytic optimum {best / 3600:.3f} h"
    if case == "upwind":
        assert route.tacks >= 1
    if case == "reach":
        assert route.tacks == 0 and route.gybes == 0


def test_more_tack_time_never_means_more_tacks(wind):
    # gybe time fixed: the optimal tack count can only fall as tacks get dearer (the boat may
    # then change sides by bearing away and gybing instead, a "chicken gybe")
    polar = robotic_sailboat_polar()
    routes = [_route(wind, polar, [START, UP], tack=t, gybe=300.0, nodes=1000) for t in (0.0, 600.0, 3600.0)]
    tacks = [r.tacks for r in routes]
    assert tacks == sorted(tacks, reverse=True), tacks
    assert tacks[0] >= 1 and all(r.tacks + r.gybes >= 1 for r in routes)  # dead upwind needs a side change


def test_same_seed_same_route(wind):
    polar = robotic_sailboat_polar()
    a = _route(wind, polar, [START, UP], tack=60.0, nodes=800, seed=3)
    b = _route(wind, polar, [START, UP], tack=60.0, nodes=800, seed=3)
    np.testing.assert_array_equal(a.lat, b.lat)
    np.testing.assert_array_equal(a.lon, b.lon)
    assert a.duration_s == b.duration_s


def test_via_points_are_visited_in_order(wind):
    polar = robotic_sailboat_polar()
    via = [(33.8, -35.2), (33.2, -34.6)]
    route = _route(wind, polar, [START, *via, REACH], nodes=1000)
    assert len(route.via_index) == 2 and route.via_index[0] < route.via_index[1]
    for k, (lat, lon) in zip(route.via_index, via, strict=True):
        assert route.lat[k] == pytest.approx(lat) and (route.lon[k] - lon) % 360 == pytest.approx(0, abs=1e-9)
    assert route.elapsed_s[route.via_index[0]] < route.elapsed_s[route.via_index[1]] < route.duration_s


def _densified(route, per_leg: int = 20) -> tuple[np.ndarray, np.ndarray]:
    """Points along each leg's great circle (slerp), written independently of sailopt.geo."""
    phi, lam = np.radians(route.lat), np.radians(route.lon)
    xyz = np.stack([np.cos(phi) * np.cos(lam), np.cos(phi) * np.sin(lam), np.sin(phi)], axis=1)
    a, b = xyz[:-1, None, :], xyz[1:, None, :]
    omega = np.arccos(np.clip(np.sum(a * b, axis=2, keepdims=True), -1, 1))
    f = np.linspace(0, 1, per_leg + 1)[None, :, None]
    with np.errstate(invalid="ignore", divide="ignore"):
        p = np.where(omega > 1e-12, (np.sin((1 - f) * omega) * a + np.sin(f * omega) * b) / np.sin(omega), a)
    p = p.reshape(-1, 3)
    return np.degrees(np.arcsin(p[:, 2])), np.degrees(np.arctan2(p[:, 1], p[:, 0]))


def test_circle_obstacle_on_the_direct_line_is_avoided(wind):
    polar = robotic_sailboat_polar()
    centre = (START[0], 0.5 * (START[1] + REACH[1]))
    radius = 20_000.0
    free = _route(wind, polar, [START, REACH], nodes=1000)
    route = _route(wind, polar, [START, REACH], nodes=1000,
                   obstacles=Obstacles(circles=(CircleObstacle(*centre, radius, "buoy"),)))
    lat, lon = _densified(route)
    assert float(distance_m(lat, lon, *centre).min()) >= radius * (1 - 1e-6)
    assert float(distance_m(*_densified(free), *centre).min()) < radius  # the obstacle was in the way
    assert route.duration_s > free.duration_s


def test_line_obstacle_is_not_crossed(wind):
    polar = robotic_sailboat_polar()
    mid_lon = 0.5 * (START[1] + REACH[1])
    wall = LineObstacle(np.array([START[0] - 0.3, START[0] + 0.3]), np.array([mid_lon, mid_lon]), "wall")
    route = _route(wind, polar, [START, REACH], nodes=1000, obstacles=Obstacles(lines=(wall,)))
    lat, lon = _densified(route)
    k = math.cos(math.radians(START[0]))
    track = shapely.LineString(np.c_[((lon + 180) % 360 - 180) * k, lat])
    barrier = shapely.LineString(np.c_[wall.lons * k, wall.lats])
    assert not track.intersects(barrier)
    assert lat.max() > START[0] + 0.3 or lat.min() < START[0] - 0.3  # went round an end
