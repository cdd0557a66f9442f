"""Roadmap on a real Biscay passage: determinism, edge bounds, sea edges, obstacles, bias, kept path, errors."""

from __future__ import annotations

import numpy as np
import pytest

from sailopt.errors import NoRouteError
from sailopt.geo import distance_m, intermediate_points
from sailopt.routing.land import LandMask, globe_is_land
from sailopt.routing.obstacles import CircleObstacle, Obstacles
from sailopt.routing.region import corridor_region, passage_region
from sailopt.routing.roadmap import InvalidPointError, build_roadmap
from sailopt.weather import WindField

START, VIA, GOAL = (47.0, -5.5), (46.0, -6.5), (45.2, -3.0)
OBSTACLE = CircleObstacle(46.2, -4.6, 8000.0)
SPACING_M, RADIUS_M = 6000.0, 27_800.0


def region_of(points, detour=1.0):
    pts = np.asarray(points, dtype=float)
    return passage_region(pts[:, 0], pts[:, 1], detour, 20_000.0)


@pytest.fixture(scope="module")
def wind() -> WindField:
    return WindField.uniform(7.0, 300.0, lat_range=(42, 50), lon_range=(345, 360), resolution_deg=0.25)


@pytest.fixture(scope="module")
def roadmap(wind):
    calls = []
    result = build_roadmap([START, VIA, GOAL], wind=wind, region=region_of([START, VIA, GOAL]), spacing_m=SPACING_M,
                           radius_m=RADIUS_M, seed=3, obstacles=Obstacles(circles=(OBSTACLE,)),
                           progress=lambda stage, done, total: calls.append((stage, done, total)))
    return result, calls


def test_deterministic_for_a_seed(roadmap, wind) -> None:
    first, _ = roadmap
    again = build_roadmap([START, VIA, GOAL], wind=wind, region=region_of([START, VIA, GOAL]), spacing_m=SPACING_M,
                          radius_m=RADIUS_M, seed=3, obstacles=Obstacles(circles=(OBSTACLE,)))
    g1, g2 = first.graph, again.graph
    assert np.array_equal(g1.lat, g2.lat) and np.array_equal(g1.lon, g2.lon)
    assert np.array_equal(g1.indptr, g2.indptr) and np.array_equal(g1.dst, g2.dst)
    other = build_roadmap([START, VIA, GOAL], wind=wind, region=region_of([START, VIA, GOAL]), spacing_m=SPACING_M,
                          radius_m=RADIUS_M, seed=4)
    assert not np.array_equal(other.graph.lat[:300], g1.lat[:300])


def test_sizes_names_and_stats(roadmap, wind) -> None:
    result, calls = roadmap
    graph, stats = result.graph, result.stats
    assert graph.n_nodes == stats.n_sampled + 3 == stats.n_nodes
    # a Poisson sample: about area / spacing**2 uniform nodes at sea plus 30% near the coasts
    area = region_of([START, VIA, GOAL]).area_m2(np.random.default_rng(0))
    assert 0.5 * area / SPACING_M**2 < stats.n_sampled < 1.3 * 1.3 * area / SPACING_M**2
    assert graph.n_edges == 2 * stats.n_edges
    assert (stats.spacing_m, stats.radius_m, stats.region) == (SPACING_M, RADIUS_M, "ellipse")
    assert stats.n_rejected_land > 0 and stats.n_rejected_obstacles > 0
    assert stats.mean_degree == pytest.approx(2 * stats.n_edges / stats.n_nodes)
    assert set(stats.timings_s) >= {"land", "sample", "pairs", "check", "graph", "total"}
    assert list(graph.names) == ["start", "via1", "goal"]
    degree = np.diff(graph.indptr)
    for name, (lat, lon) in zip(graph.names, [START, VIA, GOAL]):
        node = graph.names[name]
        assert graph.lat[node] == lat
        assert (graph.lon[node] - lon) % 360.0 == pytest.approx(0.0)
        assert wind.lon[0] <= graph.lon[node] <= wind.lon[-1]  # forecast's longitude convention
        assert degree[node] > 0
    assert {stage for stage, _, _ in calls} == {"land", "sample", "pairs", "check", "graph"}


