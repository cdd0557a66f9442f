"""The route physics (pieces bounded in length and time) against analytic answers and the independent fine-step check."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sailopt.boat import Polar, robotic_sailboat_polar
from sailopt.errors import NoRouteError
from sailopt.geo import distance_m
from sailopt.routing import kernels
from sailopt.routing.evaluate import evaluate_path
from sailopt.routing.planner import plan_route
from sailopt.routing.sailcheck import ScalarPolar, ScalarWind, sail_check
from sailopt.weather import WindField, open_forecast

DEPART = np.datetime64("2026-01-01T00:00", "s")
LAT = np.linspace(40.0, 50.0, 41)
LON = np.linspace(-10.0, 0.0, 41)


def _field(hours, u_of_t, v_of_t) -> WindField:
    """A spatially uniform wind with the components ``u_of_t(h)``, ``v_of_t(h)`` (m/s) at the given hours."""
    times = DEPART + (np.asarray(hours) * 3600).astype("timedelta64[s]")
    shape = (len(hours), LAT.size, LON.size)
    u = np.broadcast_to(np.array([u_of_t(h) for h in hours])[:, None, None], shape)
    v = np.broadcast_to(np.array([v_of_t(h) for h in hours])[:, None, None], shape)
    return WindField.from_arrays(LAT, LON, times.astype("datetime64[ns]"), u, v)


def _linear_polar(k: float = 0.5) -> Polar:
    """Boat speed ``k`` x TWS at every TWA from 40° (no-go below)."""
    tws = np.array([0.0, 10.0, 20.0, 40.0])
    twa = np.array([40.0, 90.0, 180.0])
    return Polar(tws_kn=tws, twa_deg=twa, bsp_kn=k * np.tile(tws, (twa.size, 1)), name="linear")


def test_steady_wind_leg_is_length_over_speed():
    polar = robotic_sailboat_polar()
    wind = _field([0, 24], lambda h: -6.0, lambda h: 0.0)  # from the east
    lat, lon = np.array([44.0, 45.0]), np.array([-5.0, -5.0])  # due north: TWA +90 all along
    route = evaluate_path(lat, lon, wind, polar, DEPART, 0.0, 0.0)
    speed = float(polar.speed(6.0, math.radians(90.0)))
    assert route.duration_s == pytest.approx(float(distance_m(44.0, -5.0, 45.0, -5.0)) / speed, rel=1e-9)


def test_wind_rising_during_a_leg_matches_the_closed_form():
    # TWS(t) = 3 + 0.5 t[h] m/s from the east, boat speed 0.5 TWS on a meridian:
    # s(T) = 0.5 (3 T + 0.25 T^2 / 3600) must equal the leg's length.
    polar = _linear_polar()
    wind = _field(np.arange(0, 49, 3), lambda h: -(3.0 + 0.5 * h), lambda h: 0.0)
    lat, lon = np.array([44.0, 45.5]), np.array([-5.0, -5.0])
    length = float(distance_m(44.0, -5.0, 45.5, -5.0))
    a, b = 0.5 * 3.0, 0.5 * 0.5 / 3600.0  # v(t) = a + b t, m/s
    exact = (-a + math.sqrt(a * a + 2.0 * b * length)) / b
    route = evaluate_path(lat, lon, wind, polar, DEPART, 0.0, 0.0)
    assert route.duration_s == pytest.approx(exact, rel=1e-4)  # second order: 6e-5 with 10 min pieces
    check = sail_check(lat, lon, wind, polar, DEPART)
    assert check.sailable and check.duration_s == pytest.approx(exact, rel=1e-3)


def test_a_leg_the_wind_heads_into_the_no_go_zone_cannot_be_sailed():
    # Course north; the wind veers from east (TWA 90°) to north (TWA 0°) within 6 h.
    polar = robotic_sailboat_polar()
    hours = np.arange(0, 25, 3)
    direction = np.minimum(90.0, 0.0 + 90.0 * np.maximum(0.0, 1.0 - hours / 6.0))
    wind = _field(hours, lambda h: -6.0 * math.sin(math.radians(float(np.interp(h, hours, direction)))),
                  lambda h: -6.0 * math.cos(math.radians(float(np.interp(h, hours, direction)))))
    lat, lon = np.array([44.0, 44.5]), np.array([-5.0, -5.0])  # ~55 km: ~10 h at ~1.5 m/s
    with pytest.raises(NoRouteError) as info:
        evaluate_path(lat, lon, wind, polar, DEPART, 0.0, 0.0)
    assert info.value.status == kernels.STATUS_NO_GO
    assert not sail_check(lat, lon, wind, polar, DEPART).sailable
    short = evaluate_path(np.array([44.0, 44.02]), lon, wind, polar, DEPART, 0.0, 0.0)  # done before the shift
    assert short.duration_s < 3 * 3600


def test_pieces_are_bounded_in_time_by_the_forecast_step():
    wind = _field(np.arange(0, 25, 3), lambda h: -6.0, lambda h: 0.0)
    piece_m, piece_s = kernels.piece_limits(wind)
    assert piece_s == pytest.approx(3 * 3600 / kernels.PIECES_PER_FORECAST_STEP)
    assert piece_m == pytest.approx(float(np.diff(LAT)[0]) * 111_200.0)
    hourly = _field(np.arange(0, 25, 1), lambda h: -6.0, lambda h: 0.0)
    assert kernels.piece_limits(hourly)[1] == pytest.approx(3600 / kernels.PIECES_PER_FORECAST_STEP)
    assert kernels.piece_limits(hourly, max_piece_m=500.0)[0] == 500.0


@settings(max_examples=200, deadline=None)
@given(st.floats(0, 24 * 3600), st.floats(40.0, 50.0), st.floats(-370.0, 370.0))
def test_the_checks_scalar_wind_is_the_forecasts(t, lat, lon):
    rng = np.random.default_rng(3)
    hours = np.arange(0, 25, 6)
    u = rng.normal(0, 5, (hours.size, LAT.size, LON.size))
    v = rng.normal(0, 5, (hours.size, LAT.size, LON.size))
    times = (DEPART + (hours * 3600).astype("timedelta64[s]")).astype("datetime64[ns]")
    wind = WindField.from_arrays(LAT, LON, times, u, v)
    t_s = float(DEPART.astype("datetime64[s]").astype(np.int64)) + t
    sample = wind.sample(t_s, lat, lon, mask=True)
    got = ScalarWind(wind).at(t_s, lat, lon)
    if not bool(sample.inside):
        assert got is None
    else:
        assert got == pytest.approx((float(sample.u), float(sample.v)), abs=1e-9)


@settings(max_examples=300, deadline=None)
@given(st.floats(0.0, 40.0), st.floats(0.0, 180.0))
def test_the_checks_scalar_polar_is_the_polars(tws, twa):
    polar = robotic_sailboat_polar()
    assert ScalarPolar(polar).speed_ms(tws, twa) == pytest.approx(float(polar.speed(tws, math.radians(twa))),
                                                                 abs=1e-12)


def test_sail_check_counts_manoeuvres_and_their_time():
    polar = robotic_sailboat_polar()
    wind = _field([0, 48], lambda h: 0.0, lambda h: -6.0)  # from the north
    lat = np.array([45.0, 45.1, 45.2])
    lon = np.array([-5.0, -4.9, -5.0])  # NE then NW: starboard... port, a tack between
    free = sail_check(lat, lon, wind, polar, DEPART)
    costly = sail_check(lat, lon, wind, polar, DEPART, tack_time_s=90.0, gybe_time_s=10.0)
    assert free.tacks == costly.tacks == 1 and costly.gybes == 0
    assert costly.duration_s - free.duration_s == pytest.approx(90.0, abs=1.0)
    route = evaluate_path(lat, lon, wind, polar, DEPART, 90.0, 10.0)
    assert route.tacks == 1 and route.duration_s == pytest.approx(costly.duration_s, rel=1e-3)


def test_default_route_is_sailable_and_its_eta_is_the_checks(repo_root):
    wind = open_forecast(repo_root / "weather_samples" / "gfs-synthetic-biscay-0p25.grb2")
    polar = robotic_sailboat_polar()
    plan = plan_route(wind, polar, [(47.3, -3.6), (43.7, -8.3)], wind.time[0], tack_time_s=60.0, gybe_time_s=40.0)
    for route in (plan.graph_route, plan.route):
        check = sail_check(route.lat, route.lon, wind, polar, route.time[0], tack_time_s=60.0, gybe_time_s=40.0)
        assert check.sailable, check.reason
        assert check.duration_s / route.duration_s == pytest.approx(1.0, abs=0.005)
    if plan.refinement is not None and plan.refinement.improved:
        stats = plan.refinement.solver_stats
        assert stats["check_refined_s"] < stats["check_graph_s"]
