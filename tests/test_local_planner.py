"""Tests of the potential-field local planner (sailopt.local), with a pure-kinematic boat.

The kinematic harness moves a point boat along ``gamma_r`` (plus an optional leeway towards
leeward) at the polar speed in a uniform (or shifting) wind, integrated at 1 Hz. The polars are
built here so the tests do not move when the shipped polar is regenerated.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from sailopt.boat import Polar
from sailopt.errors import SailoptError
from sailopt.frames import apparent_wind_body, true_wind_angle, wind_to_nwu
from sailopt.local import (
    LocalCommand,
    LocalPlannerError,
    LocalPlannerParams,
    MovingCircle,
    PotentialFieldPlanner,
    cpa_clearance_m,
)
from sailopt.sail_trim import ardupilot_trim, piecewise_linear_trim

TWA_DEG = [0, 30, 35, 40, 45, 50, 60, 70, 80, 90, 100, 110, 120, 130, 140, 150, 160, 170, 180]
TWS_KN = [0, 4, 8, 12, 16, 20]
# Shape of the earlier hand-made robotic-boat polar: beat 45°, run ~161°.
SHAPE_GYBING = [
    0,
    0,
    0.34,
    0.66,
    0.73,
    0.77,
    0.85,
    0.91,
    0.95,
    0.96,
    0.96,
    0.95,
    0.91,
    0.85,
    0.78,
    0.72,
    0.68,
    0.64,
    0.62,
]
# A boat fastest dead downwind (run 180°) that points higher (beat ~40°).
SHAPE_RUNNING = [
    0,
    0,
    0.55,
    0.80,
    0.83,
    0.85,
    0.88,
    0.90,
    0.92,
    0.93,
    0.94,
    0.95,
    0.96,
    0.97,
    0.98,
    0.99,
    1.0,
    1.0,
    1.0,
]

TWS_MS = 6.0
LEG_M = 2000.0


def make_polar(shape: list[float], name: str) -> Polar:
    speed = np.array(shape)[:, None] * 3.0 * np.tanh(np.array(TWS_KN)[None, :] / 6.0)
    return Polar(TWS_KN, TWA_DEG, np.round(speed, 3), name=name)


POLAR = make_polar(SHAPE_GYBING, "gybing")
POLAR_RUNNING = make_polar(SHAPE_RUNNING, "running")


@dataclass
class Track:
    """Result of a kinematic run: one row per call of the planner."""

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    commands: list[LocalCommand]

    @property
    def final(self) -> LocalCommand:
        return self.commands[-1]

    @property
    def tack_times(self) -> np.ndarray:
        tacks = np.array([c.tack for c in self.commands])
        return self.t[1:][tacks[1:] != tacks[:-1]]

    @property
    def max_crosstrack(self) -> float:
        return max(abs(c.crosstrack_m) for c in self.commands)


def sail(
    planner: PotentialFieldPlanner,
    polar: Polar,
    wind: Callable[[float], tuple[float, float]],
    t_max_s: float,
    leeway_rad: float = 0.0,
    moving: Callable[[float], tuple[MovingCircle, ...]] = lambda t: (),
    start: tuple[float, float] = (0.0, 0.0),
) -> Track:
    """Kinematic point boat at 1 Hz: heading = gamma_r, course = heading + leeway to leeward."""
    x, y = start
    psi = 0.0
    ts, xs, ys, commands = [], [], [], []
    for i in range(int(t_max_s) + 1):
        t = float(i)
        wx, wy = wind(t)
        cmd = planner.step(t, x, y, psi, wx, wy, moving(t))
        ts.append(t)
        xs.append(x)
        ys.append(y)
        commands.append(cmd)
        if cmd.reached:
            break
        psi = cmd.gamma_r_rad
        twa = float(true_wind_angle(psi, wx, wy))
        speed = float(polar.speed(math.hypot(wx, wy), twa))
        course = psi + math.copysign(leeway_rad, twa)  # wind over starboard pushes to port (CCW)
        x += speed * math.cos(course)
        y += speed * math.sin(course)
    return Track(np.array(ts), np.array(xs), np.array(ys), commands)


def uniform(from_deg: float, tws_ms: float = TWS_MS) -> Callable[[float], tuple[float, float]]:
    wx, wy = (float(v) for v in wind_to_nwu(tws_ms, from_deg))
    return lambda t: (wx, wy)


def best_speed_towards(polar: Polar, tws_ms: float, from_deg: float, bearing_rad: float) -> float:
    """Fastest speed made good towards a bearing, mixing at most two headings (convex hull of the polar)."""
    wx, wy = wind_to_nwu(tws_ms, from_deg)
    theta = np.radians(np.arange(0.0, 360.0, 0.5))
    v = polar.speed(tws_ms, true_wind_angle(theta, wx, wy))
    along, across = v * np.cos(theta - bearing_rad), v * np.sin(theta - bearing_rad)
    single = along[np.abs(across) < 1e-9].max(initial=0.0)
    left, right = across > 1e-9, across < -1e-9
    a_l, b_l = along[left][:, None], across[left][:, None]
    a_r, b_r = along[right][None, :], across[right][None, :]
    return max(single, float((a_l + (a_r - a_l) * b_l / (b_l - b_r)).max()))


def planner(polar: Polar = POLAR, waypoints=((LEG_M, 0.0),), **overrides) -> PotentialFieldPlanner:
    obstacles = overrides.pop("obstacles", ())
    trim = overrides.pop("trim", ardupilot_trim)
    return PotentialFieldPlanner(polar, LocalPlannerParams(**overrides), waypoints, obstacles, trim=trim)


# --------------------------------------------------------------------------------------------
# No-go zones


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    polar=st.sampled_from([POLAR, POLAR_RUNNING]),
    from_deg=st.floats(0.0, 360.0, exclude_max=True),
    tws=st.floats(1.0, 12.0),
    pos=st.tuples(st.floats(-3000, 3000), st.floats(-3000, 3000)),
    wp=st.tuples(st.floats(-3000, 3000), st.floats(-3000, 3000)),
    psi=st.floats(-math.pi, math.pi),
    obstacles=st.lists(
        st.tuples(st.floats(-80, 80), st.floats(-80, 80), st.floats(1, 60), st.floats(-3, 3), st.floats(-3, 3)),
        max_size=3,
    ),
    corridor=st.sampled_from([None, 20.0, 50.0]),
)
def test_never_commands_a_no_go_heading(polar, from_deg, tws, pos, wp, psi, obstacles, corridor):
    circles = [MovingCircle(pos[0] + dx, pos[1] + dy, r, vx, vy) for dx, dy, r, vx, vy in obstacles]
    pl = planner(polar, waypoints=[wp], corridor_half_width_m=corridor)
    wx, wy = (float(v) for v in wind_to_nwu(tws, from_deg))
    beat_deg = float(polar.beat_angle_deg(tws / 0.514444))
    run_deg = float(polar.run_angle_deg(tws / 0.514444))
    # A few calls, so hysteresis, tack lock and the corridor latch take part.
    for i, (dx, dy) in enumerate([(0.0, 0.0), (30.0, -20.0), (-25.0, 60.0)]):
        cmd = pl.step(float(i), pos[0] + dx, pos[1] + dy, psi, wx, wy, circles)
        if cmd.reached:
            break
        twa_deg = abs(math.degrees(float(true_wind_angle(cmd.gamma_r_rad, wx, wy))))
        assert twa_deg >= beat_deg - 0.5
        assert twa_deg <= run_deg + 0.5
        assert -math.pi <= cmd.gamma_r_rad < math.pi
        assert cmd.tack == (1 if float(true_wind_angle(cmd.gamma_r_rad, wx, wy)) >= 0 else -1)


def test_potential_is_infinite_exactly_in_the_no_go_sectors():
    pl = planner()
    wx, wy = uniform(0.0)(0.0)
    terms = pl.potential(0.0, 0.0, 0.0, wx, wy)
    abs_twa = np.abs(true_wind_angle(terms.headings_rad, wx, wy))
    beat, run = pl.no_go_limits_rad(TWS_MS)
    assert beat == pytest.approx(math.radians(45.0 + 2.0), abs=1e-3)
    np.testing.assert_array_equal(np.isinf(terms.total), (abs_twa < beat) | (abs_twa > run))
    # The shoulder is smooth (continuous) and vanishes one band away from the edge.
    outside = ~np.isinf(terms.no_go)
    assert np.all(terms.no_go[outside] <= LocalPlannerParams().no_go_band_gain + 1e-12)
    assert np.all(
        terms.no_go[outside & (abs_twa > beat + math.radians(4.0)) & (abs_twa < run - math.radians(4.0))] == 0
    )


# --------------------------------------------------------------------------------------------
# Reaching the waypoint from every wind direction


@pytest.mark.parametrize("from_deg", range(0, 360, 15))
def test_reaches_waypoint_from_every_wind_direction_within_corridor(from_deg):
    pl = planner()
    optimum_s = LEG_M / best_speed_towards(POLAR, TWS_MS, from_deg, 0.0)
    track = sail(pl, POLAR, uniform(from_deg), t_max_s=1.5 * optimum_s)
    assert track.final.reached, f"wind from {from_deg}°: not reached in {1.5 * optimum_s:.0f} s"
    # Tacks are instantaneous here, so the planner should be close to the polar's optimum.
    assert track.t[-1] <= 1.1 * optimum_s
    # 1 s of boat travel past the edge before the planner sees it.
    assert track.max_crosstrack <= 50.0 + 2.0
    gaps = np.diff(track.tack_times)
    assert np.all(gaps >= LocalPlannerParams().min_tack_interval_s)
    # Never pointed into the no-go zone on the way.
    wx, wy = uniform(from_deg)(0.0)
    abs_twa = np.abs(true_wind_angle(np.array([c.gamma_r_rad for c in track.commands]), wx, wy))
    assert np.degrees(abs_twa.min()) >= 45.0 and np.degrees(abs_twa.max()) <= 161.2


@pytest.mark.parametrize("from_deg", [0.0, 180.0])
def test_running_polar_reaches_waypoint_up_and_downwind(from_deg):
    track = sail(planner(POLAR_RUNNING), POLAR_RUNNING, uniform(from_deg), t_max_s=4000)
    optimum_s = LEG_M / best_speed_towards(POLAR_RUNNING, TWS_MS, from_deg, 0.0)
    assert track.final.reached and track.t[-1] <= 1.1 * optimum_s
    assert track.max_crosstrack <= 52.0


def test_dead_downwind_gybes_inside_the_corridor():
    track = sail(planner(), POLAR, uniform(180.0), t_max_s=4000)
    modes = {c.mode for c in track.commands}
    assert track.final.reached
    assert "gybe" in modes and "tack" not in modes
    assert len(track.tack_times) >= 3  # 2 km at ~20° off the wind axis, 100 m corridor
    assert track.max_crosstrack <= 52.0


def test_wind_shift_from_upwind_to_reach_and_back():
    def wind(t: float) -> tuple[float, float]:
        from_deg = 0.0 if t < 600 else (80.0 if t < 1200 else 350.0)
        return tuple(float(v) for v in wind_to_nwu(TWS_MS, from_deg))

    track = sail(planner(), POLAR, wind, t_max_s=5000)
    assert track.final.reached
    for t, cmd in zip(track.t, track.commands, strict=True):
        twa = abs(math.degrees(float(true_wind_angle(cmd.gamma_r_rad, *wind(t)))))
        assert 45.0 <= twa <= 161.2
    reach = [c for t, c in zip(track.t, track.commands, strict=True) if 620 <= t < 1200]
    assert all(c.tack == reach[0].tack for c in reach)  # no tacking on the reach


def test_multi_leg_route_visits_waypoints_in_order():
    route = [(800.0, 0.0), (800.0, 800.0), (0.0, 800.0), (0.0, 0.0)]
    track = sail(planner(waypoints=route), POLAR, uniform(30.0), t_max_s=8000)
    assert track.final.reached and track.final.waypoint_index == 3
    indices = np.array([c.waypoint_index for c in track.commands])
    assert np.all(np.diff(indices) >= 0)
    for k, (wx, wy) in enumerate(route):
        at_switch = np.flatnonzero(indices > k)
        i = at_switch[0] if at_switch.size else len(indices) - 1
        assert math.hypot(track.x[i] - wx, track.y[i] - wy) <= 60.0


# --------------------------------------------------------------------------------------------
# Hysteresis and corridor


def test_tack_count_on_dead_upwind_leg_is_bounded_and_no_chattering():
    width = 50.0
    with_corridor = sail(planner(corridor_half_width_m=width), POLAR, uniform(0.0), t_max_s=4000)
    without = sail(planner(corridor_half_width_m=None), POLAR, uniform(0.0), t_max_s=4000)
    assert with_corridor.final.reached and without.final.reached
    # Legs across the full corridor: distance * tan(beat) / (2 w) tacks, plus a few near the mark.
    beat = math.radians(47.0)
    expected = LEG_M * math.tan(beat) / (2 * width)
    n_with, n_without = len(with_corridor.tack_times), len(without.tack_times)
    assert 0.8 * expected <= n_with <= 1.5 * expected
    assert n_without < n_with
    for track in (with_corridor, without):
        assert np.all(np.diff(track.tack_times) >= 10.0)
    # Without a corridor the hysteresis alone lets the boat sail far off the line first.
    assert without.max_crosstrack > 3 * width


def test_no_hysteresis_chatters():
    track = sail(
        planner(hysteresis_gain=0.0, min_tack_interval_s=0.0, tack_lock_gain=0.0, corridor_half_width_m=None),
        POLAR,
        uniform(0.0),
        t_max_s=4000,
    )
    gaps = np.diff(track.tack_times)
    assert gaps.size > 0 and np.min(gaps) <= 2.0  # the failure hysteresis prevents


def test_corridor_forces_a_tack_when_heading_towards_the_edge():
    wx, wy = uniform(15.0)(0.0)  # waypoint 15° off the wind: one tack is favoured
    pl = planner(corridor_half_width_m=30.0)
    first = pl.step(0.0, 0.0, 0.0, 0.0, wx, wy)
    side = math.copysign(1.0, math.sin(first.gamma_r_rad))  # the edge the favoured tack heads to
    cmd = pl.step(1.0, 40.0, side * 31.0, first.gamma_r_rad, wx, wy)
    assert cmd.tack == -first.tack and cmd.mode == "tack"
    assert math.copysign(1.0, math.sin(cmd.gamma_r_rad)) == -side
    # Back inside, the favoured tack would win again (a fresh planner takes it) ...
    fresh = planner(corridor_half_width_m=30.0).step(20.0, 60.0, side * 10.0, 0.0, wx, wy)
    assert fresh.tack == first.tack
    # ... but the boat holds the new tack back to the line instead of short-tacking at the edge.
    later = pl.step(20.0, 60.0, side * 10.0, cmd.gamma_r_rad, wx, wy)
    assert later.tack == cmd.tack and later.mode == "corridor"
    released = pl.step(40.0, 80.0, -side * 1.0, later.gamma_r_rad, wx, wy)
    assert released.tack == first.tack and released.mode == "tack"


# --------------------------------------------------------------------------------------------
# Leeway: a heading-following boat traces the log spiral of the reference notes


def test_leeway_without_course_control_gives_the_log_spiral():
    beta = math.radians(5.0)
    track = sail(planner(corridor_half_width_m=None), POLAR, uniform(270.0), t_max_s=3000, leeway_rad=beta)
    assert track.final.reached
    spiral = LEG_M * math.sin(beta) * math.exp(-beta / math.tan(beta))
    assert track.max_crosstrack == pytest.approx(spiral, rel=0.05)


@pytest.mark.parametrize("from_deg", [0.0, 90.0, 180.0])
def test_leeway_still_reaches(from_deg):
    track = sail(planner(), POLAR, uniform(from_deg), t_max_s=5000, leeway_rad=math.radians(5.0))
    assert track.final.reached


# --------------------------------------------------------------------------------------------
# Obstacles


@pytest.mark.parametrize("from_deg", [0.0, 90.0, 180.0, 225.0])
def test_static_circle_on_the_line_is_avoided(from_deg):
    radius = 80.0
    circle = MovingCircle(1000.0, 0.0, radius)
    track = sail(planner(obstacles=[circle]), POLAR, uniform(from_deg), t_max_s=5000)
    clearance = np.hypot(track.x - circle.x_m, track.y - circle.y_m) - radius
    assert track.final.reached
    assert clearance.min() >= 0.0
    assert any(c.mode == "avoid" for c in track.commands)


def test_moving_circle_crossing_the_path_is_avoided():
    radius, vy = 20.0, -1.5
    y0 = -vy * 405.0  # an unaware boat on a beam reach meets it at x = 600 m

    def at(t: float) -> tuple[float, float]:
        return 600.0, y0 + vy * t

    def moving(t: float) -> tuple[MovingCircle, ...]:
        return (MovingCircle(*at(t), radius, 0.0, vy),)

    def min_clearance(track: Track) -> float:
        cx, cy = np.array([at(t) for t in track.t]).T
        return float(np.min(np.hypot(track.x - cx, track.y - cy)) - radius)

    unaware = sail(planner(), POLAR, uniform(90.0), t_max_s=3000)
    aware = sail(planner(), POLAR, uniform(90.0), t_max_s=3000, moving=moving)
    assert min_clearance(unaware) < 0.0
    assert min_clearance(aware) >= 5.0
    assert aware.final.reached


def test_known_moving_circle_is_propagated_from_time_zero():
    circle = MovingCircle(600.0, 607.5, 20.0, 0.0, -1.5)
    track = sail(planner(obstacles=[circle]), POLAR, uniform(90.0), t_max_s=3000)
    cy = circle.y_m + circle.vy_ms * track.t
    assert np.min(np.hypot(track.x - 600.0, track.y - cy)) - 20.0 >= 5.0


def test_cpa_clearance():
    rel_pos = np.array([[100.0, 0.0], [0.0, 50.0]])
    rel_vel = np.array([[[-1.0, 0.0], [0.0, 0.0]], [[-1.0, 1.0], [0.0, -2.0]]])
    clearance = cpa_clearance_m(rel_pos, rel_vel, np.array([10.0, 5.0]), horizon_s=60.0)
    assert clearance[0, 0] == pytest.approx(100.0 - 60.0 - 10.0)  # still closing at the horizon
    assert clearance[0, 1] == pytest.approx(45.0)  # no relative motion
    assert clearance[1, 0] == pytest.approx(math.hypot(50, 50) - 10.0)  # 45° off, CPA at 50 s
    assert clearance[1, 1] == pytest.approx(-5.0)  # straight through the centre


# --------------------------------------------------------------------------------------------
# Waypoint sequencing


def test_acceptance_radius_switches_waypoint():
    pl = planner(waypoints=[(100.0, 0.0), (100.0, 100.0)], acceptance_radius_m=10.0)
    wx, wy = uniform(270.0)(0.0)
    assert pl.step(0.0, 0.0, 0.0, 0.0, wx, wy).waypoint_index == 0
    assert pl.step(1.0, 89.0, 0.0, 0.0, wx, wy).waypoint_index == 0
    cmd = pl.step(2.0, 92.0, 3.0, 0.0, wx, wy)
    assert cmd.waypoint_index == 1 and not cmd.reached
    assert cmd.crosstrack_m == pytest.approx(8.0)  # new line (100, 0) -> (100, 100), boat 8 m to its left


def test_passing_the_perpendicular_line_switches_waypoint():
    pl = planner(waypoints=[(100.0, 0.0), (100.0, 300.0), (400.0, 300.0)], acceptance_radius_m=10.0)
    wx, wy = uniform(270.0)(0.0)
    pl.step(0.0, 0.0, 0.0, 0.0, wx, wy)
    assert pl.step(1.0, 99.0, -40.0, 0.0, wx, wy).waypoint_index == 0
    assert pl.step(2.0, 101.0, -40.0, 0.0, wx, wy).waypoint_index == 1  # 40 m off, but past it
    # Past two lines at once: beyond y = 300 on leg 2 and not yet near waypoint 3.
    assert pl.step(3.0, 150.0, 320.0, 0.0, wx, wy).waypoint_index == 2


def test_last_waypoint_latches_reached():
    pl = planner(waypoints=[(100.0, 0.0)])
    wx, wy = uniform(270.0)(0.0)
    before = pl.step(0.0, 0.0, 0.0, 0.0, wx, wy)
    done = pl.step(1.0, 95.0, 0.0, 0.0, wx, wy)
    assert done.reached and done.mode == "reached" and pl.reached
    assert done.gamma_r_rad == before.gamma_r_rad and done.omega_r_rad_s == 0.0
    assert pl.step(2.0, 0.0, 0.0, 0.0, wx, wy).reached  # stays reached


# --------------------------------------------------------------------------------------------
# Sail angle and reference rate


def test_sail_angle_follows_the_trim_law_monotone_in_awa():
    wx, wy = uniform(0.0)(0.0)
    psis = np.radians(np.arange(-180.0, 180.0, 5.0))
    awa, sail_angle = [], []
    for psi in psis:
        cmd = planner().step(0.0, 0.0, 0.0, float(psi), wx, wy)
        speed = float(POLAR.speed(TWS_MS, true_wind_angle(psi, wx, wy)))
        awa.append(abs(float(apparent_wind_body(psi, speed, 0.0, wx, wy)[1])))
        sail_angle.append(cmd.sail_angle_rad)
    order = np.argsort(awa)
    awa, sail_angle = np.array(awa)[order], np.array(sail_angle)[order]
    np.testing.assert_allclose(sail_angle, ardupilot_trim(awa), atol=1e-12)
    assert np.all(np.diff(sail_angle) >= -1e-12)
    assert sail_angle.min() >= 0.0 and sail_angle.max() <= math.pi / 2
    assert sail_angle[0] == 0.0 and sail_angle[-1] > 1.0  # sheeted in close-hauled, out running


def test_sail_angle_uses_given_trim_and_measured_velocity():
    pl = planner(trim=piecewise_linear_trim)
    wx, wy = uniform(270.0)(0.0)
    psi, velocity = 0.3, (1.2, 0.1)
    cmd = pl.step(0.0, 0.0, 0.0, psi, wx, wy, velocity_nwu=velocity)
    c, s = math.cos(psi), math.sin(psi)
    v_long, v_lat = c * velocity[0] + s * velocity[1], -s * velocity[0] + c * velocity[1]
    awa = float(apparent_wind_body(psi, v_long, v_lat, wx, wy)[1])
    assert cmd.sail_angle_rad == pytest.approx(float(piecewise_linear_trim(awa)))


def test_omega_r_is_the_filtered_rate_of_gamma_r():
    wx, wy = uniform(270.0)(0.0)  # beam reach: gamma_r follows the bearing
    fast, frozen = (
        planner(corridor_half_width_m=None),
        planner(corridor_half_width_m=None, rate_time_constant_s=math.inf),
    )
    for t in range(41):
        y = 10.0 * t  # the boat slides sideways: the bearing turns
        cmd = fast.step(float(t), 0.0, y, 0.0, wx, wy)
        assert frozen.step(float(t), 0.0, y, 0.0, wx, wy).omega_r_rad_s == 0.0
    bearing_rate = -10.0 * LEG_M / (LEG_M**2 + (10.0 * 40) ** 2)
    assert cmd.omega_r_rad_s == pytest.approx(bearing_rate, rel=0.1)


def test_omega_r_is_reset_across_a_tack():
    track = sail(planner(), POLAR, uniform(0.0), t_max_s=400)
    tacks = np.array([c.tack for c in track.commands])
    switched = np.flatnonzero(tacks[1:] != tacks[:-1]) + 1
    assert switched.size > 0
    assert all(track.commands[i].omega_r_rad_s == 0.0 for i in switched)
    assert max(abs(c.omega_r_rad_s) for c in track.commands) < 0.05


# --------------------------------------------------------------------------------------------
# Validation


@pytest.mark.parametrize(
    "change",
    [
        {"attraction_gain": 0.0},
        {"acceptance_radius_m": -1.0},
        {"corridor_half_width_m": 0.0},
        {"heading_resolution_rad": 0.5},
        {"obstacle_min_clearance_m": 60.0},
        {"tack_lock_gain": 0.1},
        {"hysteresis_gain": float("nan")},
        {"obstacle_horizon_s": math.inf},
        {"rate_jump_rad": 4.0},
        {"min_tack_interval_s": "10"},
    ],
)
def test_invalid_params_raise(change):
    with pytest.raises(LocalPlannerError) as info:
        replace(LocalPlannerParams(), **change)
    assert isinstance(info.value, SailoptError) and isinstance(info.value, ValueError)


def test_invalid_planner_inputs_raise():
    params = LocalPlannerParams()
    with pytest.raises(LocalPlannerError):
        PotentialFieldPlanner(POLAR, params, np.zeros((0, 2)))
    with pytest.raises(LocalPlannerError):
        PotentialFieldPlanner(POLAR, params, [[0.0, math.nan]])
    with pytest.raises(LocalPlannerError):
        PotentialFieldPlanner(POLAR, replace(params, no_go_margin_rad=math.radians(60)), [[1.0, 0.0]])
    with pytest.raises(LocalPlannerError):
        MovingCircle(0.0, 0.0, 0.0)
    pl = PotentialFieldPlanner(POLAR, params, [[100.0, 0.0]])
    pl.step(5.0, 0.0, 0.0, 0.0, 0.0, -6.0)
    with pytest.raises(LocalPlannerError):
        pl.step(4.0, 0.0, 0.0, 0.0, 0.0, -6.0)  # time going backwards
    with pytest.raises(LocalPlannerError):
        pl.step(math.nan, 0.0, 0.0, 0.0, 0.0, -6.0)  # the clock is not a measurement
    with pytest.raises(LocalPlannerError):
        pl.step(6.0, 0.0, 0.0, 0.0, 0.0, -6.0, velocity_nwu=(1.0,))


BAD_SAMPLES = [
    {"x_m": math.inf}, {"y_m": math.nan}, {"x_m": 3e7}, {"psi_rad": math.nan}, {"psi_rad": 1e17},
    {"wind_x": math.nan}, {"wind_y": 150.0}, {"velocity_nwu": (math.nan, 0.0)}, {"velocity_nwu": (1e15, 0.0)},
]


@pytest.mark.parametrize("bad", BAD_SAMPLES)
def test_bad_samples_hold_the_last_direction_and_change_nothing(bad):
    """A planner fed one bad sample answers every later sample as one that skipped it."""
    def sample(t):  # veering wind, boat sailing along the line
        return {"x_m": 1.5 * t, "y_m": 0.1 * t, "psi_rad": 0.05, "wind_x": -6.0 * math.cos(0.01 * t),
                "wind_y": -6.0 * math.sin(0.01 * t), "velocity_nwu": (1.5, 0.1)}

    skipping, faulty = planner(), planner()
    last = None
    for t in range(40):
        if t == 20:
            held = faulty.step(float(t), **(sample(t) | bad))
            assert held == replace(last, omega_r_rad_s=0.0, mode="hold")
            continue
        last = skipping.step(float(t), **sample(t))
        assert faulty.step(float(t), **sample(t)) == last
    assert (faulty.held_samples, skipping.held_samples) == (1, 0)


def test_a_bad_first_sample_holds_the_measured_heading():
    cmd = planner().step(0.0, math.nan, 0.0, 0.4, 0.0, -6.0)
    assert (cmd.gamma_r_rad, cmd.omega_r_rad_s, cmd.mode) == (pytest.approx(0.4, abs=1e-15), 0.0, "hold")
    cmd = planner().step(0.0, 0.0, 0.0, math.inf, 0.0, -6.0)
    assert (cmd.gamma_r_rad, cmd.mode) == (0.0, "hold")


def test_calm_wind_points_at_the_waypoint():
    cmd = planner(waypoints=[(0.0, 500.0)]).step(0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    assert cmd.gamma_r_rad == pytest.approx(math.pi / 2, abs=1e-9)
    assert cmd.mode == "direct"


@pytest.mark.parametrize("twa_deg", [150.0, 155.0, 140.0])
def test_a_new_leg_starts_on_its_own_gybe(twa_deg):
    """Downwind the two gybes' directions are close: the other-gybe penalty alone would hold the old
    gybe at the run edge long after the waypoint. The first call of a leg has no hysteresis."""
    wind = wind_to_nwu(TWS_MS, 0.0)  # from the north
    first, second = math.radians(twa_deg), -math.radians(twa_deg)  # yaw: TWA of a heading from north = its yaw
    wp1 = 300.0 * np.array([math.cos(first), math.sin(first)])
    wp2 = wp1 + 300.0 * np.array([math.cos(second), math.sin(second)])
    p = PotentialFieldPlanner(POLAR_RUNNING, LocalPlannerParams(no_go_margin_rad=0.0), [wp1, wp2])
    on_first = p.step(0.0, 0.0, 0.0, first, *wind)
    assert true_wind_angle(on_first.gamma_r_rad, *wind) > 0
    # within one leg the penalty holds the gybe when the bearing moves to the other one by as much
    held = PotentialFieldPlanner(POLAR_RUNNING, LocalPlannerParams(no_go_margin_rad=0.0), [wp2])
    held.step(0.0, *(wp2 - 300.0 * np.array([math.cos(first), math.sin(first)])), first, *wind)
    kept = held.step(20.0, *(wp2 - 300.0 * np.array([math.cos(second), math.sin(second)])), first, *wind)
    assert kept.waypoint_index == 0 and true_wind_angle(kept.gamma_r_rad, *wind) > 0
    switched = p.step(1.0, *(wp1 + 1.0), first, *wind)
    assert switched.waypoint_index == 1 and switched.mode == "gybe"
    assert math.degrees(float(true_wind_angle(switched.gamma_r_rad, *wind))) == pytest.approx(-twa_deg, abs=1.0)


@settings(max_examples=40, deadline=None)
@given(speed=st.floats(0.0, 0.6), toward=st.floats(-math.pi, math.pi), course=st.floats(-math.pi, math.pi))
def test_in_a_current_the_heading_makes_the_course_good(speed, toward, course):
    """The heading the planner reckons with makes the course over ground good (the current triangle)."""
    wind = wind_to_nwu(TWS_MS, 0.0)
    current = (speed * math.cos(toward), speed * math.sin(toward))
    p = PotentialFieldPlanner(POLAR, LocalPlannerParams(), [(1000.0, 0.0)])
    twa, tws, ok = p._wind_angles(np.array([course]), *wind, current)
    w_over_water = (wind[0] - current[0], wind[1] - current[1])
    assume(bool(ok[0]))
    heading = math.atan2(-w_over_water[1], -w_over_water[0]) + float(twa[0])
    boat = float(POLAR.speed(tws, twa[0]))
    ground = (boat * math.cos(heading) + current[0], boat * math.sin(heading) + current[1])
    across = math.cos(course) * ground[1] - math.sin(course) * ground[0]
    along = math.cos(course) * ground[0] + math.sin(course) * ground[1]
    assert abs(across) <= 0.02 * boat + 1e-9 and along > 0.0  # 1° scan, linear between


def test_a_cross_current_turns_a_sailable_course_into_a_beat():
    """Close reaching 8° outside the beat angle in still water; a current setting to windward across it
    needs a heading inside the no-go zone: the planner then beats instead of steering the bearing."""
    wind = wind_to_nwu(TWS_MS, 0.0)  # from the north
    p_still = PotentialFieldPlanner(POLAR, LocalPlannerParams(no_go_margin_rad=0.0, no_go_band_gain=0.0), [(0, 0)])
    beat = p_still.no_go_limits_rad(TWS_MS)[0]
    bearing = beat + math.radians(8.0)
    waypoint = [1000.0 * math.cos(bearing), 1000.0 * math.sin(bearing)]
    params = LocalPlannerParams(no_go_margin_rad=0.0, no_go_band_gain=0.0)
    still = PotentialFieldPlanner(POLAR, params, [waypoint]).step(0.0, 0.0, 0.0, bearing, *wind)
    assert still.gamma_r_rad == pytest.approx(bearing) and still.mode == "direct"
    leeward = bearing + math.pi / 2  # wind over starboard: the current sets the boat to port, 0.5 m/s
    current = (0.5 * math.cos(leeward), 0.5 * math.sin(leeward))
    drifting = PotentialFieldPlanner(POLAR, params, [waypoint]).step(0.0, 0.0, 0.0, bearing, *wind,
                                                                      current_nwu=current)
    assert drifting.mode == "beat" and drifting.gamma_r_rad != pytest.approx(bearing)
