"""The time-dependent least-time search: exactness against a brute force, manoeuvres, failures."""

from __future__ import annotations

import heapq

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sailopt.boat import Polar, robotic_sailboat_polar
from sailopt.errors import NoRouteError, SailoptError
from sailopt.routing import kernels
from sailopt.routing.evaluate import evaluate_path
from sailopt.routing.graph import Graph
from sailopt.routing.search import (
    DEFAULT_GYBE_TIME_S,
    DEFAULT_TACK_TIME_S,
    fastest_route,
)
from sailopt.units import wind_components
from sailopt.weather import WindField

DEPART = np.datetime64("2026-03-04T06:00:00")
T0 = DEPART.astype("datetime64[s]").astype(float)

# A polar with no tiny speeds (0 below 40°, > 0 from 40°), so time-varying winds stay FIFO.
TEST_POLAR = Polar(
    tws_kn=[4.0, 8.0, 12.0, 20.0],
    twa_deg=[40.0, 60.0, 90.0, 120.0, 150.0, 180.0],
    bsp_kn=[
        [2.0, 3.5, 4.5, 5.0],
        [2.6, 4.4, 5.6, 6.2],
        [3.0, 5.0, 6.3, 7.0],
        [2.8, 5.2, 6.8, 7.8],
        [2.2, 4.4, 6.0, 7.2],
        [1.8, 3.8, 5.4, 6.8],
    ],
    name="test",
)


def steady(speed_ms: float, from_deg: float) -> WindField:
    """Steady uniform wind around the test box for two days."""
    return WindField.uniform(speed_ms, from_deg, lat_range=(42.5, 44.0), lon_range=(4.5, 6.0),
                             time_range=(DEPART - np.timedelta64(1, "h"), DEPART + np.timedelta64(48, "h")),
                             resolution_deg=0.25)


def varying_wind(seed: int, scale_in_time: bool) -> WindField:
    """Random spatially varying wind on a 0.1° grid; its speed (not direction) may change in time."""
    rng = np.random.default_rng(seed)
    lat = np.arange(42.9, 43.51, 0.1)
    lon = np.arange(4.9, 5.61, 0.1)
    time = DEPART + np.array([-3, 0, 3, 7, 12, 20, 30, 48]) * np.timedelta64(1, "h")
    speed = rng.uniform(4.0, 12.0, (lat.size, lon.size))
    direction = rng.uniform(0.0, 360.0, (lat.size, lon.size))
    u0, v0 = wind_components(speed, direction)
    factor = rng.uniform(0.6, 1.4, time.size) if scale_in_time else np.ones(time.size)
    return WindField.from_arrays(lat, lon, time, factor[:, None, None] * u0, factor[:, None, None] * v0)


def random_graph(seed: int, n: int, radius_deg: float) -> Graph:
    rng = np.random.default_rng(seed)
    lat = rng.uniform(43.0, 43.3, n)
    lon = rng.uniform(5.0, 5.4, n)
    d = np.hypot(lat[:, None] - lat[None, :], (lon[:, None] - lon[None, :]) * np.cos(np.radians(43.15)))
    src, dst = np.nonzero((d < radius_deg) & (d > 0))
    keep = rng.uniform(size=src.size) < 0.85  # a directed graph: some edges only one way
    return Graph.from_edges(lat, lon, src[keep], dst[keep])


# --------------------------------------------------------------------------- brute force


def _label(twa_rad: np.ndarray) -> np.ndarray:
    return np.where(twa_rad >= 0, 0, 1) + 2 * (np.abs(twa_rad) >= np.pi / 2)


def _f(prev: int, lab: int, tack: float, gybe: float) -> float:
    if prev < 0 or prev % 2 == lab % 2:
        return 0.0
    up_prev, up_next = prev < 2, lab < 2
    if up_prev and up_next:
        return tack
    if not up_prev and not up_next:
        return gybe
    return min(tack, gybe)


