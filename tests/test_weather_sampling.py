"""Sampling a WindField: interpolation properties, longitude conventions, domain checks, speed."""

from __future__ import annotations

import functools

import numpy as np
import pytest
from conftest import SHARED_DATA as SHARED
from hypothesis import given, settings
from hypothesis import strategies as st

from sailopt.errors import OutOfDomainError, WeatherDataError
from sailopt.units import wind_components
from sailopt.weather import WindField, WindSample, open_forecast

T0 = np.datetime64("2024-01-01T00:00", "ns")
HOUR = np.timedelta64(3600, "s")


@functools.cache
def real(name: str) -> WindField:
    path = SHARED / "grib" / name
    if not path.exists():
        pytest.skip(f"shared data not available: {path}")
    return open_forecast(path)


def grid(lat0: float, dlat: float, nlat: int, lon0: float, dlon: float, nlon: int, nt: int = 3):
    lat = lat0 + dlat * np.arange(nlat)
    lon = lon0 + dlon * np.arange(nlon)
    times = T0 + np.arange(nt) * 3 * HOUR
    return lat, lon, times


def linear_field(coef: tuple[float, float, float, float], lon0: float, global_grid: bool = False) -> WindField:
    a, b, c, d = coef
    if global_grid:
        lat, lon, times = grid(-60.0, 1.5, 81, 0.0, 2.0, 180)
    else:
        lat, lon, times = grid(-30.0, 0.5, 41, lon0, 0.75, 37)
    hours = (times - T0) / HOUR
    u = a + b * lat[None, :, None] + c * lon[None, None, :] + d * hours[:, None, None]
    v = -u + 3.0
    return WindField.from_arrays(lat, lon, times, u, v)


coefs = st.tuples(*[st.floats(-0.5, 0.5, allow_nan=False)] * 4)
unit = st.floats(0.0, 1.0, allow_nan=False)


@settings(max_examples=40, deadline=None)
@given(coefs, st.floats(0.0, 359.0), st.lists(st.tuples(unit, unit, unit, st.integers(-2, 2)), min_size=1, max_size=20))
def test_bilinear_is_exact_for_linear_fields(coef, lon0, points) -> None:
    field = linear_field(coef, lon0)
    fy, fx, ft, turns = (np.array(x) for x in zip(*points))
    lat = field.lat[0] + fy * (field.lat[-1] - field.lat[0])
    lon_on_grid = field.lon[0] + fx * (field.lon[-1] - field.lon[0])
    hours = ft * 6.0
    times = T0 + (hours * 3600e9).astype("timedelta64[ns]")
    sample = field.sample(times, lat, lon_on_grid + 360.0 * turns)  # any longitude convention
    a, b, c, d = coef
    expected = a + b * lat + c * lon_on_grid + d * hours
    np.testing.assert_allclose(sample.u, expected, atol=1e-9)
    np.testing.assert_allclose(sample.v, -expected + 3.0, atol=1e-9)
    assert sample.inside.all()


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**32 - 1), st.lists(st.tuples(unit, unit, unit), min_size=1, max_size=30))
def test_values_bounded_by_cell_corners_and_consistent(seed, points) -> None:
    rng = np.random.default_rng(seed)
    lat, lon, times = grid(40.0, 0.25, 9, 350.0, 0.25, 11, nt=4)
    u = rng.normal(0, 8, (4, 9, 11))
    v = rng.normal(0, 8, (4, 9, 11))
    field = WindField.from_arrays(lat, lon, times, u, v)
    fy, fx, ft = (np.array(x) for x in zip(*points))
    q_lat, q_lon = lat[0] + fy * (lat[-1] - lat[0]), lon[0] + fx * (lon[-1] - lon[0])
    q_t = T0 + (ft * 9 * 3600e9).astype("timedelta64[ns]")
    sample = field.sample(q_t, q_lat, q_lon)
    j = np.clip(np.searchsorted(lat, q_lat, side="right") - 1, 0, lat.size - 2)
    i = np.clip(np.searchsorted(lon, q_lon, side="right") - 1, 0, lon.size - 2)
    k = np.clip(np.searchsorted(times, q_t, side="right") - 1, 0, times.size - 2)
    for comp, values in (("u", u), ("v", v)):
        corners = np.stack([values[k + dk, j + dj, i + di] for dk in (0, 1) for dj in (0, 1) for di in (0, 1)])
        got = getattr(sample, comp)
        assert np.all(got >= corners.min(axis=0) - 1e-9) and np.all(got <= corners.max(axis=0) + 1e-9)
    np.testing.assert_allclose(sample.tws, np.hypot(sample.u, sample.v))
    assert np.all((sample.twd >= 0) & (sample.twd < 360))
    back_u, back_v = wind_components(sample.tws, sample.twd)
    np.testing.assert_allclose(back_u, sample.u, atol=1e-9)
    np.testing.assert_allclose(back_v, sample.v, atol=1e-9)


