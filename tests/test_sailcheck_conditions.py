"""The fine-step check under sailing conditions: currents (the current triangle), limits, efficiency, motoring.

Analytic cases use a uniform wind, a uniform current and a polar of one speed ``s0`` at every TWA
above its no-go angle, on legs of constant course (a meridian, the equator): the heading is
``c + d`` with ``d = asin(-b / s0)`` (``b`` the current to the right of the course), the speed
over ground ``s0 cos d + a`` (``a`` the current along it) and the leg's time ``L / SOG``.

The error bound of those cases: the speed is the same at every step, so the explicit Euler step is
exact, and what is left is (i) the check's stop test (a leg ends when at most 1 mm is left:
<= 1e-3 m / SOG), (ii) the drift angle's bisection to ``DRIFT_TOL_RAD`` (the speed over ground
then errs by at most ``s0 * DRIFT_TOL_RAD``: ``T * s0 * DRIFT_TOL_RAD / SOG``) and (iii) rounding:
per step the position update (a few ulp of the latitude in radians, < 1e-8 m) and the clock (an
ulp of the epoch seconds), and a relative 1e-14 on the speeds (bilinear weights summing to 1 within
an ulp). :func:`_bound` is that sum.
"""

from __future__ import annotations

import dataclasses
import math
from unittest import mock

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sailopt.boat import Polar, robotic_sailboat_polar
from sailopt.errors import ArgumentError, ArgumentTypeError
from sailopt.geo import EARTH_RADIUS_M
from sailopt.routing import sailcheck
from sailopt.routing.conditions import SailingConditions
from sailopt.routing.sailcheck import (
    DRIFT_TOL_RAD,
    MAX_WAIT_S,
    ScalarCurrent,
    ScalarWind,
    sail_check,
)
from sailopt.units import KNOT_MS
from sailopt.weather import CurrentField, WindField

DEPART = np.datetime64("2026-01-01T00:00", "s")
T0 = float(DEPART.astype(np.int64))
S0_KN = 6.0
S0 = S0_KN * KNOT_MS
LAT = np.arange(-5.0, 55.01, 1.0)
LON = np.arange(-20.0, 10.01, 1.0)
TIMES = (DEPART + np.array([0, 10 * 24 * 3600]).astype("timedelta64[s]")).astype("datetime64[ns]")
ONE_DEG_M = EARTH_RADIUS_M * math.radians(1.0)

# legs of constant course, each 1 degree of a great circle: (name, lat, lon, course in degrees)
LEGS = {
    "north": ([44.0, 45.0], [-5.0, -5.0], 0.0),
    "south": ([45.0, 44.0], [-5.0, -5.0], 180.0),
    "east": ([0.0, 0.0], [-5.0, -4.0], 90.0),
    "west": ([0.0, 0.0], [-4.0, -5.0], 270.0),
}
# currents relative to the course: (along a, to the right b), m/s
CURRENTS = {
    "head": (-0.8, 0.0),
    "following": (0.8, 0.0),
    "cross to starboard": (0.0, 1.2),
    "cross to port": (0.0, -1.2),
    "oblique head": (-0.5, 0.9),
    "oblique following": (0.6, -0.7),
}


def _shape(n_t: int = 2) -> tuple[int, int, int]:
    return (n_t, LAT.size, LON.size)


def _wind(u: float, v: float, **extra: float) -> WindField:
    """A steady uniform wind (m/s); ``extra`` gives uniform ``gust`` (m/s) or ``wave_height`` (m)."""
    arrays = {name: np.full(_shape(), value) for name, value in extra.items()}
    return WindField.from_arrays(LAT, LON, TIMES, np.full(_shape(), u), np.full(_shape(), v), **arrays)


def _current(cu: float, cv: float, **meta) -> CurrentField:
    """A steady uniform current (m/s, flowing towards)."""
    return CurrentField.from_arrays(LAT, LON, TIMES, np.full(_shape(), cu), np.full(_shape(), cv), **meta)


def _components(course_deg: float, along: float, right: float) -> tuple[float, float]:
    """East/north components of a current ``along`` the course and ``right`` of it (m/s)."""
    c = math.radians(course_deg)
    return along * math.sin(c) + right * math.cos(c), along * math.cos(c) - right * math.sin(c)


def _beam_wind(course_deg: float, speed: float = 10.0) -> WindField:
    """A wind from 90 degrees left of the course (port beam), m/s."""
    frm = math.radians(course_deg - 90.0)
    return _wind(-speed * math.sin(frm), -speed * math.cos(frm))


def _constant_polar(s0_kn: float = S0_KN, no_go_deg: float = 40.0) -> Polar:
    """``s0_kn`` at every TWS (0 included) and every TWA from ``no_go_deg``; 0 inside the no-go zone.

    Its rows from 70 to 110 degrees are all in the reaching band of the efficiency factors.
    """
    tws = np.array([0.0, 10.0, 60.0])
    twa = np.array([no_go_deg, 60.0, 70.0, 90.0, 110.0, 120.0, 180.0])
    return Polar(tws_kn=tws, twa_deg=twa, bsp_kn=np.full((twa.size, tws.size), s0_kn), name="constant")


