"""Closed loop: local planner -> compiled C course controller -> simulator (the paper's §IV), and a mission.

The paper's bounds (Saoud et al. 2015, §IV): Fig. 6, max crosstrack 20 m with the course
controller against 256 m with the heading controller; Fig. 7, the heading controller ends with a
course error equal to the leeway, both course controllers near 0°, and the pure course
controller's rudder is more agitated than the switching one's during the first 5 s.
"""

from __future__ import annotations

import csv
import io
import itertools
import json
import math
import shutil
import subprocess
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from sailopt.boat import robotic_sailboat_course_polar, robotic_sailboat_polar
from sailopt.closed_loop import (
    CLOSED_LOOP_PLANNER_PARAMS,
    JSON_INF_VCRIT,
    LOG_EXTRA_COLUMNS,
    SWITCHING_VCRIT_FRACTION,
    ClosedLoopError,
    GuidedController,
    run_mission,
    run_scenario,
    sailed_polar_speed_ms,
    true_wind_estimate,
)
from sailopt.control import (
    CSV_LOG_COLUMNS,
    CompiledController,
    ControllerGains,
    SymbolicController,
    export_controller,
)
from sailopt.dynamics import BoatParams
from sailopt.errors import SailoptError
from sailopt.frames import apparent_wind_body, compass_to_yaw, wind_to_nwu
from sailopt.local.potential_field import LocalPlannerParams, PotentialFieldPlanner
from sailopt.sim import HeadingHoldController, Simulator, UniformWind
from sailopt.sim.sensors import Measurement
from sailopt.sim.steady import steady_state
from sailopt.units import ms_to_kn, wrap_pi

REPO = Path(__file__).resolve().parents[1]
SAMPLE = REPO / "weather_samples" / "gfs-synthetic-biscay-0p25.grb2"
P = BoatParams.robotic_sailboat()
RUN_KEYS = {"vcrit_ms", "max_crosstrack_m", "final_course_err_deg", "final_heading_err_deg",
            "rudder_tv_first5s_rad", "reached", "duration_s", "invalid_samples", "planner_holds"}

# (wind speed m/s, waypoint compass bearing deg) in a westerly: TWA 75° both tacks, 90°, and
# 75° in lighter and stronger wind.
SETUPS = [(4.0, 345.0), (4.0, 195.0), (4.0, 0.0), (3.0, 345.0), (6.0, 345.0)]


def test_simulator_stop_hook_ends_the_run():
    calls = []

    def stop(t_s, state):
        calls.append((t_s, state.copy()))
        return t_s >= 1.0 - 1e-9

    sim = Simulator(P, UniformWind(4.0, 270.0), HeadingHoldController(0.0))
    ds = sim.run([0, 0, 0, 0.5, 0, 0], 10.0, stop=stop)
    assert ds["time"].values[-1] == pytest.approx(1.0)
    assert ds.sizes["control_time"] == 10 and ds.sizes["time"] == 21
    assert np.allclose(calls[-1][1], [ds[k].values[-1] for k in ("x", "y", "psi", "v_long", "v_lat", "omega")])
    full = sim.run([0, 0, 0, 0.5, 0, 0], 2.0)
    assert np.array_equal(full["x"].values[:21], ds["x"].values)


def test_true_wind_estimate_inverts_the_apparent_wind():
    psi, v_long, v_lat, omega, mast = 0.4, 1.1, 0.08, 0.05, 0.3
    w = wind_to_nwu(5.0, 250.0)
    aws, awa, _ = apparent_wind_body(psi, v_long, v_lat + omega * mast, *w)
    c, s = math.cos(psi), math.sin(psi)
    m = Measurement(0.0, 0.0, 0.0, c * v_long - s * v_lat, s * v_long + c * v_lat, psi, omega, float(awa),
                    float(aws), 0.0)
    assert true_wind_estimate(m, mast) == pytest.approx((float(w[0]), float(w[1])), abs=1e-12)