@settings(max_examples=30, deadline=None)
@given(coefs, st.lists(st.tuples(unit, unit), min_size=1, max_size=20))
def test_global_grid_is_periodic(coef, points) -> None:
    field = linear_field(coef, 0.0, global_grid=True)
    assert field.is_global and field.lon[-1] == 358.0
    fy, fw = (np.array(x) for x in zip(*points))
    lat = field.lat[0] + fy * (field.lat[-1] - field.lat[0])
    lon = 358.0 + 2.0 * fw  # between the last column and 360 = first column
    u_last = field.sample(T0, lat, 358.0).u
    u_first = field.sample(T0, lat, 0.0).u
    expected = u_last + fw * (u_first - u_last)
    for shift in (-720.0, -360.0, 0.0, 360.0):
        np.testing.assert_allclose(field.sample(T0, lat, lon + shift).u, expected, atol=1e-9)


def test_from_arrays_normalises_any_axis_convention() -> None:
    rng = np.random.default_rng(1)
    lat, lon, times = grid(-10.0, 2.0, 6, 170.0, 2.0, 10)  # 170..188: crosses the antimeridian
    u, v = rng.normal(size=(2, 3, 6, 10))
    reference = WindField.from_arrays(lat, lon, times, u, v)
    assert reference.lon[0] == 170.0 and reference.lon[-1] == 188.0
    signed = ((lon + 180.0) % 360.0) - 180.0  # 170..178, -180..-172
    rotated = np.argsort(signed)  # as after sorting -180..180 longitudes
    variants = [
        (lat[::-1], lon, u[:, ::-1], v[:, ::-1]),
        (lat, signed, u, v),
        (lat, signed[rotated], u[:, :, rotated], v[:, :, rotated]),
        (lat, lon[::-1] + 360.0, u[:, :, ::-1], v[:, :, ::-1]),
    ]
    for la, lo, uu, vv in variants:
        field = WindField.from_arrays(la, lo, times[::-1], uu[::-1], vv[::-1])
        np.testing.assert_array_equal(field.lon, reference.lon)
        np.testing.assert_array_equal(field.lat, reference.lat)
        np.testing.assert_array_equal(field.time, reference.time)
        np.testing.assert_array_equal(field.u, reference.u)
    assert reference.bounds == (-10.0, 0.0, 170.0, 188.0)


def test_duplicated_360_column_is_dropped() -> None:
    lat, lon, times = grid(-10.0, 5.0, 5, 0.0, 90.0, 5)  # 0, 90, 180, 270, 360
    u = np.broadcast_to(np.array([1.0, 2.0, 3.0, 4.0, 1.0]), (3, 5, 5))
    field = WindField.from_arrays(lat, lon, times, u, u)
    assert field.is_global and field.lon.tolist() == [0.0, 90.0, 180.0, 270.0]
    assert field.sample(T0, 0.0, 315.0).u == pytest.approx(2.5)


def test_invalid_arrays_raise() -> None:
    lat, lon, times = grid(0.0, 1.0, 3, 0.0, 1.0, 3)
    good = np.zeros((3, 3, 3))
    with pytest.raises(WeatherDataError, match="shape"):
        WindField.from_arrays(lat, lon, times, good[:2], good[:2])
    with pytest.raises(WeatherDataError, match="regularly spaced"):
        WindField.from_arrays([0.0, 1.0, 3.0], lon, times, good, good)
    with pytest.raises(WeatherDataError, match="duplicated valid time"):
        WindField.from_arrays(lat, lon, times[[0, 1, 1]], good, good)
    with pytest.raises(WeatherDataError, match="strictly increasing"):
        WindField(lat=lat, lon=lon, time=times[::-1], u=good, v=good)


def test_single_step_field_is_valid_only_at_its_time() -> None:
    lat, lon, times = grid(0.0, 1.0, 3, 0.0, 1.0, 3, nt=1)
    field = WindField.from_arrays(lat, lon, times, np.ones((1, 3, 3)), np.zeros((1, 3, 3)))
    assert field.sample(T0, 1.0, 1.0).u == 1.0
    assert field.contains([T0, T0 + HOUR], 1.0, 1.0).tolist() == [True, False]
    with pytest.raises(OutOfDomainError):
        field.sample(T0 + HOUR, 1.0, 1.0)