def _calm_polar(s0_kn: float = S0_KN) -> Polar:
    """0 in a calm, rising linearly to ``s0_kn`` at 6 kn of wind and flat beyond, from 40 degrees."""
    tws = np.array([0.0, 6.0, 60.0])
    twa = np.array([40.0, 180.0])
    return Polar(tws_kn=tws, twa_deg=twa, bsp_kn=np.tile([0.0, s0_kn, s0_kn], (2, 1)), name="calm")


def _bound(check, sog: float, s0: float = S0) -> float:
    """Largest departure of ``check.duration_s`` from ``L / sog`` allowed in a uniform case (see the notes)."""
    t = check.duration_s
    clock = float(np.spacing(T0 + t))
    return 1e-3 / sog + t * s0 * DRIFT_TOL_RAD / sog + check.steps * (1e-8 / sog + clock) + 1e-14 * t


# ---------------------------------------------------------------------- the current triangle


@pytest.mark.parametrize("leg", list(LEGS))
@pytest.mark.parametrize("current", list(CURRENTS))
def test_uniform_current_gives_the_closed_form_heading_and_time(leg, current):
    lat, lon, course = LEGS[leg]
    a, b = CURRENTS[current]
    cu, cv = _components(course, a, b)
    check = sail_check(lat, lon, _beam_wind(course), _constant_polar(), DEPART,
                       conditions=SailingConditions(currents=_current(cu, cv)))
    d = math.asin(-b / S0)
    sog = S0 * math.cos(d) + a
    assert check.sailable, check.reason
    assert check.reason == "sailed" and check.limit is None and check.motor_s == 0.0
    assert abs(check.duration_s - ONE_DEG_M / sog) <= _bound(check, sog)
    assert check.tacks == check.gybes == 0 and check.stalled_s == 0.0
    track = check.track
    heading = math.degrees(math.radians(course) + d) % 360.0
    np.testing.assert_allclose(np.degrees(np.angle(np.exp(1j * np.radians(track["heading_deg"] - heading)))), 0.0,
                               atol=math.degrees(DRIFT_TOL_RAD))
    np.testing.assert_allclose(track["stw_ms"], S0, rtol=1e-14)
    np.testing.assert_allclose(track["sog_ms"], sog, rtol=1e-9)
    np.testing.assert_array_equal(track["speed_ms"], track["sog_ms"])
    np.testing.assert_allclose(track["current_ms"], math.hypot(a, b), rtol=1e-14)


def test_the_cross_current_makes_the_boat_steer_into_it():
    # flowing east across a northward leg: steer west of north, by asin(1.2 / s0) = 22.9 degrees
    lat, lon, course = LEGS["north"]
    check = sail_check(lat, lon, _beam_wind(course), _constant_polar(), DEPART,
                       conditions=SailingConditions(currents=_current(1.2, 0.0)))
    assert check.track["heading_deg"][0] == pytest.approx(360.0 - math.degrees(math.asin(1.2 / S0)), abs=1e-8)
    assert 337.0 < check.track["heading_deg"][0] < 337.2


def test_a_current_stronger_than_the_boat_across_the_leg_is_unsailable():
    lat, lon, course = LEGS["north"]
    check = sail_check(lat, lon, _beam_wind(course), _constant_polar(), DEPART,
                       conditions=SailingConditions(currents=_current(S0 + 0.5, 0.0)))
    assert not check.sailable and check.limit is None
    assert "current" in check.reason and "too strong" in check.reason and "no heading" in check.reason
    assert "leg 0" in check.reason and "for longer than the check waits" in check.reason
    assert check.first_stall_leg == 0 and check.stalled_s > MAX_WAIT_S
    assert np.all(check.track["lat"] == 44.0)  # it made no way at all


def test_a_head_current_faster_than_the_boat_is_unsailable():
    lat, lon, course = LEGS["east"]
    cu, cv = _components(course, -(S0 + 0.3), 0.0)
    check = sail_check(lat, lon, _beam_wind(course), _constant_polar(), DEPART,
                       conditions=SailingConditions(currents=_current(cu, cv)))
    assert not check.sailable
    assert "current" in check.reason and "too strong" in check.reason and "speed over ground -0.30 m/s" in check.reason
    assert np.all(check.track["lon"] == -5.0) and np.all(check.track["sog_ms"] < 0)


def test_a_current_just_weaker_than_the_boat_across_the_leg_is_sailable():
    # b = 0.99 s0: d = -81.9 degrees, SOG = s0 cos d = 0.141 s0 (the scan reaches far out)
    lat, lon = [44.0, 44.1], [-5.0, -5.0]
    b = 0.99 * S0
    check = sail_check(lat, lon, _wind(0.0, -10.0), _constant_polar(no_go_deg=30.0), DEPART,
                       conditions=SailingConditions(currents=_current(b, 0.0)))
    sog = S0 * math.cos(math.asin(-0.99))
    assert check.sailable, check.reason
    assert abs(check.duration_s - 0.1 * ONE_DEG_M / sog) <= _bound(check, sog)
    assert check.track["heading_deg"][0] == pytest.approx(360.0 - math.degrees(math.asin(0.99)), abs=1e-8)


