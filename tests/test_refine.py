"""Route refinement: never slower, never on land, near the analytic optimum; interpolant gradients."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from global_land_mask import globe

from sailopt.boat import robotic_sailboat_polar
from sailopt.geo import distance_m
from sailopt.routing import refine as refine_mod
from sailopt.routing.land import LandMask
from sailopt.routing.obstacles import CircleObstacle, Obstacles
from sailopt.routing.planner import plan_route
from sailopt.routing.refine import (
    RefineResult,
    polar_interpolant,
    refine_route,
    wind_interpolant,
)
from sailopt.weather import WindField, open_forecast
from sailopt.weather.windfield import to_epoch_seconds

DEPART = np.datetime64("2026-03-04T06:00:00")
TWS_MS = 6.0


def crosses_land(lat: np.ndarray, lon: np.ndarray, step_m: float = 50.0) -> list[int]:
    """Legs with a global-land-mask land point among samples at most ``step_m`` apart (lat/lon linear)."""
    bad = []
    for k in range(lat.size - 1):
        n = int(np.ceil(distance_m(lat[k], lon[k], lat[k + 1], lon[k + 1]) / step_m)) + 1
        f = np.linspace(0.0, 1.0, n)
        la = lat[k] + f * (lat[k + 1] - lat[k])
        lo = lon[k] + f * (lon[k + 1] - lon[k])
        if globe.is_land(la, (lo + 180.0) % 360.0 - 180.0).any():
            bad.append(k)
    return bad


def check_result(res: RefineResult) -> None:
    assert res.route.duration_s <= res.graph_duration_s
    assert res.graph_duration_s == res.graph_route.duration_s
    if res.improved:
        assert res.route is res.refined_route
        assert res.refined_duration_s == pytest.approx(res.route.duration_s)
        # excursions the graph added may be dropped, never added
        assert res.route.tacks + res.route.gybes <= res.graph_route.tacks + res.graph_route.gybes
        dropped = res.graph_route.tacks + res.graph_route.gybes - res.route.tacks - res.route.gybes
        assert res.solver_stats.get("manoeuvres_removed", 0) == dropped  # absent: the step did not run
    else:
        assert res.route is res.graph_route
    if res.refined_route is not None:  # the program's waypoints: graph legs longer than a piece cut, no leg split after
        refined = res.refined_route
        assert refined.n_waypoints == res.solver_stats["program_waypoints"] >= res.graph_route.n_waypoints
        legs = distance_m(refined.lat[:-1], refined.lon[:-1], refined.lat[1:], refined.lon[1:])
        assert np.all(legs <= res.solver_stats["piece_m"])
    assert crosses_land(res.route.lat, res.route.lon) == []


def side_runs(route) -> list[int]:
    """The route's tack sides, leg by leg, with repeats dropped (+1 starboard, -1 port)."""
    side = np.where(route.tack[:-1] >= 0, 1, -1)
    return [int(v) for k, v in enumerate(side) if k == 0 or v != side[k - 1]]


def uniform_wind(from_deg: float) -> WindField:
    return WindField.uniform(TWS_MS, from_deg, lat_range=(42.0, 48.0), lon_range=(330.0, 340.0),
                             time_range=(DEPART, DEPART + np.timedelta64(10, "D")), resolution_deg=0.25)


# name, wind from, start, goal, tack s, gybe s, analytic optimum(polar, distance)
CASES = {
    "upwind-no-tack-time": (0.0, (44.0, 335.0), (45.0, 335.0), 0.0, 0.0,
                            lambda p, d: d / float(p.best_vmg(TWS_MS, True)[1])),
    "upwind-tack-time": (0.0, (44.0, 335.0), (45.0, 335.0), 60.0, 40.0,
                         lambda p, d: d / float(p.best_vmg(TWS_MS, True)[1]) + 60.0),
    "downwind": (0.0, (45.0, 335.0), (44.0, 335.0), 60.0, 40.0,
                 lambda p, d: d / float(p.best_vmg(TWS_MS, False)[1]) + 40.0),
    "beam-reach": (0.0, (45.0, 334.3), (45.0, 335.7), 60.0, 40.0,
                   lambda p, d: d / float(p.speed(TWS_MS, np.pi / 2))),
}


