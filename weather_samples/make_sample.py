#!/usr/bin/env python
"""Generate the SYNTHETIC GFS-structured GRIB2 sample ``gfs-synthetic-biscay-0p25.grb2``.

The file is *not* a forecast. It is an analytic, deterministic wind field laid out exactly
like a NCEP GFS 0.25 deg regional extract (NOMADS-filter style): 10 m u/v (``10u``/``10v``)
on a regular lat/lon grid scanned north to south, longitudes in the 0..360 convention with
the 0 deg crossing encoded as ``longitudeOfFirstGridPoint > longitudeOfLastGridPoint``,
NCEP identification keys (centre ``kwbc``, GFS process 96), complex packing with
second-order spatial differencing at 12 bits. It exists for demos and tests of sailopt.

The weather model (all in :func:`wind_model`):

* background south-westerly flow of 6.5-8.5 m/s that veers to north-westerly behind the
  low (hours ~60-100) and slowly backs to west-north-westerly and eases by day 7;
* a moving extratropical low: smoothed-Rankine radial profile ``v = 2 vm x / (1 + x^2)``,
  ``x = r / rmax`` (solid-body core, peak vm = 15.5 m/s at rmax = 280-380 km, ~1/r outside,
  outer taper ``exp(-(r/900 km)^4)``), counter-clockwise circulation with a 25 deg inflow angle,
  travelling from the west-south-west (45.5N 18W at +24 h) to the north-east
  (52.5N 4E at +108 h), deepening from day 1 and filling after day 4;
* weak divergence-free "noise" (a handful of travelling streamfunction waves built from a
  fixed quasi-random sequence, ~0.3 m/s), no random number generator involved;
* a weak diurnal modulation (3 % over sea, up to 12 % over land, peak at 15 h local solar time);
* land effect from ``global_land_mask``: speed x0.6 and 20 deg backing over land, with a smooth
  (cell-averaged, Gaussian-filtered) land fraction so coasts show in the field.

Run ``python weather_samples/make_sample.py [--out PATH]``. Output is byte-reproducible for
a given ecCodes/numpy installation.
"""

from __future__ import annotations

import argparse
import datetime as _dt
import functools
import os
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

DEFAULT_OUT = Path(__file__).resolve().parent / "gfs-synthetic-biscay-0p25.grb2"

# --------------------------------------------------------------------------------------
# Grid and time axis
# --------------------------------------------------------------------------------------
RUN_TIME = _dt.datetime(2026, 1, 15, 0, 0)  # synthetic run, 2026-01-15 00z
STEPS_H = tuple(range(0, 192 + 1, 3))  # 0..192 h every 3 h (65 steps)
LAT_NORTH, LAT_SOUTH = 50.0, 43.0
LON_WEST, LON_EAST = -12.0, 1.0  # stored as 348.0 .. 1.0 (0..360 convention)
DLAT = DLON = 0.25

EARTH_RADIUS_M = 6371229.0  # shapeOfTheEarth = 6, as GFS

# GRIB keys copied (as values, not data) from real NCEP GFS 0.25 deg files
NCEP_KEYS = {
    "centre": 7,  # kwbc
    "subCentre": 0,
    "tablesVersion": 2,
    "localTablesVersion": 1,
    "significanceOfReferenceTime": 1,  # start of forecast
    "productionStatusOfProcessedData": 0,  # operational products
    "typeOfProcessedData": 1,  # forecast products ("fc")
}
PRODUCT_KEYS = {
    "productDefinitionTemplateNumber": 0,
    "typeOfGeneratingProcess": 2,  # forecast
    "backgroundProcess": 0,
    "generatingProcessIdentifier": 96,  # GFS
    "hoursAfterDataCutoff": 0,
    "minutesAfterDataCutoff": 0,
    "indicatorOfUnitForForecastTime": 1,  # hours
    "typeOfFirstFixedSurface": 103,  # heightAboveGround
    "scaleFactorOfFirstFixedSurface": 0,
    "scaledValueOfFirstFixedSurface": 10,
    "typeOfSecondFixedSurface": 255,
}
PARAMS = (("10u", 2), ("10v", 3))  # discipline 0, parameterCategory 2
BITS_PER_VALUE = 12
# ecCodes version the shipped sample was written with (byte-identity is checked against it)
GENERATED_WITH_ECCODES = "2.50.0"
PACKING = "grid_complex_spatial_differencing"