@pytest.mark.parametrize(("along", "right"), [(0.0, 0.9), (0.0, -0.9), (0.7, 0.5), (-0.6, -0.8)])
def test_the_polar_is_read_at_the_heading_in_the_wind_over_the_water(along, right):
    # speed proportional to the TWA (s0 at 90 degrees), wind 10 m/s from the east, northward leg: the
    # heading h solves s(TWA(h)) sin h + b = 0 with TWA(h) = twd_w - h and twd_w the direction of the
    # wind minus the current; solved here by Brent's method on the same equation
    from scipy.optimize import brentq

    tws = np.array([0.0, 60.0])
    twa = np.array([40.0, 90.0, 180.0])
    polar = Polar(tws_kn=tws, twa_deg=twa, bsp_kn=S0_KN * np.tile(twa[:, None] / 90.0, (1, 2)), name="by angle")
    lat, lon = [44.0, 44.5], [-5.0, -5.0]
    cu, cv = right, along  # course north: east is to the right
    check = sail_check(lat, lon, _wind(-10.0, 0.0), polar, DEPART, conditions=SailingConditions(currents=_current(cu, cv)))
    twd_w = math.atan2(10.0 + cu, cv)  # from where the wind over the water (-10 - cu, -cv) comes

    def stw(h: float) -> float:
        return S0 * abs(math.degrees(math.remainder(twd_w - h, 2 * math.pi))) / 90.0

    h = brentq(lambda h: stw(h) * math.sin(h) + right, -math.radians(45.0), math.radians(45.0), xtol=1e-14)
    sog = stw(h) * math.cos(h) + along
    assert check.sailable, check.reason
    assert check.track["heading_deg"][0] == pytest.approx(math.degrees(h) % 360.0, abs=1e-7)
    np.testing.assert_allclose(check.track["stw_ms"], stw(h), rtol=1e-9)
    np.testing.assert_allclose(check.track["twd_deg"], math.degrees(twd_w), atol=1e-9)
    assert abs(check.duration_s - 0.5 * ONE_DEG_M / sog) <= _bound(check, sog, 2.0 * S0)
    # read at the course instead, the speed would differ by a tenth or more
    assert abs(stw(0.0) - stw(h)) > 0.1 * S0 * abs(right)


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(u=st.floats(-12.0, 12.0), v=st.floats(-12.0, 12.0), cu=st.floats(-1.5, 1.5), cv=st.floats(-1.5, 1.5),
       tack=st.sampled_from([0.0, 60.0]))
def test_a_current_mirrored_across_the_course_mirrors_the_heading_and_keeps_the_time(u, v, cu, cv, tack):
    # northward leg; mirroring across the meridian flips the east components of wind and current
    # (a short leg, 60 s steps and a short wait keep the slow examples, nearly stalled, cheap: the
    # property is step by step)
    lat, lon = [44.0, 44.03], [-5.0, -5.0]
    polar = robotic_sailboat_polar()
    with mock.patch.object(sailcheck, "MAX_WAIT_S", 900.0):
        runs = [sail_check(lat, lon, _wind(su * u, v), polar, DEPART, tack_time_s=tack, step_s=60.0,
                           conditions=SailingConditions(currents=_current(su * cu, cv))) for su in (1.0, -1.0)]
    a, b = runs
    assert a.sailable == b.sailable and a.steps == b.steps and a.tacks == b.tacks
    assert a.duration_s == pytest.approx(b.duration_s, rel=1e-12)
    mirrored = (360.0 - b.track["heading_deg"]) % 360.0
    gap = np.degrees(np.angle(np.exp(1j * np.radians(a.track["heading_deg"] - mirrored))))
    np.testing.assert_allclose(gap, 0.0, atol=1e-9)
    np.testing.assert_allclose(a.track["sog_ms"], b.track["sog_ms"], rtol=1e-12, atol=1e-15)


# ---------------------------------------------------------------------- still water is today's check


def _smooth_wind(seed: int) -> WindField:
    """A wind varying in space and time (m/s) around the Bay of Biscay, from ``seed``."""
    rng = np.random.default_rng(seed)
    lat, lon = np.arange(43.0, 47.01, 0.25), np.arange(-8.0, -2.99, 0.25)
    hours = np.arange(0, 73, 6)
    h, la, lo = np.meshgrid(hours, lat, lon, indexing="ij")
    k = rng.uniform(0.2, 1.0, 6)
    u = 6 * np.sin(k[0] * la + k[1] * h / 6) + rng.uniform(-4, 4)
    v = 6 * np.cos(k[2] * lo + k[3] * h / 6) + rng.uniform(-4, 4) + k[4] * (la - 45)
    times = (DEPART + (hours * 3600).astype("timedelta64[s]")).astype("datetime64[ns]")
    return WindField.from_arrays(lat, lon, times, u, v)


