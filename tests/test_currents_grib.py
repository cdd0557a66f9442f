"""GRIB2 ocean currents (discipline 10, category 1, parameters 2/3): files written with eccodes, read back.

No real GRIB2 current file is in the shared data, so the files are built here (``grib_builder``)
with a known field and read back through :func:`sailopt.weather.open_currents`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from conftest import REPO_ROOT, SHARED_DATA
from grib_builder import CURRENT_U, CURRENT_V, TEMPERATURE, WIND_U, WIND_V, Field, Grid, valid_time, write_grib2

from sailopt.errors import OutOfDomainError, WeatherDataError
from sailopt.weather import open_currents
from sailopt.weather.grib import read_grib_currents

# 44.0..45.0N, 359.0..0.5E as the file writes it (crossing 0°), scanned north to south
GRID = Grid(lat_first=45.0, lon_first=359.0, nj=5, ni=4, step=0.5)
STEPS = (0, 6)


def _linear(hours, lat, lon):
    """Affine in time, latitude and longitude (-180..180): interpolation reproduces it exactly."""
    u = 0.3 + 0.2 * (lat - 44.0) - 0.1 * lon + 0.01 * hours
    v = -0.4 + 0.1 * (lat - 44.0) + 0.3 * lon - 0.02 * hours
    return u, v


def _native(step_h: int, grid: Grid = GRID) -> tuple[np.ndarray, np.ndarray]:
    """The known field at a step on the native grid (rows north to south)."""
    lon = np.mod(grid.lon + 180.0, 360.0) - 180.0
    lat2, lon2 = np.meshgrid(grid.lat, lon, indexing="ij")
    return _linear(step_h, lat2, lon2)


def _current_fields(steps=STEPS, level_type: int = 160, level: float = 0.0, grid: Grid = GRID, land=None) -> list[Field]:
    fields = []
    for s in steps:
        u, v = _native(s, grid)
        if land is not None:
            u, v = np.where(land, np.nan, u), np.where(land, np.nan, v)
        fields += [Field(CURRENT_U, u, s, level_type, level, grid), Field(CURRENT_V, v, s, level_type, level, grid)]
    return fields


def test_round_trip_of_a_known_field(tmp_path: Path) -> None:
    path = write_grib2(tmp_path / "cur.grb2", _current_fields()[::-1])  # messages in reverse time order
    field = open_currents(path)
    assert field.variables == ("UOGRD", "VOGRD") and field.depth_m == 0.0 and field.sources == (str(path),)
    np.testing.assert_array_equal(field.time, [valid_time(s) for s in STEPS])
    np.testing.assert_array_equal(field.lat, GRID.lat[::-1])
    assert field.bounds == pytest.approx((43.0, 45.0, -1.0, 0.5))
    for k, s in enumerate(STEPS):  # every node: the written values (float32 in the file)
        u, v = _native(s)
        np.testing.assert_array_equal(field.u[k], u[::-1].astype(np.float32))
        np.testing.assert_array_equal(field.v[k], v[::-1].astype(np.float32))
    rng = np.random.default_rng(3)
    hours = rng.uniform(0, 6, 100)
    lat, lon = rng.uniform(43.0, 45.0, 100), rng.uniform(-1.0, 0.5, 100)
    got = field.sample(valid_time(0) + (hours * 3.6e12).astype("timedelta64[ns]"), lat, lon)
    u, v = _linear(hours, lat, lon)
    np.testing.assert_allclose(got.u, u, rtol=0, atol=1e-6)  # float32 packing: ~3e-8 m/s
    np.testing.assert_allclose(got.v, v, rtol=0, atol=1e-6)


def test_grib_and_netcdf_of_the_same_field_agree(tmp_path: Path) -> None:
    grib = open_currents(write_grib2(tmp_path / "cur.grb2", _current_fields()))
    lon = np.mod(GRID.lon + 180.0, 360.0) - 180.0
    cubes = [np.stack([_native(s)[c] for s in STEPS]).astype(np.float32).astype(float) for c in (0, 1)]
    ds = xr.Dataset({"uo": (("time", "lat", "lon"), cubes[0], {"units": "m s-1"}),
                     "vo": (("time", "lat", "lon"), cubes[1], {"units": "m s-1"})},
                    coords={"time": [valid_time(s) for s in STEPS], "lat": GRID.lat, "lon": lon})
    ds.to_netcdf(tmp_path / "cur.nc", engine="h5netcdf")
    netcdf = open_currents(tmp_path / "cur.nc")
    for name in ("lat", "lon", "time", "u", "v"):
        np.testing.assert_array_equal(getattr(grib, name), getattr(netcdf, name))


def test_land_is_nan_and_needs_nan_as_zero(tmp_path: Path) -> None:
    land = np.zeros((GRID.nj, GRID.ni), dtype=bool)
    land[0, 0] = True  # the north-west corner, 45N 1W
    field = open_currents(write_grib2(tmp_path / "cur.grb2", _current_fields(land=land)))
    assert np.isnan(field.u[:, -1, 0]).all() and np.isfinite(field.u[:, :-1]).all()
    with pytest.raises(OutOfDomainError, match=r"needs a grid cell without data"):
        field.sample(valid_time(0), 44.8, -0.8)
    assert field.sample(valid_time(0), 44.8, -0.8, nan_as_zero=True).speed > 0.0
    assert np.isfinite(field.sample(valid_time(0), 44.2, -0.2).u)


def test_shallowest_level_is_read(tmp_path: Path) -> None:
    deep = [Field(f.parameter, f.values * 0.5, f.step_h, 160, 10.0, GRID) for f in _current_fields()]
    path = write_grib2(tmp_path / "levels.grb2", deep + _current_fields(level=0.5))
    field = open_currents(path)
    assert field.depth_m == 0.5
    np.testing.assert_array_equal(field.u[0], _native(0)[0][::-1].astype(np.float32))
    assert read_grib_currents(path).depth_m == 0.5


def test_several_files_make_one_series(tmp_path: Path) -> None:
    a = write_grib2(tmp_path / "a.grb2", _current_fields(steps=(0,)))
    b = write_grib2(tmp_path / "b.grb2", _current_fields(steps=(6,)))
    field = open_currents([a, b])
    assert field.steps == 2 and field.sources == (str(a), str(b))
    np.testing.assert_array_equal(field.u, open_currents(write_grib2(tmp_path / "ab.grb2", _current_fields())).u)
    with pytest.raises(WeatherDataError, match="duplicated valid time"):
        open_currents([a, a])


def test_currents_beside_other_fields_are_found(tmp_path: Path) -> None:
    wind = [Field(p, np.full((GRID.nj, GRID.ni), 7.0), s, 103, 10, GRID) for s in STEPS for p in (WIND_U, WIND_V)]
    path = write_grib2(tmp_path / "mixed.grb2", wind + _current_fields() + [Field(TEMPERATURE, np.full((5, 4), 280.0), grid=GRID)])
    field = open_currents(path)
    np.testing.assert_array_equal(field.v[1], _native(6)[1][::-1].astype(np.float32))


def test_grib_without_currents_is_refused(tmp_path: Path) -> None:
    sample = REPO_ROOT / "weather_samples" / "gfs-0p25-biscay-2025112906.grb2"
    with pytest.raises(WeatherDataError, match=(
            r"gfs-0p25-biscay-2025112906\.grb2: no ocean current \(GRIB2 discipline 10, parameter category 1, "
            r"numbers 2 and 3: UOGRD/VOGRD\) among 418 message\(s\) holding 10u, 10v$")):
        open_currents(sample)
    temperature = write_grib2(tmp_path / "t.grb2", [Field(TEMPERATURE, np.full((3, 4), 280.0))])
    with pytest.raises(WeatherDataError, match=r"t\.grb2: no ocean current .* among 1 message\(s\) holding t$"):
        open_currents(temperature)


def test_grib1_file_is_refused_by_name() -> None:
    path = SHARED_DATA / "grib" / "gfs-grib1-2p0-pacific-antimeridian-2009022518.grb"
    if not path.is_file():
        pytest.skip(f"{path} not found")
    with pytest.raises(WeatherDataError, match=r"no ocean current \(GRIB2 discipline 10.* holding 10u, 10v, 2t"):
        open_currents(path)


@pytest.mark.parametrize(("fields", "message"), [
    (lambda: _current_fields()[:3], r"inconsistent steps between u and v: 2 UOGRD and 1 VOGRD messages"),
    (lambda: [f for f in _current_fields() if f.parameter == CURRENT_U],
     (r"inconsistent steps between u and v: 2 UOGRD and 0 VOGRD messages; UOGRD only at "
      r"2026-03-01T00:00:00Z, 2026-03-01T06:00:00Z, VOGRD only at none")),
    (lambda: _current_fields(steps=(0,)) + _current_fields(steps=(6,), grid=Grid(45.0, 359.0, 5, 5, 0.5)),
     r"inconsistent grid: current messages on 2 different grids"),
    (lambda: [Field(f.parameter, f.values * 40, f.step_h, 160, 0.0, GRID) for f in _current_fields()],
     r"implausible UOGRD component 26.4 m/s \(wrong units\?\)"),
    (lambda: _current_fields(steps=(0,)) + _current_fields(steps=(0,), level_type=1, level=0.0),
     r"currents at several levels \(oceanSurface 0, surface 0\), two of them at the shallowest depth \(0 m\)"),
    (lambda: _current_fields(steps=(0,)) + _current_fields(steps=(0,), level_type=168, level=1.0),
     r"currents at several levels \(oceanSurface 0, oceanModel 1\), not all of them depths"),
    (lambda: [Field(f.parameter, f.values, f.step_h, 160, 0.0, GRID, number=m) for m in (1, 2) for f in _current_fields()],
     r"ensemble currents \(members \[1, 2\]\) are not supported"),
])
def test_inconsistent_grib_currents_are_refused(tmp_path: Path, fields, message) -> None:
    path = write_grib2(tmp_path / "bad.grb2", fields())
    with pytest.raises(WeatherDataError, match=r"bad\.grb2: " + message):
        open_currents(path)
