"""Ocean passages at the default settings: analytic 1000 nm optima, scale-free coarse roadmaps, a real GFS passage.

Up- and downwind along a meridian in a steady, uniform north wind the least time is known on
the sphere (the wind keeps its angle to the meridian): ``distance / VMG``. The default roadmaps
must route 1000 nm there within 0.5% of it, and never beat it.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from sailopt.geo import distance_m
from sailopt.routing.passage import COARSE_NEIGHBOURS, coarse_roadmap
from sailopt.routing.planner import plan_route
from sailopt.routing.roadmap import default_max_edge_m
from sailopt.weather import WindField, open_forecast

NM = 1852.0
M_PER_DEG = math.pi * 6_371_008.8 / 180.0
TWS_MS = 6.0
START = (19.0, -36.0)
"""Mid-Atlantic, on 36W: no land within 1000 nm north or south of it on this meridian."""
UP = (START[0] + 1000 * NM / M_PER_DEG, START[1])
DOWN = (START[0] - 600 * NM / M_PER_DEG, START[1])


@pytest.fixture(scope="module")
def wind() -> WindField:
    return WindField.uniform(TWS_MS, 0.0, lat_range=(-5.0, 45.0), lon_range=(300.0, 350.0), resolution_deg=0.25,
                             time_range=(np.datetime64("2026-01-01"), np.datetime64("2026-03-01")))


@pytest.fixture(scope="module")
def polar(both_polars):
    return both_polars


@pytest.mark.parametrize("case", ["upwind", "downwind"])
def test_a_long_passage_reaches_the_analytic_optimum_at_the_defaults(wind, polar, case, sails_as_claimed) -> None:
    goal = UP if case == "upwind" else DOWN
    d = float(distance_m(*START, *goal))
    vmg = float(polar.best_vmg(TWS_MS, upwind=case == "upwind")[1])
    straight = 0.0 if case == "upwind" else float(polar.speed(TWS_MS, math.pi))
    best = d / max(vmg, straight)
    plan = plan_route(wind, polar, [START, goal], "2026-01-10T00:00Z", tack_time_s=0.0, gybe_time_s=0.0)
    gap = plan.route.duration_s / best - 1.0
    assert gap >= -1e-4, f"{plan.route.duration_s:.0f} s beats the optimum {best:.0f} s"
    assert gap <= 0.005, f"{100 * gap:.3f}% above the optimum over {d / NM:.0f} nm"
    sails_as_claimed(plan.route, wind, polar)
    # every stage's route is at least as fast as the one before it (the kept path)
    durations = [stage.duration_s for stage in plan.stages]
    assert all(b <= a + 1e-6 for a, b in itertools.pairwise(durations)), durations
    assert plan.stages[0].region == "ellipse" and all(s.region == "capsule" for s in plan.stages[1:])
    assert plan.stages[-1].radius_m <= 1.5 * default_max_edge_m(wind.resolution_deg)


def test_the_coarse_roadmap_is_scale_free(wind) -> None:
    # the same node count and links per node for a 100 nm and a 1000 nm passage: the radius grows
    # with the passage, not the graph
    stats = []
    for nm in (100, 1000):
        goal = (START[0] + nm * NM / M_PER_DEG, START[1])
        coarse = coarse_roadmap(wind, [START, goal], nodes=3000, detour=0.5, seed=0, obstacles=None,
                                land_margin_m=0.0, time=wind.time[0])
        stats.append(coarse.roadmap.stats)
    short, long = stats
    assert long.radius_m / short.radius_m == pytest.approx(10.0, rel=0.05)
    assert long.n_nodes == pytest.approx(short.n_nodes, rel=0.1)
    for s in stats:
        # a Poisson sample of 3000 nodes (+30% near coasts: none here), ~30 neighbours each
        assert s.n_nodes == pytest.approx(3000, rel=0.1)
        assert 2 * s.n_edges / s.n_nodes == pytest.approx(COARSE_NEIGHBOURS, rel=0.2)


def test_more_nodes_mean_more_links_at_the_same_radius(wind) -> None:
    goal = (START[0] + 300 * NM / M_PER_DEG, START[1])
    a, b = (coarse_roadmap(wind, [START, goal], nodes=n, detour=0.5, seed=0, obstacles=None, land_margin_m=0.0,
                           time=wind.time[0]).roadmap.stats for n in (3000, 12000))
    assert a.radius_m == b.radius_m
    assert b.n_nodes == pytest.approx(4 * a.n_nodes, rel=0.1)
    assert b.mean_degree == pytest.approx(4 * a.mean_degree, rel=0.15)


def test_a_real_ocean_passage_at_the_defaults(shared_data, class40, sails_as_claimed) -> None:
    grib = shared_data / "grib" / "gfs-0p25-ne-atlantic-2026030406.grb2"
    if not grib.is_file():
        pytest.skip(f"{grib} not found")
    wind = open_forecast([grib])
    start, goal = (48.4, -5.6), (32.9, -16.5)  # off Ushant to Madeira, 1050 nm
    plan = plan_route(wind, class40, [start, goal], wind.time[0], tack_time_s=0.0, gybe_time_s=0.0)
    route = plan.route
    sails_as_claimed(route, wind, class40)
    assert route.great_circle_m / NM == pytest.approx(1052, abs=1)
    # a Class 40 in this forecast: faster than 8 kn made good, slower than its top speed
    assert 1052 / 16.0 < route.duration_s / 3600 < 1052 / 8.0
    assert len(plan.stages) >= 2 and plan.stages[-1].duration_s <= plan.stages[0].duration_s
