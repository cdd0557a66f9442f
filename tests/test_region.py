"""Roadmap regions: membership against independent great-circle geometry, uniform sampling, area."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sailopt.geo import EARTH_RADIUS_M, distance_m, intermediate_points
from sailopt.routing.region import corridor_region, passage_region

lats = st.floats(-60.0, 60.0)
lons = st.floats(-180.0, 180.0)


@settings(max_examples=40, deadline=None)
@given(lat1=lats, lon1=lons, lat2=lats, lon2=lons, detour=st.floats(0.05, 1.5), seed=st.integers(0, 2**31))
def test_ellipse_membership_is_the_detour_bound(lat1, lon1, lat2, lon2, detour, seed) -> None:
    length = float(distance_m(lat1, lon1, lat2, lon2))
    region = passage_region(np.array([lat1, lat2]), np.array([lon1, lon2]), detour, 20_000.0)
    slack = max(detour * length, 20_000.0)
    rng = np.random.default_rng(seed)
    lat = rng.uniform(-89, 89, 2000)
    lon = rng.uniform(-180, 180, 2000)
    excess = distance_m(lat1, lon1, lat, lon) + distance_m(lat, lon, lat2, lon2) - length - slack
    clear = np.abs(excess) > 1.0  # away from the boundary, where round-off decides
    assert np.array_equal(region.contains(lat, lon)[clear], (excess <= 0)[clear])


@settings(max_examples=30, deadline=None)
@given(lat1=lats, lon1=lons, bearing=st.floats(0, 360), length_km=st.floats(1.0, 3000.0),
       width_km=st.floats(1.0, 300.0), seed=st.integers(0, 2**31))
def test_capsule_membership_is_the_distance_to_the_arc(lat1, lon1, bearing, length_km, width_km, seed) -> None:
    delta = length_km * 1e3 / EARTH_RADIUS_M
    phi1, lmb1, th = math.radians(lat1), math.radians(lon1), math.radians(bearing)
    phi2 = math.asin(math.sin(phi1) * math.cos(delta) + math.cos(phi1) * math.sin(delta) * math.cos(th))
    lmb2 = lmb1 + math.atan2(math.sin(th) * math.sin(delta) * math.cos(phi1), math.cos(delta) - math.sin(phi1) * math.sin(phi2))
    lat2, lon2 = math.degrees(phi2), math.degrees(lmb2)
    region = corridor_region(np.array([lat1, lat2]), np.array([lon1, lon2]), width_km * 1e3)
    rng = np.random.default_rng(seed)
    # points around the segment, and their distance to it from 2001 points along its great circle
    frac = rng.uniform(-0.3, 1.3, 300)
    c_lat, c_lon = intermediate_points(lat1, lon1, lat2, lon2, np.clip(frac, 0, 1))
    lat = np.clip(c_lat + rng.normal(0, 2.0 * width_km / 111.2, 300), -89.9, 89.9)
    lon = c_lon + rng.normal(0, 2.0 * width_km / 111.2, 300) / max(math.cos(math.radians(lat1)), 0.2)
    a_lat, a_lon = intermediate_points(lat1, lon1, lat2, lon2, np.linspace(0, 1, 2001))
    gap = distance_m(lat[:, None], lon[:, None], a_lat[None, :], a_lon[None, :]).min(axis=1)
    sag = length_km * 1e3 / 2000 / 2  # the sampled arc can be this much further than the arc itself
    inside = region.contains(lat, lon)
    assert np.all(inside[gap <= width_km * 1e3 - 1.0])
    assert not np.any(inside[gap > width_km * 1e3 + sag + 1.0])


@pytest.mark.parametrize("kind", ["ellipse", "capsule"])
def test_samples_are_inside_uniform_and_count_the_area(kind) -> None:
    lat, lon = np.array([46.0, 45.0, 43.5]), np.array([-8.0, -4.0, -6.0])
    region = passage_region(lat, lon, 0.3, 20_000.0) if kind == "ellipse" else corridor_region(lat, lon, 40_000.0)
    rng = np.random.default_rng(0)
    density = 1.0 / 3000.0**2
    s_lat, s_lon = region.sample(density, rng)
    assert region.contains(s_lat, s_lon).all()
    # uniform on the sphere over the union: a count in equal-area cells of the overlap region
    area = region.area_m2(np.random.default_rng(1), n=400_000)
    assert s_lat.size == pytest.approx(area * density, rel=4 / math.sqrt(area * density))
    if kind == "capsule":
        analytic = sum(2 * 40e3 * distance_m(lat[k], lon[k], lat[k + 1], lon[k + 1]) for k in range(2)) + math.pi * 40e3**2
        # the two capsules overlap at the joint: the union is smaller than the sum, by less than a disc
        assert analytic - math.pi * 40e3**2 < area < analytic
    # uniform: the area-weighted medians (latitude, longitude) of the region split the samples in half
    probe_lat = rng.uniform(s_lat.min(), s_lat.max(), 400_000)
    probe_lon = rng.uniform(s_lon.min(), s_lon.max(), 400_000)
    keep = region.contains(probe_lat, probe_lon)
    w = np.cos(np.radians(probe_lat[keep]))
    for probe, sample in ((probe_lat[keep], s_lat), (probe_lon[keep], s_lon)):
        order = np.argsort(probe)
        median = probe[order][np.searchsorted(np.cumsum(w[order]), 0.5 * w.sum())]
        assert np.mean(sample > median) == pytest.approx(0.5, abs=3.0 / math.sqrt(sample.size))


def test_a_region_needs_a_polyline_and_positive_sizes() -> None:
    with pytest.raises(ValueError, match="two"):
        corridor_region(np.array([45.0]), np.array([-5.0]), 1000.0)
    with pytest.raises(ValueError, match="positive"):
        corridor_region(np.array([45.0, 46.0]), np.array([-5.0, -5.0]), 0.0)
    with pytest.raises(ValueError, match="density"):
        corridor_region(np.array([45.0, 46.0]), np.array([-5.0, -5.0]), 10.0).sample(0.0, np.random.default_rng(0))
