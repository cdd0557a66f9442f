"""Route refinement with the simulated boat's course polar on the real GFS sample: through a front, and cut polars."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sailopt.boat import Polar, robotic_sailboat_course_polar
from sailopt.routing import refine as refine_mod
from sailopt.routing.kernels import piece_limits
from sailopt.routing.options import RoutingOptions
from sailopt.routing.planner import plan_route
from sailopt.routing.refine import EDGE_MARGIN_DEG, polar_interpolant, refine_route
from sailopt.weather import open_forecast

UPWIND = [(45.5, -5.3), (45.6, -5.6)]
"""An upwind passage of ~8 h: from 08z to 14z on 2025-12-03 a front backs the wind from ~320° to ~250° (5-7 m/s)."""

DOWNWIND = UPWIND[::-1]
OPTIONS = RoutingOptions(nodes=1000)


@pytest.fixture(scope="module")
def gfs(repo_root):
    return open_forecast([repo_root / "weather_samples" / "gfs-0p25-biscay-2025112906.grb2"])


@pytest.fixture(scope="module")
def course_polar():
    return robotic_sailboat_course_polar()


def cut_polar(polar: Polar, lowest_deg: float, highest_deg: float) -> Polar:
    """``polar`` with no speed below ``lowest_deg`` nor beyond ``highest_deg``, each a step 0.001° wide (as
    ``Polar.without_dead_run`` cuts the dead run)."""
    edges = [lowest_deg - 1e-3, lowest_deg, highest_deg, highest_deg + 1e-3]
    rows = np.unique(np.concatenate([polar.twa_deg, [e for e in edges if 0.0 <= e <= 180.0]]))
    bsp = polar.speed_kn(polar.tws_kn[None, :], rows[:, None])
    outside = (rows[:, None] < lowest_deg - 1e-6) | (rows[:, None] > highest_deg + 1e-6)
    return Polar(tws_kn=polar.tws_kn, twa_deg=rows, bsp_kn=np.where(outside, 0.0, bsp), name="cut")


def under_way_s(route) -> np.ndarray:
    """Time under way on each leg (the manoeuvre at its start excluded), s."""
    kinds = route.manoeuvres[:-1]
    manoeuvre = np.select([kinds == "tack", kinds == "gybe"], [route.tack_time_s, route.gybe_time_s], 0.0)
    return np.diff(np.asarray(route.elapsed_s, dtype=float)) - manoeuvre


@pytest.mark.slow
def test_upwind_passage_through_a_front_is_refined(gfs, course_polar, sails_as_claimed):
    plan = plan_route(gfs, course_polar, UPWIND, np.datetime64("2025-12-03T07"), OPTIONS)
    res = plan.refinement
    assert res.improved, res.reason
    assert plan.route is res.refined_route
    assert plan.route.duration_s < plan.graph_route.duration_s
    check = sails_as_claimed(plan.route, gfs, course_polar)
    assert check.duration_s < res.solver_stats["check_graph_s"]
    assert check.max_wind_shift_deg(6 * 3600.0) > 45.0  # the passage does sail through the front


@pytest.mark.slow
@pytest.mark.parametrize("depart", ["2025-12-03T05", "2025-12-03T11"])
def test_upwind_passage_is_refined_at_other_departures(gfs, course_polar, sails_as_claimed, depart):
    plan = plan_route(gfs, course_polar, [(45.5, -5.3), (45.55, -5.65)], np.datetime64(depart), OPTIONS)
    assert plan.refinement.improved, plan.refinement.reason
    assert plan.route.duration_s < plan.graph_route.duration_s
    sails_as_claimed(plan.route, gfs, course_polar)


def test_no_refined_leg_outlasts_the_pieces_it_was_cut_into(gfs, course_polar):
    # the program times a piece by the wind at its middle: a graph leg of minutes must not grow into
    # one of hours (the front then turns the wind into the no-go zone at its start)
    graph = plan_route(gfs, course_polar, UPWIND, np.datetime64("2025-12-03T09"), OPTIONS, refine=False).route
    res = refine_route(graph, gfs, course_polar, tack_time_s=OPTIONS.tack_time_s, gybe_time_s=OPTIONS.gybe_time_s,
                       drop_excursions=False)
    assert res.improved, res.reason
    refined = res.refined_route
    assert refined.n_waypoints == graph.n_waypoints  # roadmap edges are far shorter than a piece: no leg cut
    piece_s, dense_s = refine_mod._program_piece_s(gfs), piece_limits(gfs)[1]
    start = under_way_s(graph)
    allowed = refine_mod.PIECE_STRETCH * np.maximum(np.maximum(1, np.ceil(start / piece_s)) * piece_s,
                                                    np.maximum(1, np.ceil(start / dense_s)) * dense_s)
    ratio = under_way_s(refined) / allowed
    # the bound holds for the program's times; the physics sails a leg within a few % of them (here 3.4% at most)
    assert ratio.max() <= 1.05, (ratio.max(), int(np.argmax(ratio)))
    assert np.any(ratio > 0.9)  # the bound is met somewhere: the refinement lengthens legs up to it


def test_downwind_passage_with_a_cut_dead_run_is_refined(gfs, course_polar, sails_as_claimed):
    # no speed 0.001° beyond 175°: the best-VMG run angle is at the cut, which the polar spline used to
    # swing through by hundreds of knots, and where the program's legs were becalmed in the physics
    polar = cut_polar(course_polar, 0.0, 175.0)
    plan = plan_route(gfs, polar, DOWNWIND, np.datetime64("2025-12-03T09"), OPTIONS)
    assert plan.refinement.improved, plan.refinement.reason
    check = sails_as_claimed(plan.route, gfs, polar)
    assert check.stalled_s == 0.0
    assert np.nanmax(np.abs(plan.route.twa_deg)) > 170.0  # it does run, near the cut


@settings(max_examples=20, deadline=None)
@given(lowest=st.floats(0.0, 70.0), highest=st.floats(140.0, 179.9), seed=st.integers(0, 2**16))
def test_cut_polar_spline_follows_the_table_inside_the_program_bounds(course_polar, lowest, highest, seed):
    polar = cut_polar(course_polar, lowest, highest)
    speed = polar_interpolant(polar)
    lower, upper = refine_mod._sailing_bounds(polar)
    columns = polar.tws_kn[1:]  # the bounds go through their values at the columns: EDGE_MARGIN_DEG inside the
    # range with speed, which the steps of the cut widen by 0.001°
    assert np.all(np.asarray(lower.map(columns.size)(columns[None, :])) >= lowest - 1e-3 + EDGE_MARGIN_DEG)
    assert np.all(np.asarray(upper.map(columns.size)(columns[None, :])) <= highest + 1e-3 - EDGE_MARGIN_DEG)
    rng = np.random.default_rng(seed)
    tws = rng.uniform(1.0, float(polar.tws_kn[-1]), 500)
    lo = np.asarray(lower.map(tws.size)(tws[None, :])).ravel()
    hi = np.asarray(upper.map(tws.size)(tws[None, :])).ravel()
    twa = lo + rng.uniform(0.0, 1.0, tws.size) * (hi - lo)
    for angles in (lo, hi, twa):  # the program's pieces stay where the table has speed, read right
        table = polar.speed_kn(tws, angles)
        assert np.all(table > 0.0)
        spline = np.asarray(speed.map(tws.size)(np.vstack([angles, tws]))).ravel()
        assert np.max(np.abs(spline - table)) <= 0.005 * float(polar.bsp_kn.max())  # POLAR_SPLINE_KNOTS' 0.5%


def test_course_polar_bounds_are_its_vmg_angles(course_polar):
    # a polar that sails from its first row and all the way down: the bounds are the best-VMG angles'
    lower, upper = refine_mod._sailing_bounds(course_polar)
    beat, run = course_polar.no_go_deg(course_polar.tws_kn[1:])
    for tws, b, r in zip(course_polar.tws_kn[1:], beat, run, strict=True):
        assert float(lower(tws)) == pytest.approx(b - refine_mod.BEAT_SLACK_DEG, abs=1e-9)
        assert float(upper(tws)) == pytest.approx(min(r + refine_mod.RUN_MARGIN_DEG, refine_mod.MAX_TWA_DEG),
                                                  abs=1e-9)