def _same(a, b) -> bool:
    """Whether two checks are equal field by field, the floats bit for bit."""
    for f in dataclasses.fields(a):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if f.name == "track":
            if x.keys() != y.keys() or not all(np.array_equal(x[k], y[k]) for k in x):
                return False
        elif isinstance(x, np.ndarray):
            if not np.array_equal(x, y, equal_nan=True):
                return False
        elif x != y:
            return False
    return True


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2**16), n=st.integers(2, 4), data=st.data(),
       kind=st.sampled_from(["zero", "zero held, off the route's area", "all NaN as zero"]),
       tack=st.sampled_from([0.0, 45.0]))
def test_a_zero_current_is_still_water_bit_for_bit(seed, n, data, kind, tack):
    wind = _smooth_wind(seed)
    lat = data.draw(st.lists(st.floats(44.0, 46.0), min_size=n, max_size=n))
    lon = data.draw(st.lists(st.floats(-7.0, -4.0), min_size=n, max_size=n))
    # keep legs short (at most ~0.3 degrees) so that an example sails in a fraction of a second
    lat = [lat[0] + 0.3 * math.tanh(x - lat[0]) for x in lat]
    lon = [lon[0] + 0.3 * math.tanh(x - lon[0]) for x in lon]
    if kind == "zero":
        currents = CurrentField.from_arrays([40.0, 50.0], [-10.0, 0.0], TIMES, np.zeros((2, 2, 2)), np.zeros((2, 2, 2)))
    elif kind == "zero held, off the route's area":  # one snapshot a day before, far away: off the grid
        currents = CurrentField.from_arrays([10.0, 11.0], [-30.0, -29.0], [TIMES[0] - np.timedelta64(1, "D")],
                                            np.zeros((1, 2, 2)), np.zeros((1, 2, 2)), hold=True, nan_as_zero=True)
    else:
        currents = CurrentField.from_arrays([40.0, 50.0], [-10.0, 0.0], TIMES, np.full((2, 2, 2), np.nan),
                                            np.full((2, 2, 2), np.nan), nan_as_zero=True)
    polar = robotic_sailboat_polar()
    still = sail_check(lat, lon, wind, polar, DEPART, tack_time_s=tack, gybe_time_s=tack)
    zero = sail_check(lat, lon, wind, polar, DEPART, tack_time_s=tack, gybe_time_s=tack,
                      conditions=SailingConditions(currents=currents))
    assert _same(still, zero), (still.duration_s, zero.duration_s, still.reason, zero.reason)
    assert _same(still, sail_check(lat, lon, wind, polar, DEPART, tack_time_s=tack, gybe_time_s=tack,
                                   conditions=SailingConditions()))


def test_still_water_heading_is_the_course_and_the_speeds_agree():
    lat, lon, course = LEGS["east"]
    check = sail_check(lat, lon, _beam_wind(course), _constant_polar(), DEPART)
    assert check.sailable and abs(check.duration_s - ONE_DEG_M / S0) <= _bound(check, S0)
    np.testing.assert_allclose(check.track["heading_deg"], 90.0, atol=1e-12)
    np.testing.assert_array_equal(check.track["stw_ms"], check.track["sog_ms"])
    np.testing.assert_array_equal(check.track["current_ms"], 0.0)
    assert check.motor_s == 0.0 and check.limit is None


# ---------------------------------------------------------------------- the currents' data


def test_current_lookup_follows_the_current_fields_rules():
    rng = np.random.default_rng(7)
    lat, lon = np.arange(40.0, 42.01, 0.5), np.arange(-6.0, -3.99, 0.5)
    hours = np.array([0, 3, 9])
    times = (DEPART + (hours * 3600).astype("timedelta64[s]")).astype("datetime64[ns]")
    u = rng.normal(0, 0.5, (3, lat.size, lon.size))
    v = rng.normal(0, 0.5, (3, lat.size, lon.size))
    u[:, 2, 2] = v[:, 2, 2] = np.nan  # land at (41, -5), every step
    for hold in (False, True):
        for fill in (False, True):
            field = CurrentField.from_arrays(lat, lon, times, u, v, hold=hold, nan_as_zero=fill)
            scalar = ScalarCurrent(field)
            for _ in range(300):
                t = T0 + rng.uniform(-3, 12) * 3600
                p_lat, p_lon = rng.uniform(39.5, 42.5), rng.uniform(-6.5, -3.5)
                cu, cv, problem = scalar.at(t, p_lat, p_lon)
                sample = field.sample(t, p_lat, p_lon, mask=True)
                off_grid = not bool(field.contains(times[0], p_lat, p_lon))
                in_time = hold or T0 <= t <= T0 + 9 * 3600
                if not in_time:
                    assert "time span" in problem and (cu, cv) == (0.0, 0.0)
                elif fill and off_grid:
                    assert (cu, cv, problem) == (0.0, 0.0, "")
                elif np.isfinite(sample.u):
                    assert problem == ""
                    assert (cu, cv) == pytest.approx((float(sample.u), float(sample.v)), abs=1e-12)
                else:
                    assert not fill
                    assert ("off the currents' grid" if off_grid else "without data") in problem