def grid() -> tuple[np.ndarray, np.ndarray]:
    """Latitudes (descending, as stored) and longitudes (-180..180, ascending) of the grid."""
    nj = round((LAT_NORTH - LAT_SOUTH) / DLAT) + 1
    ni = round((LON_EAST - LON_WEST) / DLON) + 1
    lats = LAT_NORTH - DLAT * np.arange(nj)
    lons = LON_WEST + DLON * np.arange(ni)
    return lats, lons


# --------------------------------------------------------------------------------------
# Weather model
# --------------------------------------------------------------------------------------
def _step(x):
    """Smooth step 0 -> 1 (logistic, via tanh)."""
    return 0.5 * (1.0 + np.tanh(x))


@dataclass(frozen=True)
class LowParams:
    lat0: float = 45.5  # position at t0_h
    lon0: float = -18.0
    lat1: float = 52.5  # position at t1_h
    lon1: float = 4.0
    t0_h: float = 24.0
    t1_h: float = 108.0
    vmax: float = 15.5  # m/s, peak of the vortex's own wind
    rmax0_km: float = 280.0  # radius of max wind, young low
    rmax1_km: float = 380.0  # ... mature low
    rout_km: float = 900.0  # outer taper radius
    inflow_deg: float = 25.0
    grow_h: float = 30.0  # envelope half-growth time
    decay_h: float = 100.0  # envelope half-decay time


LOW = LowParams()


def low_centre(step_h: float, p: LowParams = LOW) -> tuple[float, float]:
    """(lat, lon) of the low's centre at forecast hour ``step_h`` (linear track)."""
    f = (step_h - p.t0_h) / (p.t1_h - p.t0_h)
    return p.lat0 + f * (p.lat1 - p.lat0), p.lon0 + f * (p.lon1 - p.lon0)


def low_intensity(step_h: float, p: LowParams = LOW) -> float:
    """Peak vortex wind (m/s) at ``step_h``: deepening from day 1, filling after day 4."""
    env = _step((step_h - p.grow_h) / 10.0) * (1.0 - _step((step_h - p.decay_h) / 12.0))
    return float(p.vmax * env)


def low_rmax_km(step_h: float, p: LowParams = LOW) -> float:
    return float(p.rmax0_km + (p.rmax1_km - p.rmax0_km) * _step((step_h - 60.0) / 20.0))


def background(step_h: float) -> tuple[float, float]:
    """Background (speed m/s, meteorological direction FROM, deg) at ``step_h``."""
    t = step_h
    direction = 232.0 + 78.0 * _step((t - 72.0) / 14.0) - 25.0 * _step((t - 140.0) / 18.0)
    speed = 6.8 + 1.7 * _step((t - 80.0) / 12.0) - 2.0 * _step((t - 140.0) / 18.0)
    return float(speed), float(direction)


def _weyl(n: int, k: int) -> np.ndarray:
    """Deterministic quasi-random numbers in [0, 1): Weyl sequence with sqrt(prime) steps."""
    alpha = np.sqrt(np.array([2.0, 3.0, 5.0, 7.0, 11.0, 13.0])[k])
    return np.mod(0.5 + alpha * np.arange(1, n + 1), 1.0)


NOISE_MODES = 10
NOISE_AMPLITUDE = 0.30  # m/s, rms velocity of the noise field (approximately)


def _noise(lat2d, lon2d, step_h):
    """Small, smooth, non-divergent perturbation (u, v) from travelling streamfunction waves."""
    n = NOISE_MODES
    wavelength_m = (250.0 + 650.0 * _weyl(n, 0)) * 1e3
    theta = 2.0 * np.pi * _weyl(n, 1)
    phase = 2.0 * np.pi * _weyl(n, 2)
    period_h = 24.0 + 48.0 * _weyl(n, 3)
    kmag = 2.0 * np.pi / wavelength_m
    kx, ky = kmag * np.cos(theta), kmag * np.sin(theta)
    x = EARTH_RADIUS_M * np.cos(np.radians(46.5)) * np.radians(lon2d)
    y = EARTH_RADIUS_M * np.radians(lat2d)
    amp = NOISE_AMPLITUDE * np.sqrt(2.0 / n) / kmag  # streamfunction amplitude
    u = np.zeros_like(lat2d, dtype=float)
    v = np.zeros_like(lat2d, dtype=float)
    for i in range(n):
        c = np.cos(kx[i] * x + ky[i] * y - 2.0 * np.pi * step_h / period_h[i] + phase[i])
        u -= amp[i] * ky[i] * c  # u = -dpsi/dy
        v += amp[i] * kx[i] * c  # v = +dpsi/dx
    return u, v


