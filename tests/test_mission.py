"""The whole scheme on real passages: route -> local planner -> compiled C controller -> 3-DOF boat.

The default mission (``sailopt mission``: ``SAMPLE_MISSION_*``) is checked for what it must show
(several legs, an upwind section with tacks, a wind shift, a start from rest) and against its
targets with looser bounds than ``benchmarks/bench_mission.py`` holds it to (ETA within 3 %,
crosstrack <= 20 m outside manoeuvres); a downwind passage with gybes on the same forecast and a beat
in a current are sailed too, so the figures are not the default mission's alone.
"""

from __future__ import annotations

import csv
import math
import shutil
import subprocess
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from sailopt.boat import robotic_sailboat_course_polar
from sailopt.cli import SAMPLE_FORECAST, SAMPLE_MISSION_DEPART, SAMPLE_MISSION_GOAL, SAMPLE_MISSION_START
from sailopt.closed_loop import MISSION_PLANNER_PARAMS, MISSION_ROUTING, run_mission
from sailopt.control import ControllerGains, export_controller
from sailopt.frames import true_wind_angle
from sailopt.units import ms_to_kn
from sailopt.weather import CurrentField, open_forecast

ROOT = Path(__file__).resolve().parents[1]
CORRIDOR_M = MISSION_PLANNER_PARAMS.corridor_half_width_m


@pytest.fixture(scope="module")
def forecast():
    return open_forecast([ROOT / SAMPLE_FORECAST])


@pytest.fixture(scope="module")
def default(forecast, tmp_path_factory):
    out = tmp_path_factory.mktemp("default-mission")
    return run_mission(forecast, robotic_sailboat_course_polar(), SAMPLE_MISSION_START, SAMPLE_MISSION_GOAL,
                       SAMPLE_MISSION_DEPART, out_dir=out)


def _wind_from_deg(ds, i):
    return math.degrees(math.atan2(-float(ds["wind_y"].values[i]), -float(ds["wind_x"].values[i])))


def test_the_default_mission_is_a_multi_leg_upwind_passage_through_a_wind_shift(default):
    r = default
    ds = r.dataset
    assert r.reached
    assert len(r.legs) >= 3 and r.route.tacks >= 1
    assert r.refinement == "accepted"  # the graph-and-refined route is sailed
    assert r.planned_duration_s < r.graph_duration_s
    assert float(np.hypot(ds["v_long"].values[0], ds["v_lat"].values[0])) == 0.0  # from rest
    shift = (_wind_from_deg(ds, 0) - _wind_from_deg(ds, -1) + 180.0) % 360.0 - 180.0
    assert abs(shift) >= 45.0  # measured: the wind backs ~75° over the mission
    # an upwind section: ten minutes or more close hauled, within 5° of the polar's beat angle
    polar = robotic_sailboat_course_polar()
    twa = np.degrees(np.abs(true_wind_angle(ds["course"].values, ds["wind_x"].values, ds["wind_y"].values)))
    beat = polar.beat_angle_deg(ms_to_kn(np.hypot(ds["wind_x"].values, ds["wind_y"].values)))
    assert np.count_nonzero(np.abs(twa - beat) <= 5.0) * ds.attrs["dt_s"] >= 600.0


def test_the_default_mission_sails_as_planned(default):
    r = default
    assert abs(r.eta_error_fraction) <= 0.05
    assert r.max_crosstrack_m <= 30.0
    assert r.max_crosstrack_manoeuvring_m <= CORRIDOR_M
    assert r.sailing.longest_stall_s <= 30.0
    sailed_tacks = sum(m.kind == "tack" for m in r.manoeuvres)
    assert abs(sailed_tacks - r.route.tacks) <= 1
    assert r.sailing.no_go_s <= 20.0 * len(r.manoeuvres) + 60.0  # passing through the wind, not sailing in it
    assert sum(leg.planned_duration_s for leg in r.legs) == pytest.approx(r.planned_duration_s)
    assert sum(leg.sailed_duration_s for leg in r.legs) == pytest.approx(r.sailed_duration_s, abs=0.2)
    for leg in r.legs:
        assert abs(leg.sailed_duration_s - leg.planned_duration_s) <= 0.25 * leg.planned_duration_s + 60.0


