"""Route files with the boat through the water, the current and the engine: GPX, CSV and GeoJSON carry
heading, speed through the water, speed over ground, current and engine seconds per waypoint, the
older columns and elements unchanged and in place."""

from __future__ import annotations

import csv
import json
import math
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sailopt.geo import distance_m, initial_bearing_rad
from sailopt.routing.export import GPX_NS, SAILOPT_NS, write_csv, write_geojson, write_gpx
from sailopt.routing.route import Route

DEPART = np.datetime64("2026-03-04T06:00:00")
G = f"{{{GPX_NS}}}"
S = f"{{{SAILOPT_NS}}}"
LAT = np.array([25.0, 25.3, 25.8, 26.4])
LON = np.array([-80.0, -79.8, -79.7, -79.75])

OLD_CSV_COLUMNS = ["index", "name", "time", "elapsed_s", "lat", "lon", "tws_ms", "twd_deg", "twa_deg", "speed_ms",
                   "course_deg", "tack", "manoeuvre", "cumulative_m"]
"""The CSV header before currents: kept as it was, in this order, at the front."""

WATER = ["heading_deg", "stw_ms", "current_ms", "current_deg", "motor_s"]
OLD_SEGMENT_ELEMENTS = ["tws_ms", "twd_deg", "twa_deg", "speed_ms", "course_deg", "tack"]


def _route(lat=LAT, lon=LON, **water) -> Route:
    """A route along ``lat``/``lon`` at 3 m/s over the ground; ``water`` the new per-waypoint arrays."""
    lat, lon = np.asarray(lat, float), np.asarray(lon, float)
    n = lat.size
    leg = distance_m(lat[:-1], lon[:-1], lat[1:], lon[1:])
    sog = np.r_[np.full(n - 1, 3.0), np.nan]
    elapsed = np.r_[0.0, np.cumsum(leg / 3.0)]
    segment = np.r_[np.ones(n - 1), np.nan]
    return Route(time=DEPART + np.round(elapsed).astype("timedelta64[s]"), elapsed_s=elapsed, lat=lat, lon=lon,
                 tws_ms=8.0 * segment, twd_deg=270.0 * segment, twa_deg=-95.0 * segment, speed_ms=sog,
                 course_deg=np.r_[np.degrees(initial_bearing_rad(lat[:-1], lon[:-1], lat[1:], lon[1:])), np.nan],
                 tack=np.r_[np.full(n - 1, -1), 0], manoeuvres=[""] * n, cumulative_m=np.r_[0.0, np.cumsum(leg)],
                 great_circle_m=float(leg.sum()), tack_time_s=60.0, gybe_time_s=40.0, **water)


@pytest.fixture(scope="module")
def in_current():
    """Through the Florida Strait: the Gulf Stream setting north, the engine on the first and third legs."""
    return _route(heading_deg=[18.5, 352.25, 4.0, np.nan], stw_ms=[2.25, 2.0, 1.5, np.nan],
                  current_ms=[1.2, 1.6, 0.0, 0.9], current_deg=[5.0, 10.5, np.nan, 12.0],
                  motor_s=[3600.0, 0.0, 1800.0, 0.0])


def _gpx_points(path):
    root = ET.parse(path).getroot()
    return root, root.findall(f"{G}rte/{G}rtept")


def _local(tag: str) -> str:
    return tag.split("}", 1)[1]


def test_gpx_carries_water_current_and_engine(in_current, tmp_path):
    route = in_current
    root, points = _gpx_points(write_gpx(route, tmp_path / "r.gpx"))
    for i, pt in enumerate(points[:-1]):
        ext = pt.find(f"{G}extensions")
        for name in ("speed_ms", *WATER):
            value = float(getattr(route, name)[i])
            element = ext.find(f"{S}{name}")
            if math.isnan(value):
                assert element is None, (i, name)
            else:
                assert float(element.text) == value, (i, name)
        # the older elements first, in their order, then the new ones
        assert [_local(c.tag) for c in ext] == [*OLD_SEGMENT_ELEMENTS, "cumulative_m",
                                                *(n for n in WATER if math.isfinite(getattr(route, n)[i]))]
    # the arrival has no segment: only its distance, even where the route holds a current there
    assert [_local(c.tag) for c in points[-1].find(f"{G}extensions")] == ["cumulative_m"]
    desc = root.find(f"{G}metadata/{G}desc").text
    assert desc.startswith(f"{route.duration_s / 3600:.2f} h, ")
    assert "0 gybes, 1.50 h under engine; departure 2026-03-04T06:00:00Z" in desc


