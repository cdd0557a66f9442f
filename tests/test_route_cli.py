"""The ``sailopt route`` contract: its JSON report, its output files, and clean failures.

Runs the CLI in-process through :func:`sailopt.cli.main` (fast), and once as a subprocess.
Every bad input must exit with status 2, print exactly one line on stderr that names the
problem (no traceback), and leave no output file behind, not even a partial or temporary one.
"""

from __future__ import annotations

import csv
import itertools
import json
import re
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from sailopt.cli import main

ISO_UTC = re.compile(r"^\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d(\.\d+)?Z$")
GPX = "{http://www.topografix.com/GPX/1/1}"
NODES = "1000"  # a third of the default: quicker, still routes the sample
SAMPLE_START = (47.3, -3.6)


def _run(capsys, *args: str) -> tuple[int, str, str]:
    code = main(["route", "--quiet", *args])
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture(scope="module")
def sample_run(tmp_path_factory):
    """One routed sample passage with every output format and the JSON report."""
    folder = tmp_path_factory.mktemp("route")
    outs = [folder / "r.gpx", folder / "r.geojson", folder / "r.csv"]
    import contextlib
    import io

    buffer = io.StringIO()
    with contextlib.redirect_stdout(buffer):
        code = main(["route", "--quiet", "--json", "--nodes", NODES, *[a for p in outs for a in ("--out", str(p))]])
    assert code == 0
    return json.loads(buffer.getvalue()), outs


def test_json_report_contract(sample_run):
    report, _ = sample_run
    for key in ("duration_s", "distance_m", "great_circle_m"):
        assert isinstance(report[key], float) and report[key] > 0
    assert report["distance_m"] >= report["great_circle_m"] * (1 - 1e-9)
    assert isinstance(report["tacks"], int) and isinstance(report["gybes"], int)
    assert ISO_UTC.match(report["depart"]) and ISO_UTC.match(report["arrive"])
    elapsed = np.datetime64(report["arrive"].rstrip("Z")) - np.datetime64(report["depart"].rstrip("Z"))
    assert abs(elapsed / np.timedelta64(1, "s") - report["duration_s"]) <= 1.0
    waypoints = report["waypoints"]
    assert len(waypoints) >= 2
    for wp in waypoints:
        assert -90 <= wp["lat"] <= 90
        assert -180 <= wp["lon"] < 180, "waypoint longitudes must use the same -180..180 convention as --start"
        assert ISO_UTC.match(wp["time"])
    assert (waypoints[0]["lat"], waypoints[0]["lon"]) == pytest.approx(SAMPLE_START)
    assert waypoints[0]["time"] == report["depart"] and waypoints[-1]["time"] == report["arrive"]
    stages = report["stages"]
    assert stages[0]["region"] == "ellipse" and all(st["region"] == "capsule" for st in stages[1:])
    # the coarse stage: a Poisson sample of about NODES nodes (plus a share near the coasts)
    assert 0.5 * int(NODES) < stages[0]["nodes"] < 2.0 * int(NODES)
    assert report["roadmap"]["nodes"] == stages[-1]["nodes"] and report["roadmap"]["edges"] > 0
    assert all(b["duration_s"] <= a["duration_s"] + 1e-6 for a, b in itertools.pairwise(stages))
    assert report["graph_duration_s"] == pytest.approx(stages[-1]["duration_s"])
    assert set(report["timings_s"]) >= {"roadmap", "search", "total"}
    assert report["timings_s"]["total"] >= report["timings_s"]["search"] >= 0


