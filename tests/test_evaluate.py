"""The shared kernels against WindField/Polar, the path evaluator and the Route object."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from sailopt.boat import Polar, robotic_sailboat_polar
from sailopt.errors import NoRouteError, SailoptError
from sailopt.geo import distance_m
from sailopt.routing import kernels
from sailopt.routing.evaluate import evaluate_path
from sailopt.routing.route import Route, RouteError
from sailopt.units import KNOT_MS
from sailopt.weather import WindField

DEPART = np.datetime64("2026-03-04T06:00:00")


def steady(speed_ms: float, from_deg: float) -> WindField:
    return WindField.uniform(speed_ms, from_deg, lat_range=(42.0, 45.0), lon_range=(4.0, 7.0),
                             time_range=(DEPART, DEPART + np.timedelta64(3, "D")), resolution_deg=0.5)


# --------------------------------------------------------------------------- kernels


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 2**31 - 1),
    n_lat=st.integers(2, 6),
    n_lon=st.integers(2, 7),
    n_t=st.integers(1, 4),
    step=st.sampled_from([0.25, 0.5, 1.0]),
    lon0=st.floats(0.0, 359.0),
    is_global=st.booleans(),
    float32=st.booleans(),
)
def test_wind_kernel_matches_windfield(seed, n_lat, n_lon, n_t, step, lon0, is_global, float32):
    rng = np.random.default_rng(seed)
    lat = -10.0 + step * np.arange(n_lat)
    if is_global:
        step_lon = 360.0 / n_lon
        lon = step_lon * np.arange(n_lon)
    else:
        lon = lon0 + step * np.arange(n_lon)
    hours = np.cumsum(rng.integers(1, 7, n_t)) - 1  # uneven spacing
    time = np.datetime64("2026-01-01T00", "ns") + hours * np.timedelta64(1, "h")
    dtype = np.float32 if float32 else np.float64
    u = rng.normal(0, 6, (n_t, n_lat, n_lon)).astype(dtype)
    v = rng.normal(0, 6, (n_t, n_lat, n_lon)).astype(dtype)
    wind = WindField.from_arrays(lat, lon, time, u, v)
    q = 200
    t0 = time[0].astype("datetime64[ns]").astype(np.int64) / 1e9
    t = t0 + rng.uniform(-3600, (hours[-1] + 1) * 3600, q)
    if n_t == 1 or rng.uniform() < 0.3:
        t[: q // 4] = t0 + 3600.0 * rng.choice(hours, q // 4)  # exactly on valid times
    qlat = rng.uniform(lat[0] - 0.3 * step, lat[-1] + 0.3 * step, q)
    qlon = rng.uniform(-400, 400, q) if is_global else rng.uniform(lon[0] - step, lon[-1] + step, q) + 360.0 * rng.integers(-1, 2, q)
    qlat[:5] = lat[[0, -1, 0, -1, 0]]  # borders
    qlon[:5] = lon[[0, -1, -1, 0, 0]]
    expected = wind.sample(t, qlat, qlon, mask=True)
    u_k, v_k, inside = kernels.sample_many(t, qlat, qlon, *kernels.wind_arrays(wind))
    np.testing.assert_array_equal(inside, expected.inside)
    np.testing.assert_allclose(u_k[inside], expected.u[inside], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(v_k[inside], expected.v[inside], rtol=1e-12, atol=1e-12)


def _axis(n: int, low: float, high: float) -> st.SearchStrategy:
    """Strictly increasing axes within [low, high] with gaps of at least 0.5."""
    gaps = hnp.arrays(np.float64, n, elements=st.floats(0.5, (high - low) / n))
    return st.tuples(st.floats(low, low + 5.0), gaps).map(lambda p: np.minimum(p[0] + np.cumsum(p[1]) - p[1][0], high))


polar_tables = st.integers(2, 6).flatmap(lambda nr: st.integers(1, 5).flatmap(lambda nc: st.tuples(
    _axis(nr, 0.0, 180.0).filter(lambda a: np.all(np.diff(a) > 0)),
    _axis(nc, 0.0, 40.0).filter(lambda a: np.all(np.diff(a) > 0)),
    hnp.arrays(np.float64, (nr, nc), elements=st.floats(0.0, 20.0)),
)))


@settings(max_examples=60, deadline=None)
@given(table=polar_tables, seed=st.integers(0, 2**31 - 1))
def test_polar_kernel_matches_polar(table, seed):
    twa, tws, bsp = table
    if tws[-1] <= 0:
        tws = tws + 1.0
    polar = Polar(tws_kn=tws, twa_deg=twa, bsp_kn=bsp)
    rng = np.random.default_rng(seed)
    q = 300
    tws_ms = rng.uniform(-0.5, 25.0, q)
    twa_rad = rng.uniform(-4 * np.pi, 4 * np.pi, q)
    tws_ms[:tws.size] = tws * KNOT_MS  # table columns and rows exactly
    twa_rad[:twa.size] = np.radians(twa) * rng.choice([-1, 1], twa.size)
    got = kernels.polar_many(tws_ms, twa_rad, *kernels.polar_arrays(polar))
    np.testing.assert_allclose(got, polar.speed(tws_ms, twa_rad), rtol=1e-9, atol=1e-12, equal_nan=True)


def test_manoeuvre_rule():
    tack, gybe = 60.0, 40.0
    up_stbd, up_port, down_stbd, down_port = 0, 1, 2, 3
    assert kernels.label_of(np.radians(45.0)) == up_stbd
    assert kernels.label_of(np.radians(-45.0)) == up_port
    assert kernels.label_of(np.radians(135.0)) == down_stbd
    assert kernels.label_of(np.radians(-90.0)) == down_port
    cases = {
        (up_stbd, up_stbd): 0.0, (up_stbd, down_stbd): 0.0, (down_port, up_port): 0.0,
        (up_stbd, up_port): tack, (down_stbd, down_port): gybe,
        (up_stbd, down_port): gybe, (down_port, up_stbd): gybe,
        (-1, up_port): 0.0,
    }
    for (a, b), f in cases.items():
        assert kernels.manoeuvre_time(a, b, tack, gybe) == f
    assert kernels.manoeuvre_kind(up_stbd, down_port, 30.0, 40.0) == 1


# --------------------------------------------------------------------------- evaluate_path


def test_single_leg_in_steady_wind():
    polar = robotic_sailboat_polar()
    wind = steady(6.0, 0.0)  # from the north
    lat, lon = np.array([43.0, 43.0]), np.array([5.0, 5.2])  # due east
    route = evaluate_path(lat, lon, wind, polar, DEPART, 60.0, 40.0)
    length = float(distance_m(43.0, 5.0, 43.0, 5.2))
    twa = float(route.twa_deg[0])
    assert -91.0 < twa < -89.0  # wind from the left: port
    assert route.tack[0] == -1 and route.tack[-1] == 0
    # the great circle's course turns by ~0.14 deg over the leg: the mean speed is the polar's on the beam
    assert route.speed_ms[0] == pytest.approx(float(polar.speed(6.0, np.radians(90.0))), rel=1e-3)
    assert route.duration_s == pytest.approx(length / route.speed_ms[0], abs=1e-6)  # epoch-second float64 resolution
    assert route.distance_m == pytest.approx(length, rel=1e-12)
    assert route.great_circle_m == pytest.approx(length, rel=1e-12)
    assert route.tws_ms[0] == pytest.approx(6.0) and route.twd_deg[0] == pytest.approx(0.0, abs=1e-9)
    assert np.isnan(route.speed_ms[-1]) and np.isnan(route.twa_deg[-1])
    assert route.time.dtype == np.dtype("datetime64[s]")
    assert route.depart == DEPART
    assert route.arrive == DEPART + np.timedelta64(round(route.duration_s), "s")
    assert route.tacks == route.gybes == 0


def test_pieces_have_no_manoeuvre_and_keep_the_vertices():
    polar = robotic_sailboat_polar()
    wind = steady(6.0, 270.0)  # a gybe at the via point
    lat = np.array([43.0, 43.1, 43.0])
    lon = np.array([5.0, 5.2, 5.4])
    whole = evaluate_path(lat, lon, wind, polar, DEPART, 60.0, 40.0, via_index=[1])
    split = evaluate_path(lat, lon, wind, polar, DEPART, 60.0, 40.0, max_piece_m=2000.0, via_index=[1])
    legs = distance_m(lat[:-1], lon[:-1], lat[1:], lon[1:])
    pieces = np.ceil(legs / 2000.0).astype(int)
    assert split.n_waypoints == pieces.sum() + 1
    assert split.via_index == (int(pieces[0]),)
    assert split.lat[split.via_index[0]] == lat[1] and split.lon[-1] == lon[-1]
    assert np.all(np.diff(split.cumulative_m) <= 2000.0 + 1e-6)
    assert split.gybes == whole.gybes == 1 and split.tacks == whole.tacks == 0
    assert split.manoeuvres[split.via_index[0]] == whole.manoeuvres[1] != ""
    assert split.distance_m == pytest.approx(whole.distance_m, rel=1e-9)
    assert split.great_circle_m == pytest.approx(whole.great_circle_m, rel=1e-12)
    assert split.duration_s == pytest.approx(whole.duration_s, rel=1e-3)
    assert split.names()[split.via_index[0]] == "via1"


def test_time_varying_wind_is_taken_at_the_segment_start():
    polar = robotic_sailboat_polar()
    lat = np.array([43.0, 43.0, 43.0])
    lon = np.array([5.0, 5.1, 5.2])
    time = DEPART + np.array([0, 6, 48]) * np.timedelta64(1, "h")
    speeds = np.array([2.0, 8.0, 8.0])[:, None, None] * np.ones((3, 3, 3))
    wind = WindField.from_arrays([42.5, 43.0, 43.5], [4.5, 5.0, 5.5], time, np.zeros_like(speeds), -speeds)
    route = evaluate_path(lat, lon, wind, polar, DEPART, 0.0, 0.0)
    t1 = float(route.elapsed_s[1])
    assert route.tws_ms[0] == pytest.approx(2.0)
    assert route.tws_ms[1] == pytest.approx(2.0 + 6.0 * min(t1 / 21600.0, 1.0))


def test_unsailable_segment_raises_with_where():
    polar = robotic_sailboat_polar()
    wind = steady(6.0, 0.0)
    lat = np.array([43.0, 43.0, 43.2])  # east, then dead upwind
    lon = np.array([5.0, 5.1, 5.1])
    with pytest.raises(NoRouteError) as info:
        evaluate_path(lat, lon, wind, polar, DEPART, 60.0, 40.0)
    assert info.value.segment_index == 1
    assert info.value.status == kernels.STATUS_NO_GO
    assert info.value.closest_lon == pytest.approx(5.1)
    outside = np.array([43.0, 43.0]), np.array([5.0, 9.5])  # midpoint east of the grid
    with pytest.raises(NoRouteError) as info:
        evaluate_path(*outside, wind, polar, DEPART, 60.0, 40.0)
    assert info.value.status == kernels.STATUS_OUT_OF_AREA
    with pytest.raises(NoRouteError) as info:
        evaluate_path(lat[:2], lon[:2], wind, polar, DEPART - np.timedelta64(1, "h"), 60.0, 40.0)
    assert info.value.status == kernels.STATUS_OUT_OF_TIME


def test_bad_inputs():
    polar = robotic_sailboat_polar()
    wind = steady(6.0, 0.0)
    with pytest.raises(ValueError):
        evaluate_path([43.0], [5.0], wind, polar, DEPART, 60.0, 40.0)
    with pytest.raises(ValueError):
        evaluate_path([43.0, 43.0, 43.1], [5.0, 5.0, 5.1], wind, polar, DEPART, 60.0, 40.0)
    with pytest.raises(ValueError):
        evaluate_path([43.0, 43.1], [5.0, 5.1], wind, polar, DEPART, 60.0, 40.0, max_piece_m=0.0)
    with pytest.raises(ValueError):
        evaluate_path([43.0, 43.1], [5.0, 5.1], wind, polar, DEPART, np.nan, 40.0)
    with pytest.raises(ValueError):
        evaluate_path([43.0, 43.1, 43.2], [5.1, 5.2, 5.3], wind, polar, DEPART, 60.0, 40.0, via_index=[2])


def test_depart_as_text_or_seconds():
    polar = robotic_sailboat_polar()
    wind = steady(6.0, 0.0)
    a = evaluate_path([43.0, 43.0], [5.0, 5.2], wind, polar, "2026-03-04T07:00Z", 0.0, 0.0)
    b = evaluate_path([43.0, 43.0], [5.0, 5.2], wind, polar, float(np.datetime64("2026-03-04T07:00", "s").astype(float)), 0.0, 0.0)
    assert a.depart == b.depart == np.datetime64("2026-03-04T07:00:00")
    assert a.duration_s == b.duration_s


# --------------------------------------------------------------------------- Route


def _route() -> Route:
    lat = np.array([43.0, 43.05, 43.0, 43.1])
    lon = np.array([5.0, 5.1, 5.2, 5.3])
    return evaluate_path(lat, lon, steady(6.0, 300.0), robotic_sailboat_polar(), DEPART, 60.0, 40.0, via_index=[1])


def test_route_to_dict_is_json_and_consistent():
    route = _route()
    info = route.to_dict()
    text = json.dumps(info, allow_nan=False)
    back = json.loads(text)
    assert back["depart"] == "2026-03-04T06:00:00Z"
    assert back["duration_s"] == route.duration_s
    assert len(back["waypoints"]) == route.n_waypoints
    assert back["waypoints"][-1]["speed_ms"] is None and back["waypoints"][-1]["tack"] is None
    assert [w["name"] for w in back["waypoints"]] == ["start", "via1", "WP002", "goal"]
    assert back["tacks"] == route.tacks and back["gybes"] == route.gybes


def test_route_dataframe():
    frame = _route().to_dataframe()
    assert list(frame.index) == ["start", "via1", "WP002", "goal"]
    assert {"time", "tws_ms", "twa_deg", "tack", "manoeuvre"} <= set(frame.columns)


def test_route_is_frozen_and_validated():
    route = _route()
    with pytest.raises(AttributeError):
        route.lat = route.lat  # type: ignore[misc]
    with pytest.raises(ValueError):
        route.lat[0] = 0.0
    fields = {name: getattr(route, name) for name in (
        "time", "elapsed_s", "lat", "lon", "tws_ms", "twd_deg", "twa_deg", "speed_ms", "course_deg", "tack",
        "manoeuvres", "cumulative_m", "great_circle_m", "tack_time_s", "gybe_time_s")}
    Route(**fields)
    for name, bad in (("lat", route.lat[:-1]), ("tack", np.array([1, 1, 1, 1])),
                      ("manoeuvres", np.array(["", "spin", "", ""])), ("great_circle_m", -1.0),
                      ("elapsed_s", route.elapsed_s[::-1])):
        with pytest.raises(RouteError):
            Route(**{**fields, name: bad})
    assert issubclass(RouteError, SailoptError)


def test_compiled_segment_time_is_the_evaluators_rule():
    # The OMPL objective weighs PRM's edges with kernels.segment_time: one segment of it must
    # cost exactly what the exact evaluator (and so the search) charges for that segment.
    import numpy as np

    from sailopt.boat import robotic_sailboat_polar
    from sailopt.routing import kernels
    from sailopt.routing.evaluate import epoch_seconds, evaluate_path
    from sailopt.weather import WindField

    rng = np.random.default_rng(5)
    lat = np.linspace(44.0, 47.0, 13)
    lon = np.linspace(-8.0, -3.0, 21)
    time = np.array(["2026-01-01T00", "2026-01-01T06", "2026-01-01T12"], dtype="datetime64[ns]")
    u = rng.normal(4.0, 2.0, (3, lat.size, lon.size))
    v = rng.normal(-2.0, 2.0, (3, lat.size, lon.size))
    wind = WindField.from_arrays(lat, lon, time, u, v)
    polar = robotic_sailboat_polar()
    env = kernels.sailing_env(wind, polar)
    for _ in range(20):
        a = (rng.uniform(44.5, 46.5), rng.uniform(-7.5, -3.5))
        b = (a[0] + rng.uniform(-0.1, 0.1), a[1] + rng.uniform(-0.1, 0.1))
        depart = time[0] + np.timedelta64(int(rng.uniform(0, 10 * 3600)), "s")
        t0 = epoch_seconds(depart)
        cost = kernels.segment_time(t0, a[0], a[1] % 360.0, b[0], b[1] % 360.0, *kernels.piece_limits(wind), env)
        if not np.isfinite(cost):
            continue
        route = evaluate_path([a[0], b[0]], [a[1], b[1]], wind, polar, depart, 0.0, 0.0)  # segment_time: no manoeuvre
        # durations are differences of float64 seconds since 1970: good to ~2.4e-7 s
        assert cost == pytest.approx(route.duration_s, abs=1e-6)


def test_a_near_calm_fails_with_a_message_not_an_overflow():
    # 1e-60 m/s of wind: the polar gives a speed > 0 so small that the boat would reach the next
    # sample in 1e60 s; the leg is out of the forecast's time, and the message says so in words
    lat = np.linspace(-2.0, 8.0, 41)
    lon = np.linspace(-10.0, 0.0, 41)
    time = np.array(["2026-01-01T00", "2026-01-03T00"], dtype="datetime64[ns]")
    shape = (2, lat.size, lon.size)
    wind = WindField.from_arrays(lat, lon, time, np.zeros(shape), np.full(shape, 1e-60))
    with pytest.raises(NoRouteError) as info:
        evaluate_path([0.0, 0.0], [-6.0, -4.0], wind, robotic_sailboat_polar(), time[0], 0.0, 0.0)
    assert info.value.status == kernels.STATUS_OUT_OF_TIME
    assert "long after the forecast's end" in str(info.value)