def test_a_leg_across_a_gap_in_the_currents_is_unsailable_unless_gaps_are_still_water():
    # 0.5 m/s flowing north, no data at (45 N, 5 W): the cell 44..45 N west of 5 W needs it
    lat, lon, course = [42.5, 44.5], [-5.0, -5.0], 0.0
    u = np.full(_shape(), 0.0)
    v = np.full(_shape(), 0.5)
    v[:, list(LAT).index(45.0), list(LON).index(-5.0)] = np.nan
    field = CurrentField.from_arrays(LAT, LON, TIMES, u, v)
    check = sail_check(lat, lon, _beam_wind(course), _constant_polar(), DEPART,
                       conditions=SailingConditions(currents=field))
    assert not check.sailable and "without data" in check.reason and "nan_as_zero" in check.reason
    assert 44.0 - 30.0 * (S0 + 0.5) / ONE_DEG_M <= check.track["lat"][-1] < 44.0
    filled = CurrentField.from_arrays(LAT, LON, TIMES, u, v, nan_as_zero=True)
    ok = sail_check(lat, lon, _beam_wind(course), _constant_polar(), DEPART,
                    conditions=SailingConditions(currents=filled))
    assert ok.sailable, ok.reason
    # the gap counts as zero: the current falls linearly from 0.5 m/s at 44 N to 0.25 m/s at 44.5 N,
    # T = L1 (1.5 / (s0 + 0.5) + 2 ln((s0 + 0.5) / (s0 + 0.25))) with L1 a degree of latitude. The
    # Euler steps read the speed at their start: each errs by (run^2 / 2) |d pace / dx|, in all at most
    # (largest run / 2) |1 / (s0 + 0.25) - 1 / (s0 + 0.5)| (the pace is monotone)
    exact = ONE_DEG_M * (1.5 / (S0 + 0.5) + 2.0 * math.log((S0 + 0.5) / (S0 + 0.25)))
    euler = 0.5 * 30.0 * (S0 + 0.5) * (1.0 / (S0 + 0.25) - 1.0 / (S0 + 0.5))
    assert abs(ok.duration_s - exact) <= euler + _bound(ok, S0 + 0.25)
    assert ok.duration_s <= exact  # the speed at a step's start is the step's highest


def test_a_sign_change_at_the_no_go_edge_is_not_a_root():
    # dead upwind with a weak cross current: g(d) jumps across 0 at the no-go edge (d = -40 deg), where
    # no heading balances the current; the course cannot be made good
    lat, lon = [44.0, 44.5], [-5.0, -5.0]
    check = sail_check(lat, lon, _wind(0.0, -10.0), _constant_polar(), DEPART,
                       conditions=SailingConditions(currents=_current(0.3, 0.0)))
    assert not check.sailable and "no heading" in check.reason and "too strong" in check.reason
    # with the engine (motoring in the no-go zone) it is a plain current triangle at the motor's speed
    sm = 4.0 * KNOT_MS
    motor = sail_check(lat, lon, _wind(0.0, -10.0), _constant_polar(), DEPART,
                       conditions=SailingConditions(currents=_current(0.3, 0.0), motor_below_kn=1.0, motor_speed_kn=4.0))
    sog = sm * math.cos(math.asin(-0.3 / sm))
    assert motor.sailable and abs(motor.duration_s - 0.5 * ONE_DEG_M / sog) <= _bound(motor, sog, sm)


def test_currents_off_their_time_span_need_hold():
    lat, lon, course = LEGS["north"]
    snapshot = CurrentField.from_arrays(LAT, LON, [TIMES[0] + np.timedelta64(2, "D")], np.zeros(_shape(1)),
                                        np.full(_shape(1), 0.8))
    check = sail_check(lat, lon, _beam_wind(course), _constant_polar(), DEPART,
                       conditions=SailingConditions(currents=snapshot))
    assert not check.sailable and "time span" in check.reason and check.steps == 0
    held = dataclasses.replace(snapshot, hold=True)
    check = sail_check(lat, lon, _beam_wind(course), _constant_polar(), DEPART,
                       conditions=SailingConditions(currents=held))
    assert check.sailable and abs(check.duration_s - ONE_DEG_M / (S0 + 0.8)) <= _bound(check, S0 + 0.8)


# ---------------------------------------------------------------------- motoring and efficiency


