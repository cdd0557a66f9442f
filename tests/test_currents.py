"""Ocean currents: reading netCDF current files and sampling them (sailopt.weather.currents)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from hypothesis import given, settings
from hypothesis import strategies as st

from sailopt.errors import OutOfDomainError, SailoptError, WeatherDataError
from sailopt.units import KNOT_MS
from sailopt.weather import CurrentField, open_currents

T0 = np.datetime64("2024-01-01T00:00", "ns")
HOUR = np.timedelta64(3600, "s")
LAT = np.arange(40.0, 44.01, 0.5)
LON = np.arange(-10.0, -4.99, 0.5)


def _write(path: Path, u, v, *, lat=LAT, lon=LON, times=None, names=("uo", "vo"), attrs=None, engine="h5netcdf",
           dims=("time", "lat", "lon"), coords=None) -> Path:
    """Write u/v into a netCDF file; ``attrs`` go to both variables (units m/s unless given)."""
    times = np.array([T0]) if times is None else times
    attrs = {"units": "m s-1"} if attrs is None else attrs
    coords = coords or {"time": ("time", times), "lat": ("lat", lat), "lon": ("lon", lon)}
    ds = xr.Dataset({names[0]: (dims, np.asarray(u), dict(attrs)), names[1]: (dims, np.asarray(v), dict(attrs))},
                    coords=coords)
    ds.to_netcdf(path, engine=engine)
    return path


def _linear(hours, lat, lon):
    """A field bilinear-and-linear interpolation must reproduce exactly: affine in lat, lon and time."""
    u = 0.1 + 0.02 * (lat - 40) - 0.03 * (lon + 10) + 0.01 * hours
    v = -0.2 + 0.01 * (lat - 40) * (lon + 10) + 0.02 * hours
    return u, v


@pytest.fixture()
def linear_file(tmp_path) -> Path:
    hours = np.array([0.0, 3.0, 9.0])
    h, la, lo = np.meshgrid(hours, LAT, LON, indexing="ij")
    u, v = _linear(h, la, lo)
    return _write(tmp_path / "linear.nc", u, v, times=T0 + (hours * 3600).astype("timedelta64[s]"))


# ---------------------------------------------------------------------- sampling


def test_sampling_is_exact_on_a_linear_field(linear_file):
    field = open_currents(linear_file)
    rng = np.random.default_rng(1)
    hours = rng.uniform(0, 9, 200)
    lat = rng.uniform(40, 44, 200)
    lon = rng.uniform(-10, -5, 200)
    got = field.sample(T0 + (hours * 3.6e12).astype("timedelta64[ns]"), lat, lon)
    u, v = _linear(hours, lat, lon)
    np.testing.assert_allclose(got.u, u, atol=1e-9)
    np.testing.assert_allclose(got.v, v, atol=1e-9)
    np.testing.assert_allclose(got.speed, np.hypot(u, v), atol=1e-9)
    assert got.inside.all()
    assert field.bounds == pytest.approx((40.0, 44.0, -10.0, -5.0))
    assert field.time_span == (T0, T0 + 9 * HOUR)
    assert field.variables == ("uo", "vo") and field.sources == (str(linear_file),)


@pytest.mark.parametrize(("u", "v", "direction"), [(0.0, 1.0, 0.0), (1.0, 0.0, 90.0), (0.0, -1.0, 180.0),
                                                    (-1.0, 0.0, 270.0), (1.0, 1.0, 45.0)])
def test_direction_is_where_the_current_flows_to(u, v, direction):
    field = CurrentField.from_arrays(LAT, LON, [T0], np.full((LAT.size, LON.size), u), np.full((LAT.size, LON.size), v))
    got = field.sample(T0, 42.0, -7.0)
    assert float(got.direction) == pytest.approx(direction)
    assert float(got.speed) == pytest.approx(np.hypot(u, v))


def test_out_of_domain_names_the_point_and_the_domain(linear_file):
    field = open_currents(linear_file)
    with pytest.raises(OutOfDomainError, match=r"point #1 \(time .*, lat 45\.5, lon -7\).*lat 40\.\.44, lon -10\.\.-5"):
        field.sample(T0, [42.0, 45.5], -7.0)
    with pytest.raises(OutOfDomainError, match=r"time 2024-01-01T10:00.*hold=True"):
        field.sample(T0 + 10 * HOUR, 42.0, -7.0)
    with pytest.raises(SailoptError, match=r"lon -4\) is outside.*time 2024-01-01T00:00:00\.000000000\.\.2024-01-01T09:00:00\.000000000$"):
        field.sample(T0, 42.0, -4.0)  # off the grid: no hint about hold
    masked = field.sample(T0, [42.0, 45.5], -7.0, mask=True)
    assert masked.inside.tolist() == [True, False] and np.isnan(masked.u[1]) and np.isnan(masked.direction[1])
    assert field.contains(T0, [42.0, 45.5], -7.0).tolist() == [True, False]


def test_hold_uses_the_nearest_time_step(linear_file):
    held = open_currents(linear_file, hold=True)
    for when, hours in ((T0 - 48 * HOUR, 0.0), (T0 + 100 * HOUR, 9.0), (T0 + 6 * HOUR, 6.0)):
        got = held.sample(when, 41.2, -6.3)
        assert float(got.u) == pytest.approx(_linear(hours, 41.2, -6.3)[0])
    assert held.contains(T0 + 100 * HOUR, 41.2, -6.3)
    strict = open_currents(linear_file)
    assert not strict.contains(T0 + 100 * HOUR, 41.2, -6.3)
    assert float(strict.sample(T0 + 100 * HOUR, 41.2, -6.3, hold=True).u) == pytest.approx(_linear(9, 41.2, -6.3)[0])


def test_single_time_file_needs_hold_away_from_its_time(tmp_path):
    u = np.full((1, LAT.size, LON.size), 0.3)
    path = _write(tmp_path / "one.nc", u, -u)
    assert float(open_currents(path).sample(T0, 42, -7).u) == pytest.approx(0.3)
    with pytest.raises(OutOfDomainError, match="hold=True"):
        open_currents(path).sample(T0 + HOUR, 42, -7)
    got = open_currents(path, hold=True).sample(T0 + np.array([-5, 1, 500]) * HOUR, 42, -7)
    np.testing.assert_allclose(got.v, -0.3)


def test_nan_cells_raise_unless_taken_as_zero(tmp_path):
    u = np.full((1, LAT.size, LON.size), 0.4)
    u[0, 4, 4] = np.nan  # lat 42, lon -8: land
    path = _write(tmp_path / "land.nc", u, np.zeros_like(u))
    field = open_currents(path)
    assert float(field.sample(T0, 43.7, -5.2).u) == pytest.approx(0.4)  # far from the gap
    with pytest.raises(OutOfDomainError, match=r"lat 42\.2, lon -8\.1\) needs a grid cell without data.*nan_as_zero"):
        field.sample(T0, 42.2, -8.1)
    assert np.isnan(field.sample(T0, 42.2, -8.1, mask=True).u)
    # zero at the gap (lon -8 is 0.8 of a cell east, lat 42 0.6 of a cell north): 1 - 0.8 * 0.6 of 0.4 m/s
    expected = 0.4 * (1 - 0.6 * 0.8)
    assert float(field.sample(T0, 42.2, -8.1, nan_as_zero=True).u) == pytest.approx(expected)
    assert float(open_currents(path, nan_as_zero=True).sample(T0, 42.2, -8.1).u) == pytest.approx(expected)
    with pytest.raises(OutOfDomainError):
        open_currents(path, nan_as_zero=True).sample(T0, 42.2, -8.1, nan_as_zero=False)


@settings(max_examples=60, deadline=None)
@given(
    values=st.lists(st.floats(-3, 3), min_size=8, max_size=8),
    fy=st.floats(0, 1), fx=st.floats(0, 1), ft=st.floats(0, 1),
)
def test_sampled_current_bounded_by_the_surrounding_cells(values, fy, fx, ft):
    u = np.array(values[:4]).reshape(1, 2, 2).repeat(2, axis=0) * [[[1.0]], [[0.5]]]
    v = np.array(values[4:]).reshape(1, 2, 2).repeat(2, axis=0)
    field = CurrentField.from_arrays([10.0, 10.25], [20.0, 20.25], [T0, T0 + HOUR], u, v)
    got = field.sample(T0 + np.timedelta64(int(ft * 3600e9), "ns"), 10 + 0.25 * fy, 20 + 0.25 * fx)
    # a convex combination: no faster than the fastest corner (opposite vectors may cancel to zero),
    # each component within its corners' range
    assert float(got.speed) <= np.hypot(u, v).max() + 1e-12
    for component, corners in ((got.u, u), (got.v, v)):
        assert corners.min() - 1e-12 <= float(component) <= corners.max() + 1e-12


# ---------------------------------------------------------------------- longitude conventions


def test_lon_0_360_and_minus_180_180_give_the_same_current(tmp_path):
    lon = np.arange(-20.0, 20.01, 1.0)
    lat = np.array([0.0, 1.0])
    u = np.broadcast_to(lon * 0.01, (1, 2, lon.size))  # 0.01 m/s per degree east
    a = open_currents(_write(tmp_path / "a.nc", u, u, lat=lat, lon=lon))
    b = open_currents(_write(tmp_path / "b.nc", u[:, ::-1], u[:, ::-1], lat=lat[::-1],  # lat descending,
                             lon=np.mod(lon, 360.0)))  # lon 340..359 then 0..20
    query = np.array([-19.5, -0.5, 0.0, 0.5, 340.5, 359.5, 719.5])
    expected = 0.01 * (np.mod(query + 180.0, 360.0) - 180.0)
    for field in (a, b):
        np.testing.assert_allclose(field.sample(T0, 0.5, query).u, expected, atol=1e-12)
        assert field.bounds == pytest.approx((0.0, 1.0, -20.0, 20.0))


# ---------------------------------------------------------------------- reading


@pytest.mark.parametrize(("units", "scale"), [
    ("m s-1", 1.0), ("m/s", 1.0), ("meter second-1", 1.0), ("metres per second", 1.0), ("m s**-1", 1.0),
    ("cm/s", 0.01), ("cm s-1", 0.01), ("centimeter second-1", 0.01), ("knots", KNOT_MS),
])
def test_units_are_converted_to_m_per_s(tmp_path, units, scale):
    u = np.full((1, LAT.size, LON.size), 2.0)
    field = open_currents(_write(tmp_path / "u.nc", u, -u, attrs={"units": units}))
    assert float(field.sample(T0, 42, -7).u) == pytest.approx(2.0 * scale)
    assert float(field.sample(T0, 42, -7).v) == pytest.approx(-2.0 * scale)


def test_units_from_long_name_or_default_or_refused(tmp_path):
    u = np.full((1, LAT.size, LON.size), 50.0)
    path = _write(tmp_path / "ln.nc", u, u, attrs={"long_name": "eastward_sea_water_velocity (cm/s) "})
    assert float(open_currents(path).sample(T0, 42, -7).u) == pytest.approx(0.5)
    bare = _write(tmp_path / "bare.nc", u / 100, u / 100, attrs={})
    with pytest.raises(WeatherDataError, match=r"bare\.nc: uo states no units"):
        open_currents(bare)
    assert float(open_currents(bare, default_units="m/s").sample(T0, 42, -7).u) == pytest.approx(0.5)
    with pytest.raises(WeatherDataError, match=r"unsupported units 'degC'"):
        open_currents(_write(tmp_path / "deg.nc", u, u, attrs={"units": "degC"}))
    with pytest.raises(WeatherDataError, match=r"implausible uo component 50 m/s"):
        open_currents(_write(tmp_path / "cm.nc", u, u))  # cm/s values labelled m/s


@pytest.mark.parametrize(("names", "standard_names"), [
    (("uo", "vo"), None), (("u", "v"), None), (("water_u", "water_v"), None), (("ugos", "vgos"), None),
    (("utotal", "vtotal"), None),
    (("east", "north"), ("eastward_sea_water_velocity", "northward_sea_water_velocity")),
    (("us", "vs"), ("surface_eastward_sea_water_velocity", "surface_northward_sea_water_velocity")),
    (("ug", "vg"), ("surface_geostrophic_eastward_sea_water_velocity", "surface_geostrophic_northward_sea_water_velocity")),
])
def test_variable_name_variants(tmp_path, names, standard_names):
    u = np.full((1, LAT.size, LON.size), 0.25)
    path = _write(tmp_path / "n.nc", u, -2 * u, names=names)
    if standard_names:
        with xr.open_dataset(path) as ds:
            ds = ds.load()
        for name, standard in zip(names, standard_names, strict=True):
            ds[name].attrs["standard_name"] = standard
        ds.to_netcdf(path := tmp_path / "sn.nc", engine="scipy")
    field = open_currents(path)
    assert field.variables == names
    got = field.sample(T0, 42, -7)
    assert (float(got.u), float(got.v)) == pytest.approx((0.25, -0.5))


def test_wind_named_u_v_is_not_a_current(tmp_path):
    u = np.full((1, LAT.size, LON.size), 5.0)
    path = _write(tmp_path / "wind.nc", u, u, names=("u", "v"), attrs={"units": "m/s", "standard_name": "eastward_wind"})
    with pytest.raises(WeatherDataError, match=r"wind\.nc: no ocean current variables.*\['u', 'v'\]"):
        open_currents(path)


def test_shallowest_depth_level_is_read(tmp_path):
    u = np.stack([np.full((LAT.size, LON.size), level) for level in (0.05, 0.1, 0.3)])[None]  # depth 50, 10, 0.5 m
    coords = {"time": ("time", [T0]), "depth": ("depth", [50.0, 10.0, 0.5], {"positive": "down"}),
              "lat": ("lat", LAT), "lon": ("lon", LON)}
    path = _write(tmp_path / "d.nc", u, u, dims=("time", "depth", "lat", "lon"), coords=coords)
    field = open_currents(path)
    assert field.depth_m == pytest.approx(0.5)
    assert float(field.sample(T0, 42, -7).u) == pytest.approx(0.3)


def test_packed_integers_are_decoded(tmp_path):
    u = np.full((1, LAT.size, LON.size), 1.2345)
    u[0, 0, 0] = np.nan
    path = tmp_path / "packed.nc"
    ds = xr.Dataset({name: (("time", "lat", "lon"), u, {"units": "m/s"}) for name in ("ugos", "vgos")},
                    coords={"time": [T0], "lat": LAT, "lon": LON})
    encoding = {"dtype": "int16", "scale_factor": 1e-4, "add_offset": 0.5, "_FillValue": -32767}
    ds.to_netcdf(path, engine="h5netcdf", encoding={"ugos": encoding, "vgos": encoding})
    with xr.open_dataset(path, decode_cf=False) as raw:
        assert raw["ugos"].dtype == np.int16
    field = open_currents(path)
    assert np.isnan(field.u[0, 0, 0])
    assert float(field.sample(T0, 42, -7).u) == pytest.approx(1.2345, abs=1e-4)


def test_several_files_make_one_series(tmp_path):
    ones = np.ones((1, LAT.size, LON.size))
    a = _write(tmp_path / "a.nc", 0.2 * ones, ones, times=np.array([T0]))
    b = _write(tmp_path / "b.nc", 0.6 * ones, ones, times=np.array([T0 + 2 * HOUR]))
    field = open_currents([b, a])
    assert field.steps == 2
    assert float(field.sample(T0 + HOUR, 42, -7).u) == pytest.approx(0.4)
    other = _write(tmp_path / "c.nc", ones[:, :, :5], ones[:, :, :5], lon=LON[:5], times=np.array([T0 + 3 * HOUR]))
    with pytest.raises(WeatherDataError, match="inconsistent grid: .*c.nc differs"):
        open_currents([a, other])
    with pytest.raises(WeatherDataError, match="duplicated valid time"):
        open_currents([a, a])


def test_curvilinear_grid_is_rejected(tmp_path):
    y, x = np.meshgrid(np.arange(4.0), np.arange(5.0), indexing="ij")
    coords = {"time": ("time", [T0]), "lat": (("y", "x"), 40 + 0.1 * y + 0.02 * x),
              "lon": (("y", "x"), -10 + 0.1 * x - 0.02 * y)}
    u = np.zeros((1, 4, 5))
    path = _write(tmp_path / "curvi.nc", u, u, dims=("time", "y", "x"), coords=coords)
    with pytest.raises(WeatherDataError, match=r"curvi\.nc: uo is on a curvilinear grid \(2-D coordinates lat, lon\)"):
        open_currents(path)


def test_corrupt_grib_and_garbage_are_rejected(tmp_path):
    (grib := tmp_path / "c.grb2").write_bytes(b"GRIB\x00\x00\x00\x02" + bytes(100))
    with pytest.raises(WeatherDataError, match=r"c\.grb2: corrupt GRIB: the sections of message 1"):
        open_currents(grib)
    (junk := tmp_path / "j.nc").write_bytes(b"hello")
    with pytest.raises(WeatherDataError, match=r"j\.nc: not a netCDF or GRIB file"):
        open_currents(junk)
    (cut := tmp_path / "cut.nc").write_bytes(b"\x89HDF" + bytes(50))
    with pytest.raises(WeatherDataError, match=r"cut\.nc: unreadable netCDF"):
        open_currents(cut)
    with pytest.raises(WeatherDataError, match="no such file"):
        open_currents(tmp_path / "missing.nc")
    (empty := tmp_path / "empty").mkdir()
    with pytest.raises(WeatherDataError, match=r"empty: directory holds no currents file"):
        open_currents(empty)
    with pytest.raises(WeatherDataError, match=r"^no currents file given$"):
        open_currents([])


# ---------------------------------------------------------------------- real files (PROVENANCE.md figures)


@pytest.fixture(scope="module")
def currents_dir(shared_data) -> Path:
    path = shared_data / "currents"
    if not path.is_dir():
        pytest.skip(f"{path} not found")
    return path


def test_real_globcurrent_agulhas(currents_dir):
    folder = currents_dir / "globcurrent-agulhas-2002"
    field = open_currents(folder / "globcurrent-agulhas-2002-01-01_2002-03-31.nc")
    assert field.bounds == pytest.approx((-40.125, -30.125, 14.875, 34.875))
    assert field.time_span == (np.datetime64("2002-01-01", "ns"), np.datetime64("2002-03-31", "ns"))
    assert field.steps == 90
    assert field.max_speed_ms() == pytest.approx(2.29, abs=0.01)
    # the Agulhas Current core off Port Elizabeth: fast and flowing south-west along the coast
    core = field.sample(field.time, -34.5, 26.0)
    assert np.median(core.speed) > 1.0
    assert np.all((core.direction > 180) & (core.direction < 270))
    with pytest.raises(OutOfDomainError, match="without data"):
        field.sample(field.time[0], -31.0, 22.0)  # inland South Africa
    # the 90 daily files (non-CF 'Unit' attributes) hold the same values
    daily = open_currents(folder / "daily")
    assert daily.steps == 90 and np.array_equal(daily.time, field.time)
    np.testing.assert_array_equal(daily.u, field.u)


def test_real_maracoos_hf_radar(currents_dir):
    hourly = open_currents(currents_dir / "maracoos-hfradar" / "2019-01-01-hourly")
    assert hourly.bounds == pytest.approx((33.819, 43.851, -77.906, -66.581), abs=1e-3)
    assert hourly.time_span == (np.datetime64("2019-01-01T00:00", "ns"), np.datetime64("2019-01-01T23:00", "ns"))
    assert hourly.steps == 24
    assert np.isnan(hourly.u).mean() == pytest.approx(0.87, abs=0.02)  # radar coverage
    # cm/s read as m/s: the Gulf Stream off Cape Hatteras peaks at 2.44 m/s, flowing north-east
    lat = hourly.lat[(hourly.lat > 34.1) & (hourly.lat < 34.8)]
    lon = hourly.lon[(hourly.lon > 360 - 75.6) & (hourly.lon < 360 - 75.0)]
    box = hourly.sample(hourly.time[:, None, None], lat[:, None], lon, mask=True)
    assert np.nanmax(box.speed) == pytest.approx(2.44, abs=0.01) and np.nanmax(box.speed) < 3.0
    fast = box.speed > 1.5
    assert np.all((box.direction[fast] > 0) & (box.direction[fast] < 90))
    m_per_s = open_currents(currents_dir / "maracoos-hfradar" / "hfr_rtv_midatl_6km_oi_maracoos_2022_02_21_1200.nc")
    assert m_per_s.max_speed_ms() == pytest.approx(1.85, abs=0.01)
    assert m_per_s.bounds == pytest.approx(hourly.bounds)


def test_real_duacs_global(currents_dir):
    field = open_currents(currents_dir / "duacs-global-geostrophic" / "nrt_global_allsat_phy_l4_20190223_20190226.nc")
    assert field.variables == ("ugos", "vgos")
    assert field.bounds == pytest.approx((-89.875, 89.875, 0.125, 359.875))
    assert field.time_span == (np.datetime64("2019-02-23", "ns"),) * 2
    steps = np.round(field.u[np.isfinite(field.u)] * 1e4)
    np.testing.assert_allclose(field.u[np.isfinite(field.u)], steps * 1e-4, atol=1e-9)  # int32 × 1e-4
    speed = np.hypot(field.u, field.v)[0]
    assert np.nanmax(speed[np.abs(field.lat) > 5]) == pytest.approx(2.61, abs=0.01)
    # the wrap: -70° and 290° are the same place, also between the last column and 360°
    west = field.sample(field.time[0], [37.3, -45.0], [-70.0, -0.05])
    east = field.sample(field.time[0], [37.3, -45.0], [290.0, 359.95])
    np.testing.assert_allclose(west.u, east.u)
    later = np.datetime64("2019-03-01", "ns")
    with pytest.raises(OutOfDomainError, match="hold=True"):
        field.sample(later, 37.3, -70.0)
    np.testing.assert_allclose(field.sample(later, 37.3, -70.0, hold=True).u, west.u[0])


def test_real_pygnome_washington(currents_dir):
    folder = currents_dir / "pygnome-washington-coast"
    rtofs = open_currents(folder / "wa_RTOFS_global.nc")  # units only in long_name "(m/s)"
    assert rtofs.bounds == pytest.approx((46.58, 49.66, -126.76, -124.01), abs=0.01)
    assert rtofs.time_span == (np.datetime64("2024-10-28T03:00", "ns"), np.datetime64("2024-11-05T00:00", "ns"))
    assert rtofs.steps == 64 and np.all(np.diff(rtofs.time) == 3 * HOUR)
    assert rtofs.max_speed_ms() == pytest.approx(0.99, abs=0.01)
    offshore = rtofs.sample(rtofs.time, 47.5, -126.0)
    assert np.all(offshore.speed < 1.0)
    hycom = open_currents(folder / "gridded_current.nc")
    assert hycom.steps == 17 and hycom.max_speed_ms() == pytest.approx(0.76, abs=0.01)
    assert hycom.bounds == pytest.approx((47.0, 49.04, -125.92, -123.92), abs=0.01)
    with pytest.raises(WeatherDataError, match=r"GFS_Global_0p25deg\.nc: no ocean current variables"):
        open_currents(folder / "GFS_Global_0p25deg.nc")  # the matching wind, not a current


def test_real_wcofs_is_rejected(currents_dir):
    path = currents_dir / "noaa-wcofs" / "WCOFS_subset.nc"
    with pytest.raises(WeatherDataError, match=r"WCOFS_subset\.nc: ROMS curvilinear, staggered grid .*eta_u.*regrid"):
        open_currents(path)


def test_real_baltic_wind_and_current(currents_dir):
    field = open_currents(currents_dir / "wrt-baltic-wind-current" / "reduced_testdata_weather.nc")
    assert field.variables == ("utotal", "vtotal")
    assert field.depth_m == pytest.approx(0.494, abs=1e-3)
    assert field.bounds == pytest.approx((54.079, 54.992, 13.079, 13.992), abs=1e-3)
    assert field.time_span == (np.datetime64("2023-07-20T10:00", "ns"), np.datetime64("2023-07-21T13:00", "ns"))
    assert field.steps == 10
    assert field.max_speed_ms() == pytest.approx(0.24, abs=0.01)
