"""Polar interpolation, VMG, the OpenCPN / Expedition readers and writer, and the polar plot."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from sailopt.boat import (
    ROBOTIC_SAILBOAT_POLAR_PATH,
    Polar,
    read_expedition,
    read_opencpn,
    read_polar,
    robotic_sailboat_polar,
    write_opencpn,
)
from sailopt.errors import PolarError
from sailopt.units import KNOT_MS, kn_to_ms

SMALL = Polar(
    tws_kn=np.array([6.0, 10.0, 20.0]),
    twa_deg=np.array([40.0, 90.0, 150.0]),
    bsp_kn=np.array([[4.0, 6.0, 7.0], [6.0, 8.0, 9.0], [5.0, 7.0, 8.0]]),
    name="small",
)


# ----------------------------------------------------------------------------- interpolation


@pytest.mark.parametrize(
    ("tws", "twa", "expected"),
    [
        (10.0, 90.0, 8.0),  # node
        (8.0, 65.0, 6.0),  # centre of the cell (6,10) x (40,90): mean of 4, 6, 6, 8
        (15.0, 90.0, 8.5),  # along TWS only
        (20.0, 120.0, 8.5),  # along TWA only
        (10.0, 39.9, 0.0),  # below the first row: no-go
        (10.0, 0.0, 0.0),
        (10.0, 170.0, 7.0),  # above the last row: held
        (3.0, 90.0, 3.0),  # between TWS 0 and the first column: linear from 0
        (0.0, 90.0, 0.0),
        (35.0, 90.0, 9.0),  # above the last column: held
        (35.0, 180.0, 8.0),
    ],
)
def test_speed_kn_known_values(tws, twa, expected):
    assert SMALL.speed_kn(tws, twa) == pytest.approx(expected, abs=1e-12)


def test_speed_symmetric_and_wrapped():
    for twa in (-65.0, 295.0, 65.0 + 360.0, -65.0 - 720.0):
        assert SMALL.speed_kn(8.0, twa) == pytest.approx(6.0, abs=1e-12)


def test_speed_si_and_broadcasting():
    tws = kn_to_ms([[6.0], [10.0], [20.0]])
    twa = np.radians([40.0, 90.0, 150.0, -90.0])
    out = SMALL.speed(tws, twa)
    assert out.shape == (3, 4)
    np.testing.assert_allclose(out[:, :3], SMALL.bsp_kn.T * KNOT_MS, rtol=1e-12)
    np.testing.assert_allclose(out[:, 3], out[:, 1], rtol=1e-12)
    assert np.ndim(SMALL.speed(5.0, 1.0)) == 0


def test_nan_and_negative_input_give_nan():
    out = SMALL.speed_kn([np.nan, 10.0, -1.0], [90.0, np.nan, 90.0])
    assert np.isnan(out).all()


def test_zero_tws_column_is_used_as_is():
    polar = Polar(np.array([0.0, 10.0]), np.array([0.0, 180.0]), np.array([[1.0, 3.0], [1.0, 3.0]]))
    assert polar.speed_kn(5.0, 45.0) == pytest.approx(2.0)
    assert polar.speed_kn(0.0, 45.0) == pytest.approx(1.0)


# ----------------------------------------------------------------------------- validation


@pytest.mark.parametrize(
    ("tws", "twa", "bsp"),
    [
        ([10.0, 6.0], [40.0, 90.0], [[1, 1], [1, 1]]),  # TWS decreasing
        ([6.0, 6.0], [40.0, 90.0], [[1, 1], [1, 1]]),  # TWS repeated
        ([-1.0, 6.0], [40.0, 90.0], [[1, 1], [1, 1]]),  # TWS negative
        ([0.0], [40.0, 90.0], [[1], [1]]),  # only a 0 kn column
        ([6.0], [90.0, 40.0], [[1], [1]]),  # TWA decreasing
        ([6.0], [90.0, 190.0], [[1], [1]]),  # TWA > 180
        ([6.0], [90.0], [[1]]),  # a single TWA row
        ([6.0, 10.0], [40.0, 90.0], [[1, 1]]),  # wrong shape
        ([6.0], [40.0, 90.0], [[1], [-1]]),  # negative speed
        ([6.0], [40.0, 90.0], [[1], [np.nan]]),  # NaN speed
        ([6.0], [40.0, 90.0], [["a"], [1]]),  # not numeric
    ],
)
def test_invalid_tables_raise(tws, twa, bsp):
    with pytest.raises(PolarError, match="somewhere.pol"):
        Polar(tws, twa, bsp, source="somewhere.pol")


def test_polar_is_frozen_and_compares_tables():
    with pytest.raises(dataclasses.FrozenInstanceError):
        SMALL.name = "x"  # type: ignore[misc]
    with pytest.raises(ValueError):
        SMALL.bsp_kn[0, 0] = 1.0
    same = Polar(SMALL.tws_kn.tolist(), SMALL.twa_deg.tolist(), SMALL.bsp_kn.tolist(), name="other", source="f")
    assert same == SMALL
    assert Polar(SMALL.tws_kn, SMALL.twa_deg, SMALL.bsp_kn * 2) != SMALL


# ----------------------------------------------------------------------------- VMG


def test_best_vmg_constant_speed_table():
    polar = Polar(np.array([10.0]), np.array([40.0, 180.0]), np.full((2, 1), 5.0))
    angle, vmg = polar.best_vmg(kn_to_ms(10.0))
    assert np.degrees(angle) == pytest.approx(40.0)
    assert vmg == pytest.approx(kn_to_ms(5.0 * np.cos(np.radians(40.0))))
    angle, vmg = polar.best_vmg(kn_to_ms(10.0), upwind=False)
    assert np.degrees(angle) == pytest.approx(180.0)
    assert vmg == pytest.approx(kn_to_ms(5.0))
    upwind, downwind = polar.no_go_deg([10.0, 20.0])
    np.testing.assert_allclose(upwind, [40.0, 40.0])
    np.testing.assert_allclose(downwind, [180.0, 180.0])


def test_best_vmg_shapes_nan_and_calm():
    angle, vmg = SMALL.best_vmg(np.array([[np.nan, 0.0], [3.0, 5.0]]))
    assert angle.shape == vmg.shape == (2, 2)
    assert np.isnan(angle[0, 0]) and np.isnan(vmg[0, 0])
    assert vmg[0, 1] == 0.0 and angle[0, 1] == 0.0
    assert SMALL.run_angle_deg(0.0) == 180.0


def test_robotic_sailboat_polar_is_plausible():
    polar = robotic_sailboat_polar()
    assert ROBOTIC_SAILBOAT_POLAR_PATH.is_file()
    assert polar.name == "robotic_sailboat"
    assert polar.tws_kn[0] == 0 and polar.tws_kn[-1] == 20
    assert polar.twa_deg[0] == 0 and polar.twa_deg[-1] == 180
    assert np.all(np.diff(polar.twa_deg) > 0)
    assert 0.5 < polar.speed(kn_to_ms(10.0), np.radians(90.0)) < 1.8  # m/s
    assert polar.speed_kn(np.arange(0, 21), 25.0).max() == 0.0  # no-go zone
    assert polar.speed_kn(np.arange(0, 7), 30.0).max() == 0.0  # wider in light wind
    beam = polar.speed_kn(np.arange(0, 21), 90.0)
    assert np.all(np.diff(beam) >= 0)
    assert np.argmax(polar.speed_kn(12.0, np.arange(0, 181))) in range(90, 136)
    assert polar.bsp_kn.max() < 1.3 * 1.34 * np.sqrt(2.0 / 0.3048)  # 1.3 x hull speed of a 2 m waterline
    beat = polar.beat_angle_deg([4, 10, 16])
    assert np.all((beat >= 45) & (beat <= 60)) and np.all(np.diff(beat) < 0)  # points higher in more wind
    assert "generated by sailopt.sim.polar_from_model" in ROBOTIC_SAILBOAT_POLAR_PATH.read_text()


# ----------------------------------------------------------------------------- hypothesis


@st.composite
def polars(draw, monotone_tws: bool = False):
    # Grids in 0.1 kn and 0.01 deg steps: the realistic range, without degenerate 1e-300 spacings.
    tws = np.array(sorted(draw(st.sets(st.integers(1, 400), min_size=1, max_size=5)))) / 10
    twa = np.array(sorted(draw(st.sets(st.integers(0, 18000), min_size=2, max_size=7)))) / 100
    cells = st.floats(0.0, 25.0, allow_nan=False, allow_subnormal=False)
    row = st.lists(cells, min_size=tws.size, max_size=tws.size)
    bsp = np.array(draw(st.lists(row, min_size=twa.size, max_size=twa.size)))
    if monotone_tws:
        bsp = np.cumsum(bsp, axis=1)
    return Polar(tws, twa, bsp)


angles = st.floats(-720.0, 720.0, allow_nan=False)
fractions = st.floats(0.0, 1.0)


@given(polars(), st.floats(0.0, 50.0), st.floats(0.0, 180.0))
def test_property_symmetry(polar, tws, twa):
    base = polar.speed_kn(tws, twa)
    assert polar.speed_kn(tws, -twa) == base
    assert polar.speed_kn(tws, 360.0 - twa) == pytest.approx(base, rel=1e-6, abs=1e-6)


@given(polars(), st.data())
def test_property_between_corner_values(polar, data):
    i = data.draw(st.integers(0, polar.twa_deg.size - 2))
    j = data.draw(st.integers(0, polar.tws_kn.size - 2)) if polar.tws_kn.size > 1 else None
    t = data.draw(fractions)
    twa = polar.twa_deg[i] + t * (polar.twa_deg[i + 1] - polar.twa_deg[i])
    if j is None:
        tws, corners = polar.tws_kn[0], polar.bsp_kn[i : i + 2, 0]
    else:
        u = data.draw(fractions)
        tws = polar.tws_kn[j] + u * (polar.tws_kn[j + 1] - polar.tws_kn[j])
        corners = polar.bsp_kn[i : i + 2, j : j + 2]
    value = polar.speed_kn(tws, twa)
    assert corners.min() - 1e-9 <= value <= corners.max() + 1e-9


@given(polars(), st.floats(0.0, 60.0), fractions)
def test_property_zero_below_first_row(polar, tws, t):
    assume(polar.twa_deg[0] > 0)
    twa = t * np.nextafter(polar.twa_deg[0], 0.0)
    assert polar.speed_kn(tws, twa) == 0.0
    assert polar.speed_kn(tws, -twa) == 0.0


@given(polars(), st.floats(0.0, 100.0), angles)
def test_property_held_above_last_tws(polar, extra, twa):
    last = polar.tws_kn[-1]
    assert polar.speed_kn(last + extra, twa) == pytest.approx(polar.speed_kn(last, twa), abs=1e-12)


@given(polars(monotone_tws=True), st.floats(0.0, 45.0), st.floats(0.0, 45.0), angles)
def test_property_monotone_in_tws(polar, w1, w2, twa):
    low, high = sorted((w1, w2))
    assert polar.speed_kn(low, twa) <= polar.speed_kn(high, twa) + 1e-9


@settings(max_examples=50, deadline=None)
@given(polars(), st.floats(0.0, 45.0), st.lists(st.floats(0.0, 180.0), min_size=1, max_size=20))
def test_property_vmg_is_best(polar, tws, samples):
    step = np.radians(0.1)
    slope = np.max(np.abs(np.diff(polar.bsp_kn, axis=0)) / np.radians(np.diff(polar.twa_deg))[:, None])
    tolerance = (2 * slope + polar.bsp_kn.max()) * step**2 / 8 + 1e-9  # off-grid curvature bound, kn
    samples = np.array(samples)
    for upwind, low, high in ((True, 0.0, 90.0), (False, 90.0, 180.0)):
        angle, vmg = polar.best_vmg(kn_to_ms(tws), upwind=upwind)
        assert low <= np.degrees(angle) <= high
        assert vmg >= 0.0
        made_good = polar.speed_kn(tws, samples) * np.cos(np.radians(samples)) * (1 if upwind else -1)
        assert np.all(vmg / KNOT_MS >= made_good - tolerance)


@settings(max_examples=50, deadline=None)
@given(polars())
def test_property_write_read_round_trip(tmp_path_factory, polar):
    path = tmp_path_factory.mktemp("rt") / "boat.pol"
    assert write_opencpn(polar, path) == path
    again = read_polar(path)
    assert again == polar
    assert again.name == "boat" and again.source == str(path)


# ----------------------------------------------------------------------------- OpenCPN reader


def _write(tmp_path, text: str | bytes, name: str = "boat.pol"):
    path = tmp_path / name
    if isinstance(text, str):
        text = text.encode()
    path.write_bytes(text)
    return path


GOOD = "TWA\\TWS\t6\t10\n40\t4\t6\n90\t6\t8\n150\t5\t7\n"


@pytest.mark.parametrize(
    "text",
    [
        GOOD,
        GOOD.replace("\t", ";").replace("TWA\\TWS", "twa/tws"),
        GOOD.replace("\t", ",").replace("TWA\\TWS", "TWA/TWS"),
        GOOD.replace("\t", "   ").replace("TWA\\TWS", "Twa"),
        GOOD.replace("\n", "\r\n"),
        GOOD.replace("\n", "\t\n"),  # trailing separators
        "\ufeff" + GOOD,  # UTF-8 BOM
        GOOD.replace("10\n", "1\x020\n"),  # stray control byte, as in gweatherrouting/cat20.pol
        "Boat: my boat\nfrom the builder\n\n" + GOOD,  # description lines
        GOOD.replace("TWA\\TWS", "TWS") + "\n\n",  # Volvo Open 70 style label, blank lines
    ],
)
def test_read_opencpn_variants(tmp_path, text):
    polar = read_opencpn(_write(tmp_path, text))
    np.testing.assert_array_equal(polar.tws_kn, [6.0, 10.0])
    np.testing.assert_array_equal(polar.twa_deg, [40.0, 90.0, 150.0])
    np.testing.assert_array_equal(polar.bsp_kn, [[4, 6], [6, 8], [5, 7]])
    assert polar.name == "boat"


def test_blank_cells_are_interpolated(tmp_path):
    text = "TWA\\TWS\t6\t10\t20\n40\t4\t\t8\n90\t\t8\t9\n150\t5\t7\t8\n"
    polar = read_opencpn(_write(tmp_path, text))
    # (90, 6) along TWA between 4 at 40 and 5 at 150; (40, 10) has no value below it in its
    # column, so along TWS between 4 at 6 kn and 8 at 20 kn.
    expected = [[4, 4 + 4 * 4 / 14, 8], [4 + 50 / 110, 8, 9], [5, 7, 8]]
    np.testing.assert_allclose(polar.bsp_kn, expected, rtol=1e-12)


def test_blank_cells_fill_along_twa_first(tmp_path):
    text = "TWA\\TWS\t6\t10\n40\t4\t6\n90\t\t\n150\t5\t9\n"
    polar = read_opencpn(_write(tmp_path, text))
    np.testing.assert_allclose(polar.bsp_kn[1], [4 + 50 / 110, 6 + 3 * 50 / 110])


def test_blank_first_column_uses_zero_at_tws_0(tmp_path):
    text = "TWA\\TWS\t2\t4\n40\t\t2\n90\t\t4\n"
    polar = read_opencpn(_write(tmp_path, text))
    np.testing.assert_allclose(polar.bsp_kn[:, 0], [1.0, 2.0])


@pytest.mark.parametrize(
    ("text", "line", "words"),
    [
        ("desc\nTWA\\TWS\t6\t10\t8\n40\t1\t2\t3\n90\t1\t2\t3\n", 2, "TWS header"),
        ("desc\nTWA\\TWS\t6\t10\n40\t1\t2\n90\t1\t2\n90\t1\t2\n", 5, "TWA"),
        ("desc\nTWA\\TWS\t6\t10\n40\t1\t2\n30\t1\t2\n", 4, "TWA"),
        ("desc\nTWA\\TWS\t6\t10\n40\t1\t2\n200\t1\t2\n", 4, "TWA"),
        ("desc\nTWA\\TWS\t6\t10\n40\t1\t2\n90\t1\t2\t3\n", 4, "row has 3 speeds"),
        ("desc\nTWA\\TWS\t6\t10\n40\t1\t-2\n90\t1\t2\n", 3, "boat speeds"),
        ("desc\nTWA\\TWS\t6\t10\n40\t1\t2\n90\t1\tfast\n", 4, "'fast' is not a number"),
        ("desc\nTWA\\TWS\t6\t10\n40\t1\t2\n90\t1\tnan\n", 4, "not a number"),
        ("desc\nTWA\\TWS\t6\t1O\n40\t1\t2\n90\t1\t2\n", 2, "'1O' is not a number"),
        ("desc\nTWA\\TWS\t6\t10\nabc\t1\t2\n", 3, "TWA cell"),
        ("desc\nTWA\\TWS\t6\t10\n40\t1\t\n90\t1\t2\n150\t1\t2\n", 3, "cannot be interpolated"),
        ("desc\nTWA\\TWS\t6\t10\n40\t1\t2\n", 2, "at least 2 TWA rows"),
        ("desc\nTWA\\TWS\n40\t1\n90\t1\n", 2, "no TWS column"),
        ("TWA\\TWS\t6\t10\n40\t1000\t2\n90\t1\t2\n", 2, "boat speeds"),
    ],
)
def test_invalid_opencpn_names_file_and_line(tmp_path, text, line, words):
    path = _write(tmp_path, text, "bad_table.pol")
    with pytest.raises(PolarError) as info:
        read_polar(path)
    message = str(info.value)
    assert f"bad_table.pol:{line}:" in message
    assert words in message


@pytest.mark.parametrize(
    ("content", "name", "words"),
    [
        (None, "missing.pol", "cannot read"),
        (b"", "empty.pol", "empty"),
        (b" \n\t\n", "blank.pol", "empty"),
        (b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR", "image.pol", "binary"),
        (b"just some text\nwithout a header\n", "notes.txt", "no OpenCPN header"),
        (b"[]", "orc.json", "read_orc"),
    ],
)
def test_unusable_files_raise(tmp_path, content, name, words):
    path = tmp_path / name
    if content is not None:
        path.write_bytes(content)
    with pytest.raises(PolarError, match=words) as info:
        read_polar(path)
    assert name in str(info.value)


def test_directory_raises(tmp_path):
    with pytest.raises(PolarError):
        read_polar(tmp_path)


def test_write_is_atomic(tmp_path, monkeypatch):
    path = tmp_path / "out.pol"
    write_opencpn(SMALL, path)
    before = path.read_bytes()

    def fail(*args):
        raise OSError("disk full")

    monkeypatch.setattr("os.replace", fail)
    with pytest.raises(OSError, match="disk full"):
        write_opencpn(Polar(SMALL.tws_kn, SMALL.twa_deg, SMALL.bsp_kn * 2), path)
    assert path.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["out.pol"]


def test_written_file_is_tab_separated_opencpn(tmp_path):
    text = write_opencpn(SMALL, tmp_path / "s.pol").read_text()
    assert text.splitlines()[0] == "TWA\\TWS\t6.0\t10.0\t20.0"
    assert text.splitlines()[1] == "40.0\t4.0\t6.0\t7.0"


# ----------------------------------------------------------------------------- Expedition


EXPEDITION = """! Expedition polar
# TWS TWA BSP ...
6\t40 4.0 90 6.0 150 5.0
10 45 6.0\t90 8.0 180 6.5
"""


def test_read_expedition_resamples_onto_union(tmp_path):
    path = _write(tmp_path, EXPEDITION, "exp.txt")
    for polar in (read_expedition(path), read_polar(path)):
        np.testing.assert_array_equal(polar.tws_kn, [6.0, 10.0])
        np.testing.assert_array_equal(polar.twa_deg, [40.0, 45.0, 90.0, 150.0, 180.0])
        expected = [[4.0, 0.0], [4.2, 6.0], [6.0, 8.0], [5.0, 7.0], [5.0, 6.5]]
        np.testing.assert_allclose(polar.bsp_kn, expected, rtol=1e-12)
        assert polar.name == "exp"


@pytest.mark.parametrize(
    ("text", "line"),
    [
        ("6 40 4 90\n", 1),  # even number of cells
        ("! c\n10 40 4 90 5\n6 40 4 90 5\n", 3),  # TWS decreasing
        ("6 40 4 30 5\n", 1),  # TWA decreasing
        ("6 40 4 90 -5\n", 1),  # negative speed
        ("6 40 4 90 5\n8 40 x 90 5\n", 2),  # garbage
    ],
)
def test_invalid_expedition_names_file_and_line(tmp_path, text, line):
    path = _write(tmp_path, text, "exp.txt")
    with pytest.raises(PolarError, match=f"exp.txt:{line}:"):
        read_expedition(path)


# ----------------------------------------------------------------------------- plot


def test_plot_polar_writes_image(tmp_path):
    from sailopt.plotting import plot_polar, save_figure

    png = save_figure(plot_polar(robotic_sailboat_polar(), title="robot"), tmp_path / "polar.png")
    assert png == tmp_path / "polar.png"
    assert png.read_bytes().startswith(b"\x89PNG")
    svg = save_figure(plot_polar(SMALL, tws_kn=[6, 10]), tmp_path / "polar.svg")
    assert b"<svg" in svg.read_bytes()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["polar.png", "polar.svg"]


# ----------------------------------------------------------------------------- without the dead run


def _real_polars():
    from sailopt.boat import robotic_sailboat_course_polar

    return [robotic_sailboat_polar(), robotic_sailboat_course_polar(), SMALL]


@settings(max_examples=60, deadline=None)
@given(margin=st.floats(0.0, 90.0), tws=st.floats(0.0, 25.0), twa=st.floats(-360.0, 360.0), which=st.integers(0, 2))
def test_without_dead_run_is_the_polar_up_to_its_limit_and_nothing_beyond(margin, tws, twa, which):
    polar = _real_polars()[which]
    clipped = polar.without_dead_run(margin)
    limit = 180.0 - margin
    abs_twa = abs((twa + 180.0) % 360.0 - 180.0)
    if abs_twa <= limit:
        assert clipped.speed_kn(tws, twa) == pytest.approx(float(polar.speed_kn(tws, twa)), abs=1e-9)
    if abs_twa >= limit + 1e-3:
        assert clipped.speed_kn(tws, twa) == 0.0
    assert clipped.speed_kn(tws, twa) <= polar.speed_kn(tws, twa) + 1e-9


def test_without_dead_run_moves_a_dead_run_angle_off_180():
    from sailopt.boat import robotic_sailboat_course_polar

    polar = robotic_sailboat_course_polar()
    assert np.any(polar.run_angle_deg(polar.tws_kn[1:]) > 177.0)
    assert np.all(polar.without_dead_run(5.0).run_angle_deg(polar.tws_kn[1:]) <= 175.0 + 1e-9)
    np.testing.assert_array_equal(polar.without_dead_run(5.0).beat_angle_deg(polar.tws_kn),
                                  polar.beat_angle_deg(polar.tws_kn))


@pytest.mark.parametrize("bad", [-1.0, 90.5, float("nan"), float("inf")])
def test_without_dead_run_refuses_a_bad_margin(bad):
    with pytest.raises(PolarError):
        robotic_sailboat_polar().without_dead_run(bad)


@pytest.mark.parametrize("which", [0, 1, 2])
def test_sailing_range_is_where_the_speed_starts_and_ends(which):
    polar = _real_polars()[which]
    tws = np.array([2.0, 6.0, 10.0, 15.0, 30.0])
    lowest, highest = polar.sailing_range_deg(tws)
    for k, w in enumerate(tws):
        assert polar.speed_kn(w, lowest[k]) > 0.0 and polar.speed_kn(w, highest[k]) > 0.0
        assert polar.speed_kn(w, max(lowest[k] - 0.1, 0.0)) == 0.0 or lowest[k] == 0.0
        assert highest[k] == 180.0 or polar.speed_kn(w, highest[k] + 0.1) == 0.0
    assert polar.sailing_range_deg(0.0)[0] == 180.0 or polar.speed_kn(0.0, 90.0) > 0.0
    assert polar.without_dead_run(10.0).sailing_range_deg(10.0)[1] <= 170.0 + 1e-3
