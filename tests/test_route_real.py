"""Routes on real forecasts never cross land, checked independently against Natural Earth.

The router avoids land with ``global_land_mask``; here every leg of the found routes is checked
against another source, the Natural Earth 1:10m ocean polygons (``land/ne_10m_ocean.zip`` of
the shared data), read with a small shapefile reader below (no GDAL/pyshp needed) and tested with
shapely along each leg's great circle. Skips when the shared data are absent.

:func:`natural_earth_ocean` and :func:`legs_on_land` are also used by ``benchmarks/bench_route_irma.py``.
"""

from __future__ import annotations

import itertools
import struct
import zipfile
from pathlib import Path

import numpy as np
import pytest
import shapely

from sailopt.boat import robotic_sailboat_polar
from sailopt.routing.planner import plan_route
from sailopt.weather import open_forecast


def _ring_area(ring: np.ndarray) -> float:
    x, y = ring[:, 0], ring[:, 1]
    return 0.5 * float(np.sum(x[:-1] * y[1:] - x[1:] * y[:-1]))


def read_polygon_rings(zip_path: str | Path) -> list[np.ndarray]:
    """All rings ``(k, 2)`` [lon, lat] of the polygon shapefile inside ``zip_path`` (ESRI spec, type 5)."""
    with zipfile.ZipFile(zip_path) as archive:
        data = archive.read(next(n for n in archive.namelist() if n.lower().endswith(".shp")))
    if struct.unpack(">i", data[:4])[0] != 9994 or struct.unpack("<i", data[32:36])[0] != 5:
        raise ValueError(f"{zip_path}: not a polygon shapefile")
    rings, pos = [], 100
    while pos + 8 <= len(data):
        length_words = struct.unpack(">i", data[pos + 4 : pos + 8])[0]
        content = pos + 8
        if struct.unpack("<i", data[content : content + 4])[0] == 5:
            n_parts, n_points = struct.unpack("<ii", data[content + 36 : content + 44])
            parts = np.frombuffer(data, "<i4", n_parts, content + 44)
            points = np.frombuffer(data, "<f8", 2 * n_points, content + 44 + 4 * n_parts).reshape(n_points, 2)
            bounds = [*parts.tolist(), n_points]
            rings.extend(points[a:b] for a, b in itertools.pairwise(bounds))
        pos = content + 2 * length_words
    return rings


def natural_earth_ocean(zip_path: str | Path, lat_min: float, lat_max: float, lon_min: float, lon_max: float):
    """The Natural Earth ocean clipped to a box (lon in [-180, 180]), as a prepared shapely geometry.

    Shapefile outer rings are clockwise (here: the two world-ocean shells, whose boundary follows
    the continents), holes counter-clockwise (islands and inland land).
    """
    shells, holes = [], []
    for ring in read_polygon_rings(zip_path):
        (x0, y0), (x1, y1) = ring.min(axis=0), ring.max(axis=0)
        if x1 < lon_min or x0 > lon_max or y1 < lat_min or y0 > lat_max:
            continue
        clipped = shapely.clip_by_rect(shapely.Polygon(ring), lon_min, lat_min, lon_max, lat_max)
        (holes if _ring_area(ring) > 0 else shells).append(clipped)
    ocean = shapely.union_all(shells)
    if holes:
        ocean = shapely.difference(ocean, shapely.union_all(holes))
    shapely.prepare(ocean)
    return ocean


def great_circle_points(lat: np.ndarray, lon: np.ndarray, per_leg: int = 16) -> np.ndarray:
    """``(n_legs, per_leg + 1, 2)`` [lon, lat] points along each leg's great circle, lon in [-180, 180)."""
    phi, lam = np.radians(lat), np.radians(lon)
    xyz = np.stack([np.cos(phi) * np.cos(lam), np.cos(phi) * np.sin(lam), np.sin(phi)], axis=1)
    a, b = xyz[:-1, None, :], xyz[1:, None, :]
    omega = np.arccos(np.clip(np.sum(a * b, axis=2, keepdims=True), -1.0, 1.0))
    f = np.linspace(0.0, 1.0, per_leg + 1)[None, :, None]
    with np.errstate(invalid="ignore", divide="ignore"):
        p = np.where(omega > 1e-12, (np.sin((1 - f) * omega) * a + np.sin(f * omega) * b) / np.sin(omega), a)
    return np.stack([np.degrees(np.arctan2(p[..., 1], p[..., 0])), np.degrees(np.arcsin(p[..., 2]))], axis=-1)


