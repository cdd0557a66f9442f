"""Tests of the shipped forecasts in ``weather_samples/``.

* the synthetic GFS-structured sample ``gfs-synthetic-biscay-0p25.grb2`` and its generator
  ``make_sample.py``: independent of ``sailopt.weather``, read with cfgrib/eccodes directly;
* the real NCEP GFS extract ``gfs-0p25-biscay-2025112906.grb2`` (the CLI's default forecast) and
  its cut script ``cut_gfs_sample.py``: opened with ``sailopt.weather`` too, and compared with its
  source in the shared real data when present (skipped otherwise).

cfgrib is always given ``indexpath=""`` so no ``.idx`` file is written next to a shipped sample.
"""

from __future__ import annotations

import functools
import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

eccodes = pytest.importorskip("eccodes")
xr = pytest.importorskip("xarray")
pytest.importorskip("cfgrib")

REPO_ROOT = Path(__file__).resolve().parents[1]
SCRIPT = REPO_ROOT / "weather_samples" / "make_sample.py"
SAMPLE = REPO_ROOT / "weather_samples" / "gfs-synthetic-biscay-0p25.grb2"
EARTH_RADIUS_M = 6371229.0
FILTER = {"typeOfLevel": "heightAboveGround", "level": 10}


@pytest.fixture(scope="module")
def ms():
    spec = importlib.util.spec_from_file_location("sailopt_make_sample", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod  # dataclasses need the module registered
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def ds():
    d = xr.open_dataset(
        SAMPLE, engine="cfgrib", backend_kwargs={"filter_by_keys": FILTER, "indexpath": ""}
    )
    d.load()
    yield d
    d.close()


@pytest.fixture(scope="module")
def landfrac(ms):
    return ms.land_fraction(*ms.grid())


def _messages(path):
    with open(path, "rb") as f:
        while True:
            h = eccodes.codes_grib_new_from_file(f)
            if h is None:
                return
            try:
                yield h
            finally:
                eccodes.codes_release(h)


def _vorticity(u, v, lat, lon):
    """Relative vorticity dv/dx - du/dy (s^-1) by centred differences on a lat/lon grid."""
    dy = EARTH_RADIUS_M * np.radians(lat[1] - lat[0])  # negative: lat descending
    dx = EARTH_RADIUS_M * np.cos(np.radians(lat))[:, None] * np.radians(lon[1] - lon[0])
    return np.gradient(v, axis=1) / dx - np.gradient(u, axis=0) / dy


# ----------------------------------------------------------------------------------------
# determinism / no drift
# ----------------------------------------------------------------------------------------
def _content(path):
    """Per message: md5 of the identification/grid/product sections and the decoded values."""
    out = []
    for h in _messages(path):
        md5 = tuple(eccodes.codes_get(h, f"md5Section{k}") for k in (1, 3, 4))
        out.append((md5, eccodes.codes_get_values(h)))
    return out


def test_generator_is_deterministic_and_sample_matches(ms, tmp_path):
    a = ms.generate(tmp_path / "a.grb2")
    b = ms.generate(tmp_path / "b.grb2")
    assert a.read_bytes() == b.read_bytes()
    assert not list(tmp_path.glob("*.tmp")), "temporary file left behind"
    assert SAMPLE.is_file(), "run python weather_samples/make_sample.py"
    regen = "shipped sample differs from a fresh generation: rerun weather_samples/make_sample.py"
    if eccodes.codes_get_api_version() == ms.GENERATED_WITH_ECCODES:
        assert SAMPLE.read_bytes() == a.read_bytes(), regen
    else:
        # another ecCodes may split complex-packing groups differently; the headers and the
        # decoded (quantised) values must still be exactly those of the shipped file
        shipped, fresh = _content(SAMPLE), _content(a)
        assert len(shipped) == len(fresh), regen
        for (m1, v1), (m2, v2) in zip(shipped, fresh):
            assert m1 == m2, regen
            np.testing.assert_array_equal(v1, v2, err_msg=regen)


def test_cli_out_option_and_summary(ms, tmp_path, capsys):
    out = tmp_path / "sub" / "cli.grb2"
    assert ms.main(["--out", str(out)]) == 0
    line = capsys.readouterr().out.strip()
    assert str(out) in line and str(out.stat().st_size) in line and "65 steps" in line
    assert line.count("\n") == 0


def test_sample_is_small():
    assert SAMPLE.stat().st_size < 1_000_000


# ----------------------------------------------------------------------------------------
# structure (cfgrib + eccodes)
# ----------------------------------------------------------------------------------------
def test_cfgrib_structure(ds):
    assert {"u10", "v10"} <= set(ds.data_vars)
    lat, lon = ds.latitude.values, ds.longitude.values
    assert np.allclose(np.diff(lat), -0.25)  # north -> south as GFS
    assert np.allclose(np.diff(lon), 0.25)  # monotonic across 0 deg
    assert lat[0] == 50.0 and lat[-1] == 43.0
    assert lon[0] == -12.0 and lon[-1] == 1.0
    steps_h = ds.step.values / np.timedelta64(1, "h")
    assert steps_h[0] == 0 and steps_h[-1] >= 168
    assert np.all(np.diff(steps_h) == 3)
    assert str(ds.time.values)[:13] == "2026-01-15T00"
    for name in ("u10", "v10"):
        assert np.isfinite(ds[name].values).all()


def test_eccodes_keys_are_gfs_like():
    n = 0
    for h in _messages(SAMPLE):
        g = functools.partial(eccodes.codes_get, h)
        n += 1
        assert g("editionNumber") == 2
        assert g("centre") == "kwbc" and g("subCentre") == 0
        assert g("generatingProcessIdentifier") == 96
        assert g("significanceOfReferenceTime") == 1
        assert g("productionStatusOfProcessedData") == 0
        assert g("typeOfProcessedData") == "fc"
        assert g("discipline") == 0 and g("parameterCategory") == 2
        assert g("parameterNumber") in (2, 3)
        assert g("shortName") == {2: "10u", 3: "10v"}[g("parameterNumber")]
        assert eccodes.codes_get_long(h, "typeOfFirstFixedSurface") == 103
        assert g("typeOfLevel") == "heightAboveGround" and g("level") == 10
        assert g("gridType") == "regular_ll" and g("scanningMode") == 0
        assert g("longitudeOfFirstGridPoint") == 348_000_000
        assert g("longitudeOfLastGridPoint") == 1_000_000
        assert g("iDirectionIncrementInDegrees") == 0.25
        assert g("jDirectionIncrementInDegrees") == 0.25
        assert g("packingType") == "grid_complex_spatial_differencing"
        # with spatial differencing, section 5 bitsPerValue is that of the (smaller) group
        # references; the 12-bit precision itself is checked in test_decoded_values_match_model
        assert 1 <= g("bitsPerValue") <= 16
        assert g("isMessageValid") == 1
    assert n == 2 * 65


# ----------------------------------------------------------------------------------------
# decoded values == analytic model (to packing precision)
# ----------------------------------------------------------------------------------------
def test_decoded_values_match_model(ms):
    lats, lons = ms.grid()
    nj, ni = len(lats), len(lons)
    worst = 0.0
    for h in _messages(SAMPLE):
        step = eccodes.codes_get(h, "step")
        comp = {2: 0, 3: 1}[eccodes.codes_get(h, "parameterNumber")]
        decoded = eccodes.codes_get_values(h).reshape(nj, ni)
        model = ms.model_fields(step)[comp]
        e = eccodes.codes_get(h, "binaryScaleFactor")
        d = eccodes.codes_get(h, "decimalScaleFactor")
        tol = 0.5 * 2.0**e / 10.0**d + 1e-5
        err = np.abs(decoded - model).max()
        assert err <= tol, (step, comp, err, tol)
        worst = max(worst, err)
    assert worst < 0.01  # 12-bit packing of a ~+-25 m/s field


# ----------------------------------------------------------------------------------------
# physics
# ----------------------------------------------------------------------------------------
def test_wind_speed_range(ds):
    speed = np.hypot(ds.u10.values, ds.v10.values)
    assert 10.0 <= speed.max() <= 25.0
    assert speed.min() >= 0.0
    quiet = speed[ds.step.values / np.timedelta64(1, "h") <= 12]
    assert 4.0 <= quiet.max() <= 10.0  # background only before the low arrives
    # the low's passage is the windiest time
    steps_h = ds.step.values / np.timedelta64(1, "h")
    tmax = steps_h[np.argmax(speed.max(axis=(1, 2)))]
    assert 36 <= tmax <= 96


def _centre_from_vorticity(ds, step_h, landfrac):
    d = ds.sel(step=np.timedelta64(int(step_h), "h"))
    lat, lon = ds.latitude.values, ds.longitude.values
    z = _vorticity(d.u10.values, d.v10.values, lat, lon)
    z = np.where(landfrac < 0.02, z, -np.inf)  # open sea: ignore coastal shear lines
    j, i = np.unravel_index(np.argmax(z), z.shape)
    return lat[j], lon[i], z, (j, i)


def test_low_moves_north_east_and_is_cyclonic(ds, ms, landfrac):
    lat, lon = ds.latitude.values, ds.longitude.values
    track = []
    for step_h in (51, 57, 63, 69):
        clat, clon, z, (j, i) = _centre_from_vorticity(ds, step_h, landfrac)
        track.append((clat, clon))
        # diagnostic centre agrees with the model's track (within ~80 km)
        mlat, mlon = ms.low_centre(step_h)
        dlat, dlon = np.radians(clat - mlat), np.cos(np.radians(mlat)) * np.radians(clon - mlon)
        dist = EARTH_RADIUS_M * np.hypot(dlat, dlon)
        assert dist < 80e3, (step_h, clat, clon, mlat, mlon)
        # cyclonic: positive relative vorticity around the centre, of synoptic magnitude
        block = z[max(j - 2, 0) : j + 3, max(i - 2, 0) : i + 3]
        block = block[np.isfinite(block)]
        assert (block > 0).all() and z[j, i] > 5e-5
        # and a positive circulation on a ~150 km ring (counter-clockwise)
        d = ds.sel(step=np.timedelta64(int(step_h), "h"))
        ring = (slice(max(j - 6, 0), j + 7), slice(max(i - 8, 0), i + 9))
        la2, lo2 = np.meshgrid(lat[ring[0]], lon[ring[1]], indexing="ij")
        ex = np.cos(np.radians(clat)) * (lo2 - clon)
        ey = la2 - clat
        r = np.hypot(ex, ey)
        sel = (r > 0.8) & (r < 1.6)
        tang = (-ey * d.u10.values[ring] + ex * d.v10.values[ring]) / np.where(r > 0, r, 1)
        assert tang[sel].mean() > 5.0
    lats_t = np.array([t[0] for t in track])
    lons_t = np.array([t[1] for t in track])
    assert (np.diff(lats_t) > 0).all() and (np.diff(lons_t) > 0).all()
    assert lons_t[-1] - lons_t[0] > 3.0


def test_model_track_crosses_north_of_area_days_2_to_4(ms):
    lat48, lon48 = ms.low_centre(48)
    lat96, lon96 = ms.low_centre(96)
    assert lat96 > lat48 and lon96 > lon48
    assert 46.5 <= ms.low_centre(66)[0] <= 50.0  # northern half of 43-50N
    assert ms.low_intensity(0) < 1.0 and ms.low_intensity(168) < 1.0
    assert 15.0 <= max(ms.low_intensity(t) for t in range(0, 193, 3)) <= 18.0


def test_veers_to_north_westerly_behind_the_low(ds):
    def mean_dir_from(step_h):
        d = ds.sel(step=np.timedelta64(step_h, "h"))
        u, v = float(d.u10.mean()), float(d.v10.mean())
        return np.degrees(np.arctan2(-u, -v)) % 360.0

    assert 200 <= mean_dir_from(12) <= 260  # south-westerly
    assert 280 <= mean_dir_from(108) <= 330  # north-westerly


def test_land_winds_weaker_than_sea(ds, landfrac):
    speed = np.hypot(ds.u10.values, ds.v10.values).mean(axis=0)
    land = speed[landfrac > 0.9].mean()
    sea = speed[landfrac < 0.02].mean()
    assert (landfrac > 0.9).sum() > 50 and (landfrac < 0.02).sum() > 500
    assert land < 0.8 * sea


def test_model_has_no_nan_and_is_smooth_in_time(ms):
    prev = None
    for step in range(0, 193, 3):
        u, v = ms.model_fields(step)
        assert np.isfinite(u).all() and np.isfinite(v).all()
        if prev is not None:
            assert np.abs(u - prev[0]).max() < 6.0 and np.abs(v - prev[1]).max() < 6.0
        prev = (u, v)


# ========================================================================================
# The REAL NCEP GFS sample weather_samples/gfs-0p25-biscay-2025112906.grb2 (the CLI default)
# and its cut script weather_samples/cut_gfs_sample.py
# ========================================================================================
REAL_SAMPLE = REPO_ROOT / "weather_samples" / "gfs-0p25-biscay-2025112906.grb2"
CUT_SCRIPT = REPO_ROOT / "weather_samples" / "cut_gfs_sample.py"
SAMPLE_README = REPO_ROOT / "weather_samples" / "README.md"
REAL_SOURCE = "gfs-0p25-biscay-384h-2025112906.grb2"
REAL_STEPS_H = [*range(121), *range(123, 385, 3)]  # hourly to +120 h, then 3-hourly: 209 steps
REAL_SIZE = 639_321


@pytest.fixture(scope="module")
def cutter():
    spec = importlib.util.spec_from_file_location("sailopt_cut_gfs_sample", CUT_SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def real_wind():
    from sailopt.weather import open_forecast

    return open_forecast(REAL_SAMPLE)


@pytest.fixture
def real_source(shared_data):
    path = shared_data / "grib" / REAL_SOURCE
    if not path.is_file():
        pytest.skip(f"{path} not found")
    return path


def test_real_sample_is_the_cli_default_and_small():
    from sailopt import cli

    assert REPO_ROOT / cli.SAMPLE_FORECAST == REAL_SAMPLE
    assert cli._default_sample() == REAL_SAMPLE
    assert REAL_SAMPLE.stat().st_size == REAL_SIZE <= 2_000_000


def test_real_sample_opens_with_sailopt_as_documented(real_wind):
    w = real_wind
    assert w.model == "GFS" and w.centre == "kwbc" and w.edition == 2
    assert w.run_time == np.datetime64("2025-11-29T06:00")
    assert w.steps == 209 == len(REAL_STEPS_H)
    hours = (w.time - w.run_time) / np.timedelta64(1, "h")
    np.testing.assert_array_equal(hours, REAL_STEPS_H)
    assert w.time[0] == np.datetime64("2025-11-29T06:00") and w.time[-1] == np.datetime64("2025-12-15T06:00")
    assert w.u.shape == w.v.shape == (209, 26, 39)
    assert w.resolution_deg == pytest.approx(0.25)
    lat = np.sort(np.asarray(w.lat, dtype=float))
    lon = np.sort((np.asarray(w.lon, dtype=float) + 180.0) % 360.0 - 180.0)
    assert (lat[0], lat[-1]) == (42.75, 49.0) and (lon[0], lon[-1]) == (-10.0, -0.5)
    assert np.isfinite(w.u).all() and np.isfinite(w.v).all()
    assert 20.0 < w.max_speed_ms() < 30.0  # a real winter week in the Bay of Biscay (25.7 m/s)
    from sailopt import cli

    # the CLI's default passages and the default departure (the first time) lie inside the file
    for point in (cli.SAMPLE_START, cli.SAMPLE_GOAL, cli.SAMPLE_MISSION_START, cli.SAMPLE_MISSION_GOAL):
        assert w.contains(w.time[0], *point), point


def test_real_sample_is_10m_wind_only_in_gfs_messages():
    n, order = 0, []
    for h in _messages(REAL_SAMPLE):
        g = functools.partial(eccodes.codes_get, h)
        n += 1
        assert g("editionNumber") == 2
        assert g("centre") == "kwbc" and g("generatingProcessIdentifier") == 96
        assert g("dataDate") == 20251129 and g("dataTime") == 600
        assert g("discipline") == 0 and g("parameterCategory") == 2
        assert g("parameterNumber") in (2, 3)
        assert eccodes.codes_get_long(h, "typeOfFirstFixedSurface") == 103
        assert g("typeOfLevel") == "heightAboveGround" and g("level") == 10
        assert g("gridType") == "regular_ll" and (g("Ni"), g("Nj")) == (39, 26)
        assert g("packingType") == "grid_simple"  # the source's packing, kept
        order.append((g("step"), g("shortName")))
    assert n == 2 * 209
    assert order == [(s, name) for s in REAL_STEPS_H for name in ("10u", "10v")]
    ds = xr.open_dataset(REAL_SAMPLE, engine="cfgrib", backend_kwargs={"indexpath": ""})
    try:
        assert set(ds.data_vars) == {"u10", "v10"}  # no filter needed: nothing else is in the file
    finally:
        ds.close()


def test_readme_documents_the_real_sample():
    text = " ".join(SAMPLE_README.read_text().replace("**", "").split())
    for fact in (REAL_SAMPLE.name, REAL_SOURCE, "cut_gfs_sample.py", "2025-11-29 06z", "639 321 bytes",
                 "209 steps", "42.75", "49.0", "10.0°W", "0.5°W", "public domain"):
        assert fact in text, fact


def _decoded(path):
    return [(eccodes.codes_get(h, "step"), eccodes.codes_get(h, "shortName"), eccodes.codes_get_values(h))
            for h in _messages(path)]


def test_real_sample_values_equal_the_source(real_source, real_wind):
    from sailopt.weather import open_forecast

    source = {(step, name): values for step, name, values in _decoded(real_source) if name in ("10u", "10v")}
    shipped = _decoded(REAL_SAMPLE)
    assert len(shipped) == len(source) == 418
    for step, name, values in shipped:
        np.testing.assert_array_equal(values, source[(step, name)], err_msg=f"{name} +{step} h")
    # and through sailopt, at the grid points and in between
    full = open_forecast(real_source)
    np.testing.assert_array_equal(real_wind.time, full.time)
    np.testing.assert_array_equal(real_wind.u, full.u)
    np.testing.assert_array_equal(real_wind.v, full.v)
    for lat, lon, hours in ((47.3, -3.6, 0.0), (45.5, -5.0, 30.5), (43.7, -8.3, 200.0)):
        when = real_wind.time[0] + np.timedelta64(int(hours * 3600), "s")
        a, b = real_wind.sample(when, lat, lon), full.sample(when, lat, lon)
        assert a.inside and (a.u, a.v) == (b.u, b.v)


def test_cut_script_reproduces_the_shipped_file(cutter, real_source, tmp_path, monkeypatch):
    out, steps = cutter.cut(real_source, tmp_path / "a.grb2")
    assert steps == REAL_STEPS_H
    assert out.read_bytes() == REAL_SAMPLE.read_bytes(), "rerun weather_samples/cut_gfs_sample.py"
    # the default source follows SAILOPT_SHARED_DATA, as the tests do
    monkeypatch.setenv("SAILOPT_SHARED_DATA", str(real_source.parents[1]))
    assert cutter.default_source() == real_source
    assert cutter.main(["--out", str(tmp_path / "b.grb2")]) == 0
    assert (tmp_path / "b.grb2").read_bytes() == REAL_SAMPLE.read_bytes()
    assert not list(tmp_path.glob("*.tmp")), "temporary file left behind"


def test_cut_script_fails_cleanly_without_the_source(cutter, tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("SAILOPT_SHARED_DATA", str(tmp_path / "nowhere"))
    assert cutter.default_source() == tmp_path / "nowhere" / "grib" / REAL_SOURCE
    assert cutter.main(["--out", str(tmp_path / "x.grb2")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "SAILOPT_SHARED_DATA" in err
    assert list(tmp_path.iterdir()) == []
    # a GRIB without 10 m wind is refused, and leaves nothing behind
    (tmp_path / "src").mkdir()
    other = tmp_path / "src" / "no-wind.grb2"
    h = eccodes.codes_grib_new_from_samples("GRIB2")
    try:
        with open(other, "wb") as f:
            eccodes.codes_write(h, f)
    finally:
        eccodes.codes_release(h)
    assert cutter.main([str(other), "--out", str(tmp_path / "y.grb2")]) == 2
    assert "no 10 m wind" in capsys.readouterr().err
    assert not (tmp_path / "y.grb2").exists() and not list(tmp_path.glob("*.tmp"))