@pytest.mark.parametrize("polar_name", ["robotic", "class40"])
@pytest.mark.parametrize("case", list(CASES))
def test_uniform_wind_within_half_percent_of_analytic(case, polar_name, request):
    polar = robotic_sailboat_polar() if polar_name == "robotic" else request.getfixturevalue("class40")
    from_deg, start, goal, tack, gybe, optimum = CASES[case]
    wind = uniform_wind(from_deg)
    graph = plan_route(wind, polar, [start, goal], DEPART, nodes=1000, seed=3, tack_time_s=tack, gybe_time_s=gybe, refine=False).route
    res = refine_route(graph, wind, polar, land=None, tack_time_s=tack, gybe_time_s=gybe)
    check_result(res)
    best = optimum(polar, float(distance_m(*start, *goal)))
    assert res.improved, res.reason
    assert res.route.duration_s <= 1.005 * best, (res.route.duration_s / best - 1, graph.duration_s / best - 1)
    assert res.route.duration_s >= 0.999 * best  # no better than the optimum, up to great-circle effects


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_class40_dead_upwind_extra_tacks_are_dropped(class40, seed):
    """The graph's extra tack pairs cost a full tack each; dropping them reaches the one-tack optimum."""
    wind = uniform_wind(0.0)
    start, goal = (44.0, 335.0), (45.0, 335.0)
    graph = plan_route(wind, class40, [start, goal], DEPART, nodes=1500, seed=seed, tack_time_s=60.0,
                       gybe_time_s=40.0, refine=False).route
    res = refine_route(graph, wind, class40, land=None, tack_time_s=60.0, gybe_time_s=40.0)
    check_result(res)
    best = float(distance_m(*start, *goal)) / float(class40.best_vmg(TWS_MS, True)[1]) + 60.0
    assert res.improved, res.reason
    assert res.route.duration_s <= graph.duration_s
    assert res.route.duration_s <= 1.005 * best, (res.route.duration_s / best - 1, res.reason)
    assert res.route.duration_s >= 0.999 * best
    assert res.route.tacks >= 1  # dead upwind needs at least one tack
    assert res.solver_stats["manoeuvre_solves"] <= refine_mod.MANOEUVRE_SOLVES
    assert "removed" in res.reason
    kept = refine_route(graph, wind, class40, land=None, tack_time_s=60.0, gybe_time_s=40.0, drop_excursions=False)
    assert kept.improved, kept.reason
    assert kept.route.tacks + kept.route.gybes == graph.tacks + graph.gybes  # sides kept; a gybe may turn into a tack
    assert side_runs(kept.route) == side_runs(graph)
    assert "manoeuvres_removed" not in kept.solver_stats
    assert res.route.duration_s <= kept.route.duration_s


def test_free_manoeuvres_keep_the_graph_structure(class40):
    # With tack and gybe times 0 an excursion costs nothing to drop: the step is skipped.
    wind = uniform_wind(0.0)
    graph = plan_route(wind, class40, [(44.0, 335.0), (45.0, 335.0)], DEPART, nodes=1500, seed=0, tack_time_s=0.0,
                       gybe_time_s=0.0, refine=False).route
    res = refine_route(graph, wind, class40, land=None, tack_time_s=0.0, gybe_time_s=0.0)
    check_result(res)
    assert res.improved, res.reason
    assert "manoeuvre_solves" not in res.solver_stats
    assert (res.route.tacks, res.route.gybes) == (graph.tacks, graph.gybes)


@pytest.fixture(scope="module")
def biscay(repo_root):
    return open_forecast([repo_root / "weather_samples" / "gfs-synthetic-biscay-0p25.grb2"])


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_synthetic_forecast_refined_never_slower_never_on_land(biscay, seed):
    polar = robotic_sailboat_polar()
    plan = plan_route(biscay, polar, [(47.3, -3.6), (43.7, -8.3)], biscay.time[0], nodes=1200, seed=seed, refine=False)
    res = refine_route(plan.route, biscay, polar, tack_time_s=60.0, gybe_time_s=40.0)
    check_result(res)
    assert res.improved, res.reason  # the zig-zags of a 1200-node roadmap leave time to gain


def test_real_forecast_round_ushant_never_slower_never_on_land(shared_data, class40):
    path = shared_data / "grib" / "gfs-0p25-ne-atlantic-2026030406.grb2"
    if not path.is_file():
        pytest.skip(f"{path} not found")
    wind = open_forecast([path])
    for margin in (0.0, 2000.0):
        plan = plan_route(wind, class40, [(47.6, -4.2), (49.9, -3.5)], wind.time[4], nodes=3000, land_margin_m=margin, refine=False)
        res = refine_route(plan.route, wind, class40, land_margin_m=margin, tack_time_s=60.0, gybe_time_s=40.0)
        check_result(res)
        if res.improved and margin > 0:
            mask = LandMask.from_globe(47.0, 50.5, -6.5, -3.0, margin_m=margin)
            r = res.route
            assert not mask.segments_on_land(r.lat[:-1], r.lon[:-1], r.lat[1:], r.lon[1:]).any()