def brute_force(graph: Graph, wind: WindField, polar: Polar, t0: float, waypoints: list[int], tack: float,
                gybe: float) -> float | None:
    """Dijkstra over (leg, node, incoming edge) states in plain Python, edges sailed by ``kernels.sail_leg``."""
    dst = graph.dst
    xyz = kernels.node_vectors(np.asarray(graph.lat, dtype=float), np.asarray(graph.lon, dtype=float))
    length = kernels.edge_lengths(xyz, graph.indptr.astype(np.int64), dst)
    args = (*kernels.piece_limits(wind), tack, gybe, kernels.sailing_env(wind, polar))
    legs = len(waypoints) - 1
    best: dict[tuple[int, int, int], float] = {}
    heap = [(t0, 0, waypoints[0], -1, -1)]  # time, leg, node, incoming edge, its last label
    while heap:
        t, leg, node, edge, lab = heapq.heappop(heap)
        if best.get((leg, node, edge), np.inf) < t:
            continue
        if node == waypoints[leg + 1]:
            if leg == legs - 1:
                return t
            leg += 1  # sail on through the via point, same incoming segment
            if best.get((leg, node, edge), np.inf) <= t:
                continue
            best[(leg, node, edge)] = t
        for e in range(graph.indptr[node], graph.indptr[node + 1]):  # each edge sailed with the one leg physics
            d = int(dst[e])
            arrive, status, _, last, *_ = kernels.sail_leg(t, lab, *xyz[node], *xyz[d], length[e], *args)
            if status != kernels.STATUS_OK:
                continue
            key = (leg, d, e)
            if arrive < best.get(key, np.inf):
                best[key] = arrive
                heapq.heappush(heap, (arrive, leg, d, e, int(last)))
    return None


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    seed=st.integers(0, 2**31 - 1),
    n=st.integers(10, 40),
    radius=st.floats(0.05, 0.15),
    kind=st.sampled_from(["uniform", "space", "space+time"]),
    tack=st.floats(0.0, 1200.0),
    gybe=st.floats(0.0, 1200.0),
    with_via=st.booleans(),
)
def test_search_equals_brute_force(seed, n, radius, kind, tack, gybe, with_via):
    graph = random_graph(seed, n, radius)
    if kind == "uniform":
        wind = steady(4.0 + seed % 9, float(seed % 360))
    else:
        wind = varying_wind(seed, scale_in_time=kind == "space+time")
    waypoints = [0, 2, 1] if with_via else [0, 1]
    expected = brute_force(graph, wind, TEST_POLAR, T0, waypoints, tack, gybe)
    if expected is None:
        with pytest.raises(NoRouteError):
            fastest_route(graph, wind, TEST_POLAR, DEPART, waypoints, tack, gybe)
        return
    route = fastest_route(graph, wind, TEST_POLAR, DEPART, waypoints, tack, gybe)
    assert route.duration_s == pytest.approx(expected - T0, rel=1e-9, abs=1e-6)
    assert abs(route.search_duration_s - route.duration_s) <= 1e-9
    again = evaluate_path(route.lat, route.lon, wind, TEST_POLAR, DEPART, tack, gybe, via_index=route.via_index)
    assert abs(again.duration_s - route.search_duration_s) <= 1e-9
    assert list(route.node_index[[0, *route.via_index, -1]]) == waypoints
    assert np.all(route.speed_ms[:-1] > 0)


# --------------------------------------------------------------------------- properties


def test_direction_matters_in_non_uniform_wind():
    graph = random_graph(3, 30, 0.12)
    wind = varying_wind(3, scale_in_time=True)
    there = fastest_route(graph, wind, TEST_POLAR, DEPART, [0, 1], 30.0, 30.0)
    back = fastest_route(graph, wind, TEST_POLAR, DEPART, [1, 0], 30.0, 30.0)
    assert there.duration_s != pytest.approx(back.duration_s, rel=1e-3)
    assert list(back.node_index[[0, -1]]) == [1, 0]


def _ladder(zigs: int, half_width_deg: float = 0.03, rung_deg: float = 0.02) -> tuple[Graph, int, int]:
    """Start at the bottom, goal straight upwind (north); the only edges zig-zag between two columns.

    A direct edge start -> goal exists too but points dead upwind (no-go).
    """
    lat = [43.0] + [43.0 + rung_deg * (k + 1) for k in range(zigs)] + [43.0 + rung_deg * (zigs + 1)]
    lon = [5.0] + [5.0 + (half_width_deg if k % 2 == 0 else -half_width_deg) for k in range(zigs)] + [5.0]
    n = len(lat)
    src = list(range(n - 1)) + [0]
    dst = list(range(1, n)) + [n - 1]
    return Graph.from_edges(np.array(lat), np.array(lon), src, dst), 0, n - 1