def test_uniform_field_spans_its_time_range_everywhere() -> None:
    field = WindField.uniform(7.5, 225.0)
    rng = np.random.default_rng(2)
    sample = field.sample(np.datetime64("2050-06-01T12:34"), rng.uniform(-80, 80, 100), rng.uniform(-400, 400, 100))
    np.testing.assert_allclose(sample.tws, 7.5)
    np.testing.assert_allclose(sample.twd, 225.0)
    assert field.is_global and field.resolution_deg == 0.5 and field.steps == 2
    assert field.time_span == (np.datetime64("2000-01-01", "ns"), np.datetime64("2100-01-01", "ns"))


def test_out_of_domain_raises_and_mask() -> None:
    lat, lon, times = grid(40.0, 1.0, 5, 350.0, 1.0, 15)  # 40..44N, 10W..4E, 0..6 h
    field = WindField.from_arrays(lat, lon, times, np.ones((3, 5, 15)), np.ones((3, 5, 15)))
    cases = {
        "lat": (T0, 45.5, 0.0),
        "lon": (T0, 42.0, -11.0),
        "before": (T0 - HOUR, 42.0, 0.0),
        "after": (T0 + 7 * HOUR, 42.0, 0.0),
    }
    for point in cases.values():
        with pytest.raises(OutOfDomainError, match=r"point #1 .*outside the forecast domain \(lat 40\.\.44, lon -10\.\.4"):
            field.sample(np.array([T0, point[0]]), [42.0, point[1]], [0.0, point[2]])
    q_t = np.array([T0, T0, T0 - HOUR, T0 + 6 * HOUR, T0 + 3 * HOUR])
    q_lat = np.array([42.0, 39.0, 42.0, 44.0, 40.0])
    q_lon = np.array([-10.0, 0.0, 0.0, 364.0, -370.0])
    sample = field.sample(q_t, q_lat, q_lon, mask=True)
    assert isinstance(sample, WindSample)
    assert sample.inside.tolist() == [True, False, False, True, True]
    for values in (sample.u, sample.v, sample.tws, sample.twd):
        assert np.isnan(values[~sample.inside]).all()
    np.testing.assert_allclose(sample.u[sample.inside], 1.0)
    np.testing.assert_array_equal(field.contains(q_t, q_lat, q_lon), sample.inside)
    # float seconds since 1970 are accepted as time
    seconds = (T0 - np.datetime64("1970-01-01", "ns")) / np.timedelta64(1, "s")
    assert field.sample(seconds + 1800.0, 42.0, 0.0).u == 1.0


def test_same_physical_longitude_in_every_convention() -> None:
    field = real("gfs-0p25-ne-atlantic-2026030406.grb2")
    t = field.time[5] + HOUR
    values = [field.sample(t, 47.1, lon).u for lon in (-5.1, 354.9, 714.9, -365.1)]
    assert np.ptp(values) < 1e-9


def test_iberia_sampled_across_zero() -> None:
    field = real("gfs-0p25-iberia-lon0-crossing-2026042200.grb2")
    t = field.time[0]
    lons = np.linspace(-1.0, 0.25, 11)
    west = field.sample(t, 40.0, lons)
    east = field.sample(t, 40.0, lons + 360.0)
    np.testing.assert_array_equal(west.u, east.u)
    assert west.inside.all() and np.all(np.isfinite(west.u))
    # -0.125 lies between nodes 359.75 and 360.0 (= 0.0): the mean of the two
    mid = field.sample(t, 40.0, -0.125).u
    assert mid == pytest.approx((field.sample(t, 40.0, -0.25).u + field.sample(t, 40.0, 0.0).u) / 2)
    assert not field.contains(t, 40.0, 0.5)


def test_antimeridian_sampled_on_both_sides() -> None:
    field = real("gfs-grib1-2p0-pacific-antimeridian-2009022518.grb")
    t = field.time[2]
    lat = np.array([-30.0, 0.0, 31.0])
    for lon, alias in ((179.5, -180.5), (-179.5, 180.5), (180.0, -180.0)):
        a, b = field.sample(t, lat, lon), field.sample(t, lat, alias)
        np.testing.assert_array_equal(a.u, b.u)
        assert a.inside.all()
    # 179.5 sits between nodes 178 and 180 at 3/4: linear along the row
    u178, u180 = field.sample(t, lat, 178.0).u, field.sample(t, lat, -180.0).u
    np.testing.assert_allclose(field.sample(t, lat, 179.5).u, u178 + 0.75 * (u180 - u178))
    assert not field.contains(t, 0.0, -109.0).any() and field.contains(t, 0.0, -110.0).all()