def test_edges_short_symmetric_and_at_sea(roadmap) -> None:
    graph = roadmap[0].graph
    src, dst = graph.src(), graph.dst
    assert graph.length_m.max() <= roadmap[0].stats.radius_m
    forward = set(zip(src.tolist(), dst.tolist()))
    assert all((d, s) in forward for s, d in list(forward)[:5000])
    rng = np.random.default_rng(0)
    pick = rng.choice(src.size, 400, replace=False)
    # Independent re-check: great-circle points every <= 50 m against global-land-mask.
    frac = np.linspace(0.0, 1.0, 600)[None, :]
    lat, lon = intermediate_points(graph.lat[src[pick], None], graph.lon[src[pick], None],
                                   graph.lat[dst[pick], None], graph.lon[dst[pick], None], frac)
    assert not globe_is_land(lat, lon).any()
    assert not globe_is_land(graph.lat, graph.lon).any()


def test_edges_and_nodes_clear_of_obstacles(roadmap) -> None:
    graph = roadmap[0].graph
    assert np.all(distance_m(graph.lat, graph.lon, OBSTACLE.lat, OBSTACLE.lon) >= OBSTACLE.radius_m)
    s, d = graph.src(), graph.dst
    near = np.flatnonzero(np.minimum(distance_m(graph.lat[s], graph.lon[s], OBSTACLE.lat, OBSTACLE.lon),
                                     distance_m(graph.lat[d], graph.lon[d], OBSTACLE.lat, OBSTACLE.lon)) < 40_000.0)
    # independent re-check along the great circle the boat sails, every <= 30 m
    lat, lon = intermediate_points(graph.lat[s[near], None], graph.lon[s[near], None],
                                   graph.lat[d[near], None], graph.lon[d[near], None], np.linspace(0, 1, 1000)[None])
    assert distance_m(lat, lon, OBSTACLE.lat, OBSTACLE.lon).min() >= OBSTACLE.radius_m


def test_more_nodes_near_the_coast(roadmap) -> None:
    graph, stats = roadmap[0].graph, roadmap[0].stats
    sampled = slice(0, stats.n_sampled)
    lat_min, lat_max, lon_min, lon_max = stats.bounds
    land = LandMask.from_globe(lat_min, lat_max, lon_min, lon_max)
    d_nodes = land.distance_to_land_m(graph.lat[sampled], graph.lon[sampled])
    rng = np.random.default_rng(1)
    area_lat = rng.uniform(lat_min, lat_max, 200_000)
    area_lon = rng.uniform(lon_min, lon_max, 200_000)
    area_lat, area_lon = area_lat[~land.is_land(area_lat, area_lon)], area_lon[~land.is_land(area_lat, area_lon)]
    d_area = land.distance_to_land_m(area_lat, area_lon)
    near, far = (lambda d: d < 10e3), (lambda d: d > 40e3)
    density_near = near(d_nodes).mean() / near(d_area).mean()
    density_far = far(d_nodes).mean() / far(d_area).mean()
    assert density_near > 1.5 * density_far


def test_nodes_inside_the_region(roadmap) -> None:
    graph, stats = roadmap[0].graph, roadmap[0].stats
    assert region_of([START, VIA, GOAL]).contains(graph.lat[: stats.n_sampled], graph.lon[: stats.n_sampled]).all()


def test_long_edges_are_checked_along_their_great_circle(wind) -> None:
    # 150 km links across the Bay of Biscay: the great circle of an edge leaves the straight
    # lat/lon line by kilometres, and the check must follow what the boat sails
    points = [(47.6, -3.3), (43.7, -1.8)]
    result = build_roadmap(points, wind=wind, region=region_of(points, 0.6), spacing_m=25_000.0,
                           radius_m=150_000.0, seed=1)
    graph = result.graph
    s, d = graph.src(), graph.dst
    long = np.flatnonzero(graph.length_m > 60_000.0)
    assert long.size > 100
    frac = np.linspace(0.0, 1.0, 3000)[None, :]
    lat, lon = intermediate_points(graph.lat[s[long], None], graph.lon[s[long], None],
                                   graph.lat[d[long], None], graph.lon[d[long], None], frac)
    assert not globe_is_land(lat, lon).any()