def test_zigzag_upwind_tacks_once_per_zig():
    wind = steady(8.0, 0.0)  # from the north
    for zigs in (1, 2, 5):
        graph, start, goal = _ladder(zigs)
        route = fastest_route(graph, wind, TEST_POLAR, DEPART, [start, goal], 60.0, 30.0)
        assert route.n_waypoints == zigs + 2  # not the no-go direct edge
        assert route.tacks == zigs and route.gybes == 0
        assert np.all(np.abs(route.twa_deg[:-1]) >= 40.0)
        signs = route.tack[:-1]
        assert np.all(signs[1:] != signs[:-1])


def test_path_never_uses_a_zero_speed_segment():
    graph = random_graph(11, 35, 0.12)
    wind = steady(7.0, 45.0)
    polar = robotic_sailboat_polar()
    for a, b in ((0, 1), (1, 0), (2, 3)):
        try:
            route = fastest_route(graph, wind, polar, DEPART, [a, b])
        except NoRouteError:
            continue
        assert np.all(route.speed_ms[:-1] > 0)
        assert np.all(np.abs(route.twa_deg[:-1]) >= 35.0)


def _two_ways_upwind() -> tuple[Graph, int, int]:
    """Start and goal 0.12° apart, goal dead upwind (wind from the north). Two ways up:

    A: close-hauled (TWA 47.6°) boards 0 -> 2 -> 3 -> 4 -> 1 with 3 tacks, about 7,500 s of sailing;
    B: a single wide board (TWA 65°) each way 0 -> 5 -> 1 with 1 tack, about 10,300 s.
    """
    lat = np.array([43.0, 43.12, 43.02, 43.06, 43.10, 43.06])
    lon = np.array([5.0, 5.0, 5.0 + 0.03, 5.0 - 0.03, 5.0 + 0.03, 5.0 + 0.06 * np.tan(np.radians(65)) / np.cos(np.radians(43.06))])
    src = [0, 2, 3, 4, 0, 5, 0]
    dst = [2, 3, 4, 1, 5, 1, 1]
    return Graph.from_edges(lat, lon, src, dst), 0, 1


def test_expensive_tacks_mean_fewer_tacks():
    graph, start, goal = _two_ways_upwind()
    wind = steady(8.0, 0.0)
    cheap = fastest_route(graph, wind, TEST_POLAR, DEPART, [start, goal], 60.0, 60.0)
    dear = fastest_route(graph, wind, TEST_POLAR, DEPART, [start, goal], 3000.0, 3000.0)
    assert list(cheap.node_index) == [0, 2, 3, 4, 1] and cheap.tacks == 3
    assert list(dear.node_index) == [0, 5, 1] and dear.tacks == 1
    assert dear.duration_s > cheap.duration_s + 3 * (3000.0 - 60.0) - 1e4  # B wins only by the tacks saved
    # the cheap route's sailing alone is faster, its manoeuvres are what make it lose at 3000 s
    assert cheap.duration_s - 3 * 60.0 < dear.duration_s - 3000.0


def test_manoeuvre_costs_carry_across_a_via_point():
    graph, start, goal = _ladder(2)
    wind = steady(8.0, 0.0)
    route = fastest_route(graph, wind, TEST_POLAR, DEPART, [start, 1, goal], 500.0, 30.0)
    assert route.via_index == (1,)
    assert route.manoeuvres[0] == ""  # the first segment has no previous one
    assert route.manoeuvres[1] == "tack"  # the boat sails on through the via point: its tack counts
    assert route.manoeuvres[2] == "tack"
    assert route.tacks == 2
    direct = fastest_route(graph, wind, TEST_POLAR, DEPART, [start, goal], 500.0, 30.0)
    assert route.duration_s == pytest.approx(direct.duration_s, abs=1e-9)


def test_mixed_up_and_downwind_side_change_costs_the_cheaper_manoeuvre():
    # wind from the north; first leg close reach on starboard heading north-west, then a broad
    # reach on port heading south-east would be a side change with one up, one downwind.
    lat = np.array([43.0, 43.02, 43.0])
    lon = np.array([5.0, 4.97, 5.03])
    wind = steady(8.0, 0.0)
    for tack, gybe in ((100.0, 300.0), (300.0, 100.0)):
        route = evaluate_path(lat, lon, wind, TEST_POLAR, DEPART, tack, gybe)
        assert route.tack[0] == 1 and route.tack[1] == -1
        assert abs(route.twa_deg[0]) < 90 < abs(route.twa_deg[1])
        assert route.manoeuvres[1] == ("tack" if tack < gybe else "gybe")
        sail_only = np.sum(np.diff(route.cumulative_m) / route.speed_ms[:-1])
        assert route.duration_s == pytest.approx(sail_only + min(tack, gybe), abs=1e-6)


