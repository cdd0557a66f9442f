"""The course polar: TWA rows are angles between the course over ground (heading + leeway) and the wind."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from sailopt.boat import (
    ROBOTIC_SAILBOAT_COURSE_POLAR_PATH,
    read_opencpn,
    robotic_sailboat_course_polar,
    robotic_sailboat_polar,
)
from sailopt.dynamics import BoatParams
from sailopt.sim import polar_from_model as pfm
from sailopt.sim.polar_from_model import (
    BSP_DECIMALS,
    DEFAULT_TWA_DEG,
    TWA_DECIMALS,
    VMG_MERGE_DEG,
    _course_vmg_angles,
    _vmg_angles,
    course_angle_deg,
    course_steady_state,
    polar_from_model,
    write_model_polar,
)
from sailopt.sim.steady import steady_state
from sailopt.units import kn_to_ms, ms_to_kn

P = BoatParams.robotic_sailboat()
ROUND_KN = 0.5 * 10.0**-BSP_DECIMALS
"""Half a unit of the tables' speed rounding, knots."""
ROUND_DEG = 0.5 * 10.0**-TWA_DECIMALS
"""Half a unit of the tables' angle rounding, degrees."""


def _cell(polar, tws_kn: float, twa_deg: float) -> float:
    """The table's speed at an exact (TWS, TWA) node, knots."""
    i = int(np.flatnonzero(polar.twa_deg == twa_deg)[0])
    j = int(np.flatnonzero(polar.tws_kn == tws_kn)[0])
    return float(polar.bsp_kn[i, j])


def _gybing_speed_kn(tws_kn: float, course_deg: float) -> tuple[float, float]:
    """Largest course angle (the dead run's) and the speed made good along ``course_deg`` above it by gybing."""
    run = steady_state(P, kn_to_ms(tws_kn), 180.0)
    top = course_angle_deg(run)
    return top, float(ms_to_kn(run.speed_ms * math.cos(math.radians(180.0 - top))
                               / math.cos(math.radians(180.0 - course_deg))))


@pytest.mark.parametrize(("twa", "leeway", "course"), [
    (60.0, 8.0, 68.0),  # starboard tack, sliding to leeward: the course is further from the wind
    (-60.0, -8.0, 68.0),  # the same on port tack
    (178.0, -2.0, 176.0),  # near the run the model slides to windward
    (180.0, 1.5, 178.5),  # past the dead run the course is on the other side of the wind
    (179.0, 3.0, 178.0),
    (40.0, -3.0, 37.0),
])
def test_course_angle_is_heading_angle_plus_leeway(twa, leeway, course):
    state = dataclasses.replace(steady_state(P, 4.0, 90.0), twa_deg=twa, leeway_deg=leeway)
    assert course_angle_deg(state) == pytest.approx(course, abs=1e-12)


def test_course_angle_of_real_states_and_bad_input():
    port, starboard = steady_state(P, 4.0, -70.0), steady_state(P, 4.0, 70.0)
    assert course_angle_deg(starboard) == pytest.approx(70.0 + starboard.leeway_deg, abs=1e-9)
    assert course_angle_deg(port) == pytest.approx(course_angle_deg(starboard), abs=1e-6)
    assert 3.0 < course_angle_deg(starboard) - 70.0 < 10.0
    with pytest.raises(ValueError, match="no-go"):
        course_angle_deg(steady_state(P, 4.0, 10.0))
    with pytest.raises(ValueError, match="course_deg"):
        course_steady_state(P, 4.0, 190.0)
    with pytest.raises(ValueError, match="tws_ms"):
        course_steady_state(P, 0.0, 90.0)
    with pytest.raises(ValueError, match="angle must be one of"):
        polar_from_model(P, tws_kn=(4.0,), twa_deg=(0.0, 90.0), angle="bearing")


@pytest.mark.parametrize(("tws_kn", "row"), [
    (2.0, 50.0), (4.0, 55.0), (6.0, 60.0), (10.0, 56.9), (14.0, 58.0), (14.0, 90.0), (8.0, 120.0),
    (20.0, 150.0), (20.0, 175.0), (12.0, 177.0),
])
def test_shipped_course_rows_are_steady_courses(tws_kn, row):
    """Solving (cold) at the heading found makes the row's course, at the table's speed."""
    found = course_steady_state(P, kn_to_ms(tws_kn), row)
    cold = steady_state(P, kn_to_ms(tws_kn), found.twa_deg)
    assert course_angle_deg(cold) == pytest.approx(row, abs=1e-4)
    assert row - cold.twa_deg == pytest.approx(cold.leeway_deg, abs=1e-4)
    assert _cell(robotic_sailboat_course_polar(), tws_kn, row) == pytest.approx(
        ms_to_kn(cold.speed_ms), abs=ROUND_KN + 1e-9)