@pytest.mark.parametrize(("along", "right"), [(0.0, 0.0), (-0.5, 0.0), (0.5, 0.0), (0.0, 0.6)])
def test_motoring_in_a_calm(along, right):
    lat, lon, course = LEGS["north"]
    motor_kn = 5.0
    polar = _calm_polar()
    cu, cv = _components(course, along, right)
    # the wind over the water is the current reversed: the polar's speed in it is below motor_below_kn
    assert float(polar.speed(math.hypot(cu, cv), math.radians(180.0))) < 2.0 * KNOT_MS
    conditions = SailingConditions(currents=_current(cu, cv), motor_below_kn=2.0, motor_speed_kn=motor_kn)
    check = sail_check(lat, lon, _wind(0.0, 0.0), polar, DEPART, conditions=conditions)
    sm = motor_kn * KNOT_MS
    sog = sm * math.cos(math.asin(-right / sm)) + along
    assert check.sailable, check.reason
    assert abs(check.duration_s - ONE_DEG_M / sog) <= _bound(check, sog, sm)
    assert abs(check.motor_s - check.duration_s) <= check.steps * float(np.spacing(T0 + check.duration_s))
    np.testing.assert_allclose(check.track["stw_ms"], sm, rtol=1e-14)
    if along == right == 0.0:
        without = sail_check(lat, lon, _wind(0.0, 0.0), polar, DEPART)
        assert not without.sailable and without.motor_s == 0.0 and "calm" in without.reason


def test_motoring_only_the_leg_in_the_no_go_zone():
    # wind from the north: leg 0 east (beam reach, sailed), leg 1 north (dead upwind, motored)
    lat, lon = [44.0, 44.0, 44.5], [-6.0, -5.5, -5.5]
    polar = _constant_polar()
    conditions = SailingConditions(motor_below_kn=1.0, motor_speed_kn=4.0)
    check = sail_check(lat, lon, _wind(0.0, -10.0), polar, DEPART, conditions=conditions)
    assert check.sailable, check.reason
    assert check.motor_s == pytest.approx(check.leg_durations_s[1], abs=1e-6)
    assert check.leg_durations_s[1] == pytest.approx(0.5 * ONE_DEG_M / (4.0 * KNOT_MS), abs=1e-3)
    assert not sail_check(lat, lon, _wind(0.0, -10.0), polar, DEPART).sailable


@pytest.mark.parametrize(("factors", "scale"), [({"efficiency": 0.8}, 0.8),
                                                ({"efficiency": 0.8, "efficiency_reach": 0.9}, 0.72),
                                                ({"efficiency_upwind": 0.5, "efficiency_downwind": 0.7}, 1.0)])
def test_efficiency_scales_the_time(factors, scale):
    # a beam reach: the reaching factor applies, the upwind and downwind ones do not
    lat, lon, course = LEGS["north"]
    check = sail_check(lat, lon, _beam_wind(course), _constant_polar(), DEPART,
                       conditions=SailingConditions(**factors))
    still = sail_check(lat, lon, _beam_wind(course), _constant_polar(), DEPART)
    sog = scale * S0
    assert check.sailable
    assert abs(check.duration_s - ONE_DEG_M / sog) <= _bound(check, sog)
    assert abs(check.duration_s - still.duration_s / scale) <= _bound(check, sog) + _bound(still, S0) / scale


# ---------------------------------------------------------------------- limits


def test_max_tws_below_the_forecast_wind_is_unsailable_and_named():
    lat, lon, course = LEGS["north"]
    check = sail_check(lat, lon, _beam_wind(course, 10.0), _constant_polar(), DEPART,
                       conditions=SailingConditions(max_tws_kn=15.0))
    assert not check.sailable and check.limit == "max_tws_kn"
    assert check.reason.startswith("max_tws_kn: ") and "19.4 kn > 15 kn" in check.reason
    assert "(44.0000, -5.0000)" in check.reason and check.steps == 0 and check.first_stall_leg == 0
    assert sail_check(lat, lon, _beam_wind(course, 10.0), _constant_polar(), DEPART,
                      conditions=SailingConditions(max_tws_kn=20.0)).sailable


def test_max_tws_reads_the_wind_over_the_water():
    # 10 m/s (19.4 kn) from the north over a current flowing south at 1 m/s: 9 m/s (17.5 kn) over the water
    lat, lon = [44.0, 44.0], [-5.0, -4.5]
    wind = _wind(0.0, -10.0)
    limits = SailingConditions(max_tws_kn=18.0)
    assert not sail_check(lat, lon, wind, _constant_polar(), DEPART, conditions=limits).sailable
    check = sail_check(lat, lon, wind, _constant_polar(), DEPART, conditions=limits.replace(currents=_current(0.0, -1.0)))
    assert check.sailable, check.reason
    np.testing.assert_allclose(check.track["tws_ms"], 9.0, rtol=1e-12)
    np.testing.assert_allclose(check.track["twd_deg"], 0.0, atol=1e-9)