def test_timings_and_defaults_are_exposed():
    graph, start, goal = _ladder(3)
    route = fastest_route(graph, steady(8.0, 0.0), TEST_POLAR, DEPART, [start, goal])
    assert route.tack_time_s == DEFAULT_TACK_TIME_S and route.gybe_time_s == DEFAULT_GYBE_TIME_S
    assert set(route.timings) == {"prepare_s", "search_s", "evaluate_s", "total_s"}
    assert all(v >= 0 for v in route.timings.values())


# --------------------------------------------------------------------------- failures


def test_enclosed_goal_reports_the_closest_point():
    graph, start, goal = _ladder(3)
    # drop every edge into the goal
    src, dst = graph.src(), graph.dst
    keep = dst != goal
    cut = Graph.from_edges(graph.lat, graph.lon, src[keep], dst[keep])
    with pytest.raises(NoRouteError) as info:
        fastest_route(cut, steady(8.0, 0.0), TEST_POLAR, DEPART, [start, goal])
    err = info.value
    assert isinstance(err, SailoptError) and isinstance(err, RuntimeError)
    assert err.reason == "target enclosed"
    assert err.closest_node == 3  # the last corner of the ladder
    assert err.closest_lat == pytest.approx(graph.lat[3])
    assert err.closest_time > DEPART
    assert "closest point reached" in str(err).lower() and "target enclosed" in str(err)


def test_enclosure_is_told_before_what_the_search_met_on_the_way():
    # The goal is cut off, and the search also ran out of forecast on the way: enclosure is the
    # reason (widening the roadmap can help, a longer forecast cannot).
    graph, start, goal = _ladder(4)
    src, dst = graph.src(), graph.dst
    keep = dst != goal
    cut = Graph.from_edges(graph.lat, graph.lon, src[keep], dst[keep])
    short = WindField.uniform(8.0, 0.0, lat_range=(42.5, 44.0), lon_range=(4.5, 6.0),
                              time_range=(DEPART, DEPART + np.timedelta64(50, "m")), resolution_deg=0.25)
    with pytest.raises(NoRouteError) as info:
        fastest_route(cut, short, TEST_POLAR, DEPART, [start, goal])
    assert info.value.reason == "target enclosed"
    assert info.value.stats.out_of_time > 0


def test_edges_only_in_the_no_go_zone_are_not_an_enclosure():
    graph, start, goal = _ladder(2)
    # keep only the direct edge start -> goal, dead upwind: linked, but not sailable
    direct = Graph.from_edges(graph.lat, graph.lon, [start], [goal])
    with pytest.raises(NoRouteError) as info:
        fastest_route(direct, steady(8.0, 0.0), TEST_POLAR, DEPART, [start, goal])
    assert info.value.reason == "no sailable sequence"
    assert info.value.stats.no_go >= 1
    route = fastest_route(direct, steady(8.0, 90.0), TEST_POLAR, DEPART, [start, goal])  # a beam reach
    assert route.n_waypoints == 2


def test_forecast_too_short():
    graph, start, goal = _ladder(4)
    short = WindField.uniform(8.0, 0.0, lat_range=(42.5, 44.0), lon_range=(4.5, 6.0),
                              time_range=(DEPART, DEPART + np.timedelta64(50, "m")), resolution_deg=0.25)
    with pytest.raises(NoRouteError) as info:
        fastest_route(graph, short, TEST_POLAR, DEPART, [start, goal])
    assert info.value.reason == "forecast too short"
    assert info.value.closest_node != start


def test_no_wind():
    graph, start, goal = _ladder(2)
    with pytest.raises(NoRouteError) as info:
        fastest_route(graph, steady(0.0, 0.0), TEST_POLAR, DEPART, [start, goal])
    assert info.value.reason == "no wind"
    assert info.value.closest_node == start
    assert info.value.closest_time == DEPART


def test_bad_waypoints():
    graph, start, goal = _ladder(2)
    wind = steady(8.0, 0.0)
    with pytest.raises(ValueError):
        fastest_route(graph, wind, TEST_POLAR, DEPART, [start])
    with pytest.raises(ValueError):
        fastest_route(graph, wind, TEST_POLAR, DEPART, [start, start, goal])
    with pytest.raises(ValueError):
        fastest_route(graph, wind, TEST_POLAR, DEPART, [start, 99])
    with pytest.raises(ValueError):
        fastest_route(graph, wind, TEST_POLAR, DEPART, [start, goal], tack_time_s=-1.0)