def land_fraction(lats: np.ndarray, lons: np.ndarray, sub: int = 5, sigma_cells: float = 1.0):
    """Smooth land fraction on the (lats x lons) regular grid, from ``global_land_mask``.

    Each cell is the mean of ``sub x sub`` land/sea samples across the cell, then lightly
    Gaussian-filtered so the coastal transition spans about two cells.
    """
    from global_land_mask import globe
    from scipy.ndimage import gaussian_filter

    dlat = abs(float(lats[1] - lats[0])) if len(lats) > 1 else DLAT
    dlon = abs(float(lons[1] - lons[0])) if len(lons) > 1 else DLON
    off = (np.arange(sub) + 0.5) / sub - 0.5
    la = (lats[:, None] + dlat * off[None, :]).ravel()
    lo = (lons[:, None] + dlon * off[None, :]).ravel()
    lo = (lo + 180.0) % 360.0 - 180.0
    la2, lo2 = np.meshgrid(la, lo, indexing="ij")
    mask = globe.is_land(la2, lo2).astype(float)
    frac = mask.reshape(len(lats), sub, len(lons), sub).mean(axis=(1, 3))
    return np.clip(gaussian_filter(frac, sigma_cells, mode="nearest"), 0.0, 1.0)


def wind_model(lat2d, lon2d, step_h, landfrac, p: LowParams = LOW):
    """Analytic 10 m wind (u, v) in m/s at forecast hour ``step_h``.

    ``lat2d``/``lon2d`` in degrees (lon -180..180), ``landfrac`` in [0, 1] of the same shape.
    """
    lat2d = np.asarray(lat2d, dtype=float)
    lon2d = np.asarray(lon2d, dtype=float)
    # background, with a weak spatial gradient (stronger offshore to the north-west)
    spd, dirn = background(step_h)
    spd2d = spd * (1.0 + 0.06 * (lat2d - 46.5) / 3.5 - 0.05 * (lon2d + 5.5) / 6.5)
    d = np.radians(dirn)
    u = -spd2d * np.sin(d)
    v = -spd2d * np.cos(d)
    # the low
    clat, clon = low_centre(step_h, p)
    vm = low_intensity(step_h, p)
    if vm > 1e-6:
        rm = low_rmax_km(step_h, p) * 1e3
        mlat = np.radians(0.5 * (lat2d + clat))
        dx = EARTH_RADIUS_M * np.cos(mlat) * np.radians(lon2d - clon)
        dy = EARTH_RADIUS_M * np.radians(lat2d - clat)
        r = np.hypot(dx, dy)
        rs = np.maximum(r, 1.0)
        x = r / rm
        # smoothed Rankine core: solid-body rotation inside rmax (vorticity maximum at the
        # centre), peak vm at rmax, ~1/r decay outside, cut off by the outer taper
        vt = vm * 2.0 * x / (1.0 + x * x) * np.exp(-((r / (p.rout_km * 1e3)) ** 4))
        a = np.radians(p.inflow_deg)
        # counter-clockwise tangential (-dy, dx)/r turned by the inflow angle towards the centre
        u += vt * (np.cos(a) * (-dy) + np.sin(a) * (-dx)) / rs
        v += vt * (np.cos(a) * dx + np.sin(a) * (-dy)) / rs
    # small smooth perturbations
    nu, nv = _noise(lat2d, lon2d, step_h)
    u += nu
    v += nv
    # land: friction (slower, backed), stronger diurnal cycle
    lf = np.asarray(landfrac, dtype=float)
    hour_utc = (RUN_TIME.hour + step_h) % 24.0
    solar = hour_utc + lon2d / 15.0
    diurnal = 1.0 + (0.03 + 0.09 * lf) * np.cos(2.0 * np.pi * (solar - 15.0) / 24.0)
    factor = (1.0 - 0.4 * lf) * diurnal
    back = np.radians(20.0 * lf)  # counter-clockwise turn of the vector = backing
    ur = u * np.cos(back) - v * np.sin(back)
    vr = u * np.sin(back) + v * np.cos(back)
    return ur * factor, vr * factor