def test_a_limit_met_on_the_way_stops_the_check_there():
    # the wind rises from 8 m/s to 16 m/s over 12 h; the limit (25 kn = 12.86 m/s) is met at 7.3 h
    lat, lon = [44.0, 46.0], [-5.0, -5.0]
    u = np.zeros(_shape(3))
    v = np.zeros(_shape(3))
    u[0], u[1], u[2] = -8.0, -16.0, -16.0
    times = (DEPART + np.array([0, 12 * 3600, 48 * 3600]).astype("timedelta64[s]")).astype("datetime64[ns]")
    wind = WindField.from_arrays(LAT, LON, times, u, v)
    check = sail_check(lat, lon, wind, _constant_polar(), DEPART, conditions=SailingConditions(max_tws_kn=25.0))
    assert not check.sailable and check.limit == "max_tws_kn"
    met_s = 12.0 * 3600.0 * (25.0 * KNOT_MS - 8.0) / 8.0
    assert 0.0 <= check.duration_s - met_s < 30.0  # the first step after it
    last = check.track["time_s"][-1] - T0  # the step before: still within the limit
    assert last == check.duration_s - 30.0 and check.track["tws_ms"][-1] <= 25.0 * KNOT_MS
    assert check.track["lat"][-1] == pytest.approx(44.0 + last * S0 / ONE_DEG_M, abs=1e-9)


def test_max_lat_below_a_waypoint_is_unsailable_and_named():
    lat, lon = [44.0, 45.0, 44.0], [-5.0, -5.0, -4.0]
    wind = _wind(-10.0, 0.0)
    check = sail_check(lat, lon, wind, _constant_polar(), DEPART, conditions=SailingConditions(max_lat=44.5))
    assert not check.sailable and check.limit == "max_lat" and check.first_stall_leg == 0
    assert check.reason.startswith("max_lat: latitude 44.50") and "> 44.5 deg" in check.reason
    assert check.track["lat"][-1] <= 44.5 < check.track["lat"][-1] + 30.0 * S0 / ONE_DEG_M + 1e-9  # the next step
    # just below the waypoint: no step is there, the arrival is checked
    check = sail_check(lat, lon, wind, _constant_polar(), DEPART, conditions=SailingConditions(max_lat=45.0 - 1e-7))
    assert check.limit == "max_lat" and "at waypoint 1 (45.0000, -5.0000)" in check.reason
    assert check.leg_durations_s[0] == pytest.approx(ONE_DEG_M / S0, rel=1e-9)
    assert sail_check(lat, lon, wind, _constant_polar(), DEPART, conditions=SailingConditions(max_lat=45.0)).sailable


def test_min_lat_above_the_route_is_unsailable_and_named():
    lat, lon, course = LEGS["south"]
    check = sail_check(lat, lon, _beam_wind(course), _constant_polar(), DEPART,
                       conditions=SailingConditions(min_lat=44.25, max_lat=50.0))
    assert not check.sailable and check.limit == "min_lat" and "< 44.25 deg" in check.reason


def test_gust_and_wave_limits():
    lat, lon, _course = LEGS["north"]
    wind = WindField.from_arrays(LAT, LON, TIMES, np.full(_shape(), -8.0), np.zeros(_shape()),
                                 gust=np.full(_shape(), 14.0), wave_height=np.full(_shape(), 2.5))
    polar = _constant_polar()
    gusty = sail_check(lat, lon, wind, polar, DEPART, conditions=SailingConditions(max_gust_kn=25.0))
    assert gusty.limit == "max_gust_kn" and "gusts 27.2 kn > 25 kn" in gusty.reason
    assert sail_check(lat, lon, wind, polar, DEPART, conditions=SailingConditions(max_gust_kn=28.0)).sailable
    rough = sail_check(lat, lon, wind, polar, DEPART, conditions=SailingConditions(max_wave_m=2.0))
    assert rough.limit == "max_wave_m" and "2.50 m > 2 m" in rough.reason
    assert sail_check(lat, lon, wind, polar, DEPART, conditions=SailingConditions(max_wave_m=3.0)).sailable
    # missing gusts and waves (NaN) break no limit
    blank = dataclasses.replace(wind, gust=np.full(_shape(), np.nan), wave_height=np.full(_shape(), np.nan))
    assert sail_check(lat, lon, blank, polar, DEPART,
                      conditions=SailingConditions(max_gust_kn=1.0, max_wave_m=0.1)).sailable
    with pytest.raises(ArgumentError, match="max_gust_kn needs gusts"):
        sail_check(lat, lon, _wind(-8.0, 0.0), polar, DEPART, conditions=SailingConditions(max_gust_kn=25.0))