def test_guided_controller_needs_the_compiled_controller():
    planner = PotentialFieldPlanner(robotic_sailboat_polar(), LocalPlannerParams(), [(100.0, 0.0)])
    with pytest.raises(ClosedLoopError, match="CompiledController"):
        GuidedController(planner, SymbolicController())
    with pytest.raises(ClosedLoopError):
        GuidedController(planner, CompiledController(), planner_period_s=0.0)


def test_invalid_scenario_arguments():
    assert issubclass(ClosedLoopError, SailoptError) and issubclass(ClosedLoopError, ValueError)
    with pytest.raises(ClosedLoopError, match="unknown scenario"):
        run_scenario("fig8")
    with pytest.raises(ClosedLoopError, match="switching"):
        run_scenario("fig6", ["switching"])
    with pytest.raises(ClosedLoopError):
        run_scenario("fig6", distance_m=-1.0)


@pytest.fixture(scope="module")
def fig6_paper():
    return run_scenario("fig6")


def test_fig6_default_setup_against_the_paper(fig6_paper, monkeypatch):
    course, heading = fig6_paper.runs["course"], fig6_paper.runs["heading"]
    assert course.reached and heading.reached
    assert course.max_crosstrack_m <= 20.0  # the paper: 20 m
    assert heading.max_crosstrack_m >= 5.0 * course.max_crosstrack_m
    # Log spiral of REFERENCE-NOTES.md with the heading controller's steady leeway.
    beta = math.radians(abs(heading.final_course_err_deg))
    spiral = 5000.0 * math.sin(beta) * math.exp(-beta / math.tan(beta))
    assert 0.7 * spiral <= heading.max_crosstrack_m <= 1.3 * spiral
    d = fig6_paper.to_dict()
    json.dumps(d, allow_nan=False)
    assert set(d["controllers"]) == {"course", "heading"}
    for run in d["controllers"].values():
        assert set(run) == RUN_KEYS
        assert run["invalid_samples"] == run["planner_holds"] == 0  # no clean sample is rejected
    assert d["controllers"]["heading"]["vcrit_ms"] == JSON_INF_VCRIT


@pytest.mark.parametrize(("tws", "bearing"), SETUPS[1:])
def test_fig6_course_beats_heading_across_setups(tws, bearing):
    r = run_scenario("fig6", wind_speed_ms=tws, waypoint_bearing_deg=bearing, distance_m=2000.0)
    course, heading = r.runs["course"], r.runs["heading"]
    assert course.reached and heading.reached
    assert course.max_crosstrack_m <= 10.0
    assert heading.max_crosstrack_m >= 3.0 * course.max_crosstrack_m
    assert heading.max_crosstrack_m >= 25.0


FIG7_SETUPS = [s for s in SETUPS if s[0] != 3.0]


@pytest.mark.parametrize(("tws", "bearing"), FIG7_SETUPS)
def test_fig7_final_errors(tws, bearing):
    r = run_scenario("fig7", wind_speed_ms=tws, waypoint_bearing_deg=bearing, max_duration_s=110.0)
    sw, course, heading = (r.runs[k] for k in ("switching", "course", "heading"))
    leeway = steady_state(P, tws, abs(r.twa_deg)).leeway_deg
    # Heading control: psi -> gamma_r, the course is off by the leeway (paper: 5.5°).
    assert abs(heading.final_heading_err_deg) < 0.3
    # (steady_state trims the sail for speed, the loop uses the linear law: 70-90 % of it)
    assert 0.6 * leeway < abs(heading.final_course_err_deg) < 1.1 * leeway
    # Both course controllers compensate the leeway (paper: -> 0°).
    assert abs(sw.final_course_err_deg) < 0.6 and abs(course.final_course_err_deg) < 0.6
    assert abs(sw.final_heading_err_deg) > 0.6 * leeway


# TWA 75°, 60°, 110° and 130° on both tacks (wind from 270°).
FIG7_BEARINGS = (345.0, 330.0, 20.0, 40.0, 195.0, 210.0, 160.0, 140.0)