def test_csv_carries_water_current_and_engine(in_current, tmp_path):
    route = in_current
    with open(write_csv(route, tmp_path / "r.csv"), newline="") as handle:
        header = next(csv.reader(handle))
        handle.seek(0)
        rows = list(csv.DictReader(handle))
    assert header == OLD_CSV_COLUMNS + WATER
    for name in ("speed_ms", "course_deg", *WATER):
        cells = [row[name] for row in rows]
        expected = getattr(route, name)
        assert [c == "" for c in cells] == list(np.isnan(expected)), name
        np.testing.assert_array_equal([float(c) for c in cells if c], expected[~np.isnan(expected)])


def test_geojson_carries_water_current_and_engine(in_current, tmp_path):
    route = in_current
    line, *points = json.loads(write_geojson(route, tmp_path / "r.geojson").read_text())["features"]
    assert line["properties"]["motor_s"] == 5400.0 == route.motor_total_s
    for name in WATER:
        got = [p["properties"][name] for p in points]
        assert got == [None if math.isnan(v) else float(v) for v in getattr(route, name)], name


def test_still_water_route_keeps_its_files(tmp_path):
    """A route built without the new fields: the older values as before, the new ones the defaults
    (heading = course, speed through the water = over the ground, no current, no engine)."""
    route = _route()
    root, points = _gpx_points(write_gpx(route, tmp_path / "r.gpx"))
    assert "engine" not in root.find(f"{G}metadata/{G}desc").text
    for i, pt in enumerate(points[:-1]):
        ext = pt.find(f"{G}extensions")
        assert [_local(c.tag) for c in ext] == [*OLD_SEGMENT_ELEMENTS, "cumulative_m", "heading_deg", "stw_ms",
                                                "current_ms", "motor_s"]
        assert float(ext.find(f"{S}heading_deg").text) == route.course_deg[i]
        assert float(ext.find(f"{S}stw_ms").text) == float(ext.find(f"{S}speed_ms").text) == route.speed_ms[i]
        assert float(ext.find(f"{S}current_ms").text) == 0.0 and float(ext.find(f"{S}motor_s").text) == 0.0
    with open(write_csv(route, tmp_path / "r.csv"), newline="") as handle:
        rows = list(csv.reader(handle))
    assert rows[0] == OLD_CSV_COLUMNS + WATER
    for row in rows[1:-1]:
        values = dict(zip(rows[0], row, strict=True))
        assert values["heading_deg"] == values["course_deg"] and values["stw_ms"] == values["speed_ms"]
        assert values["current_ms"] == "0.0" and values["current_deg"] == "" and values["motor_s"] == "0.0"


_maybe_nan = st.one_of(st.just(math.nan), st.floats(0.0, 359.999, allow_nan=False))


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    heading=st.lists(st.floats(0.0, 359.999, allow_nan=False), min_size=3, max_size=3),
    stw=st.lists(st.floats(0.0, 20.0, allow_nan=False), min_size=3, max_size=3),
    current=st.lists(st.floats(0.0, 5.0, allow_nan=False), min_size=4, max_size=4),
    current_deg=st.lists(_maybe_nan, min_size=4, max_size=4),
    motor=st.lists(st.floats(0.0, 1e6, allow_nan=False), min_size=3, max_size=3),
)
def test_files_give_back_the_route_values(tmp_path, heading, stw, current, current_deg, motor):
    """Every value written reads back bit for bit, NaN as an empty cell / a missing element."""
    route = _route(heading_deg=[*heading, np.nan], stw_ms=[*stw, np.nan], current_ms=current,
                   current_deg=current_deg, motor_s=[*motor, 0.0])
    with open(write_csv(route, tmp_path / "r.csv"), newline="") as handle:
        rows = list(csv.DictReader(handle))
    _, points = _gpx_points(write_gpx(route, tmp_path / "r.gpx"))
    for name in WATER:
        expected = getattr(route, name)
        from_csv = np.array([float(row[name]) if row[name] else np.nan for row in rows])
        np.testing.assert_array_equal(from_csv, expected)
        from_gpx = [pt.find(f"{G}extensions/{S}{name}") for pt in points[:-1]]
        np.testing.assert_array_equal([np.nan if e is None else float(e.text) for e in from_gpx], expected[:-1])
    assert (f"{route.motor_total_s / 3600:.2f} h under engine" in ET.parse(tmp_path / "r.gpx").getroot().find(
        f"{G}metadata/{G}desc").text) == (route.motor_total_s > 0)
