"""Route refinement under sailing conditions: currents, hard limits, motoring; still water unchanged."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest
from scipy.optimize import brentq

from sailopt.boat import robotic_sailboat_polar
from sailopt.errors import ArgumentTypeError
from sailopt.geo import distance_m, initial_bearing_rad, intermediate_points
from sailopt.routing.conditions import SailingConditions
from sailopt.routing.evaluate import evaluate_path
from sailopt.routing.planner import plan_route
from sailopt.routing.refine import current_interpolant, refine_route
from sailopt.routing.sailcheck import sail_check
from sailopt.units import KNOT_MS
from sailopt.weather import CurrentField, WindField, open_forecast
from sailopt.weather.windfield import to_epoch_seconds

DEPART = np.datetime64("2026-03-04T06:00:00")
T0 = float(to_epoch_seconds(DEPART))
TWS_MS = 6.0
START, GOAL = (45.0, 334.3), (45.0, 335.7)  # 110 km due east, open water
MANOEUVRES = {"tack_time_s": 60.0, "gybe_time_s": 40.0}


def uniform_wind(from_deg: float, speed_ms: float = TWS_MS) -> WindField:
    return WindField.uniform(speed_ms, from_deg, lat_range=(43.0, 47.0), lon_range=(332.0, 338.0),
                             time_range=(DEPART, DEPART + np.timedelta64(10, "D")), resolution_deg=0.25)


def uniform_current(u: float, v: float, **meta) -> CurrentField:
    return CurrentField.from_arrays([43.0, 47.0], [332.0, 338.0], [DEPART], np.full((2, 2), u), np.full((2, 2), v),
                                    hold=True, **meta)


def graph_route(wind, polar, conditions: SailingConditions, nodes: int = 600, seed: int = 0, **settings):
    """The roadmap route (no refinement) under ``conditions``."""
    fields = {f: getattr(conditions, f) for f in ("currents", "max_tws_kn", "max_gust_kn", "max_wave_m", "max_lat",
                                                  "min_lat", "motor_below_kn", "motor_speed_kn")}
    fields = {k: v for k, v in fields.items() if v is not None}
    return plan_route(wind, polar, [START, GOAL], DEPART, nodes=nodes, seed=seed, refine=False, **MANOEUVRES,
                      **fields, **settings).route


def fine_check(route, wind, polar, conditions):
    return sail_check(route.lat, route.lon, wind, polar, route.time[0], conditions=conditions, **MANOEUVRES)


def straight_line_s(polar, from_deg: float, c_u: float, c_v: float, pieces: int = 40) -> float:
    """Time (s) to sail START -> GOAL on its great circle in the uniform wind and current, solved here.

    Each of ``pieces`` equal pieces at the speed over the ground of the current triangle at its
    middle: the heading ``h`` solving ``s(h) sin(h - c) + b = 0`` closest to the course ``c``
    (scanned, then Brent), ``s`` the measured polar at the TWA of ``h`` in the wind over the water.
    """
    w_u, w_v = -TWS_MS * math.sin(math.radians(from_deg)) - c_u, -TWS_MS * math.cos(math.radians(from_deg)) - c_v
    tws_kn = math.hypot(w_u, w_v) / KNOT_MS
    twd = math.atan2(-w_u, -w_v)
    f = np.linspace(0.0, 1.0, pieces + 1)
    lat, lon = intermediate_points(START[0], START[1], GOAL[0], GOAL[1], f)
    total = 0.0
    for k in range(pieces):
        m_lat, m_lon = intermediate_points(lat[k], lon[k], lat[k + 1], lon[k + 1], 0.5)
        course = float(initial_bearing_rad(m_lat, m_lon, lat[k + 1], lon[k + 1]))
        along = c_u * math.sin(course) + c_v * math.cos(course)
        right = c_u * math.cos(course) - c_v * math.sin(course)

        def stw(d: float, course: float = course) -> float:
            twa = abs((twd - course - d + math.pi) % (2 * math.pi) - math.pi)
            return float(polar.speed_kn(tws_kn, math.degrees(twa))) * KNOT_MS

        def g(d: float, stw=stw, right=right) -> float:
            return stw(d) * math.sin(d) + right

        sign = -1.0 if right > 0 else 1.0
        grid = sign * np.radians(np.arange(0.0, 90.01, 0.25))
        values = np.array([g(d) for d in grid])
        cross = int(np.flatnonzero(np.sign(values[1:]) != np.sign(values[0]))[0]) + 1
        d = brentq(g, grid[cross - 1], grid[cross], xtol=1e-13) if right != 0 else 0.0
        total += float(distance_m(lat[k], lon[k], lat[k + 1], lon[k + 1])) / (stw(d) * math.cos(d) + along)
    return total


# --------------------------------------------------------------------------- currents


@pytest.mark.parametrize("current", [(0.0, 0.5), (0.3, 0.5), (-0.3, -0.4)], ids=["cross", "cross-following", "cross-head"])
def test_uniform_current_refined_route_is_sailed_as_claimed(current):
    polar = robotic_sailboat_polar()
    wind = uniform_wind(0.0)  # beam reach east
    cond = SailingConditions(currents=uniform_current(*current))
    graph = graph_route(wind, polar, cond)
    res = refine_route(graph, wind, polar, land=None, conditions=cond, **MANOEUVRES)
    assert res.improved, res.reason
    check = fine_check(res.route, wind, polar, cond)
    assert check.sailable, check.reason
    assert check.duration_s <= graph.duration_s
    assert abs(check.duration_s / res.route.duration_s - 1.0) < 0.005
    # the straight line is the optimum of a reach in uniform wind and current (solved here, not by the router)
    best = straight_line_s(polar, 0.0, *current)
    assert 0.999 * best <= res.route.duration_s <= 1.005 * best, (res.route.duration_s / best - 1)
    # the program itself timed the current (ignoring it would be 5-14% off here)
    assert abs(res.solver_stats["nlp_duration_s"] / res.route.duration_s - 1.0) < 0.005


def test_current_stronger_than_the_boat_across_the_route_is_never_sailed():
    # A cross current beyond what the boat can stem on the course: the exact physics finds no heading.
    polar = robotic_sailboat_polar()
    wind = uniform_wind(0.0)
    cond = SailingConditions(currents=uniform_current(0.0, 3.0))
    lat = np.array([45.0, 45.0])
    lon = np.array([334.3, 335.7])
    with pytest.raises(Exception, match="current too strong"):
        evaluate_path(lat, lon, wind, polar, DEPART, 60.0, 40.0, conditions=cond)


def test_refinement_does_not_keep_a_route_through_currents_without_data():
    # Still water with a patch without data on the straight line (nan_as_zero off: not still water).
    # The graph route goes round it; the program sees still water there and straightens through it,
    # which the physics cannot sail: what the refinement returns never enters the patch.
    polar = robotic_sailboat_polar()
    wind = uniform_wind(0.0)
    lat = np.arange(43.0, 47.01, 0.05)
    lon = np.arange(332.0, 338.01, 0.05)
    u = np.zeros((1, lat.size, lon.size))
    patch = (np.abs(lat - 45.0) < 0.08)[:, None] & (np.abs(lon - 335.0) < 0.08)[None, :]
    u[:, patch] = np.nan
    currents = CurrentField.from_arrays(lat, lon, [DEPART], u, np.zeros_like(u), hold=True)
    cond = SailingConditions(currents=currents)
    graph = graph_route(wind, polar, cond)
    res = refine_route(graph, wind, polar, land=None, conditions=cond, **MANOEUVRES)
    assert not res.improved and res.route is graph
    assert "currents file has no data" in res.reason, res.reason
    still = CurrentField.from_arrays(lat, lon, [DEPART], u, np.zeros_like(u), hold=True, nan_as_zero=True)
    free = refine_route(graph, wind, polar, land=None, conditions=SailingConditions(currents=still), **MANOEUVRES)
    assert free.improved, free.reason  # where the patch is still water, the route goes through it
    inside = patch[np.abs(lat[:, None] - free.route.lat[None, :]).argmin(axis=0),
                   np.abs(lon[:, None] - free.route.lon[None, :]).argmin(axis=0)]
    assert inside.any()
    check = fine_check(free.route, wind, polar, SailingConditions(currents=still))
    assert check.sailable and abs(check.duration_s / free.route.duration_s - 1.0) < 0.005


# --------------------------------------------------------------------------- limits


def gradient_wind(north: bool = True) -> WindField:
    """Wind from the north, 7 m/s at 45N, 6 m/s stronger per degree to the north (or to the south)."""
    lat = np.arange(43.0, 47.01, 0.25)
    lon = np.arange(332.0, 338.01, 0.25)
    speed = np.clip(7.0 + (6.0 if north else -6.0) * (lat - 45.0), 2.0, 14.0)
    v = -np.broadcast_to(speed[None, :, None], (2, lat.size, lon.size)).copy()
    times = DEPART + np.array([0, 240], dtype="timedelta64[h]")
    return WindField.from_arrays(lat, lon, times, np.zeros_like(v), v, gust=1.4 * -v, wave_height=0.25 * -v)


EDGE = 0.015  # degrees from 45N where each limit is set
LIMITS = {  # limit -> value reached EDGE north of 45N in gradient_wind (south for min_lat)
    "max_lat": 45.0 + EDGE,
    "min_lat": 45.0 - EDGE,
    "max_tws_kn": (7.0 + 6.0 * EDGE) / KNOT_MS,
    "max_gust_kn": 1.4 * (7.0 + 6.0 * EDGE) / KNOT_MS,
    "max_wave_m": 0.25 * (7.0 + 6.0 * EDGE),
}


@pytest.fixture(scope="module")
def stronger_north():
    """The graph route east along 45N held south of the limits, and its refinement without them."""
    polar = robotic_sailboat_polar()
    winds = {True: gradient_wind(True), False: gradient_wind(False)}
    out = {}
    for north, wind in winds.items():
        bound = {"max_lat": LIMITS["max_lat"]} if north else {"min_lat": LIMITS["min_lat"]}
        graph = graph_route(wind, polar, SailingConditions(**bound))
        free = refine_route(graph, wind, polar, land=None, **MANOEUVRES)
        out[north] = (wind, graph, free)
    return polar, out


@pytest.mark.parametrize("limit", list(LIMITS))
def test_limit_cutting_through_the_refined_route_holds(stronger_north, limit):
    polar, setups = stronger_north
    north = limit != "min_lat"
    wind, graph, free = setups[north]
    edge = 45.0 + EDGE if north else 45.0 - EDGE
    assert free.improved, free.reason
    if north:  # without the limit the refined route goes well past it (more wind there)
        assert free.route.lat.max() > edge + 0.01 and graph.lat.max() <= edge
    else:
        assert free.route.lat.min() < edge - 0.01 and graph.lat.min() >= edge
    cond = SailingConditions(**{limit: LIMITS[limit]})
    res = refine_route(graph, wind, polar, land=None, conditions=cond, **MANOEUVRES)
    assert res.improved, res.reason
    if north:
        assert np.all(res.route.lat <= edge)
    else:
        assert np.all(res.route.lat >= edge)
    check = fine_check(res.route, wind, polar, cond)  # every 30 s step within the limit
    assert check.sailable, check.reason
    assert abs(check.duration_s / res.route.duration_s - 1.0) < 0.005
    assert res.route.duration_s < graph.duration_s


# --------------------------------------------------------------------------- motoring


def test_motoring_in_light_air_reaches_the_engine_straight_line():
    polar = robotic_sailboat_polar()
    wind = uniform_wind(0.0, speed_ms=2.0)  # the robotic boat sails ~0.8 kn on the beam
    cond = SailingConditions(motor_below_kn=2.0, motor_speed_kn=5.0)
    graph = graph_route(wind, polar, cond)
    assert graph.motor_total_s > 0.9 * graph.duration_s
    res = refine_route(graph, wind, polar, land=None, conditions=cond, **MANOEUVRES)
    assert res.improved, res.reason
    best = float(distance_m(*START, *GOAL)) / (5.0 * KNOT_MS)
    assert (1.0 - 1e-9) * best <= res.route.duration_s <= 1.002 * best
    assert abs(res.solver_stats["nlp_duration_s"] / res.route.duration_s - 1.0) < 0.002  # the program motors too
    check = fine_check(res.route, wind, polar, cond)
    assert check.sailable and abs(check.duration_s / res.route.duration_s - 1.0) < 0.005


# --------------------------------------------------------------------------- still water


@pytest.fixture(scope="module")
def beam_graph():
    polar = robotic_sailboat_polar()
    wind = uniform_wind(0.0)
    return graph_route(wind, polar, SailingConditions(), nodes=600, seed=1), wind, polar


def same_result(a, b) -> None:
    assert a.reason == b.reason
    assert a.route.duration_s == b.route.duration_s  # to the bit
    np.testing.assert_array_equal(a.route.lat, b.route.lat)
    np.testing.assert_array_equal(a.route.lon, b.route.lon)
    for key in ("iterations", "nlp_duration_s", "variables", "constraints"):
        assert a.solver_stats.get(key) == b.solver_stats.get(key), key


def test_still_water_conditions_are_the_still_water_program(beam_graph):
    route, wind, polar = beam_graph
    plain = refine_route(route, wind, polar, land=None, **MANOEUVRES)
    assert plain.improved, plain.reason
    for cond in (SailingConditions(), SailingConditions(max_lat=80.0, min_lat=-80.0, efficiency=1.0)):
        same_result(plain, refine_route(route, wind, polar, land=None, conditions=cond, **MANOEUVRES))


def test_synthetic_sample_refinement_unchanged_with_still_water_conditions(repo_root):
    wind = open_forecast([repo_root / "weather_samples" / "gfs-synthetic-biscay-0p25.grb2"])
    polar = robotic_sailboat_polar()
    graph = plan_route(wind, polar, [(47.3, -3.6), (46.8, -3.2)], wind.time[0], nodes=600, seed=0,
                       refine=False).route  # out of Lorient, past Groix: land in the program
    plain = refine_route(graph, wind, polar, **MANOEUVRES)
    assert plain.improved, plain.reason
    same_result(plain, refine_route(graph, wind, polar, conditions=SailingConditions(), **MANOEUVRES))


def test_conditions_of_the_wrong_type_raise(beam_graph):
    route, wind, polar = beam_graph
    with pytest.raises(ArgumentTypeError, match="SailingConditions"):
        refine_route(route, wind, polar, land=None, conditions={"max_lat": 45.0}, **MANOEUVRES)


# --------------------------------------------------------------------------- current interpolant


def varying_current(**meta) -> CurrentField:
    lat = np.arange(44.0, 46.01, 0.1)
    lon = np.arange(333.0, 336.01, 0.1)
    hours = np.arange(0, 49, 6)
    tt, la, lo = np.meshgrid(hours, lat, lon, indexing="ij")
    u = 0.4 * np.sin(2 * np.pi * tt / 12.42) + 0.2 * np.cos(3 * la) * np.sin(2 * lo)
    v = 0.3 * np.cos(2 * np.pi * tt / 12.42) - 0.1 * np.sin(5 * la)
    return CurrentField.from_arrays(lat, lon, DEPART + hours.astype("timedelta64[h]"), u, v, **meta)


def test_current_interpolant_reproduces_the_grid_and_has_its_gradient():
    currents = varying_current()
    fn, gaps = current_interpolant(currents, T0, T0 + 36 * 3600.0, (44.6, 45.4, 334.0, 335.0))
    assert gaps == 0
    for k, j, i in ((1, 7, 12), (4, 10, 15), (6, 12, 19)):
        t_h = (float(to_epoch_seconds(currents.time[k])) - T0) / 3600.0
        np.testing.assert_allclose(np.asarray(fn([t_h, currents.lat[j], currents.lon[i]])).ravel(),
                                   [currents.u[k, j, i], currents.v[k, j, i]], atol=1e-9)
    sym = ca.MX.sym("x", 3)
    jac = ca.Function("jacobian_fn", [sym], [ca.jacobian(fn(sym), sym)])
    rng = np.random.default_rng(0)
    for _ in range(10):
        x = np.array([rng.uniform(1.0, 35.0), rng.uniform(44.7, 45.3), rng.uniform(334.1, 334.9)])
        h = np.array([1e-3, 1e-5, 1e-5])
        fd = np.stack([(np.asarray(fn(x + e)).ravel() - np.asarray(fn(x - e)).ravel()) / (2 * e.sum())
                       for e in np.diag(h)], axis=1)
        np.testing.assert_allclose(np.asarray(jac(x)), fd, rtol=1e-4, atol=1e-6)


def test_current_interpolant_of_a_uniform_field_is_uniform():
    # Nodes beyond the field's grid would read as still water and bend the spline inside it.
    fn, _ = current_interpolant(uniform_current(0.3, -0.5), T0, T0 + 48 * 3600.0, (44.0, 46.0, 333.0, 337.0))
    rng = np.random.default_rng(1)
    for _ in range(20):
        x = [rng.uniform(0.0, 48.0), rng.uniform(43.0, 47.0), rng.uniform(332.0, 338.0)]
        np.testing.assert_allclose(np.asarray(fn(x)).ravel(), [0.3, -0.5], atol=1e-12)


def test_current_interpolant_takes_gaps_as_still_water():
    base = varying_current()
    u = np.array(base.u)
    u[:, 8:13, 10:16] = np.nan
    for nan_as_zero in (True, False):
        currents = CurrentField.from_arrays(base.lat, base.lon, base.time, u, base.v, nan_as_zero=nan_as_zero)
        fn, gaps = current_interpolant(currents, T0, T0 + 24 * 3600.0, (44.5, 45.5, 333.8, 335.2))
        assert gaps >= 5 * 6 * 5  # the gap's 5 x 6 nodes at the span's ends and the 3 valid times inside it
        t_h = (float(to_epoch_seconds(base.time[2])) - T0) / 3600.0
        np.testing.assert_allclose(np.asarray(fn([t_h, base.lat[10], base.lon[12]])).ravel(), [0.0, 0.0], atol=1e-12)
        np.testing.assert_allclose(np.asarray(fn([t_h, base.lat[6], base.lon[20]])).ravel(),
                                   [base.u[2, 6, 20], base.v[2, 6, 20]], atol=1e-9)


def test_current_interpolant_holds_a_snapshot_over_the_span():
    snapshot = CurrentField.from_arrays(varying_current().lat, varying_current().lon, [DEPART],
                                        varying_current().u[:1], varying_current().v[:1], hold=True)
    fn, gaps = current_interpolant(snapshot, T0 + 3600.0, T0 + 30 * 3600.0, (44.5, 45.5, 334.0, 335.0))
    assert gaps == 0
    for t_h in (0.0, 7.3, 29.0):
        np.testing.assert_allclose(np.asarray(fn([t_h, snapshot.lat[10], snapshot.lon[12]])).ravel(),
                                   [snapshot.u[0, 10, 12], snapshot.v[0, 10, 12]], atol=1e-9)