@pytest.mark.parametrize("tws", [3.0, 4.0, 5.0, 6.0, 7.0, 8.0])
def test_fig7_switching_calms_the_early_rudder(tws):
    """The paper: the pure course controller's rudder oscillates during the first 5 s, the
    switching one's much less. Heading control sees no noise, so the rudder travel beyond its
    own is what the noisy course adds: the switching controller's is smaller on every bearing
    the boat starts on (no initial turn), and at most half where pure course control really
    oscillates (> 1 rad of extra travel in 5 s)."""
    oscillating = on_leg = 0
    for bearing, seed in itertools.product(FIG7_BEARINGS, (0, 1, 2)):
        r = run_scenario("fig7", wind_speed_ms=tws, waypoint_bearing_deg=bearing, max_duration_s=6.0, seed=seed)
        sw, course, heading = (r.runs[k].rudder_tv_first5s_rad for k in ("switching", "course", "heading"))
        gamma_r0 = r.runs["heading"].dataset["log_gamma_r"].values[0]
        if abs(wrap_pi(gamma_r0 - compass_to_yaw(bearing))) < math.radians(1.0):
            on_leg += 1
            assert sw < course, (bearing, seed)
        if course - heading > 1.0:
            oscillating += 1
            assert sw - heading < 0.5 * (course - heading), (bearing, seed)
    assert on_leg >= 18  # only the TWA 60° legs start with a turn (the no-go margin)
    # The premise holds in the paper's wind and around it; it fades as the boat gets going faster.
    if tws <= 6.0:
        assert oscillating >= 12


@pytest.mark.parametrize("tws", [3.0, 4.0, 6.0, 8.0])
def test_switching_vcrit_uses_the_speed_actually_sailed(tws):
    polar = robotic_sailboat_polar()
    beat, run = (float(a) for a in polar.no_go_deg(ms_to_kn(tws)))
    beat_speed = float(polar.speed(tws, math.radians(beat)))
    assert beat_speed > 0
    # A waypoint dead upwind is beaten to at the beat angle, not sailed at the polar's zero.
    assert sailed_polar_speed_ms(polar, tws, 0.0) == pytest.approx(beat_speed)
    assert sailed_polar_speed_ms(polar, tws, -0.5 * beat) == pytest.approx(beat_speed)
    assert sailed_polar_speed_ms(polar, tws, 180.0) == pytest.approx(float(polar.speed(tws, math.radians(run))))
    reach = 0.5 * (beat + run)
    assert sailed_polar_speed_ms(polar, tws, -reach) == pytest.approx(float(polar.speed(tws, math.radians(reach))))
    # fig7 towards a waypoint inside the no-go zone (TWA 30°): V_crit is a real speed, not 0.
    r = run_scenario("fig7", ["switching"], wind_speed_ms=tws, waypoint_bearing_deg=300.0, max_duration_s=0.5)
    assert r.runs["switching"].vcrit_ms == pytest.approx(SWITCHING_VCRIT_FRACTION * beat_speed)


def test_fig7_vcrit_above_the_boat_speed_stays_a_heading_controller():
    # The paper's V_crit = 1.3 m/s is near our boat's speed on this leg; any V_crit well above
    # the polar speed must keep the blend at heading control: the course is off by the leeway.
    twa = 270.0 - 345.0
    vcrit = 2.0 * float(robotic_sailboat_polar().speed(4.0, np.radians(twa)))
    run = run_scenario("fig7", ["switching"], vcrit_ms=vcrit, max_duration_s=110.0).runs["switching"]
    assert run.vcrit_ms == vcrit
    assert abs(run.final_course_err_deg) > 0.6 * steady_state(P, 4.0, abs(twa)).leeway_deg


def test_control_loop_calls_the_compiled_controller(monkeypatch):
    calls = []
    original = CompiledController.step

    def counting(self, measurement):
        assert type(self) is CompiledController
        calls.append(1)
        return original(self, measurement)

    monkeypatch.setattr(CompiledController, "step", counting)
    r = run_scenario("fig6", ["course"], max_duration_s=10.0)
    assert len(calls) == r.runs["course"].dataset.sizes["control_time"] == 100