@pytest.mark.parametrize("tws_kn", [2.0, 10.0, 20.0])
def test_no_go_zone_is_below_the_smallest_course(tws_kn):
    """Pinching below ~37 deg raises the course again: the smallest course is the edge of the no-go zone."""
    tws_ms = kn_to_ms(tws_kn)
    courses, guess = [], None
    for heading in np.arange(60.0, 0.0, -0.25):
        guess = steady_state(P, tws_ms, heading, initial_guess=guess)
        if not guess.feasible:
            break
        courses.append(course_angle_deg(guess))
    smallest = min(courses)
    assert courses[-1] > smallest + 1.0  # the course map has a minimum inside the feasible headings
    assert course_steady_state(P, tws_ms, smallest - 0.01) is None
    assert course_steady_state(P, tws_ms, smallest) is not None
    course_table = robotic_sailboat_course_polar()
    column = course_table.bsp_kn[:, int(np.flatnonzero(course_table.tws_kn == tws_kn)[0])]
    assert np.all(column[course_table.twa_deg < smallest - 0.01] == 0.0)
    assert np.all(column[course_table.twa_deg >= smallest] > 0.0)


HEADING_TOL_DEG = 1e-6  # the heading root find's tolerance (polar_from_model's course search)


@settings(max_examples=15, deadline=None)
@given(tws_kn=st.floats(2.0, 20.0), heading=st.floats(35.0, 179.5))
@example(tws_kn=7.0, heading=39.0)  # found 4e-8 deg low by the root find: 1.1e-9 m/s slower (CI, stop 23)
def test_course_map_inverts_the_heading_map(tws_kn, heading):
    """The heading found for a steady state's course is that state's (or, pinched past the smallest
    course, a higher and faster heading making the same course)."""
    tws_ms = kn_to_ms(tws_kn)
    state = steady_state(P, tws_ms, heading)
    back = course_steady_state(P, tws_ms, course_angle_deg(state))
    assert course_angle_deg(back) == pytest.approx(course_angle_deg(state), abs=1e-6)
    assert back.twa_deg >= heading - HEADING_TOL_DEG
    # the heading is found to HEADING_TOL_DEG: the speed may fall short by what that much heading is worth
    speed_slack = abs(steady_state(P, tws_ms, heading - HEADING_TOL_DEG).speed_ms - state.speed_ms)
    assert back.speed_ms >= state.speed_ms - speed_slack - 1e-12
    if heading >= 45.0:
        assert back.twa_deg == pytest.approx(heading, abs=1e-4)
        assert back.speed_ms == pytest.approx(state.speed_ms, abs=1e-8)


@settings(max_examples=15, deadline=None)
@given(tws_kn=st.floats(2.0, 20.0), tenths=st.integers(1, 1800))
def test_course_table_speed_is_the_heading_speed(tws_kn, tenths):
    """Every course row's speed is the speed of the steady state at its heading (what the heading table
    holds at that heading), 0 in the no-go zone, and the gybing speed above the dead run's course."""
    row = tenths / 10.0
    table = polar_from_model(P, tws_kn=(tws_kn,), twa_deg=(0.0, row), angle="course")
    speed = float(table.bsp_kn[1, 0])
    found = course_steady_state(P, kn_to_ms(tws_kn), row)
    if found is not None:
        heading_table = steady_state(P, kn_to_ms(tws_kn), found.twa_deg)
        assert speed == pytest.approx(ms_to_kn(heading_table.speed_ms), abs=ROUND_KN + 1e-9)
    elif row < 90.0:
        assert speed == 0.0
    else:
        top, gybing = _gybing_speed_kn(tws_kn, row)
        assert row > top
        assert speed == pytest.approx(gybing, abs=ROUND_KN + 1e-9)


@pytest.mark.parametrize("tws_kn", [6.0, 10.0, 14.0])
def test_course_beat_is_the_heading_beat_plus_leeway(tws_kn):
    """The model's best-VMG course angle (a course-table row) exceeds the heading table's beat by the
    leeway there, less the <= 1 deg by which the course's optimum is sailed at a lower heading;
    and its true VMG beats the heading beat's, which the heading table overstates."""
    tws_ms = kn_to_ms(tws_kn)
    heading_beat = _vmg_angles(P, tws_ms, list(DEFAULT_TWA_DEG))[0]
    course_beat = _course_vmg_angles(P, tws_ms, list(DEFAULT_TWA_DEG))[0]
    at_heading_beat = steady_state(P, tws_ms, heading_beat)
    at_course_beat = course_steady_state(P, tws_ms, course_beat)
    assert 6.0 < at_heading_beat.leeway_deg < 10.0
    assert course_beat - heading_beat == pytest.approx(at_heading_beat.leeway_deg, abs=1.2)
    assert heading_beat - 1.2 < at_course_beat.twa_deg <= heading_beat + ROUND_DEG
    assert course_beat <= course_angle_deg(at_heading_beat) + ROUND_DEG
    true_vmg = at_heading_beat.speed_ms * math.cos(math.radians(course_angle_deg(at_heading_beat)))
    course_vmg = at_course_beat.speed_ms * math.cos(math.radians(course_beat))
    assert course_vmg >= true_vmg - 1e-5
    assert at_heading_beat.speed_ms * math.cos(math.radians(heading_beat)) > 1.1 * course_vmg
    for polar, beat in ((robotic_sailboat_polar(), heading_beat), (robotic_sailboat_course_polar(), course_beat)):
        assert np.min(np.abs(polar.twa_deg - beat)) < VMG_MERGE_DEG, (polar.name, beat)  # the beat is (near) a row