def legs_on_land(lat, lon, zip_path: str | Path, margin_deg: float = 0.5) -> list[int]:
    """Indices of the route legs that leave the Natural Earth ocean (empty when none does)."""
    lat, lon = np.asarray(lat, float), (np.asarray(lon, float) + 180.0) % 360.0 - 180.0
    if np.ptp(lon) > 180:
        raise ValueError("routes across the antimeridian are not supported by this check")
    ocean = natural_earth_ocean(zip_path, lat.min() - margin_deg, lat.max() + margin_deg,
                                lon.min() - margin_deg, lon.max() + margin_deg)
    legs = shapely.linestrings(great_circle_points(lat, lon))
    return np.flatnonzero(~shapely.covers(ocean, legs)).tolist()


@pytest.fixture(scope="module")
def ocean_zip(shared_data) -> Path:
    path = shared_data / "land" / "ne_10m_ocean.zip"
    if not path.is_file():
        pytest.skip(f"{path} not found")
    return path


@pytest.fixture(scope="module")
def ne_atlantic(shared_data):
    path = shared_data / "grib" / "gfs-0p25-ne-atlantic-2026030406.grb2"
    if not path.is_file():
        pytest.skip(f"{path} not found")
    return open_forecast([path])


def test_the_checker_sees_land(ocean_zip):
    # a leg across Brittany (Brest -> Saint-Brieuc) is on land; one off Ushant is not
    assert legs_on_land([48.38, 48.52], [-4.49, -2.76], ocean_zip) == [0]
    assert legs_on_land([48.0, 48.0, 47.0], [-6.0, -5.5, -5.5], ocean_zip) == []


def test_sample_passage_never_crosses_land(repo_root, ocean_zip, sails_as_claimed):
    wind = open_forecast([repo_root / "weather_samples" / "gfs-synthetic-biscay-0p25.grb2"])
    polar = robotic_sailboat_polar()
    route = plan_route(wind, polar, [(47.3, -3.6), (43.7, -8.3)], wind.time[0], nodes=1500).route
    assert legs_on_land(route.lat, route.lon, ocean_zip) == []
    sails_as_claimed(route, wind, polar)


def test_rounding_ushant_never_crosses_land(ne_atlantic, class40, ocean_zip, sails_as_claimed):
    # Bay of Biscay -> western Channel: the route has to go round Finistère and Ushant
    points = [(47.6, -4.2), (49.9, -3.5)]
    plan = plan_route(ne_atlantic, class40, points, ne_atlantic.time[4], nodes=3000)
    route = plan.route
    # round the mainland's western tip (Pointe de Corsen, 4.79W), via the Chenal du Four or off Ushant
    assert (route.lon.min() + 180) % 360 - 180 < -4.79
    assert legs_on_land(route.lat, route.lon, ocean_zip) == []
    sails_as_claimed(route, ne_atlantic, class40)


def test_real_forecast_is_direction_dependent(ne_atlantic, class40, ocean_zip, sails_as_claimed):
    a, b = (47.0, -5.5), (43.8, -8.5)
    depart = ne_atlantic.time[0]
    there = plan_route(ne_atlantic, class40, [a, b], depart, nodes=1500).route
    back = plan_route(ne_atlantic, class40, [b, a], depart, nodes=1500).route
    assert abs(there.duration_s / back.duration_s - 1.0) > 0.02, (there.duration_s, back.duration_s)
    assert there.great_circle_m == pytest.approx(back.great_circle_m)
    for route in (there, back):
        assert legs_on_land(route.lat, route.lon, ocean_zip) == []
        sails_as_claimed(route, ne_atlantic, class40)


def test_via_points_on_a_real_forecast(ne_atlantic, class40, ocean_zip, sails_as_claimed):
    via = [(46.0, -7.0), (45.0, -5.0)]
    route = plan_route(ne_atlantic, class40, [(47.0, -5.5), *via, (43.8, -8.5)], ne_atlantic.time[0], nodes=1500).route
    assert len(route.via_index) == 2
    for k, (lat, lon) in zip(route.via_index, via, strict=True):
        assert route.lat[k] == pytest.approx(lat) and (route.lon[k] - lon) % 360 == pytest.approx(0.0, abs=1e-9)
    assert legs_on_land(route.lat, route.lon, ocean_zip) == []
    sails_as_claimed(route, ne_atlantic, class40)


@pytest.mark.parametrize(("points", "offset_h"), [
    ([(47.0, -5.5), (43.8, -8.5)], 0),  # Bay of Biscay: the wind veers by 80 deg within 3 h
    ([(49.0, -6.0), (46.0, -12.0)], 24),  # western approaches: a front, 100 deg
])
def test_frontal_passages_sail_as_claimed(ne_atlantic, class40, points, offset_h, sails_as_claimed):
    depart = ne_atlantic.time[0] + np.timedelta64(offset_h, "h")
    plan = plan_route(ne_atlantic, class40, points, depart, tack_time_s=0.0, gybe_time_s=0.0)
    for route in (plan.graph_route, plan.route):
        check = sails_as_claimed(route, ne_atlantic, class40)
    assert check.max_wind_shift_deg() >= 30.0  # it is a frontal passage