PIECE_M = 4000.0
"""Longest refined leg in the piece-length test, m."""


def test_refined_legs_at_the_piece_length_are_not_split(shared_data):
    # Coastal ECMWF wind off southern Brittany: the program pushes legs to the piece length, and a
    # leg a hair longer would be split and sailed in other wind (here: into the no-go zone). The
    # piece length is set below what a leg's pieces may take in time (a leg's pieces are bounded in
    # duration too), so that the length bound is the one the program meets.
    path = shared_data / "grib" / "ecmwf-ifs-0p25-brittany-2026022712.grb2"
    if not path.is_file():
        pytest.skip(f"{path} not found")
    wind = open_forecast([path])
    polar = robotic_sailboat_polar()
    graph = plan_route(wind, polar, [(47.5, -3.3), (48.6, -5.2)], wind.time[0], tack_time_s=120.0, refine=False).route
    res = refine_route(graph, wind, polar, tack_time_s=120.0, gybe_time_s=40.0, max_piece_m=PIECE_M)
    check_result(res)
    assert res.refined_route is not None, res.reason
    legs = distance_m(res.refined_route.lat[:-1], res.refined_route.lon[:-1],
                      res.refined_route.lat[1:], res.refined_route.lon[1:])
    assert legs.max() < PIECE_M
    assert legs.max() > 0.99 * PIECE_M  # the bound was active


def test_obstacle_is_kept_clear():
    polar = robotic_sailboat_polar()
    wind = uniform_wind(0.0)
    start, goal = (45.0, 334.3), (45.0, 335.7)
    obstacles = Obstacles(circles=(CircleObstacle(45.0, 335.0, 8000.0),))
    graph = plan_route(wind, polar, [start, goal], DEPART, nodes=1000, seed=1, obstacles=obstacles, refine=False).route
    res = refine_route(graph, wind, polar, land=None, obstacles=obstacles, tack_time_s=60.0, gybe_time_s=40.0)
    check_result(res)
    assert res.improved, res.reason
    r = res.route
    assert not obstacles.segments_blocked(r.lat[:-1], r.lon[:-1], r.lat[1:], r.lon[1:]).any()


# --------------------------------------------------------------------------- failures keep the graph route


@pytest.fixture(scope="module")
def beam_graph():
    polar = robotic_sailboat_polar()
    wind = uniform_wind(0.0)
    route = plan_route(wind, polar, [(45.0, 334.3), (45.0, 335.7)], DEPART, nodes=600, seed=0, refine=False).route
    return route, wind, polar


def test_zero_iterations_keep_the_graph_route(beam_graph):
    route, wind, polar = beam_graph
    res = refine_route(route, wind, polar, land=None, tack_time_s=60.0, gybe_time_s=40.0, max_iter=0)
    assert not res.improved and res.route is route
    assert res.solver_stats["iterations"] == 0
    assert "not faster" in res.reason


def test_solver_exception_keeps_the_graph_route(beam_graph, monkeypatch):
    route, wind, polar = beam_graph

    def broken(*args, **kwargs):
        raise RuntimeError("IPOPT exploded")

    monkeypatch.setattr(ca, "nlpsol", broken)
    res = refine_route(route, wind, polar, land=None, tack_time_s=60.0, gybe_time_s=40.0)
    assert not res.improved and res.route is route and res.refined_route is None
    assert res.refined_duration_s is None
    assert "IPOPT exploded" in res.reason


def test_bad_settings_raise(beam_graph):
    route, wind, polar = beam_graph
    with pytest.raises(ValueError):
        refine_route(route, wind, polar, land=None, tack_time_s=-1.0, gybe_time_s=40.0)
    with pytest.raises(ValueError):
        refine_route(route, wind, polar, land=None, tack_time_s=60.0, gybe_time_s=40.0, max_iter=-1)


# --------------------------------------------------------------------------- interpolant gradients