@settings(max_examples=200, deadline=None)
@given(st.floats(0, 10 * 24 * 3600), st.floats(-5.0, 55.0), st.floats(-25.0, 15.0))
def test_the_checks_gusts_and_waves_are_the_forecasts(t, lat, lon):
    rng = np.random.default_rng(5)
    gust = rng.uniform(0, 30, _shape())
    wave = rng.uniform(0, 8, _shape())
    wave[:, 10:12, 5:7] = np.nan  # land
    wind = WindField.from_arrays(LAT, LON, TIMES, np.zeros(_shape()), np.zeros(_shape()), gust=gust, wave_height=wave)
    scalar = ScalarWind(wind, extra=(wind.gust, wind.wave_height))
    at = scalar.locate(T0 + t, lat, lon)
    sample = wind.sample_extra(T0 + t, lat, lon, mask=True)
    if not bool(sample.inside):
        assert at is None
        return
    for index, expected in ((2, float(sample.gust)), (3, float(sample.wave_height))):
        got = scalar.value(at, index)
        assert math.isnan(got) == math.isnan(expected)
        if not math.isnan(expected):
            assert got == pytest.approx(expected, abs=1e-9)


def test_bad_conditions_are_refused():
    lat, lon, _course = LEGS["north"]
    with pytest.raises(ArgumentTypeError, match="SailingConditions or None"):
        sail_check(lat, lon, _wind(-8.0, 0.0), _constant_polar(), DEPART, conditions={"max_tws_kn": 20})


# ---------------------------------------------------------------------- real currents


def _trapezoid(y: np.ndarray, x: np.ndarray) -> float:
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(x)))


def test_the_gulf_stream_speeds_a_leg_with_it_and_slows_one_against_it(shared_data):
    from sailopt.weather import open_currents

    folder = shared_data / "currents" / "duacs-global-geostrophic"
    if not folder.is_dir():
        pytest.skip(f"{folder} not found")
    currents = open_currents(folder, hold=True)
    # along 79.875 W, 27.5..30 N: the Florida Current, 1.3-1.4 m/s flowing north, all in the data
    wind = WindField.uniform(8.0, 90.0, lat_range=(20, 40), lon_range=(270, 300), resolution_deg=0.5,
                             time_range=(np.datetime64("2019-02-20"), np.datetime64("2019-03-10")))
    polar = _constant_polar()
    depart = np.datetime64("2019-02-23T00:00", "s")
    conditions = SailingConditions(currents=currents)
    times = {}
    for name, lat in (("with", [27.5, 30.0]), ("against", [30.0, 27.5])):
        lon = [-79.875, -79.875]
        still = sail_check(lat, lon, wind, polar, depart)
        check = sail_check(lat, lon, wind, polar, depart, conditions=conditions)
        assert still.sailable and check.sailable, check.reason
        times[name] = (still.duration_s, check.duration_s)
        # the check's time against a quadrature of the same physics on the array sampler
        q_lat = np.linspace(min(lat), max(lat), 2001)
        sample = currents.sample(currents.time[0], q_lat, -79.875)
        sign = 1.0 if lat[1] > lat[0] else -1.0
        sog = np.sqrt(S0**2 - sample.u**2) + sign * sample.v
        pace = 1.0 / sog
        quad = _trapezoid(pace, q_lat) * ONE_DEG_M
        # first-order Euler on a pace varying along the leg: each step errs by (run^2 / 2) d(pace)/dx,
        # summing to at most (largest run / 2) x the total variation of the pace, plus the trapezoid's error
        run = float(np.max(check.track["sog_ms"])) * 30.0
        euler = 0.5 * run * float(np.sum(np.abs(np.diff(pace))))
        trapezoid = abs(quad - _trapezoid(pace[::2], q_lat[::2]) * ONE_DEG_M)
        assert abs(check.duration_s - quad) <= euler + trapezoid + _bound(check, float(sog.min()))
    with_still, with_current = times["with"]
    against_still, against_current = times["against"]
    assert with_still == pytest.approx(against_still, rel=1e-9)
    assert with_current < 0.75 * with_still and against_current > 1.5 * against_still


def test_the_check_uses_none_of_the_routers_cost_code():
    import subprocess
    import sys

    code = (
        "import sys, numpy as np\n"
        "from sailopt.boat import robotic_sailboat_polar\n"
        "from sailopt.routing.conditions import SailingConditions\n"
        "from sailopt.routing.sailcheck import sail_check\n"
        "from sailopt.weather import CurrentField, WindField\n"
        "t = np.array(['2026-01-01', '2026-01-03'], dtype='datetime64[ns]')\n"
        "wind = WindField.uniform(8.0, 90.0, lat_range=(40, 50), lon_range=(350, 360), resolution_deg=1.0)\n"
        "c = CurrentField.from_arrays([40.0, 50.0], [-10.0, 0.0], t, np.full((2, 2, 2), 0.3), np.zeros((2, 2, 2)))\n"
        "check = sail_check([44.0, 44.1], [-5.0, -5.0], wind, robotic_sailboat_polar(), t[0],\n"
        "                   conditions=SailingConditions(currents=c, max_tws_kn=30.0, motor_below_kn=1.0,\n"
        "                                                motor_speed_kn=4.0, efficiency=0.9))\n"
        "assert check.sailable, check.reason\n"
        "used = sorted(m for m in sys.modules if m.split('.')[-1] in ('kernels', 'evaluate', 'search', 'refine'))\n"
        "print(','.join(used))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "", out.stdout
