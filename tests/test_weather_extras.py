"""Gusts and significant wave height beside the wind: WindField's optional arrays and reading them from files.

Real files: the values read equal cfgrib's (an independent decoder) at nodes, cell centres and
half-way between steps; wind-only files give None. Written files (``grib_builder``) cover the
cases the shared data lacks: missing steps, another grid, extra steps, several gust kinds.
"""

from __future__ import annotations

import functools
import logging
import zlib
from pathlib import Path

import eccodes
import hypothesis.strategies as st
import numpy as np
import pytest
import xarray as xr
from conftest import REPO_ROOT, SHARED_DATA
from grib_builder import GUST, TEMPERATURE, WAVE, WIND_U, WIND_V, Field, Grid, valid_time, write_grib2
from hypothesis import given, settings

from sailopt.errors import OutOfDomainError, WeatherDataError
from sailopt.weather import ExtraSample, WindField, open_forecast

T0 = np.datetime64("2026-03-01T00:00", "ns")
HOUR = np.timedelta64(1, "h")


def _linear(hours, lat, lon):
    """A field linear in time, latitude and longitude: bilinear/linear interpolation reproduces it exactly."""
    return 10.0 + 0.5 * hours + 2.0 * (lat - 40.0) + 1.0 * (lon + 5.0)


def _field(**extras) -> WindField:
    """A 3-step field on lat 40..42 (descending as given), lon -5..-2 (-180..180), times given out of order."""
    lat = np.array([42.0, 41.0, 40.0])
    lon = np.array([-5.0, -4.0, -3.0, -2.0])
    hours = np.array([6.0, 0.0, 3.0])
    time = T0 + (hours * 3600).astype("timedelta64[s]")
    h, y, x = np.meshgrid(hours, lat, lon, indexing="ij")
    u = np.full(h.shape, 3.0)
    arrays = {name: scale * _linear(h, y, x) for name, scale in extras.items()}
    return WindField.from_arrays(lat, lon, time, u, -u, **arrays)


# ---------------------------------------------------------------------- WindField


def test_from_arrays_reorders_extras_with_the_axes() -> None:
    field = _field(gust=1.0, wave_height=0.1)
    assert field.lat.tolist() == [40.0, 41.0, 42.0] and field.lon.tolist() == [355.0, 356.0, 357.0, 358.0]
    hours = (field.time - T0) / HOUR
    h, y, x = np.meshgrid(hours, field.lat, field.lon - 360.0, indexing="ij")
    np.testing.assert_allclose(field.gust, _linear(h, y, x), rtol=0, atol=1e-12)
    np.testing.assert_allclose(field.wave_height, 0.1 * _linear(h, y, x), rtol=0, atol=1e-12)
    assert not field.gust.flags.writeable and not field.wave_height.flags.writeable