def test_kept_path_joins_the_graph(wind) -> None:
    points = [(46.0, -6.0), (46.3, -5.0)]
    path_lat = np.array([46.0, 46.4, 46.3])
    path_lon = np.array([-6.0, -5.6, -5.0])
    region = corridor_region(path_lat, path_lon, 5000.0)
    result = build_roadmap(points, wind=wind, region=region, spacing_m=2000.0, radius_m=4000.0, land=None,
                           keep=(path_lat, path_lon))
    graph = result.graph
    start, goal = graph.names["start"], graph.names["goal"]
    middle = int(np.flatnonzero((graph.lat == 46.4) & np.isclose(graph.lon, 360.0 - 5.6))[0])
    out = {int(v) for v in graph.dst[graph.indptr[middle]:graph.indptr[middle + 1]]}
    assert {start, goal} <= out  # the kept edges (30 km, beyond the 4 km radius) are there
    assert graph.n_nodes == result.stats.n_sampled + 1 + 2  # the path's ends are the route points


@pytest.mark.parametrize("repeat", [[46.4, -5.6], [46.4, -5.6, 46.4, -5.6], [46.0, -6.0]])
def test_a_kept_path_through_one_point_twice_has_one_node_there(wind, repeat) -> None:
    """A time-dependent route may come back to a point (or stay on it): one node, and no zero-length edge
    (the leg kernel divides by the edge length)."""
    points = [(46.0, -6.0), (46.3, -5.0)]
    extra = np.array(repeat).reshape(-1, 2)
    path_lat = np.concatenate([[46.0, 46.4, 46.2], extra[:, 0], [46.3]])
    path_lon = np.concatenate([[-6.0, -5.6, -5.3], extra[:, 1], [-5.0]])
    region = corridor_region(path_lat, path_lon, 5000.0)
    result = build_roadmap(points, wind=wind, region=region, spacing_m=2000.0, radius_m=4000.0, land=None,
                           keep=(path_lat, path_lon))
    graph = result.graph
    assert graph.length_m.min() > 0.0
    distinct = {(la, lo) for la, lo in zip(path_lat, path_lon, strict=True)} - set(points)
    assert graph.n_nodes == result.stats.n_sampled + len(distinct) + 2
    at = np.flatnonzero((graph.lat == 46.4) & np.isclose(graph.lon, 360.0 - 5.6))
    assert at.size == 1


@pytest.mark.parametrize(
    ("points", "message"),
    [
        ([(47.5, -2.0), (45.0, -4.0)], r"start \(47\.5000, -2\.0000\) is on land"),
        ([(47.0, -5.5), (46.0, -6.0), (48.1, -1.7), (45.0, -4.0)], "via 2 .* is on land"),
        ([(47.0, -5.5), (46.2, -4.6)], "goal .* inside an obstacle"),
        ([(47.0, -5.5), (40.0, -5.0)], "goal .* outside the forecast"),
    ],
)
def test_bad_points_are_named(wind, points, message) -> None:
    with pytest.raises(InvalidPointError, match=message):
        build_roadmap(points, wind=wind, region=region_of(points), spacing_m=20_000.0, radius_m=RADIUS_M,
                      obstacles=Obstacles(circles=(OBSTACLE,)))


def test_point_without_edges(wind) -> None:
    with pytest.raises(NoRouteError, match="(start|goal) has no sea edge"):
        build_roadmap([(46.0, -6.0), (46.0, -5.9)], wind=wind, region=region_of([(46.0, -6.0), (46.0, -5.9)]),
                      spacing_m=5000.0, radius_m=20.0, land=None)


def test_land_margin_keeps_edges_off_the_coast(wind) -> None:
    points = [(47.0, -5.5), (46.6, -4.5)]
    result = build_roadmap(points, wind=wind, region=region_of(points), spacing_m=4000.0, radius_m=RADIUS_M,
                           land_margin_m=2000.0)
    graph = result.graph
    s, d = graph.src(), graph.dst
    pick = np.random.default_rng(2).choice(s.size, 300, replace=False)
    lat, lon = intermediate_points(graph.lat[s[pick], None], graph.lon[s[pick], None],
                                   graph.lat[d[pick], None], graph.lon[d[pick], None], np.linspace(0, 1, 200)[None])
    plain = LandMask.from_globe(*result.stats.bounds)
    assert plain.distance_to_land_m(lat, lon).min() >= 2000.0 - 1300.0  # margin minus one cell diagonal
    assert distance_m(graph.lat[s], graph.lon[s], graph.lat[d], graph.lon[d]).max() <= result.stats.radius_m