def central_difference(fn: ca.Function, x: np.ndarray, h: np.ndarray) -> np.ndarray:
    cols = []
    for i in range(x.size):
        e = np.zeros(x.size)
        e[i] = h[i]
        cols.append((np.asarray(fn(x + e)).ravel() - np.asarray(fn(x - e)).ravel()) / (2 * h[i]))
    return np.stack(cols, axis=1)


def casadi_jacobian(fn: ca.Function, x: np.ndarray) -> np.ndarray:
    sym = ca.MX.sym("x", x.size)
    jac = ca.Function("jacobian_fn", [sym], [ca.jacobian(fn(sym), sym)])
    return np.asarray(jac(x))


def test_wind_interpolant_gradient_matches_finite_differences(biscay):
    t0 = float(to_epoch_seconds(biscay.time[0]))
    fn, (t_max, lat0, lat1, lon0, lon1) = wind_interpolant(biscay, t0, t0 + 48 * 3600.0, (44.0, 47.0, 352.0, 356.0))
    rng = np.random.default_rng(0)
    for _ in range(20):
        x = np.array([rng.uniform(1.0, min(t_max, 48.0) - 1), rng.uniform(lat0 + 0.1, lat1 - 0.1),
                      rng.uniform(lon0 + 0.1, lon1 - 0.1)])
        np.testing.assert_allclose(casadi_jacobian(fn, x), central_difference(fn, x, np.array([1e-3, 1e-5, 1e-5])),
                                   rtol=1e-4, atol=1e-5)


def test_wind_interpolant_reproduces_the_grid(biscay):
    t0 = float(to_epoch_seconds(biscay.time[0]))
    fn, _ = wind_interpolant(biscay, t0, t0 + 24 * 3600.0, (44.0, 47.0, 352.0, 356.0))
    k, j, i = 3, 10, 20
    t_h = (float(to_epoch_seconds(biscay.time[k])) - t0) / 3600.0
    np.testing.assert_allclose(np.asarray(fn([t_h, biscay.lat[j], biscay.lon[i]])).ravel(),
                               [biscay.u[k, j, i], biscay.v[k, j, i]], atol=1e-9)


@pytest.mark.parametrize("which", ["robotic", "class40"])
def test_polar_interpolant_gradient_matches_finite_differences(which, request):
    polar = robotic_sailboat_polar() if which == "robotic" else request.getfixturevalue("class40")
    speed = polar_interpolant(polar)
    lower, upper = refine_mod._sailing_bounds(polar)
    rng = np.random.default_rng(1)
    for _ in range(30):
        x = np.array([rng.uniform(40.0, 320.0), rng.uniform(1.0, 0.9 * polar.tws_kn[-1])])
        np.testing.assert_allclose(casadi_jacobian(speed, x), central_difference(speed, x, np.array([1e-4, 1e-4])),
                                   rtol=1e-4, atol=1e-6)
        w = np.array([x[1]])
        for fn in (lower, upper):
            np.testing.assert_allclose(casadi_jacobian(fn, w), central_difference(fn, w, np.array([1e-5])),
                                       rtol=1e-4, atol=1e-5)
    # the spline goes through the table and is symmetric about dead downwind
    row, col = polar.twa_deg.size - 3, polar.tws_kn.size // 2
    twa, tws = polar.twa_deg[row], polar.tws_kn[col]
    assert float(speed([twa, tws])) == pytest.approx(polar.bsp_kn[row, col], abs=1e-9)
    assert float(speed([360.0 - twa, tws])) == pytest.approx(polar.bsp_kn[row, col], abs=1e-9)


def test_refine_module_has_no_print():
    import inspect

    assert "print(" not in inspect.getsource(refine_mod)


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="known: with PIECE_STRETCH = 1 IPOPT stops at its 600 iterations on this "
                   "route and the graph route is kept (refine.PIECE_STRETCH gives the measured trade-off)")
def test_the_default_route_is_refined_and_sails_faster(repo_root, sails_as_claimed):
    # `sailopt route` with no arguments: the shipped real GFS sample, 93.6 h on the graph route
    from sailopt.cli import SAMPLE_FORECAST, SAMPLE_GOAL, SAMPLE_START

    wind = open_forecast([repo_root / SAMPLE_FORECAST])
    polar = robotic_sailboat_polar()
    plan = plan_route(wind, polar, [SAMPLE_START, SAMPLE_GOAL], wind.time[0])
    assert plan.refinement.improved, plan.refinement.reason
    check = sails_as_claimed(plan.route, wind, polar)
    assert check.duration_s < plan.refinement.solver_stats["check_graph_s"]