@pytest.mark.parametrize("tws_kn", [6.0, 20.0])
def test_rows_above_the_dead_run_course_are_made_good_by_gybing(tws_kn):
    top, _ = _gybing_speed_kn(tws_kn, 180.0)
    assert 176.0 < top < 180.0  # the dead run slides to windward: 180 deg is not a steady course
    assert course_steady_state(P, kn_to_ms(tws_kn), top + 0.01) is None
    course_table = robotic_sailboat_course_polar()
    rows = course_table.twa_deg[course_table.twa_deg > top]
    assert rows.size >= 1
    for row in rows:
        assert _cell(course_table, tws_kn, row) == pytest.approx(_gybing_speed_kn(tws_kn, row)[1],
                                                                abs=ROUND_KN + 1e-9)


def test_shipped_course_table_is_regenerated(repo_root):
    """Two columns of the shipped table are what the generator makes today, and it has their VMG rows."""
    path = repo_root / "sailopt" / "data" / "robotic_sailboat_course.pol"
    assert path == ROBOTIC_SAILBOAT_COURSE_POLAR_PATH
    header = path.read_text(encoding="utf-8").splitlines()[0]
    assert header.startswith("# robotic_sailboat_course: generated by sailopt.sim.polar_from_model --course "
                             "from robotic_sailboat_params.toml")
    assert "TWA is the COURSE angle" in header
    shipped = robotic_sailboat_course_polar()
    assert shipped is robotic_sailboat_course_polar() and shipped == read_opencpn(path)
    heading = robotic_sailboat_polar()
    np.testing.assert_array_equal(shipped.tws_kn, heading.tws_kn)
    assert set(DEFAULT_TWA_DEG) <= set(shipped.twa_deg)
    assert np.all(np.diff(shipped.twa_deg) >= VMG_MERGE_DEG)
    assert np.array_equal(shipped.twa_deg, np.round(shipped.twa_deg, TWA_DECIMALS))
    columns = [3, 7]  # 6 and 14 kn
    fresh = polar_from_model(P, tws_kn=shipped.tws_kn[columns], twa_deg=shipped.twa_deg, angle="course", workers=2)
    np.testing.assert_array_equal(fresh.bsp_kn, shipped.bsp_kn[:, columns])
    for tws_kn in shipped.tws_kn[columns]:
        for angle in _course_vmg_angles(P, kn_to_ms(tws_kn), list(DEFAULT_TWA_DEG)):
            assert np.min(np.abs(shipped.twa_deg - angle)) < VMG_MERGE_DEG, (tws_kn, angle)


def test_cli_course_flag_writes_a_course_table(tmp_path, monkeypatch):
    """``--course`` generates course angles and says so in the file (columns cut to 8 kn to stay cheap)."""
    calls = []

    def two_columns(params, **kwargs):
        calls.append(kwargs)
        return polar_from_model(params, tws_kn=(0.0, 8.0), **kwargs)

    monkeypatch.setattr(pfm, "polar_from_model", two_columns)
    course_out = pfm.main(["--course", str(tmp_path / "course.pol"), "--workers", "1"])
    heading_out = pfm.main([str(tmp_path / "heading.pol"), "--workers", "1"])
    assert [c["angle"] for c in calls] == ["course", "heading"] and all(c["vmg_angles"] for c in calls)
    assert course_out == tmp_path / "course.pol"
    course_header = course_out.read_text(encoding="utf-8").splitlines()[0]
    heading_header = heading_out.read_text(encoding="utf-8").splitlines()[0]
    assert course_header.startswith("# course: generated by sailopt.sim.polar_from_model --course from ")
    assert "COURSE" in course_header and "COURSE" not in heading_header
    written, shipped = read_opencpn(course_out), robotic_sailboat_course_polar()
    common = np.intersect1d(written.twa_deg, shipped.twa_deg)
    assert common.size >= len(DEFAULT_TWA_DEG)
    np.testing.assert_array_equal(written.speed_kn(8.0, common), shipped.speed_kn(8.0, common))
    with pytest.raises(ValueError, match="angle must be one of"):
        write_model_polar(written, tmp_path / "x.pol", "params.toml", angle="bearing")