def test_gpx_geojson_csv_outputs(sample_run):
    report, (gpx, geojson, table) = sample_run
    n = len(report["waypoints"])
    root = ET.parse(gpx).getroot()
    assert root.tag == f"{GPX}gpx" and root.get("version") == "1.1"
    points = list(root.iter(f"{GPX}rtept"))
    assert len(points) == n
    for pt, wp in zip(points, report["waypoints"], strict=True):
        assert float(pt.get("lat")) == pytest.approx(wp["lat"]) and float(pt.get("lon")) == pytest.approx(wp["lon"])
        assert ISO_UTC.match(pt.find(f"{GPX}time").text)
    doc = json.loads(geojson.read_text())
    assert doc["type"] == "FeatureCollection"
    kinds = [f["geometry"]["type"] for f in doc["features"]]
    assert kinds[0] in ("LineString", "MultiLineString") and kinds.count("Point") == n
    with open(table, newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert len(rows) == n
    assert {"time", "lat", "lon", "speed_ms", "twa_deg"} <= set(rows[0])
    np.testing.assert_allclose([float(r["lon"]) for r in rows], [wp["lon"] for wp in report["waypoints"]], atol=1e-6)


def test_plot_is_written(tmp_path, capsys):
    png = tmp_path / "map.png"
    code, out, _ = _run(capsys, "--nodes", NODES, "--plot", str(png))
    assert code == 0 and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert str(png) in out


def _bad_obstacles(tmp_path: Path) -> Path:
    path = tmp_path / "bad-obstacles.geojson"
    path.write_text('{"type": "FeatureCollection", "features": [{"type": "Feature", '
                    '"geometry": {"type": "Point", "coordinates": [-5, 46]}, "properties": {}}]}')
    return path


def _not_json(tmp_path: Path) -> Path:
    path = tmp_path / "broken.geojson"
    path.write_text('{"type": "FeatureCollection", "features": [')
    return path


def _enclosing_ring(tmp_path: Path) -> Path:
    """A closed line obstacle (radius 0.5°) around the sample goal 43.7N 8.3W... minus the coast side."""
    lat0, lon0 = 44.2, -8.3
    angles = np.radians(np.linspace(0, 360, 73))
    ring = [[lon0 + 0.9 * np.sin(a), lat0 + 0.6 * np.cos(a)] for a in angles]
    path = tmp_path / "ring.geojson"
    path.write_text(json.dumps({"type": "FeatureCollection", "features": [
        {"type": "Feature", "geometry": {"type": "LineString", "coordinates": ring}, "properties": {"name": "ring"}}]}))
    return path


BAD_INPUTS = [
    ("start-on-land", ["--start", "47.0,-1.5"], r"start \(47\.00*, -1\.50*\) is on land"),
    ("via-on-land", ["--via", "46.5,-1.0"], r"via 1 \(46\.50*, -1\.00*\) is on land"),
    ("goal-outside", ["--goal", "40.0,-8.5"], r"goal .*outside the forecast"),
    ("depart-outside", ["--depart", "2026-02-01T00:00Z"], r"departure .*outside the forecast"),
    ("unknown-extension", ["--out", "{tmp}/route.kml"], r"route\.kml.*\.gpx"),
    ("unwritable-folder", ["--out", "{tmp}/missing/route.gpx"], r"missing.*does not exist"),
    ("obstacle-without-radius", ["--obstacles", "{bad_obstacles}"], r"bad-obstacles\.geojson: feature 0.*radius_m"),
    ("obstacles-not-json", ["--obstacles", "{not_json}"], r"broken\.geojson.*not valid JSON"),
    ("obstacles-missing", ["--obstacles", "{tmp}/nope.geojson"], r"nope\.geojson.*cannot read"),
    ("goal-enclosed", ["--obstacles", "{ring}"], r"no route to waypoint 1.*Closest point reached"),
]


@pytest.mark.parametrize(("name", "args", "message"), BAD_INPUTS, ids=[b[0] for b in BAD_INPUTS])
def test_bad_input_exits_2_with_one_line_and_no_files(tmp_path, capsys, name, args, message):
    out_dir = tmp_path / "out"
    out_dir.mkdir()
    subs = {"tmp": str(out_dir), "bad_obstacles": str(_bad_obstacles(tmp_path)),
            "not_json": str(_not_json(tmp_path)), "ring": str(_enclosing_ring(tmp_path))}
    argv = [a.format(**subs) for a in args]
    outputs = [] if "--out" in args else ["--out", str(out_dir / "r.gpx"), "--out", str(out_dir / "r.csv")]
    code, out, err = _run(capsys, "--nodes", NODES, *argv, *outputs, "--plot", str(out_dir / "r.png"))
    assert code == 2, (out, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("sailopt: error: ") and "Traceback" not in err
    assert re.search(message, lines[0]), lines[0]
    assert list(out_dir.rglob("*")) == [], "no output file (partial or temporary) may be left behind"


def test_cli_as_subprocess_fails_cleanly(tmp_path, repo_root):
    out = tmp_path / "r.gpx"
    proc = subprocess.run(
        [sys.executable, "-m", "sailopt.cli", "route", "--quiet", "--start", "47.0,-1.5", "--out", str(out)],
        capture_output=True, text=True, cwd=repo_root, timeout=120, check=False,
    )
    assert proc.returncode == 2
    assert proc.stdout == ""
    assert proc.stderr.strip().splitlines() == [proc.stderr.strip()]
    assert "start" in proc.stderr and "on land" in proc.stderr and "Traceback" not in proc.stderr
    assert not out.exists()


def test_map_labels_longitudes_in_plus_minus_180():
    from sailopt.plotting.route_map import _lon_formatter

    label = _lon_formatter(350.5, 357.7)  # the sample passage, stored 0-360 by the forecast
    assert [label(x, 0) for x in (351.0, 356.5, 360.0)] == ["\u22129", "\u22123.5", "0"]
    across = _lon_formatter(170.0, 195.0)  # spans the antimeridian: stays continuous
    assert [label(x, 0) for x in (175.0,)] == ["175"] and across(185.0, 0) == "185"
