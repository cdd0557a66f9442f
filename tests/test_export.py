"""Route files (GPX 1.1, GeoJSON, CSV), atomic writes, and the route map figure."""

from __future__ import annotations

import csv
import json
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from sailopt.boat import robotic_sailboat_polar
from sailopt.errors import SailoptError
from sailopt.routing import export
from sailopt.routing.evaluate import evaluate_path
from sailopt.routing.export import (
    GPX_NS,
    SAILOPT_NS,
    UnsupportedFormatError,
    write_csv,
    write_geojson,
    write_gpx,
    write_route,
)
from sailopt.routing.graph import Graph
from sailopt.routing.search import fastest_route
from sailopt.weather import WindField

DEPART = np.datetime64("2026-03-04T06:00:00")
G = f"{{{GPX_NS}}}"
S = f"{{{SAILOPT_NS}}}"

# Child order of GPX 1.1 wptType and rteType (gpx.xsd), restricted to the elements we may write.
WPT_ORDER = ["ele", "time", "magvar", "geoidheight", "name", "cmt", "desc", "src", "link", "sym", "type", "extensions"]
RTE_ORDER = ["name", "cmt", "desc", "src", "link", "number", "type", "extensions", "rtept"]
GPX_ORDER = ["metadata", "wpt", "rte", "trk", "extensions"]


@pytest.fixture(scope="module")
def route():
    lat = np.array([43.0, 43.05, 43.0, 43.1, 43.15])
    lon = np.array([5.0, 5.1, 5.2, 5.3, 5.35])
    wind = WindField.uniform(6.0, 300.0, lat_range=(42.0, 45.0), lon_range=(4.0, 7.0),
                             time_range=(DEPART, DEPART + np.timedelta64(3, "D")), resolution_deg=0.5)
    return evaluate_path(lat, lon, wind, robotic_sailboat_polar(), DEPART, 60.0, 40.0, via_index=[2])


def _local(tag: str) -> str:
    return tag.split("}", 1)[1]


def _in_order(children: list[str], order: list[str]) -> bool:
    ranks = [order.index(c) for c in children]
    return ranks == sorted(ranks)


def test_gpx_is_gpx_11(route, tmp_path):
    path = write_gpx(route, tmp_path / "route.gpx")
    text = path.read_text(encoding="utf-8")
    assert text.startswith("<?xml version='1.0' encoding='UTF-8'?>")
    root = ET.parse(path).getroot()
    assert root.tag == f"{G}gpx"
    assert root.get("version") == "1.1" and root.get("creator")
    assert _in_order([_local(c.tag) for c in root], GPX_ORDER)
    for el in root.iter():
        assert el.tag.startswith((G, S)), el.tag  # only GPX elements, ours only inside extensions
    rtes = root.findall(f"{G}rte")
    assert len(rtes) == 1
    assert _in_order([_local(c.tag) for c in rtes[0]], RTE_ORDER)
    points = rtes[0].findall(f"{G}rtept")
    assert len(points) == route.n_waypoints
    names = []
    for i, pt in enumerate(points):
        lat, lon = float(pt.get("lat")), float(pt.get("lon"))
        assert -90 <= lat <= 90 and -180 <= lon < 180
        assert lat == route.lat[i] and lon == pytest.approx(route.lon[i])
        assert _in_order([_local(c.tag) for c in pt], WPT_ORDER)
        assert np.datetime64(pt.find(f"{G}time").text.rstrip("Z")) == route.time[i]
        names.append(pt.find(f"{G}name").text)
        ext = pt.find(f"{G}extensions")
        assert all(c.tag.startswith(S) for c in ext)
        if i < route.n_waypoints - 1:
            assert float(ext.find(f"{S}tws_ms").text) == route.tws_ms[i]
            assert float(ext.find(f"{S}twa_deg").text) == route.twa_deg[i]
            assert float(ext.find(f"{S}speed_ms").text) == route.speed_ms[i]
            assert ext.find(f"{S}tack").text in ("starboard", "port")
            for name in ("twd_deg", "course_deg"):
                assert ext.find(f"{S}{name}") is not None
        else:
            assert ext.find(f"{S}speed_ms") is None
    assert names == route.names() and names[2] == "via1"
    tags = [m.text for m in root.iter(f"{S}manoeuvre")]
    assert len(tags) == route.tacks + route.gybes


def test_gpx_wraps_longitudes(route, tmp_path):
    shifted = evaluate_path(route.lat, route.lon + 360.0,
                            WindField.uniform(6.0, 300.0, lat_range=(42.0, 45.0), lon_range=(364.0, 367.0),
                                              time_range=(DEPART, DEPART + np.timedelta64(3, "D"))),
                            robotic_sailboat_polar(), DEPART, 60.0, 40.0)
    root = ET.parse(write_gpx(shifted, tmp_path / "r.gpx")).getroot()
    lons = [float(p.get("lon")) for p in root.iter(f"{G}rtept")]
    np.testing.assert_allclose(lons, route.lon, atol=1e-9)