@pytest.mark.skipif(shutil.which("make") is None or shutil.which("cc") is None, reason="needs make and cc")
def test_log_replayed_by_the_exported_c_demo(tmp_path):
    r = run_scenario("fig7", ["switching", "heading"], max_duration_s=30.0, log_dir=tmp_path / "logs")
    for name, run in r.runs.items():
        log = tmp_path / "logs" / f"fig7-{name}.csv"
        with log.open() as fh:
            rows = list(csv.DictReader(fh))
        assert tuple(rows[0])[: len(CSV_LOG_COLUMNS)] == CSV_LOG_COLUMNS
        assert tuple(rows[0])[len(CSV_LOG_COLUMNS):] == LOG_EXTRA_COLUMNS
        export = tmp_path / f"export-{name}"
        export_controller(export, run.gains)
        subprocess.run(["make", "-C", str(export)], check=True, capture_output=True)
        text = log.read_text()
        out = subprocess.run([str(export / "controller_demo")], input=text, capture_output=True, text=True,
                             check=True).stdout
        replay = np.array([float(row["delta_r"]) for row in csv.DictReader(io.StringIO(out))])
        logged = np.array([float(row["delta_r"]) for row in rows])
        assert replay.shape == logged.shape == (300,)
        assert np.max(np.abs(replay - logged)) <= 1e-9
        assert np.allclose(logged, run.dataset["log_delta_r"].values, atol=0, rtol=0)


def test_plot_scenario(tmp_path):
    from sailopt.plotting import plot_scenario, save_figure

    r = run_scenario("fig7", max_duration_s=20.0)
    path = save_figure(plot_scenario(r), tmp_path / "fig7.png")
    assert path.stat().st_size > 10_000


# Bad samples on the way, each just before a local-planner call (every 1 s): what the controller
# rejects (velocity, heading, yaw rate) and what the planner holds through (position, velocity, heading).
MISSION_FAULTS = {
    599.95: {"vx_ms": math.nan},
    1199.95: {"vy_ms": 1e15},
    1799.95: {"psi_rad": 1e17},
    2399.95: {"omega_rads": 100.0},
    2999.95: {"x_m": math.nan},
}


@pytest.fixture(scope="module")
def mission(tmp_path_factory):
    from sailopt.weather import open_forecast

    field = open_forecast([SAMPLE])
    out = tmp_path_factory.mktemp("mission")
    return run_mission(field, robotic_sailboat_course_polar(), (45.5, -5.0), (45.38, -4.85), field.time[0],
                       out_dir=out, sensor_faults=MISSION_FAULTS)


def test_mission_reaches_the_goal_on_time_with_bounded_crosstrack(mission):
    """Through the five bad samples of MISSION_FAULTS, counted where they were caught."""
    r = mission
    assert (r.invalid_samples, r.planner_holds) == (4, 4)
    assert r.to_dict()["invalid_samples"] == 4
    assert r.reached
    assert 10_000.0 < r.route.distance_m < 40_000.0
    assert abs(r.eta_error_s) <= 0.15 * r.planned_duration_s
    assert r.max_crosstrack_m <= 25.0
    assert len(r.legs) == len(r.leg_points) - 1 == len(r.waypoints_nwu) - 1
    assert r.leg_points[0] == 0 and r.leg_points[-1] == r.route.n_waypoints - 1
    assert sum(leg.planned_duration_s for leg in r.legs) == pytest.approx(r.planned_duration_s)
    assert sum(leg.sailed_duration_s for leg in r.legs) == pytest.approx(r.sailed_duration_s, abs=0.2)
    goal_dist = math.hypot(*(r.dataset["x"].values[-1] - r.waypoints_nwu[-1][0],
                             r.dataset["y"].values[-1] - r.waypoints_nwu[-1][1]))
    assert goal_dist <= 15.0
    d = r.to_dict()
    json.dumps(d, allow_nan=False)
    assert {"reached", "planned_duration_s", "sailed_duration_s", "eta_error_s", "planned_arrival",
            "sailed_arrival", "max_crosstrack_m", "legs", "files"} <= set(d)