@functools.lru_cache(maxsize=1)
def _grid_land_fraction() -> np.ndarray:
    lf = land_fraction(*grid())
    lf.flags.writeable = False
    return lf


def model_fields(step_h: float) -> tuple[np.ndarray, np.ndarray]:
    """(u, v) of the model on the sample grid, shape (nlat, nlon), lat descending.

    These are the exact values the GRIB file encodes (before packing).
    """
    lats, lons = grid()
    lat2d, lon2d = np.meshgrid(lats, lons, indexing="ij")
    return wind_model(lat2d, lon2d, step_h, _grid_land_fraction())


# --------------------------------------------------------------------------------------
# GRIB writing
# --------------------------------------------------------------------------------------
def _template():
    import eccodes as ec

    lats, lons = grid()
    h = ec.codes_grib_new_from_samples("GRIB2")
    for k, val in NCEP_KEYS.items():
        ec.codes_set(h, k, val)
    ec.codes_set(h, "dataDate", int(RUN_TIME.strftime("%Y%m%d")))
    ec.codes_set(h, "dataTime", int(RUN_TIME.strftime("%H%M")))
    # grid: regular_ll, north -> south, west -> east, longitudes 0..360
    grid_keys = {
        "shapeOfTheEarth": 6,
        "Ni": len(lons),
        "Nj": len(lats),
        "latitudeOfFirstGridPoint": round(lats[0] * 1e6),
        "longitudeOfFirstGridPoint": round((lons[0] % 360.0) * 1e6),
        "latitudeOfLastGridPoint": round(lats[-1] * 1e6),
        "longitudeOfLastGridPoint": round((lons[-1] % 360.0) * 1e6),
        "resolutionAndComponentFlags": 48,
        "iDirectionIncrement": round(DLON * 1e6),
        "jDirectionIncrement": round(DLAT * 1e6),
        "scanningMode": 0,
    }
    for k, val in grid_keys.items():
        ec.codes_set(h, k, val)
    ec.codes_set(h, "discipline", 0)
    for k, val in PRODUCT_KEYS.items():
        ec.codes_set(h, k, val)
    ec.codes_set_missing(h, "scaleFactorOfSecondFixedSurface")
    ec.codes_set_missing(h, "scaledValueOfSecondFixedSurface")
    ec.codes_set(h, "parameterCategory", 2)
    ec.codes_set(h, "packingType", PACKING)
    ec.codes_set(h, "bitsPerValue", BITS_PER_VALUE)
    ec.codes_set(h, "orderOfSpatialDifferencing", 2)  # as GFS
    return h


def generate(out: Path | str = DEFAULT_OUT, steps=STEPS_H) -> Path:
    """Write the sample to ``out`` atomically; return the path."""
    import eccodes as ec

    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmpl = _template()
    fd, tmp = tempfile.mkstemp(prefix=out.name + ".", suffix=".tmp", dir=out.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            for step in steps:
                fields = dict(zip(("10u", "10v"), model_fields(step)))
                for short, number in PARAMS:
                    h = ec.codes_clone(tmpl)
                    ec.codes_set(h, "parameterNumber", number)
                    ec.codes_set(h, "forecastTime", int(step))
                    vals = np.ascontiguousarray(fields[short], dtype=np.float64).ravel()
                    if not np.all(np.isfinite(vals)):
                        raise ValueError(f"non-finite values at step {step} ({short})")
                    ec.codes_set_values(h, vals)
                    ec.codes_write(h, f)
                    ec.codes_release(h)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, 0o644)  # mkstemp creates 0600; ship an ordinary readable file
        os.replace(tmp, out)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    finally:
        ec.codes_release(tmpl)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=DEFAULT_OUT, help="output GRIB2 path")
    args = ap.parse_args(argv)
    path = generate(args.out)
    lats, lons = grid()
    print(
        f"{path}: {path.stat().st_size} bytes, {len(STEPS_H)} steps "
        f"{STEPS_H[0]}..{STEPS_H[-1]} h /3 h from {RUN_TIME:%Y-%m-%d %H}z, "
        f"grid {len(lats)}x{len(lons)} 0.25 deg lat {lats[0]:g}..{lats[-1]:g} "
        f"lon {lons[0] % 360:g}..{lons[-1] % 360:g} (10u, 10v)"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