def test_the_default_mission_files(default):
    files = default.files
    assert set(files) == {"route_gpx", "track_gpx", "control_log", "gains", "map", "timeseries"}
    ns = {"g": "http://www.topografix.com/GPX/1/1"}
    for key in ("route_gpx", "track_gpx"):
        lons = [float(p.get("lon")) for p in ET.parse(files[key]).getroot().iter() if p.get("lon") is not None]
        assert lons and all(-180.0 <= lon < 180.0 for lon in lons)
    points = ET.parse(files["track_gpx"]).getroot().findall(".//g:trkpt", ns)
    assert len(points) >= default.sailed_duration_s / 10.0
    assert np.all((default.track_lon >= -180.0) & (default.track_lon < 180.0))
    assert ControllerGains.from_file(files["gains"]) == default.gains


@pytest.mark.skipif(shutil.which("make") is None or shutil.which("cc") is None, reason="needs make and cc")
def test_the_default_missions_control_log_replays_through_the_exported_c(default, tmp_path):
    export = tmp_path / "c"
    export_controller(export, ControllerGains.from_file(default.files["gains"]))
    subprocess.run(["make", "-s", "-C", str(export)], check=True, capture_output=True)
    log = default.files["control_log"]
    out = subprocess.run([str(export / "controller_demo")], input=log.read_text(), capture_output=True, text=True,
                         check=True).stdout
    replay = np.array([float(row["delta_r"]) for row in csv.DictReader(out.splitlines())])
    logged = default.dataset["log_delta_r"].values
    assert replay.shape == logged.shape and replay.size > 100_000
    assert np.max(np.abs(replay - logged)) <= 1e-9


def test_a_downwind_passage_gybes_where_planned(forecast):
    r = run_mission(forecast, robotic_sailboat_course_polar(), (45.62, -5.6), (45.52, -5.35), "2025-12-02T22:00")
    assert r.reached and r.route.gybes >= 1
    assert abs(r.eta_error_fraction) <= 0.05
    assert abs(sum(m.kind == "gybe" for m in r.manoeuvres) - r.route.gybes) <= 1
    assert r.max_crosstrack_m <= 30.0 and r.max_crosstrack_manoeuvring_m <= CORRIDOR_M


def test_a_passage_in_a_current_is_sailed_with_it(forecast):
    """A 0.4 m/s current setting south-east across a beat: routed with it, then sailed in it, the local
    planner reckoning with the same current (courses over ground, no-go zones of the heading)."""
    lat, lon = np.arange(45.0, 46.01, 0.25), np.arange(-6.0, -4.99, 0.25)
    times = forecast.time[:60]
    shape = (times.size, lat.size, lon.size)
    currents = CurrentField.from_arrays(lat, lon, times, np.full(shape, 0.28), np.full(shape, -0.28))
    passage = (45.5, -5.0), (45.45, -5.08), forecast.time[0]
    r = run_mission(forecast, robotic_sailboat_course_polar(), *passage, routing=MISSION_ROUTING.replace(currents=currents))
    still = run_mission(forecast, robotic_sailboat_course_polar(), *passage)
    ds = r.dataset
    np.testing.assert_allclose(ds["current_x"].values, -0.28, atol=1e-12)  # NWU: south ...
    np.testing.assert_allclose(ds["current_y"].values, -0.28, atol=1e-12)  # ... and east
    assert r.reached and abs(r.eta_error_fraction) <= 0.05
    # legs planned on the edge of what the current lets the boat make good turn into beats along
    # them when the wind differs a little (measured 34 m): they stay inside the tacking corridor
    assert r.max_crosstrack_m <= CORRIDOR_M
    assert abs(r.planned_duration_s - still.planned_duration_s) > 0.02 * still.planned_duration_s
