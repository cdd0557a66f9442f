"""What a mission measures (sailopt.closed_loop.mission_stats), on constructed runs with known answers."""

import itertools
import math

import numpy as np
import pytest
import xarray as xr
from hypothesis import given, settings
from hypothesis import strategies as st

from sailopt.boat import robotic_sailboat_course_polar
from sailopt.closed_loop.mission_stats import (
    MANOEUVRE_WINDOW_S,
    STALL_SPEED_MS,
    leg_stats,
    sailed_manoeuvres,
    sailing_stats,
)

DT, PERIOD = 0.05, 0.1


def _run(psi_deg, *, wind_from_deg=0.0, wind_ms=5.0, speed=None, x=None, y=None, legs=None, rudder_deg=None):
    """A dataset shaped like Simulator.run + attach_control_log: heading psi (deg, NWU yaw) every DT."""
    psi = np.radians(np.asarray(psi_deg, dtype=float))
    n = psi.size
    n_ctrl = (n - 1) // 2
    t = np.arange(n) * DT
    from_rad = math.radians(wind_from_deg)  # NWU yaw the wind comes from; the air goes the other way
    wind = np.full(n, -wind_ms * math.cos(from_rad)), np.full(n, -wind_ms * math.sin(from_rad))
    data = {
        "psi": ("time", psi), "course": ("time", psi),
        "x": ("time", np.zeros(n) if x is None else x), "y": ("time", np.zeros(n) if y is None else y),
        "speed": ("time", np.ones(n) if speed is None else speed),
        "wind_x": ("time", wind[0]), "wind_y": ("time", wind[1]),
        "log_waypoint_index": ("control_time", np.zeros(n_ctrl) if legs is None else legs),
        "log_delta_r": ("control_time", np.zeros(n_ctrl) if rudder_deg is None else np.radians(rudder_deg)),
    }
    return xr.Dataset(data, coords={"time": t, "control_time": np.arange(n_ctrl) * PERIOD},
                      attrs={"dt_s": DT, "control_period_s": PERIOD})


def test_a_tack_through_the_bow_and_a_gybe_through_the_stern():
    # wind from north (yaw 0): +45 -> -45 crosses the bow; then bear away to -135 and gybe to +135 through 180
    psi = np.concatenate([np.full(200, 45.0), np.linspace(45, -45, 100), np.full(200, -45.0),
                          np.linspace(-45, -135, 50), np.full(200, -135.0), np.linspace(-135, -225, 100),
                          np.full(201, -225.0)])
    found = sailed_manoeuvres(_run(psi))
    assert [m.kind for m in found] == ["tack", "gybe"]
    assert found[0].time_s == pytest.approx((200 + 50) * DT, abs=DT)  # the bow crossing, mid-turn
    assert found[1].time_s == pytest.approx((200 + 100 + 200 + 50 + 200 + 50) * DT, abs=DT)


@settings(max_examples=60, deadline=None)
@given(wobble=st.floats(0.5, 9.5), cycles=st.integers(1, 20))
def test_hesitating_head_to_wind_counts_one_tack(wobble, cycles):
    """Crossing the wind axis back and forth within the hysteresis band is not a tack; the final side change is."""
    hesitation = wobble * np.sin(np.linspace(0, 2 * math.pi * cycles, 40 * cycles))
    psi = np.concatenate([np.full(100, 45.0), np.linspace(45, 0, 50), hesitation, np.linspace(0, -45, 50),
                          np.full(101, -45.0)])
    assert [m.kind for m in sailed_manoeuvres(_run(psi))] == ["tack"]


@settings(max_examples=60, deadline=None)
@given(wind_from=st.floats(-180, 180), tacks=st.integers(0, 6))
def test_the_tack_count_does_not_depend_on_the_wind_direction(wind_from, tacks):
    sides = [45.0 if k % 2 == 0 else -45.0 for k in range(tacks + 1)]
    parts = [np.full(100, sides[0])]
    for a, b in itertools.pairwise(sides):
        parts += [np.linspace(a, b, 60), np.full(100, b)]
    psi = np.concatenate([*parts, [sides[-1]]]) + wind_from
    assert len(sailed_manoeuvres(_run(psi, wind_from_deg=wind_from))) == tacks


def test_leg_crosstrack_is_split_around_manoeuvres():
    n = 2 * 6000 + 1  # 600 s
    t = np.arange(n) * DT
    y = np.where(np.abs(t - 300.0) < 5.0, -30.0, -3.0)  # 3 m right of the line; 30 m during the tack at 300 s
    psi = np.where(t < 300.0, 45.0, -45.0)
    ds = _run(psi, x=t, y=y)
    found = sailed_manoeuvres(ds)
    (leg,) = leg_stats(np.array([[0.0, 0.0], [600.0, 0.0]]), np.array([0.0, 590.0]), np.array(["tack"]), ds, found)
    assert leg.max_crosstrack_m == pytest.approx(3.0)
    assert leg.rms_crosstrack_m == pytest.approx(3.0)
    assert leg.max_crosstrack_manoeuvring_m == pytest.approx(30.0)
    assert (leg.planned_tacks, leg.sailed_tacks, leg.planned_gybes, leg.sailed_gybes) == (1, 1, 0, 0)
    assert leg.planned_duration_s == 590.0 and leg.sailed_duration_s == pytest.approx(600.0)
    assert MANOEUVRE_WINDOW_S > 5.0


def test_time_per_leg_follows_the_planner_waypoint():
    n = 2001
    legs = np.repeat([0, 1, 2], [300, 500, 200]).astype(float)
    ds = _run(np.full(n, 90.0), x=np.arange(n) * DT, legs=legs)
    stats = leg_stats(np.array([[0, 0], [30, 0], [80, 0], [100, 0]], dtype=float), np.array([0, 31, 80, 101.0]),
                      np.array(["", "", ""]), ds, [])
    assert [s.sailed_duration_s for s in stats] == pytest.approx([30.0, 50.0, 20.0])
    assert [s.planned_duration_s for s in stats] == pytest.approx([31.0, 49.0, 21.0])


def test_stall_no_go_and_rudder():
    polar = robotic_sailboat_course_polar()
    n = 2001  # 100 s
    t = np.arange(n) * DT
    speed = np.where((t >= 10.0) & (t < 42.5), 0.5 * STALL_SPEED_MS, 1.0)  # 32.5 s stalled
    lowest = float(polar.sailing_range_deg(5.0 / 0.514444)[0])  # where the polar's speed starts
    psi = np.where(t < 50.0, lowest - 1.0, lowest - 10.0)  # 50 s inside the no-go zone (with way on)
    rudder = np.tile([5.0, -5.0], 500)  # +-5 deg every control period: 100 deg/s
    s = sailing_stats(_run(psi, speed=speed, rudder_deg=rudder), polar)
    assert s.longest_stall_s == pytest.approx(32.5, abs=DT)
    assert s.no_go_s == pytest.approx(50.0, abs=DT)
    assert s.rudder_rms_deg == pytest.approx(5.0)
    assert s.rudder_rate_deg_s == pytest.approx(100.0)