def test_mission_files(mission):
    files = mission.files
    assert set(files) == {"route_gpx", "track_gpx", "control_log", "gains", "map", "timeseries"}
    assert ControllerGains.from_file(files["gains"]) == mission.gains
    ns = {"g": "http://www.topografix.com/GPX/1/1"}
    points = ET.parse(files["track_gpx"]).getroot().findall(".//g:trkpt", ns)
    assert len(points) >= mission.sailed_duration_s / 10.0
    first, last = points[0], points[-1]
    assert float(first.get("lat")) == pytest.approx(45.5, abs=1e-6)
    assert float(last.get("lat")) == pytest.approx(float(mission.route.lat[-1]), abs=2e-4)
    goal_lon = (float(mission.route.lon[-1]) + 180.0) % 360.0 - 180.0  # the forecast's 0-360 convention
    assert float(last.get("lon")) == pytest.approx(goal_lon, abs=2e-4)
    assert all(p.find("g:time", ns) is not None for p in (first, last))
    assert files["map"].stat().st_size > 10_000 and files["timeseries"].stat().st_size > 10_000


# ---------------------------------------------------------------- beating through the closed loop


def _guided(waypoint, vcrit_ms=0.7):
    gains = ControllerGains(j33=P.j33, sigma_r=P.sigma_r, dt=0.1, v_crit=vcrit_ms)
    planner = PotentialFieldPlanner(robotic_sailboat_polar(), CLOSED_LOOP_PLANNER_PARAMS, [waypoint])
    return GuidedController(planner, CompiledController(gains), vane_x_m=P.mast_x_m)


@pytest.mark.parametrize("tws", [3.0, 4.0, 6.0])
def test_guided_controller_tacks_through_the_wind(tws):
    """Close hauled on starboard (TWA +50°), waypoint on the port-tack bearing: the planner switches
    gamma_r across the wind and the compiled controller tacks in <= 20 s without losing way."""
    s = steady_state(P, tws, 50.0)
    yaw0, yaw_wp = float(compass_to_yaw(320.0)), float(compass_to_yaw(200.0))  # wind from 270°: TWA +50 -> -70
    guided = _guided((500.0 * math.cos(yaw_wp), 500.0 * math.sin(yaw_wp)))
    ds = Simulator(P, UniformWind(tws, 270.0), guided).run([0, 0, yaw0, s.v_long_ms, s.v_lat_ms, 0], 40.0)
    log = guided.log_array()
    yaw1 = float(log["gamma_r"][-1])
    assert 180.0 < (-math.degrees(yaw1)) % 360.0 < 225.0  # compass: on port tack, TWA -45..-90
    err = np.degrees(np.abs(np.remainder(ds["psi"].values - yaw1 + math.pi, math.tau) - math.pi))
    done = np.flatnonzero(err < 15.0)
    assert done.size and ds["time"].values[done[0]] <= 20.0
    assert ds["v_long"].values.min() > 0.0
    assert ds["v_long"].values[-1] > 0.6 * s.v_long_ms


@pytest.mark.parametrize(("tws", "distance_m"), [(3.0, 1000.0), (4.0, 1500.0), (6.0, 1500.0)])
def test_guided_controller_beats_to_a_waypoint_dead_upwind(tws, distance_m):
    """Started at rest close hauled, the boat tacks inside the 50 m corridor up to a waypoint dead
    upwind, within 1.6 x the time the polar's best upwind VMG needs."""
    yaw = float(compass_to_yaw(270.0))
    guided = _guided((distance_m * math.cos(yaw), distance_m * math.sin(yaw)))
    vmg = float(robotic_sailboat_polar().best_vmg(tws, upwind=True)[1])
    bound = 1.6 * distance_m / vmg
    ds = Simulator(P, UniformWind(tws, 270.0), guided).run([0, 0, yaw + math.radians(50.0), 0, 0, 0], bound,
                                                           stop=guided.stop)
    assert guided.reached
    log = guided.log_array()
    assert np.count_nonzero(np.diff(log["mode_code"] == 5.0) & (log["mode_code"][1:] == 5.0)) >= 4  # tacks
    assert np.max(np.abs(log["crosstrack"])) < 70.0  # the corridor's 50 m plus a tack's overshoot
    t = ds["time"].values
    assert ds["v_long"].values[t > 30.0].min() > 0.0  # never in irons
