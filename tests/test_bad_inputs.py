"""Bad arguments and files at the command line: exit 2, one line on stderr, no traceback, no file left."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from sailopt.cli import main

REPO = Path(__file__).resolve().parents[1]
SAMPLE = REPO / "weather_samples" / "gfs-synthetic-biscay-0p25.grb2"
POLAR = REPO / "sailopt" / "data" / "robotic_sailboat.pol"
SWEEP = ["sweep", "--grib", str(SAMPLE), "--polar", str(POLAR), "--start", "47.3,-3.6", "--goal", "43.7,-8.3",
         "--depart-from", "2026-01-15T00:00Z", "--depart-to", "2026-01-15T12:00Z", "--every", "6h"]
FIG6 = ["simulate", "--scenario", "fig6"]

# (id, argv); "{empty}", "{empty_pol}", "{text}" and "{missing}" stand for an empty .grb2 file, an
# empty .pol file, a text file of junk and a path that does not exist (all in the working folder);
# outputs are written into the working folder
CASES = [
    ("no-command", []),
    ("unknown-command", ["navigate"]),
    ("unknown-option", ["route", "--bogus"]),
    ("route-same-start-goal", ["route", "--start", "47.3,-3.6", "--goal", "47.3,-3.6", "--grib", str(SAMPLE)]),
    ("route-via-on-start", ["route", "--start", "47.3,-3.6", "--via", "47.3,-3.6", "--goal", "43.7,-8.3"]),
    ("route-via-on-goal", ["route", "--start", "47.3,-3.6", "--via", "43.7,-8.3", "--goal", "43.7,-8.3"]),
    ("route-seed-negative", ["route", "--seed", "-1"]),
    ("route-seed-text", ["route", "--seed", "one"]),
    ("route-nodes-zero", ["route", "--nodes", "0"]),
    ("route-nodes-huge", ["route", "--nodes", "10000000"]),
    ("route-nodes-float", ["route", "--nodes", "3.5"]),
    ("route-tack-negative", ["route", "--tack-time", "-1"]),
    ("route-tack-nan", ["route", "--tack-time", "nan"]),
    ("route-gybe-inf", ["route", "--gybe-time", "inf"]),
    ("route-margin-inf", ["route", "--land-margin", "inf"]),
    ("route-lat-91", ["route", "--start", "91,0", "--goal", "43.7,-8.3"]),
    ("route-lon-huge", ["route", "--start", "46,1e300", "--goal", "43.7,-8.3"]),
    ("route-lat-lon-text", ["route", "--start", "north", "--goal", "43.7,-8.3"]),
    ("route-lat-lon-three", ["route", "--start", "46,-4,0", "--goal", "43.7,-8.3"]),
    ("route-start-on-land", ["route", "--start", "48.0,-3.0", "--goal", "43.7,-8.3"]),
    ("route-start-outside", ["route", "--start", "30.0,-20.0", "--goal", "43.7,-8.3"]),
    ("route-out-format", ["route", "--out", "route.xyz"]),
    ("route-out-folder", ["route", "--out", "missing/route.gpx"]),
    ("route-plot-folder", ["route", "--plot", "missing/map.png"]),
    ("route-plot-format", ["route", "--plot", "map.xyz"]),
    ("route-out-in-a-file", ["route", "--out", "route.gpx", "--out", "junk.txt/route.csv"]),
    ("route-out-is-a-folder", ["route", "--out", "folder.csv"]),
    ("polar-plot-format", ["polar", "--plot", "polar.xyz"]),
    ("polar-out-format", ["polar", "--out", "polar.xyz"]),
    ("sweep-plot-format", [*SWEEP, "--plot", "eta.xyz"]),
    ("simulate-log-format", [*FIG6, "--log", "log.txt"]),
    ("route-grib-missing", ["route", "--grib", "{missing}", "--start", "47.3,-3.6", "--goal", "43.7,-8.3"]),
    ("route-grib-empty", ["route", "--grib", "{empty}", "--start", "47.3,-3.6", "--goal", "43.7,-8.3"]),
    ("route-grib-junk", ["route", "--grib", "{text}", "--start", "47.3,-3.6", "--goal", "43.7,-8.3"]),
    ("route-polar-empty", ["route", "--polar", "{empty_pol}"]),
    ("route-polar-missing", ["route", "--polar", "{missing}"]),
    ("route-depart-text", ["route", "--depart", "tomorrow"]),
    ("route-depart-outside", ["route", "--depart", "2030-01-01T00:00Z"]),
    ("route-start-without-goal", ["route", "--grib", str(SAMPLE), "--start", "47.3,-3.6"]),
    ("sweep-nodes-zero", [*SWEEP, "--nodes", "0"]),
    ("sweep-seed-negative", [*SWEEP, "--seed", "-1"]),
    ("sweep-workers-zero", [*SWEEP, "--workers", "0"]),
    ("sweep-every-text", [*SWEEP[:-1], "often"]),
    ("sweep-out-format", [*SWEEP, "--out", "runs.xyz"]),
    ("sweep-out-folder", [*SWEEP, "--out", "missing/runs.csv"]),
    ("sweep-missing-goal", SWEEP[:7] + SWEEP[9:]),
    ("simulate-steady-no-wind", ["simulate", "--scenario", "steady", "--wind-speed", "0"]),
    ("simulate-wind-negative", ["simulate", "--scenario", "steady", "--wind-speed", "-2"]),
    ("simulate-wind-from-inf", ["simulate", "--scenario", "steady", "--wind-from", "inf"]),
    ("simulate-twa-nan", ["simulate", "--scenario", "steady", "--twa", "nan"]),
    ("simulate-scenario-unknown", ["simulate", "--scenario", "fig9"]),
    ("simulate-distance-zero", [*FIG6, "--distance", "0"]),
    ("simulate-noise-negative", [*FIG6, "--noise", "-1"]),
    ("simulate-seed-negative", [*FIG6, "--seed", "-1"]),
    ("simulate-controller-wrong", [*FIG6, "--controller", "switching"]),
    ("simulate-plot-folder", [*FIG6, "--plot", "missing/fig.png"]),
    ("simulate-params-missing", ["simulate", "--scenario", "steady", "--params", "{missing}"]),
    ("info-tws-nan", ["info", str(POLAR), "--tws", "nan", "--json"]),
    ("info-tws-negative", ["info", str(POLAR), "--tws", "-3"]),
    ("info-empty-grib", ["info", "{empty}"]),
    ("info-missing", ["info", "{missing}"]),
    ("info-junk-polar", ["info", "{text}"]),
    ("wind-lon-huge", ["wind", str(SAMPLE), "--at", "46,1e300", "--time", "2026-01-15T00:00Z"]),
    ("wind-lat-91", ["wind", str(SAMPLE), "--at", "91,0", "--time", "2026-01-15T00:00Z"]),
    ("wind-time-text", ["wind", str(SAMPLE), "--at", "46,-5", "--time", "noon"]),
    ("wind-outside", ["wind", str(SAMPLE), "--at", "10,-5", "--time", "2026-01-15T00:00Z"]),
    ("polar-tws-nan", ["polar", "--tws", "nan", "--twa", "40"]),
    ("polar-twa-inf", ["polar", "--tws", "10", "--twa", "inf"]),
    ("polar-tws-alone", ["polar", "--tws", "10"]),
    ("polar-nothing", ["polar"]),
    ("mission-nodes-zero", ["mission", "--nodes", "0"]),
    ("mission-seed-negative", ["mission", "--seed", "-1"]),
    ("mission-same-start-goal", ["mission", "--start", "45.5,-5.0", "--goal", "45.5,-5.0", "--grib", str(SAMPLE)]),
    ("mission-out-file", ["mission", "--out", "{text}"]),
    ("export-gains-missing", ["export-controller", "--out", "c", "--gains", "{missing}"]),
]


@pytest.fixture
def workdir(tmp_path, monkeypatch):
    (tmp_path / "empty.grb2").write_bytes(b"")
    (tmp_path / "empty.pol").write_bytes(b"")
    (tmp_path / "junk.txt").write_text("this is not a forecast\nnor a polar\n")
    (tmp_path / "folder.csv").mkdir()
    monkeypatch.chdir(tmp_path)
    return tmp_path


def _expand(argv: list[str]) -> list[str]:
    names = {"{empty}": "empty.grb2", "{empty_pol}": "empty.pol", "{text}": "junk.txt", "{missing}": "missing.grb2"}
    return [names.get(arg, arg) for arg in argv]


LATE = {  # cases found in the data, after this many progress lines ("opening the forecast", ...)
    "route-start-on-land": 3, "route-start-outside": 3, "route-depart-outside": 1, "route-grib-missing": 1,
    "route-grib-empty": 1, "route-grib-junk": 1, "mission-same-start-goal": 0,
}


@pytest.mark.parametrize(("name", "argv"), CASES, ids=[name for name, _ in CASES])
def test_bad_input_exits_2_with_one_line(name, argv, workdir, capsys):
    before = sorted(p.name for p in workdir.rglob("*"))
    try:
        code = main(_expand(argv))
    except SystemExit as done:  # argparse's own exit
        code = done.code
    captured = capsys.readouterr()
    lines = [line for line in captured.err.splitlines() if line.strip()]
    assert code == 2, captured.err
    *progress, error = lines
    assert error.startswith("sailopt") and ": error: " in error, captured.err
    # what the data reveal only once read may follow the progress lines; everything else comes first
    assert len(progress) <= LATE.get(name, 0), captured.err
    assert all(line.startswith("sailopt: ") and "error" not in line for line in progress), captured.err
    assert "Traceback" not in captured.err and captured.out == ""
    assert sorted(p.name for p in workdir.rglob("*")) == before  # nothing written, nothing half-written


def test_help_is_still_multi_line(capsys):
    with pytest.raises(SystemExit) as done:
        main(["route", "--help"])
    assert done.value.code == 0 and "--nodes" in capsys.readouterr().out


@pytest.mark.parametrize("command", [["route", "--nodes", "200", "--no-refine"], ["mission", "--nodes", "200"]])
def test_quiet_silences_progress(command, workdir):
    def stderr(*extra: str) -> str:
        done = subprocess.run([sys.executable, "-m", "sailopt", *command, *extra], capture_output=True, text=True,
                              timeout=600, cwd=workdir, check=False)
        assert done.returncode == 0, done.stderr
        return done.stderr

    assert "sailopt: opening the forecast" in stderr()
    assert stderr("--quiet") == ""


WRITE_AFTER_THE_READER_LEFT = """
import sys, time
from sailopt.cli import main
time.sleep(1.0)  # the reader has read its line and gone
sys.exit(main(["info", {polar!r}, "--json"]))
"""


def test_broken_pipe_is_not_a_traceback(workdir):
    # ``sailopt info POLAR --json | head -0``: the reader is gone before the first byte
    reader_gone = subprocess.Popen([sys.executable, "-c", "pass"], stdin=subprocess.PIPE)
    reader_gone.wait(timeout=60)
    writer = subprocess.run(
        [sys.executable, "-c", WRITE_AFTER_THE_READER_LEFT.format(polar=str(POLAR))],
        stdout=reader_gone.stdin, stderr=subprocess.PIPE, text=True, timeout=300, cwd=workdir, check=False,
    )
    reader_gone.stdin.close()
    assert writer.returncode == 141, writer.stderr
    assert writer.stderr == ""


def test_empty_forecast_file_is_named_as_a_forecast(workdir, capsys):
    assert main(["info", "empty.grb2"]) == 2
    error = capsys.readouterr().err
    assert "not a GRIB or netCDF file" in error and "polar" not in error


@pytest.mark.parametrize("failure", [OSError("disk full"), KeyboardInterrupt()], ids=["error", "ctrl-c"])
def test_route_outputs_all_or_nothing(failure, workdir, monkeypatch, capsys):
    """The plot fails after the GPX and CSV were written: neither is left, nor any temporary file."""
    import sailopt.plotting_route

    def failing_plot(route, path, **kwargs):
        Path(path).write_bytes(b"half a png")
        raise failure

    monkeypatch.setattr(sailopt.plotting_route, "plot_route_map", failing_plot)
    before = sorted(p.name for p in workdir.iterdir())
    argv = ["route", "--nodes", "200", "--no-refine", "--quiet", "--out", "r.gpx", "--out", "r.csv", "--plot", "m.png"]
    if isinstance(failure, KeyboardInterrupt):
        assert main(argv) == 130
    else:
        with pytest.raises(OSError, match="disk full"):
            main(argv)
    assert sorted(p.name for p in workdir.iterdir()) == before
    assert main(argv[:-2]) == 0  # without the plot both are written
    assert {"r.gpx", "r.csv"} <= {p.name for p in workdir.iterdir()}


def test_mission_outputs_all_or_nothing(workdir, monkeypatch):
    """The last of the mission's five files fails: the four before it are not left, nor the new folder."""
    import sailopt.plotting_route

    def failing_map(route, path, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(sailopt.plotting_route, "plot_route_map", failing_map)
    with pytest.raises(OSError, match="disk full"):
        main(["mission", "--nodes", "200", "--quiet", "--out", "run"])
    assert not (workdir / "run").exists()