@settings(max_examples=60, deadline=None)
@given(hours=st.floats(0.0, 6.0), lat=st.floats(40.0, 42.0), lon=st.floats(-5.0, -2.0))
def test_sample_extra_is_exact_on_a_linear_field(hours, lat, lon) -> None:
    field = _field(gust=1.0, wave_height=0.1)
    when = T0 + np.timedelta64(round(hours * 3.6e12), "ns")
    s = field.sample_extra(when, lat, lon + 360.0 * (lon < -3.5))  # either longitude convention
    expected = _linear(round(hours * 3.6e12) / 3.6e12, lat, lon)
    assert s.inside
    np.testing.assert_allclose(s.gust, expected, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(s.wave_height, 0.1 * expected, rtol=1e-12, atol=1e-10)


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_sample_extra_uses_the_winds_weights(seed) -> None:
    """Gust set equal to u (on a periodic global grid): sampled gust equals sampled u, bit for bit."""
    rng = np.random.default_rng(seed)
    lat = np.arange(-60.0, 61.0, 30.0)
    lon = np.arange(0.0, 360.0, 45.0)
    time = T0 + np.arange(3) * 6 * HOUR
    u = rng.uniform(0.0, 30.0, (3, lat.size, lon.size)).astype(np.float32)
    field = WindField.from_arrays(lat, lon, time, u, u[::-1], gust=u, wave_height=u / 10)
    n = 50
    t = T0 + (rng.uniform(0, 12, n) * 3.6e12).astype("timedelta64[ns]")
    q_lat, q_lon = rng.uniform(-60, 60, n), rng.uniform(-540, 540, n)  # across the seam, any convention
    wind, extra = field.sample(t, q_lat, q_lon), field.sample_extra(t, q_lat, q_lon)
    np.testing.assert_array_equal(extra.gust, wind.u)
    np.testing.assert_array_equal(extra.inside, wind.inside)
    np.testing.assert_allclose(extra.wave_height, wind.u / 10, rtol=1e-6)


def test_nan_cells_give_nan_where_the_interpolation_reads_them() -> None:
    lat, lon = np.array([40.0, 41.0, 42.0]), np.array([0.0, 1.0, 2.0])
    time = T0 + np.arange(2) * HOUR
    wave = np.full((2, 3, 3), 2.0)
    wave[:, 2, 2] = np.nan  # a land cell in the north-east corner
    field = WindField.from_arrays(lat, lon, time, np.ones((2, 3, 3)), np.ones((2, 3, 3)), wave_height=wave)
    s = field.sample_extra(T0 + HOUR / 2, [40.5, 41.5, 41.5, 40.0], [0.5, 0.5, 1.5, 2.0])
    np.testing.assert_array_equal(s.wave_height[[0, 1, 3]], 2.0)  # cells without the land corner
    assert np.isnan(s.wave_height[2]) and s.inside.all()  # the cell with it
    assert s.gust is None
    # on a node the cell to the north-east is read too, with weight 0 (as for u/v and in the kernels)
    on_nodes = field.sample_extra(T0, [41.0, 42.0, 41.0, 40.0], [1.0, 1.0, 0.0, 2.0]).wave_height
    assert np.isnan(on_nodes[:2]).all() and (on_nodes[2:] == 2.0).all()


def test_outside_raises_or_masks_like_sample() -> None:
    field = _field(gust=1.0)
    with pytest.raises(OutOfDomainError, match=r"point #1 \(time .*, lat 45, lon -3\) is outside the forecast domain"):
        field.sample_extra(T0, [41.0, 45.0], [-3.0, -3.0])
    s = field.sample_extra(T0 + 7 * HOUR, [41.0], [-3.0], mask=True)
    assert isinstance(s, ExtraSample) and not s.inside[0] and np.isnan(s.gust[0]) and s.wave_height is None


def test_fields_without_extras_give_none() -> None:
    field = WindField.uniform(5.0, 270.0)
    assert field.gust is None and field.wave_height is None
    s = field.sample_extra(np.datetime64("2050-01-01"), [10.0, 20.0], [0.0, 1.0])
    assert s.gust is None and s.wave_height is None and s.inside.all()


def test_single_step_field_with_extras() -> None:
    field = WindField.from_arrays([40.0, 41.0], [0.0, 1.0], [T0], np.ones((2, 2)), np.ones((2, 2)),
                                  gust=np.array([[1.0, 3.0], [5.0, 7.0]]))
    assert field.gust.shape == (1, 2, 2)
    assert field.sample_extra(T0, 40.5, 0.5).gust == 4.0
    assert not field.contains(T0 + HOUR, 40.5, 0.5)


@pytest.mark.parametrize(("extras", "message"), [
    ({"gust": np.ones((3, 3, 3))}, r"gust must have the shape of u \(3, 3, 4\), got \(3, 3, 3\)"),
    ({"wave_height": np.ones((2, 3, 4))}, r"wave_height must have the shape of u"),
    ({"gust": np.full((3, 3, 4), -0.5)}, r"implausible gust -0.5 m/s \(expected 0..100 m/s"),
    ({"gust": np.full((3, 3, 4), 150.0)}, r"implausible gust 150 m/s"),
    ({"wave_height": np.full((3, 3, 4), 45.0)}, r"implausible wave height 45 m \(expected 0..40 m"),
    ({"wave_height": np.full((3, 3, 4), np.inf)}, r"wave_height holds infinite values"),
    ({"gust": np.full((3, 3, 4), "x")}, r"gust must hold numbers"),
])
def test_bad_extras_are_refused(extras, message) -> None:
    lat, lon = [40.0, 41.0, 42.0], [0.0, 1.0, 2.0, 3.0]
    time = T0 + np.arange(3) * HOUR
    with pytest.raises(WeatherDataError, match=message):
        WindField.from_arrays(lat, lon, time, np.ones((3, 3, 4)), np.ones((3, 3, 4)), **extras)


def test_extras_validated_by_the_constructor_too() -> None:
    good = _field(gust=1.0)
    with pytest.raises(WeatherDataError, match="implausible gust 101 m/s"):
        WindField(lat=good.lat, lon=good.lon, time=good.time, u=good.u, v=good.v, gust=np.full(good.u.shape, 101.0))
    allowed = np.full(good.u.shape, np.nan)
    allowed[0, 0, 0] = 0.0
    allowed[1, 1, 1] = 100.0
    field = WindField(lat=good.lat, lon=good.lon, time=good.time, u=good.u, v=good.v,
                      gust=allowed.astype(np.float32), wave_height=np.zeros(good.u.shape, dtype=np.int16))
    assert field.gust.dtype == np.float32 and field.wave_height.dtype == np.float64


@pytest.mark.parametrize("engine", ["h5netcdf", "scipy"])
def test_netcdf_round_trip_keeps_extras(tmp_path: Path, engine: str) -> None:
    field = _field(gust=1.0, wave_height=0.1)
    path = tmp_path / "f.nc"
    field.to_dataset().to_netcdf(path, engine=engine)
    back = open_forecast(path)
    np.testing.assert_allclose(back.gust, field.gust, rtol=1e-12)
    np.testing.assert_allclose(back.wave_height, field.wave_height, rtol=1e-12)
    only_wind = tmp_path / "w.nc"
    WindField.from_arrays(field.lat, field.lon, field.time, field.u, field.v).to_dataset().to_netcdf(only_wind, engine=engine)
    back = open_forecast(only_wind)
    assert back.gust is None and back.wave_height is None


def test_netcdf_gust_in_knots_and_unknown_units(tmp_path: Path, caplog) -> None:
    ds = _field(gust=1.0, wave_height=0.1).to_dataset()
    knots = ds.copy()
    knots["gust"] = knots["gust"] / 0.514444
    knots["gust"].attrs["units"] = "knots"
    knots.to_netcdf(tmp_path / "kt.nc", engine="h5netcdf")
    np.testing.assert_allclose(open_forecast(tmp_path / "kt.nc").gust, ds["gust"].values, rtol=1e-6)
    odd = ds.copy()
    odd["swh"].attrs["units"] = "ft"
    odd.to_netcdf(tmp_path / "ft.nc", engine="h5netcdf")
    with caplog.at_level(logging.WARNING, logger="sailopt.weather.grib"):
        assert open_forecast(tmp_path / "ft.nc").wave_height is None
    assert "wave heights not read: swh has unsupported units 'ft'" in caplog.text


# ---------------------------------------------------------------------- real files

WITH_GUST = [
    "grib/gfs-0p25-biscay-384h-2025112906.grb2",
    "grib/gfs-0p25-biscay-1h3h-steps-2026030600.grb2",
    "grib/ecmwf-ifs-0p25-brittany-2026022712.grb2",
    "grib/gfs-2p5-global-2011011012-f120.grib2",
]
WITH_WAVES = [
    "grib/gfs-grib1-1p0-north-atlantic-2023031206.grb",
    "grib/gfs-grib1-2p0-pacific-antimeridian-2009022518.grb",
]
WIND_ONLY = [
    "grib/gfs-0p25-ne-atlantic-2026030406.grb2",
    "grib/gfs-0p25-iberia-lon0-crossing-2026042200.grb2",
    "grib/arome-0p025-brittany-2026032706.grb2",
    "grib/gfs-global-1p0-2019122212",
    "cases/irma-2017/gfs-1p0-irma-2017090618.grib2",
]


def _shared(relative: str) -> Path:
    path = SHARED_DATA / relative
    if not path.exists():
        pytest.skip(f"shared data not available: {path}")
    return path


@functools.cache
def _opened(relative: str) -> WindField:
    return open_forecast(_shared(relative))


@functools.cache
def _cfgrib(relative: str, short_name: str) -> tuple[np.ndarray, np.ndarray, dict]:
    """``short_name`` read by cfgrib (values (steps, Nj, Ni) in the file's order, valid times) and eccodes' grid keys."""
    path = _shared(relative)
    with xr.open_dataset(path, engine="cfgrib", decode_timedelta=True,
                         backend_kwargs={"filter_by_keys": {"shortName": short_name}, "indexpath": ""}) as ds:
        var = ds[next(iter(ds.data_vars))]
        values = np.asarray(var.values, dtype=float).reshape(-1, *var.shape[-2:])
        valid = np.asarray(ds["valid_time"].values, dtype="datetime64[ns]").reshape(-1)
    with open(path, "rb") as stream:
        handle = eccodes.codes_grib_new_from_file(stream)
        try:
            keys = {key: eccodes.codes_get(handle, key) for key in (
                "latitudeOfFirstGridPointInDegrees", "longitudeOfFirstGridPointInDegrees",
                "iDirectionIncrementInDegrees", "jDirectionIncrementInDegrees", "iScansNegatively", "jScansPositively")}
        finally:
            eccodes.codes_release(handle)
    return values, valid, keys


def _node(keys: dict, j, i):
    """Latitude and longitude (as the file writes them) of native node (j, i)."""
    dj = keys["jDirectionIncrementInDegrees"] * (1 if keys["jScansPositively"] else -1)
    di = keys["iDirectionIncrementInDegrees"] * (-1 if keys["iScansNegatively"] else 1)
    return keys["latitudeOfFirstGridPointInDegrees"] + np.asarray(j) * dj, keys["longitudeOfFirstGridPointInDegrees"] + np.asarray(i) * di


def _check_against_cfgrib(relative: str, attribute: str, short_name: str) -> None:
    field = _opened(relative)
    ref, valid, keys = _cfgrib(relative, short_name)
    order = np.argsort(valid)
    ref, valid = ref[order], valid[order]
    mine = getattr(field, attribute)
    assert mine is not None and mine.shape == field.u.shape == ref.shape
    np.testing.assert_array_equal(field.time, valid)
    # every cell, the missing ones (land for waves) included: native row j / column i of the file
    # is the field's row and column at the node's latitude and longitude
    nt, nj, ni = ref.shape
    lat, lon = _node(keys, np.arange(nj), np.arange(ni))
    rows = np.rint((lat - field.lat[0]) / field.lat_step_deg).astype(int)
    cols = np.rint(np.mod(lon - field.lon[0], 360.0) / field.lon_step_deg).astype(int) % field.lon.size
    np.testing.assert_array_equal(mine[:, rows][:, :, cols], ref.astype(np.float32))
    # samples at cell centres: the mean of the four corners, at a step and half-way to the next
    rng = np.random.default_rng(zlib.crc32(relative.encode()))
    cell = ref[:, :-1, :-1] + ref[:, 1:, :-1] + ref[:, :-1, 1:] + ref[:, 1:, 1:]
    k_next = np.minimum(np.arange(nt) + 1, nt - 1)
    usable = np.isfinite(cell + cell[k_next])  # the interpolation reads the next step too (weight 0 at a step)
    k, j, i = (index[rng.choice(int(usable.sum()), 40)] for index in np.nonzero(usable))
    lat_c, lon_c = _node(keys, j + 0.5, i + 0.5)
    got = getattr(field.sample_extra(valid[k], lat_c, lon_c), attribute)
    np.testing.assert_allclose(got, cell[k, j, i] / 4, rtol=1e-6, atol=1e-5)
    if nt > 1:
        later = k_next[k]
        got = getattr(field.sample_extra(valid[k] + (valid[later] - valid[k]) / 2, lat_c, lon_c), attribute)
        np.testing.assert_allclose(got, (cell[k, j, i] + cell[later, j, i]) / 8, rtol=1e-6, atol=1e-5)


@pytest.mark.parametrize("relative", WITH_GUST)
def test_real_gusts_equal_cfgrib(relative: str) -> None:
    _check_against_cfgrib(relative, "gust", "gust")
    field = _opened(relative)
    assert field.wave_height is None
    assert 15.0 < np.nanmax(field.gust) < 45.0  # gales in every one of these winter forecasts
    assert np.mean(field.gust) > np.mean(np.hypot(field.u, field.v))  # gusts exceed the mean wind


@pytest.mark.parametrize("relative", WITH_WAVES)
def test_real_wave_heights_equal_cfgrib(relative: str) -> None:
    _check_against_cfgrib(relative, "wave_height", "swh")
    field = _opened(relative)
    assert field.gust is None
    # land is missing: a point in the middle of the Sahara / of Australia has no wave height
    land = (23.0, 10.0) if "north-atlantic" in relative else (-25.0, 135.0)
    assert np.isnan(field.sample_extra(field.time[0], *land).wave_height)
    assert 0.0 <= np.nanmin(field.wave_height) and 8.0 < np.nanmax(field.wave_height) < 20.0


def test_real_waves_at_a_known_point() -> None:
    """North Atlantic file, 2023-03-12 06z analysis, 50N 20W (a grid node): eccodes' own value."""
    relative = WITH_WAVES[0]
    field = _opened(relative)
    path = _shared(relative)
    with open(path, "rb") as stream:
        while (handle := eccodes.codes_grib_new_from_file(stream)) is not None:
            try:
                if eccodes.codes_get(handle, "shortName") == "swh" and eccodes.codes_get(handle, "step") == 0:
                    nearest = eccodes.codes_grib_find_nearest(handle, 50.0, -20.0)[0]
                    break
            finally:
                eccodes.codes_release(handle)
    assert abs(nearest.lat - 50.0) < 1e-6 and abs((nearest.lon + 180) % 360 - 160.0) < 1e-6
    assert 1.0 < nearest.value < 15.0
    assert field.sample_extra(field.time[0], 50.0, -20.0).wave_height == pytest.approx(nearest.value, abs=1e-6)


@pytest.mark.parametrize("relative", WIND_ONLY)
def test_real_wind_only_files_have_no_extras(relative: str) -> None:
    field = _opened(relative)
    assert field.gust is None and field.wave_height is None


def test_repository_samples_have_no_extras() -> None:
    for name in ("gfs-0p25-biscay-2025112906.grb2", "gfs-synthetic-biscay-0p25.grb2"):
        field = open_forecast(REPO_ROOT / "weather_samples" / name)
        assert field.gust is None and field.wave_height is None


def test_real_message_removed_gives_nan_at_that_step(tmp_path: Path, caplog) -> None:
    """The North Atlantic file without its 24 h swh message: that step is NaN, the others unchanged."""
    relative = WITH_WAVES[0]
    source, full = _shared(relative), _opened(relative)
    cut = tmp_path / "cut.grb"
    with open(source, "rb") as stream, open(cut, "wb") as out:
        while (handle := eccodes.codes_grib_new_from_file(stream)) is not None:
            try:
                if not (eccodes.codes_get(handle, "shortName") == "swh" and eccodes.codes_get(handle, "step") == 24):
                    out.write(eccodes.codes_get_message(handle))
            finally:
                eccodes.codes_release(handle)
    with caplog.at_level(logging.WARNING, logger="sailopt.weather.grib"):
        field = open_forecast(cut)
    step = int(np.flatnonzero(full.time == full.run_time + 24 * HOUR)[0])
    assert np.isnan(field.wave_height[step]).all()
    others = np.arange(field.steps) != step
    np.testing.assert_array_equal(field.wave_height[others], full.wave_height[others])
    np.testing.assert_array_equal(field.u, full.u)
    assert "wave heights (swh at surface 0) missing at 1 of 16 wind step(s) (2023-03-13T06:00:00Z): NaN there" in caplog.text


# ---------------------------------------------------------------------- written files: the cases the shared data lacks

GRID = Grid()
OTHER_GRID = Grid(lat_first=31.0, lon_first=280.0, nj=5, ni=7, step=0.25)
U = np.arange(12.0).reshape(3, 4)


def _wind(steps=(0, 3, 6), grid=GRID) -> list[Field]:
    shape = (grid.nj, grid.ni)
    return [Field(p, np.full(shape, 5.0), s, 103, 10, grid) for s in steps for p in (WIND_U, WIND_V)]


def test_written_gust_and_waves_round_trip(tmp_path: Path) -> None:
    gust = {s: U + s for s in (0, 3, 6)}
    wave = {s: np.where(U == 7.0, np.nan, U / 4 + s / 10) for s in (0, 3, 6)}
    path = write_grib2(tmp_path / "f.grb2", _wind() + [Field(GUST, gust[s], s) for s in (6, 0, 3)]
                       + [Field(WAVE, wave[s], s) for s in (0, 3, 6)] + [Field(TEMPERATURE, U + 280, 0)])
    field = open_forecast(path)
    # rows ascend (the file scans north to south); longitudes stay 280..281.5
    assert field.lat.tolist() == [30.0, 30.5, 31.0] and field.lon.tolist() == [280.0, 280.5, 281.0, 281.5]
    for k, s in enumerate((0, 3, 6)):
        assert field.time[k] == valid_time(s)
        np.testing.assert_array_equal(field.gust[k], gust[s][::-1])
        np.testing.assert_array_equal(field.wave_height[k], wave[s][::-1].astype(np.float32))
    # a sample between the nodes: the mean of the cell's corners, half-way between steps
    s = field.sample_extra(valid_time(3) + 90 * np.timedelta64(1, "m"), 30.75, -79.25)
    expected = np.mean([gust[3][0:2, 1:3].mean(), gust[6][0:2, 1:3].mean()])  # native rows 0-1: 31.0, 30.5N
    assert s.gust == pytest.approx(expected, abs=1e-12)


def test_written_missing_steps_extra_steps_and_preference(tmp_path: Path, caplog) -> None:
    fields = _wind() + [Field(GUST, U, 0, 103, 10), Field(GUST, U + 1, 3, 103, 10), Field(GUST, U + 2, 9, 103, 10),
                        Field(GUST, U + 5, 0, 1, 0), Field(GUST, U + 6, 3, 1, 0)]
    path = write_grib2(tmp_path / "f.grb2", fields)
    with caplog.at_level(logging.INFO, logger="sailopt.weather.grib"):
        field = open_forecast(path)
    # "gust" (surface) is preferred to "i10fg" (10 m); its 6 h step is missing; i10fg's 9 h step is not read
    np.testing.assert_array_equal(field.gust[0], (U + 5)[::-1])
    np.testing.assert_array_equal(field.gust[1], (U + 6)[::-1])
    assert np.isnan(field.gust[2]).all()
    assert "gusts read from gust at surface 0 (also in the file: i10fg at heightAboveGround 10)" in caplog.text
    assert "gusts (gust at surface 0) missing at 1 of 3 wind step(s) (2026-03-01T06:00:00Z): NaN there" in caplog.text
    only_i10fg = write_grib2(tmp_path / "g.grb2", fields[:-2])
    caplog.clear()
    with caplog.at_level(logging.INFO, logger="sailopt.weather.grib"):
        field = open_forecast(only_i10fg)
    np.testing.assert_array_equal(field.gust[1], (U + 1)[::-1])
    assert "1 i10fg at heightAboveGround 10 step(s) at times without 10 m wind ignored" in caplog.text


def test_written_waves_on_another_grid_are_left_out(tmp_path: Path, caplog) -> None:
    path = write_grib2(tmp_path / "f.grb2", _wind() + [Field(WAVE, np.ones((5, 7)), s, grid=OTHER_GRID) for s in (0, 3, 6)]
                       + [Field(GUST, U, s) for s in (0, 3, 6)])
    with caplog.at_level(logging.WARNING, logger="sailopt.weather.grib"):
        field = open_forecast(path)
    assert field.wave_height is None and field.gust is not None
    assert ("wave heights not read: swh at surface 0 is on a 5×7 grid, lat 31..30, lon 280..281.5, not on the "
            "wind's 3×4 grid, lat 31..30, lon 280..281.5 (regrid it onto the wind grid first)") in caplog.text


def test_written_implausible_gust_names_the_file(tmp_path: Path) -> None:
    path = write_grib2(tmp_path / "bad.grb2", _wind((0,)) + [Field(GUST, U * 20, 0)])
    with pytest.raises(WeatherDataError, match=r"bad\.grb2: implausible gust 220 m/s \(gusts must be 0..100 m/s"):
        open_forecast(path)


def test_written_files_one_per_step_some_without_gusts(tmp_path: Path, caplog) -> None:
    folder = tmp_path / "run"
    folder.mkdir()
    write_grib2(folder / "f000", _wind((0,)))  # analysis: no gust, as NOMADS f000 files of some products
    write_grib2(folder / "f003", _wind((3,)) + [Field(GUST, U, 3)])
    write_grib2(folder / "f006", _wind((6,)) + [Field(GUST, U + 1, 6)])
    with caplog.at_level(logging.WARNING, logger="sailopt.weather.grib"):
        field = open_forecast(folder)
    assert np.isnan(field.gust[0]).all()
    np.testing.assert_array_equal(field.gust[1:], np.stack([U, U + 1])[:, ::-1])
    assert "gusts missing in 1 of 3 files" in caplog.text
    assert field.wave_height is None


def test_written_ensemble_member_gusts(tmp_path: Path) -> None:
    fields = [Field(p, np.full((3, 4), 5.0 + m), s, 103, 10, number=m) for m in (1, 2) for s in (0, 3) for p in (WIND_U, WIND_V)]
    fields += [Field(GUST, U + m, s, number=m) for m in (1, 2) for s in (0, 3)]
    path = write_grib2(tmp_path / "ens.grb2", fields)
    field = open_forecast(path, member=2)
    np.testing.assert_array_equal(field.gust[0], (U + 2)[::-1])
    assert field.u[0, 0, 0] == 7.0
