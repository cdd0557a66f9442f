"""`sailopt mission` on the command line: its passage arguments, its polar, its refusals and its outputs."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from sailopt.boat import robotic_sailboat_course_polar
from sailopt.cli import main
from sailopt.dynamics import DATA_PARAMS_PATH

SHORT = ["--start", "45.5,-5.0", "--goal", "45.48,-5.03", "--depart", "2025-11-29T06:00Z", "--nodes", "300"]


def _exit_code(argv: list[str]) -> int:
    try:
        return main(argv)
    except SystemExit as stop:
        return int(stop.code)


@pytest.mark.parametrize("argv", [["--start", "45.5,-5.0"], ["--goal", "45.5,-5.0"], ["--via", "45.5,-5.2"]])
def test_a_partial_passage_is_refused_before_any_work(argv, capsys):
    assert _exit_code(["mission", *argv]) == 2
    assert "--start LAT,LON and --goal LAT,LON" in capsys.readouterr().err


def test_a_mission_with_an_engine_is_refused(capsys):
    assert _exit_code(["mission", *SHORT, "--motor-below", "2", "--motor-speed", "4"]) == 2
    assert "no engine" in capsys.readouterr().err


def test_params_without_a_polar_route_with_the_course_polar_of_that_model(monkeypatch, capsys, tmp_path):
    import sailopt.sim.polar_from_model as model_polar

    calls = []

    def fake(params, *args, **kwargs):
        calls.append((params.name, kwargs))
        return robotic_sailboat_course_polar()  # the shipped boat's, without the 30 s of solving

    monkeypatch.setattr(model_polar, "polar_from_model", fake)
    params = tmp_path / "boat.toml"
    params.write_text(Path(DATA_PARAMS_PATH).read_text())
    assert main(["mission", *SHORT, "--params", str(params), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["reached"]
    assert len(calls) == 1 and calls[0][1]["angle"] == "course" and calls[0][1]["vmg_angles"] is True


def test_a_short_mission_reports_its_figures_and_writes_its_files(tmp_path, capsys):
    out = tmp_path / "m"
    assert main(["mission", *SHORT, "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "mission reached: planned" in text and "tacks planned" in text and "x real time" in text
    assert "  route: refined (graph route " in text or "  route: graph (graph route " in text
    for name in ("route.gpx", "track.gpx", "control_log.csv", "control_log.gains.toml", "mission_map.png",
                 "mission_timeseries.png"):
        assert (out / name).is_file(), name


def test_no_refine_sails_the_graph_route(capsys):
    assert main(["mission", *SHORT, "--no-refine", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["refinement"] == "off"
    assert report["planned_duration_s"] == report["graph_duration_s"]
