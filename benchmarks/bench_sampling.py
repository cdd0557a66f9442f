"""Sampling throughput of WindField and Polar: vectorised calls against a scalar Python loop.

Samples 10^6 random points (time, lat, lon) of a forecast and 10^6 (TWS, TWA) pairs of a polar
with one vectorised call each, then times the same API called point by point in a Python loop on
a subset of the points (the loop is too slow to run 10^6 times; its per-point cost is what is
compared). Prints points per second and the ratio, measured in this one run.

Usage: python benchmarks/bench_sampling.py [--points N] [--loop-points N] [--grib FILE] [--polar FILE]
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np

from sailopt.boat import read_polar, robotic_sailboat_polar
from sailopt.units import kn_to_ms
from sailopt.weather import open_forecast

REPO = Path(__file__).resolve().parents[1]
DEFAULT_GRIB = Path(os.environ.get("SAILOPT_SHARED_DATA", REPO.parent / "shared" / "data")) / "grib" / "gfs-0p25-ne-atlantic-2026030406.grb2"
SAMPLE_GRIB = REPO / "weather_samples" / "gfs-synthetic-biscay-0p25.grb2"


def best_of(repeats: int, call) -> float:
    """Smallest wall time (s) of ``repeats`` calls."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        call()
        times.append(time.perf_counter() - start)
    return min(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=int, default=1_000_000)
    parser.add_argument("--loop-points", type=int, default=20_000)
    parser.add_argument("--grib", type=Path, default=DEFAULT_GRIB if DEFAULT_GRIB.exists() else SAMPLE_GRIB)
    parser.add_argument("--polar", type=Path)
    args = parser.parse_args()
    rng = np.random.default_rng(0)

    field = open_forecast(args.grib)
    lat_min, lat_max = float(field.lat[0]), float(field.lat[-1])
    lon_min, lon_max = float(field.lon[0]), float(field.lon[-1])
    t0 = field.time[0].astype("datetime64[s]").astype(float)
    t1 = field.time[-1].astype("datetime64[s]").astype(float)
    n = args.points
    times = rng.uniform(t0, t1, n)
    lats = rng.uniform(lat_min, lat_max, n)
    lons = rng.uniform(lon_min, lon_max, n)
    vector_s = best_of(3, lambda: field.sample(times, lats, lons))
    m = args.loop_points
    loop_s = best_of(1, lambda: [field.sample(times[i], lats[i], lons[i]) for i in range(m)]) * n / m

    polar = read_polar(args.polar) if args.polar else robotic_sailboat_polar()
    tws = rng.uniform(0.0, float(kn_to_ms(polar.tws_kn[-1])), n)
    twa = rng.uniform(-np.pi, np.pi, n)
    polar_vector_s = best_of(3, lambda: polar.speed(tws, twa))
    polar_loop_s = best_of(1, lambda: [polar.speed(tws[i], twa[i]) for i in range(m)]) * n / m

    print(f"forecast: {args.grib.name} ({field.steps} steps, {field.lat.size}x{field.lon.size}); polar: {polar.name}")
    print(f"{'what':<28}{'vectorised (pts/s)':>20}{'scalar loop (pts/s)':>22}{'ratio':>10}")
    for label, vec, loop in (
        (f"WindField.sample, {n:.0e} pts", vector_s, loop_s),
        (f"Polar.speed, {n:.0e} pts", polar_vector_s, polar_loop_s),
    ):
        print(f"{label:<28}{n / vec:>20.3e}{n / loop:>22.3e}{loop / vec:>9.0f}x")
    print(f"(scalar loop timed on {m} points and scaled to {n}; best of 3 vectorised calls)")


if __name__ == "__main__":
    main()
