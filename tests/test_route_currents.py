"""The route physics with currents, limits, efficiency and motoring, against closed forms and invariants."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sailopt.boat import Polar, robotic_sailboat_polar
from sailopt.errors import ArgumentError, NoRouteError
from sailopt.geo import distance_m
from sailopt.routing import kernels
from sailopt.routing.conditions import SailingConditions
from sailopt.routing.evaluate import evaluate_path
from sailopt.units import KNOT_MS
from sailopt.weather import CurrentField, WindField

DEPART = np.datetime64("2026-01-01T00:00", "s")
LAT = np.linspace(-2.0, 8.0, 41)
LON = np.linspace(-10.0, 0.0, 41)
HOURS = np.array([0, 240])
S0_KN = 6.0


def _times(hours=HOURS) -> np.ndarray:
    return (DEPART + (np.asarray(hours) * 3600).astype("timedelta64[s]")).astype("datetime64[ns]")


def _uniform_wind(u: float, v: float) -> WindField:
    shape = (HOURS.size, LAT.size, LON.size)
    return WindField.from_arrays(LAT, LON, _times(), np.full(shape, u), np.full(shape, v))


def _uniform_current(u: float, v: float, **meta) -> CurrentField:
    shape = (HOURS.size, LAT.size, LON.size)
    return CurrentField.from_arrays(LAT, LON, _times(), np.full(shape, u), np.full(shape, v), **meta)


def _constant_polar(speed_kn: float = S0_KN, no_go_deg: float = 30.0) -> Polar:
    """The same boat speed at every TWS above 0 and every TWA from ``no_go_deg``."""
    tws = np.array([0.0, 1.0, 40.0, 80.0])
    twa = np.array([no_go_deg, 60.0, 75.0, 90.0, 105.0, 120.0, 180.0])  # rows in each efficiency band
    bsp = np.tile([0.0, speed_kn, speed_kn, speed_kn], (twa.size, 1))
    return Polar(tws_kn=tws, twa_deg=twa, bsp_kn=bsp, name="constant")


def _triangle(course_deg: float, cu: float, cv: float, s0: float) -> tuple[float, float]:
    """Closed form for a constant polar: drift angle (rad) and speed over the ground (m/s)."""
    c = math.radians(course_deg)
    along = cu * math.sin(c) + cv * math.cos(c)
    right = cu * math.cos(c) - cv * math.sin(c)
    d = math.asin(-right / s0)
    return d, s0 * math.cos(d) + along


# A leg along the equator (course 90° all along: the great circle is the equator) and one along a
# meridian (course 0°): the current's components along and across the course are constant.
LEGS = {"equator east": ((0.0, -6.0), (0.0, -4.0), 90.0), "meridian north": ((1.0, -5.0), (3.0, -5.0), 0.0)}


@pytest.mark.parametrize("leg", list(LEGS))
@pytest.mark.parametrize(("cu", "cv", "kind"), [
    (0.0, 0.0, "still"), (-1.0, 0.0, "head"), (1.0, 0.0, "following"), (0.0, 1.2, "cross"), (0.0, -1.2, "cross"),
    (0.7, -0.9, "oblique"), (-1.5, 1.5, "oblique"),
])
def test_uniform_current_gives_the_closed_form_eta(leg, cu, cv, kind):
    (lat1, lon1), (lat2, lon2), course = LEGS[leg]
    if course == 0.0:  # rotate the case so that "head"/"following" stay along the course
        cu, cv = -cv, cu
    s0 = S0_KN * KNOT_MS
    wind = _uniform_wind(0.0, -8.0) if course == 90.0 else _uniform_wind(-8.0, 0.0)  # wind on the beam
    conditions = SailingConditions(currents=_uniform_current(cu, cv))
    route = evaluate_path([lat1, lat2], [lon1, lon2], wind, _constant_polar(), DEPART, 0.0, 0.0, conditions=conditions)
    d, sog = _triangle(course, cu, cv, s0)
    length = float(distance_m(lat1, lon1, lat2, lon2))
    assert route.duration_s == pytest.approx(length / sog, rel=1e-9)
    assert route.speed_ms[0] == pytest.approx(sog, rel=1e-9)
    assert route.stw_ms[0] == pytest.approx(s0, rel=1e-12)
    heading_off = math.remainder(math.radians(route.heading_deg[0] - course), 2 * math.pi)
    assert heading_off == pytest.approx(d, abs=1e-9)
    assert route.current_ms[0] == pytest.approx(math.hypot(cu, cv), rel=1e-9)


@pytest.mark.parametrize(("cu", "cv", "why"), [(0.0, -3.2, "across"), (-3.2, 0.0, "against")])
def test_a_current_stronger_than_the_boat_makes_the_leg_unsailable(cu, cv, why):
    # boat 6 kn = 3.09 m/s; along the equator eastward: cross current 3.2 m/s (no heading cancels
    # it) or a head current 3.2 m/s (no way made over the ground)
    wind = _uniform_wind(0.0, -8.0)
    conditions = SailingConditions(currents=_uniform_current(cu, cv))
    with pytest.raises(NoRouteError) as info:
        evaluate_path([0.0, 0.0], [-6.0, -4.0], wind, _constant_polar(), DEPART, 0.0, 0.0, conditions=conditions)
    assert info.value.status == kernels.STATUS_NO_HEADWAY
    assert "current too strong" in str(info.value)


def test_the_polar_is_read_in_the_wind_over_the_water():
    # 1 m/s of wind towards the east over water moving east at 1 m/s: no wind over the water, a calm
    polar = _constant_polar()
    conditions = SailingConditions(currents=_uniform_current(1.0, 0.0))
    with pytest.raises(NoRouteError) as info:
        evaluate_path([1.0, 2.0], [-5.0, -5.0], _uniform_wind(1.0, 0.0), polar, DEPART, 0.0, 0.0,
                      conditions=conditions)
    assert info.value.status == kernels.STATUS_CALM
    # the same current against the wind doubles the wind over the water
    route = evaluate_path([1.0, 2.0], [-5.0, -5.0], _uniform_wind(-1.0, 0.0), polar, DEPART, 0.0, 0.0,
                          conditions=conditions)
    assert route.tws_ms[0] == pytest.approx(2.0, rel=1e-12)
    assert route.twd_deg[0] == pytest.approx(90.0, abs=1e-9)  # from the east


def _beam_reach_polar() -> Polar:
    """A polar that varies with TWA and TWS (so the triangle is solved numerically)."""
    return robotic_sailboat_polar()


@settings(max_examples=40, deadline=None)
@given(cu=st.floats(-1.0, 1.0), cv=st.floats(-1.0, 1.0), wu=st.floats(-9.0, 9.0), wv=st.floats(-9.0, 9.0),
       course=st.sampled_from(["equator east", "meridian north"]))
def test_the_heading_solves_the_current_triangle(cu, cv, wu, wv, course):
    (lat1, lon1), (lat2, lon2), c_deg = LEGS[course]
    wind = _uniform_wind(wu, wv)
    conditions = SailingConditions(currents=_uniform_current(cu, cv))
    try:
        route = evaluate_path([lat1, lat2], [lon1, lon2], wind, _beam_reach_polar(), DEPART, 0.0, 0.0,
                              conditions=conditions)
    except NoRouteError:
        return
    c = math.radians(c_deg)
    h = math.radians(route.heading_deg[0])
    stw = route.stw_ms[0]
    along = cu * math.sin(c) + cv * math.cos(c)
    right = cu * math.cos(c) - cv * math.sin(c)
    assert stw * math.sin(h - c) + right == pytest.approx(0.0, abs=1e-9)
    assert route.speed_ms[0] == pytest.approx(stw * math.cos(h - c) + along, rel=1e-9)
    # the polar's own speed at the heading, in the wind over the water
    ru, rv = wu - cu, wv - cv
    twd = math.atan2(-ru, -rv)
    expected = float(_beam_reach_polar().speed(math.hypot(ru, rv), twd - h))
    assert stw == pytest.approx(expected, rel=1e-9)


@settings(max_examples=25, deadline=None)
@given(wu=st.floats(-9.0, 9.0), wv=st.floats(-9.0, 9.0), dlat=st.floats(-1.5, 1.5), dlon=st.floats(-1.5, 1.5))
def test_zero_current_is_still_water_to_the_bit(wu, wv, dlat, dlon):
    if abs(dlat) + abs(dlon) < 0.05:
        return
    wind = _uniform_wind(wu, wv)
    lat, lon = [3.0, 3.0 + dlat], [-5.0, -5.0 + dlon]
    kwargs = {"tack_time_s": 60.0, "gybe_time_s": 30.0}
    try:
        still = evaluate_path(lat, lon, wind, _beam_reach_polar(), DEPART, **kwargs)
    except NoRouteError as exc:
        with pytest.raises(NoRouteError) as info:
            evaluate_path(lat, lon, wind, _beam_reach_polar(), DEPART, **kwargs,
                          conditions=SailingConditions(currents=_uniform_current(0.0, 0.0)))
        assert info.value.status == exc.status
        return
    moving = evaluate_path(lat, lon, wind, _beam_reach_polar(), DEPART, **kwargs,
                           conditions=SailingConditions(currents=_uniform_current(0.0, 0.0)))
    assert moving.duration_s == still.duration_s
    np.testing.assert_array_equal(moving.speed_ms, still.speed_ms)


def test_mirrored_current_mirrors_the_heading_and_keeps_the_time():
    wind = _uniform_wind(0.0, -7.0)  # from the north, the leg eastward along the equator: a beam reach
    polar = _constant_polar()
    times = []
    offs = []
    for cv in (0.8, -0.8):
        route = evaluate_path([0.0, 0.0], [-6.0, -4.0], wind, polar, DEPART, 0.0, 0.0,
                              conditions=SailingConditions(currents=_uniform_current(0.3, cv)))
        times.append(route.duration_s)
        offs.append(math.remainder(math.radians(route.heading_deg[0] - 90.0), 2 * math.pi))
    assert times[0] == pytest.approx(times[1], rel=1e-12)
    assert offs[0] == pytest.approx(-offs[1], abs=1e-12)


def test_motoring_in_a_calm_takes_length_over_engine_speed_plus_current():
    calm = _uniform_wind(0.0, 0.0)
    length = float(distance_m(0.0, -6.0, 0.0, -5.0))
    conditions = SailingConditions(motor_below_kn=2.0, motor_speed_kn=5.0, currents=_uniform_current(0.5, 0.0))
    route = evaluate_path([0.0, 0.0], [-6.0, -5.0], calm, robotic_sailboat_polar(), DEPART, 0.0, 0.0,
                          conditions=conditions)
    assert route.duration_s == pytest.approx(length / (5.0 * KNOT_MS + 0.5), rel=1e-9)
    assert route.motor_total_s == pytest.approx(route.duration_s, abs=1e-6)  # times are float s since 1970
    with pytest.raises(NoRouteError):  # without the engine a calm cannot be sailed
        evaluate_path([0.0, 0.0], [-6.0, -5.0], calm, robotic_sailboat_polar(), DEPART, 0.0, 0.0)


def test_motoring_only_below_the_threshold():
    wind = _uniform_wind(0.0, -8.0)
    conditions = SailingConditions(motor_below_kn=S0_KN - 0.5, motor_speed_kn=9.0)
    route = evaluate_path([0.0, 0.0], [-6.0, -5.0], wind, _constant_polar(), DEPART, 0.0, 0.0, conditions=conditions)
    assert route.motor_total_s == 0.0  # sailing at 6 kn is not below 5.5 kn
    upwind = evaluate_path([0.0, 1.0], [-6.0, -6.0], wind, _constant_polar(), DEPART, 0.0, 0.0,
                           conditions=conditions)  # dead upwind, in the no-go zone: motor
    assert upwind.motor_total_s == pytest.approx(upwind.duration_s, abs=1e-6)
    assert upwind.speed_ms[0] == pytest.approx(9.0 * KNOT_MS, rel=1e-12)


@pytest.mark.parametrize(("factors", "expected"), [
    ({"efficiency": 0.8}, 0.8),
    ({"efficiency_reach": 0.9}, 0.9),  # a beam reach is a reach
    ({"efficiency_upwind": 0.5, "efficiency_downwind": 0.7}, 1.0),  # neither applies on a beam reach
    ({"efficiency": 0.9, "efficiency_reach": 0.5}, 0.45),
])
def test_polar_efficiency_scales_the_boat_speed(factors, expected):
    wind = _uniform_wind(0.0, -8.0)
    polar = _constant_polar()
    still = evaluate_path([0.0, 0.0], [-6.0, -5.0], wind, polar, DEPART, 0.0, 0.0)
    slow = evaluate_path([0.0, 0.0], [-6.0, -5.0], wind, polar, DEPART, 0.0, 0.0,
                         conditions=SailingConditions(**factors))
    assert slow.duration_s == pytest.approx(still.duration_s / expected, rel=1e-11)


def test_efficiency_bands_follow_the_rows_twa():
    polar = robotic_sailboat_polar()
    cond = SailingConditions(efficiency_upwind=0.5, efficiency_reach=0.75, efficiency_downwind=0.9)
    scaled = cond.boat_polar(polar)
    for row, twa in enumerate(polar.twa_deg):
        factor = 0.5 if twa < 67.5 else 0.9 if twa >= 112.5 else 0.75
        np.testing.assert_allclose(scaled.bsp_kn[row], factor * polar.bsp_kn[row], rtol=1e-15)
    assert SailingConditions().boat_polar(polar) is polar


@pytest.mark.parametrize(("limit", "value", "status"), [
    ("max_tws_kn", 12.0, kernels.STATUS_MAX_TWS),  # the wind is 8 m/s = 15.6 kn
    ("max_lat", 0.5, kernels.STATUS_MAX_LAT),
    ("min_lat", 2.5, kernels.STATUS_MIN_LAT),
])
def test_a_hard_limit_makes_the_leg_unsailable_and_is_named(limit, value, status):
    wind = _uniform_wind(-8.0, 0.0)
    with pytest.raises(NoRouteError) as info:
        evaluate_path([1.0, 2.0], [-5.0, -5.0], wind, _constant_polar(), DEPART, 0.0, 0.0,
                      conditions=SailingConditions(**{limit: value}))
    assert info.value.status == status
    assert info.value.limit == limit
    assert limit in str(info.value)


def test_limits_that_hold_change_nothing():
    wind = _uniform_wind(-8.0, 0.0)
    still = evaluate_path([1.0, 2.0], [-5.0, -5.0], wind, _constant_polar(), DEPART, 0.0, 0.0)
    held = evaluate_path([1.0, 2.0], [-5.0, -5.0], wind, _constant_polar(), DEPART, 0.0, 0.0,
                         conditions=SailingConditions(max_tws_kn=16.0, max_lat=2.5, min_lat=0.5))
    assert held.duration_s == still.duration_s


def test_the_wind_over_the_water_is_what_the_tws_limit_reads():
    # 7 m/s (13.6 kn) from the north, the water flowing north at 1 m/s: 8 m/s (15.6 kn) over the water
    wind = _uniform_wind(0.0, -7.0)
    conditions = SailingConditions(max_tws_kn=14.5, currents=_uniform_current(0.0, 1.0))
    evaluate_path([0.0, 0.0], [-6.0, -5.0], wind, _constant_polar(), DEPART, 0.0, 0.0,
                  conditions=SailingConditions(max_tws_kn=14.5))
    with pytest.raises(NoRouteError) as info:
        evaluate_path([0.0, 0.0], [-6.0, -5.0], wind, _constant_polar(), DEPART, 0.0, 0.0, conditions=conditions)
    assert info.value.limit == "max_tws_kn"


def test_currents_without_data_are_an_error_unless_taken_as_still_water():
    wind = _uniform_wind(0.0, -8.0)
    shape = (HOURS.size, LAT.size, LON.size)
    u = np.full(shape, 0.5)
    u[:, :, 20:] = np.nan  # east of -5°: no data
    gappy = CurrentField.from_arrays(LAT, LON, _times(), u, np.zeros(shape))
    with pytest.raises(NoRouteError) as info:
        evaluate_path([0.0, 0.0], [-6.0, -4.0], wind, _constant_polar(), DEPART, 0.0, 0.0,
                      conditions=SailingConditions(currents=gappy))
    assert info.value.status == kernels.STATUS_NO_CURRENT
    filled = CurrentField.from_arrays(LAT, LON, _times(), u, np.zeros(shape), nan_as_zero=True)
    route = evaluate_path([0.0, 0.0], [-6.0, -4.0], wind, _constant_polar(), DEPART, 0.0, 0.0,
                          conditions=SailingConditions(currents=filled))
    s0 = S0_KN * KNOT_MS
    # as CurrentField.sample reads it with nan_as_zero: the cells without data are zero, so 0.5 m/s
    # behind up to -5.25°, falling linearly to 0 at -5° (the cell between), still water after
    first = float(distance_m(0.0, -6.0, 0.0, -5.25))
    cell = float(distance_m(0.0, -5.25, 0.0, -5.0))
    rest = float(distance_m(0.0, -5.0, 0.0, -4.0))
    blend = cell / 0.5 * math.log((s0 + 0.5) / s0)  # integral of dx / (s0 + 0.5 (1 - x / cell))
    assert route.duration_s == pytest.approx(first / (s0 + 0.5) + blend + rest / s0, rel=1e-5)


def test_a_snapshot_of_currents_needs_hold():
    wind = _uniform_wind(0.0, -8.0)
    shape = (1, LAT.size, LON.size)
    snap = {"lat": LAT, "lon": LON, "time": _times([0]), "u": np.full(shape, 0.5), "v": np.zeros(shape)}
    with pytest.raises(NoRouteError) as info:
        evaluate_path([0.0, 0.0], [-6.0, -5.0], wind, _constant_polar(), DEPART, 0.0, 0.0,
                      conditions=SailingConditions(currents=CurrentField.from_arrays(**snap)))
    assert info.value.status == kernels.STATUS_CURRENT_TIME
    route = evaluate_path([0.0, 0.0], [-6.0, -5.0], wind, _constant_polar(), DEPART, 0.0, 0.0,
                          conditions=SailingConditions(currents=CurrentField.from_arrays(**snap, hold=True)))
    assert route.duration_s == pytest.approx(float(distance_m(0.0, -6.0, 0.0, -5.0)) / (S0_KN * KNOT_MS + 0.5),
                                             rel=1e-9)


def test_gust_and_wave_limits_need_the_data():
    wind = _uniform_wind(0.0, -8.0)
    for limit in ("max_gust_kn", "max_wave_m"):
        with pytest.raises(ArgumentError, match=limit):
            evaluate_path([0.0, 0.0], [-6.0, -5.0], wind, _constant_polar(), DEPART, 0.0, 0.0,
                          conditions=SailingConditions(**{limit: 20.0}))


@pytest.mark.parametrize("bad", [
    {"max_tws_kn": -1.0}, {"max_tws_kn": math.nan}, {"max_lat": 91.0}, {"min_lat": 10.0, "max_lat": 5.0},
    {"efficiency": 0.0}, {"efficiency_upwind": 2.5}, {"motor_below_kn": 3.0}, {"motor_speed_kn": 0.0,
                                                                              "motor_below_kn": 1.0},
    {"currents": "tides.nc"}, {"max_wave_m": True},
])
def test_bad_conditions_are_refused_by_name(bad):
    with pytest.raises(ArgumentError) as info:
        SailingConditions(**bad)
    assert any(name in str(info.value) for name in bad)


# --------------------------------------------------------------------------- whole routes


def _blob_wind(strong_ms: float) -> WindField:
    """8 m/s from the north everywhere, ``strong_ms`` inside 0.6° of (40N, 28.5W), on an open-ocean grid."""
    lat = np.arange(37.0, 43.01, 0.25)
    lon = np.arange(-33.0, -24.0 + 1e-9, 0.25)
    glat, glon = np.meshgrid(lat, lon, indexing="ij")
    speed = np.where(np.hypot(glat - 40.0, glon + 28.5) < 0.6, strong_ms, 8.0)
    shape = (HOURS.size, lat.size, lon.size)
    v = -np.broadcast_to(speed, shape)
    return WindField.from_arrays(lat, lon, _times(), np.zeros(shape), v)


def test_a_wind_limit_forces_a_detour_the_fine_step_check_confirms(sails_as_claimed):
    from sailopt.routing.planner import plan_route

    wind = _blob_wind(14.0)
    polar = robotic_sailboat_polar()
    points = [(40.0, -31.0), (40.0, -26.0)]
    free = plan_route(wind, polar, points, DEPART, nodes=600, refine=False).route
    limited = plan_route(wind, polar, points, DEPART, nodes=600, refine=False, max_tws_kn=20.0).route
    samples = wind.sample(free.time, free.lat, free.lon)
    assert np.nanmax(samples.tws) > 20.0 * KNOT_MS  # the free route goes through the blob
    # the limited one stays out of it: no fine step meets more than the limit, and it takes longer
    check = sails_as_claimed(limited, wind, polar, conditions=SailingConditions(max_tws_kn=20.0))
    assert np.max(check.track["tws_ms"]) <= 20.0 * KNOT_MS
    assert limited.duration_s > free.duration_s
    assert limited.distance_m > free.distance_m


def test_a_limit_that_closes_every_way_is_named_in_the_error():
    from sailopt.routing.planner import plan_route

    wind = _blob_wind(8.0)
    with pytest.raises(NoRouteError) as info:
        plan_route(wind, robotic_sailboat_polar(), [(40.0, -31.0), (40.0, -26.0)], DEPART, nodes=300,
                   refine=False, max_tws_kn=12.0)  # 8 m/s = 15.6 kn everywhere
    assert info.value.reason == "blocked by max_tws_kn"
    with pytest.raises(ArgumentError, match="max_lat"):
        plan_route(wind, robotic_sailboat_polar(), [(40.0, -31.0), (41.0, -26.0)], DEPART, nodes=300,
                   refine=False, max_lat=40.5)


def test_the_search_with_currents_costs_what_the_evaluator_says():
    from sailopt.routing.planner import plan_route

    lat = np.arange(37.0, 43.01, 0.25)
    lon = np.arange(-33.0, -24.0 + 1e-9, 0.25)
    glat, _ = np.meshgrid(lat, lon, indexing="ij")
    shape = (HOURS.size, lat.size, lon.size)
    jet = np.broadcast_to(1.2 * np.exp(-((glat - 40.6) / 0.3) ** 2), shape)  # an eastward jet north of the line
    currents = CurrentField.from_arrays(lat, lon, _times(), jet, np.zeros(shape))
    wind = _blob_wind(8.0)
    polar = robotic_sailboat_polar()
    conditions = SailingConditions(currents=currents)
    plan = plan_route(wind, polar, [(40.0, -31.0), (40.0, -26.0)], DEPART, nodes=600, refine=False,
                      currents=currents)
    route = plan.route
    assert route.search_duration_s == pytest.approx(route.duration_s, abs=1e-6)
    still = plan_route(wind, polar, [(40.0, -31.0), (40.0, -26.0)], DEPART, nodes=600, refine=False).route
    still_in_jet = evaluate_path(still.lat, still.lon, wind, polar, DEPART, still.tack_time_s, still.gybe_time_s,
                                 conditions=conditions)
    assert route.duration_s < still_in_jet.duration_s  # it goes looking for the jet
    assert np.max(route.lat) > 40.3


@pytest.mark.parametrize(("folder", "hold", "start", "goal", "depart", "box"), [
    ("duacs-global-geostrophic", True, (25.6, -79.95), (29.5, -80.2), "2019-02-23T00", (23.0, 31.0, -82.0, -77.0)),
    ("globcurrent-agulhas-2002/globcurrent-agulhas-2002-01-01_2002-03-31.nc", False, (-33.3, 28.3), (-34.1, 25.0),
     "2002-01-10T00", (-36.0, -32.0, 23.0, 30.0)),
], ids=["gulf-stream-duacs", "agulhas-globcurrent"])
def test_a_route_in_real_currents_uses_them_and_sails_as_claimed(shared_data, sails_as_claimed, folder, hold, start,
                                                                 goal, depart, box):
    from sailopt.routing.planner import plan_route
    from sailopt.weather import open_currents

    currents = open_currents(shared_data / "currents" / folder, hold=hold, nan_as_zero=True)
    lat = np.arange(box[0], box[1] + 1e-9, 0.25)
    lon = np.arange(box[2], box[3] + 1e-9, 0.25)
    times = (np.datetime64(depart, "s") + np.arange(0, 121, 3) * np.timedelta64(3600, "s")).astype("datetime64[ns]")
    shape = (times.size, lat.size, lon.size)
    wind = WindField.from_arrays(lat, lon, times, np.full(shape, -6.0), np.full(shape, 2.0))  # from the ESE
    polar = robotic_sailboat_polar()
    conditions = SailingConditions(currents=currents)
    aware = plan_route(wind, polar, [start, goal], depart, nodes=800, refine=False, currents=currents).route
    still = plan_route(wind, polar, [start, goal], depart, nodes=800, refine=False).route
    still_in_currents = evaluate_path(still.lat, still.lon, wind, polar, still.time[0], still.tack_time_s,
                                      still.gybe_time_s, conditions=conditions)
    assert aware.duration_s < still_in_currents.duration_s
    assert np.nanmax(aware.current_ms) > 0.5  # it meets the current (m/s)
    sails_as_claimed(aware, wind, polar, conditions=conditions)


@pytest.mark.parametrize(("grib", "field", "limit", "points"), [
    ("gfs-grib1-1p0-north-atlantic-2023031206.grb", "wave_height", "max_wave_m", [(38.0, -30.0), (40.0, -25.0)]),
    ("gfs-0p25-biscay-384h-2025112906.grb2", "gust", "max_gust_kn", [(47.3, -3.6), (45.5, -6.0)]),
], ids=["waves-gfs-grib1", "gusts-gfs-0p25"])
def test_real_wave_and_gust_limits(shared_data, grib, field, limit, points):
    from sailopt.routing.planner import plan_route
    from sailopt.routing.sailcheck import sail_check
    from sailopt.weather import open_forecast

    wind = open_forecast(shared_data / "grib" / grib)
    polar = robotic_sailboat_polar()
    free = plan_route(wind, polar, points, wind.time[0], nodes=800, refine=False).route
    track = sail_check(free.lat, free.lon, wind, polar, free.time[0]).track
    met = getattr(wind.sample_extra(track["time_s"], track["lat"], track["lon"], mask=True), field)
    worst = float(np.nanmax(met)) / (KNOT_MS if limit == "max_gust_kn" else 1.0)
    # a limit above everything the route meets leaves it sailable as it was ...
    same = evaluate_path(free.lat, free.lon, wind, polar, free.time[0], free.tack_time_s, free.gybe_time_s,
                         conditions=SailingConditions(**{limit: 1.2 * worst}))
    assert same.duration_s == free.duration_s
    with pytest.raises(NoRouteError) as info:  # ... one below its worst does not
        evaluate_path(free.lat, free.lon, wind, polar, free.time[0], free.tack_time_s, free.gybe_time_s,
                      conditions=SailingConditions(**{limit: 0.9 * worst}))
    assert info.value.limit == limit
    # half of it closes the way near the start, and the planner's error names it
    with pytest.raises(NoRouteError) as info:
        plan_route(wind, polar, points, wind.time[0], nodes=800, refine=False, **{limit: 0.5 * worst})
    assert info.value.reason == f"blocked by {limit}"


def test_a_current_does_not_carry_a_boat_that_cannot_sail():
    # dead upwind (the no-go zone) with a following current straight along the leg: the router and
    # the fine-step check both refuse to count drifting as sailing
    from sailopt.routing.sailcheck import sail_check

    wind = _uniform_wind(0.0, -8.0)  # from the north; the leg goes north
    conditions = SailingConditions(currents=_uniform_current(0.0, 1.0))
    with pytest.raises(NoRouteError) as info:
        evaluate_path([1.0, 2.0], [-5.0, -5.0], wind, _constant_polar(), DEPART, 0.0, 0.0, conditions=conditions)
    assert info.value.status == kernels.STATUS_NO_GO
    check = sail_check([1.0, 2.0], [-5.0, -5.0], wind, _constant_polar(), DEPART, conditions=conditions)
    assert not check.sailable


def test_a_leg_into_a_current_it_can_barely_stem_ends():
    # the speed over the ground falls towards zero ahead: pieces cut to the speed would shrink
    # without end (a Zeno loop); MIN_PIECE_M bounds them, and the leg ends (slow, or unsailable)
    lat = LAT
    lon = LON
    shape = (HOURS.size, lat.size, lon.size)
    s0 = S0_KN * KNOT_MS
    head = np.broadcast_to(-np.clip((lon + 6.0) / 0.5, 0.0, 1.0) * 1.02 * s0, shape)  # 0 west of -6°, > s0 east of -5.5°
    currents = CurrentField.from_arrays(lat, lon, _times(), np.array(head), np.zeros(shape))
    wind = _uniform_wind(0.0, -8.0)
    with pytest.raises(NoRouteError) as info:
        evaluate_path([0.0, 0.0], [-6.5, -5.0], wind, _constant_polar(), DEPART, 0.0, 0.0,
                      conditions=SailingConditions(currents=currents))
    assert info.value.status in (kernels.STATUS_NO_HEADWAY, kernels.STATUS_OUT_OF_TIME)


@pytest.mark.parametrize(("folder", "start", "goal"), [
    ("maracoos-hfradar/2019-01-01-hourly", (36.3, -74.6), (37.6, -73.4)),  # HF radar, 87% of cells empty
    ("pygnome-washington-coast/wa_RTOFS_global.nc", (47.2, -125.3), (48.3, -125.6)),  # RTOFS off Washington
    ("wrt-baltic-wind-current", (54.75, 13.75), (54.9, 13.25)),  # Copernicus Baltic, north of Rügen
], ids=["hf-radar-gulf-stream", "rtofs-washington", "baltic"])
def test_routes_in_every_regular_currents_folder_sail_as_claimed(shared_data, sails_as_claimed, folder, start, goal):
    from sailopt.routing.planner import plan_route
    from sailopt.weather import open_currents

    currents = open_currents(shared_data / "currents" / folder, hold=True, nan_as_zero=True)
    lat0, lat1, lon0, lon1 = currents.bounds
    lat = np.arange(math.floor(lat0) - 1.0, math.ceil(lat1) + 1.01, 0.25)
    lon = np.arange(math.floor(lon0) - 1.0, math.ceil(lon1) + 1.01, 0.25)
    depart = currents.time[0]
    times = depart + np.arange(0, 97, 3) * np.timedelta64(3600, "s")
    shape = (times.size, lat.size, lon.size)
    wind = WindField.from_arrays(lat, lon, times, np.full(shape, -5.0), np.full(shape, 3.0))
    polar = robotic_sailboat_polar()
    conditions = SailingConditions(currents=currents)
    route = plan_route(wind, polar, [start, goal], depart, nodes=300, refine=False, currents=currents).route
    assert np.nanmax(route.current_ms) > 0.01
    sails_as_claimed(route, wind, polar, conditions=conditions)