def test_track_gpx_is_gpx_11(tmp_path):
    from sailopt.routing.export import write_gpx_track

    time = DEPART + np.array([0, 10, 20]).astype("timedelta64[s]")
    path = write_gpx_track(np.array([45.5, 45.5001, 45.6]), np.array([355.0, -4.99, 10.0]), time,
                           tmp_path / "track.gpx", name="sailed")
    root = ET.parse(path).getroot()
    assert root.tag == f"{G}gpx" and root.get("version") == "1.1"
    assert [_local(c.tag) for c in root] == ["trk"]
    (trk,) = root
    assert trk.find(f"{G}name").text == "sailed"
    points = trk.findall(f"{G}trkseg/{G}trkpt")
    assert [(p.get("lat"), p.get("lon")) for p in points] == [
        ("45.5000000", "-5.0000000"), ("45.5001000", "-4.9900000"), ("45.6000000", "10.0000000")]
    assert [p.find(f"{G}time").text for p in points] == [
        "2026-03-04T06:00:00Z", "2026-03-04T06:00:10Z", "2026-03-04T06:00:20Z"]
    with pytest.raises(ValueError):
        write_gpx_track(np.zeros(2), np.zeros(3), time, tmp_path / "bad.gpx")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["track.gpx"]


def test_geojson(route, tmp_path):
    data = json.loads(write_geojson(route, tmp_path / "route.geojson").read_text())
    assert data["type"] == "FeatureCollection"
    line, *points = data["features"]
    assert line["geometry"]["type"] == "LineString"
    assert line["geometry"]["coordinates"][0] == [route.lon[0], route.lat[0]]
    assert line["properties"]["duration_s"] == route.duration_s
    assert len(points) == route.n_waypoints
    assert all(p["geometry"]["type"] == "Point" for p in points)
    assert points[-1]["properties"]["speed_ms"] is None
    assert points[1]["properties"]["twa_deg"] == route.twa_deg[1]
    assert points[0]["properties"]["time"] == "2026-03-04T06:00:00Z"


def test_geojson_splits_at_the_antimeridian():
    geometry = export._track_geometry(np.array([10.0, 10.0, 11.0]), np.array([179.0, 181.0, 182.0]))
    assert geometry["type"] == "MultiLineString"
    first, second = geometry["coordinates"]
    assert first[-1] == [180.0, 10.0] and second[0] == [-180.0, 10.0]
    assert second[-1] == [-178.0, 11.0]


def test_csv(route, tmp_path):
    with open(write_csv(route, tmp_path / "route.csv"), newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert len(rows) == route.n_waypoints
    assert rows[0]["name"] == "start" and rows[-1]["name"] == "goal"
    assert float(rows[1]["speed_ms"]) == route.speed_ms[1]
    assert rows[-1]["speed_ms"] == "" and rows[-1]["tack"] == ""
    assert rows[0]["time"] == "2026-03-04T06:00:00Z"
    assert float(rows[-1]["elapsed_s"]) == route.duration_s


def test_write_route_dispatch(route, tmp_path):
    for suffix in (".gpx", ".geojson", ".json", ".csv", ".GPX"):
        assert write_route(route, tmp_path / f"r{suffix}").stat().st_size > 0
    with pytest.raises(UnsupportedFormatError) as info:
        write_route(route, tmp_path / "r.kml")
    assert isinstance(info.value, SailoptError) and ".kml" in str(info.value)
    assert not (tmp_path / "r.kml").exists()


def test_writes_are_atomic(route, tmp_path, monkeypatch):
    target = tmp_path / "route.gpx"
    target.write_text("old")

    def broken(self, file, *args, **kwargs):
        with open(file, "w") as handle:
            handle.write("<gpx partial")
        raise OSError("disk full")

    monkeypatch.setattr(ET.ElementTree, "write", broken)
    with pytest.raises(OSError):
        write_gpx(route, target)
    assert target.read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["route.gpx"]


def test_route_map(tmp_path):
    from sailopt.plotting import plot_route_map, save_figure

    rng = np.random.default_rng(0)
    lat = np.r_[43.0, 43.25, rng.uniform(43.0, 43.25, 60)]
    lon = np.r_[5.2, 5.2, rng.uniform(5.0, 5.4, 60)]
    d = np.hypot(lat[:, None] - lat[None, :], (lon[:, None] - lon[None, :]) * 0.73)
    src, dst = np.nonzero((d > 0) & (d < 0.08))
    graph = Graph.from_edges(lat, lon, src, dst)
    wind = WindField.uniform(7.0, 10.0, lat_range=(42.5, 44.0), lon_range=(4.5, 6.0),
                             time_range=(DEPART, DEPART + np.timedelta64(3, "D")), resolution_deg=0.25)
    route = fastest_route(graph, wind, robotic_sailboat_polar(), DEPART, [0, 1])
    out = save_figure(plot_route_map(route, wind=wind, graph=graph, title="test"), tmp_path / "map.png")
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    bare = save_figure(plot_route_map(route, coastline=False), tmp_path / "bare.svg")
    assert b"<svg" in bare.read_bytes()[:500]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bare.svg", "map.png"]
