"""Bad arguments and files at the command line: exit 2, one line on stderr, no traceback, no file left.

Two tables: ``CASES``, bad arguments, and ``READERS``, bad files of every kind a command reads
(forecasts, polars, ORC records, boat parameters, controller gains, obstacles), generated in the
working folder and given to every command that reads that kind. The messages must name the file
and say what is wrong in the user's words (``INTERNALS``: no exception class, library, function
or Python parameter names).
"""

from __future__ import annotations

import contextlib
import functools
import io
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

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
    ("route-margin-beyond-land-mask", ["route", "--land-margin", "1e9"]),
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
    ("simulate-distance-huge", [*FIG6, "--distance", "1e12"]),
    ("simulate-fig6-no-wind", [*FIG6, "--wind-speed", "0"]),
    ("simulate-vcrit-nan", [*FIG6, "--vcrit", "nan"]),
    ("simulate-vcrit-minus-inf", [*FIG6, "--vcrit=-inf"]),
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


INTERNALS = re.compile(
    r"Traceback|\b[A-Z]\w*(Error|Exception)\b|Errno|codec|\bcfgrib\b|\beccodes\b|\bxarray\b|\bnumpy\b|dtype|"
    r"array\(|PosixPath|<\w[^>]*>|\b\w+\((\)|['\"])|\b(tws_kn|twa_deg|bsp_kn|margin_m|land_margin_m|member=)|"
    r"step\(\)|inputs must be finite"
)
"""What a message for the user must not show: exception classes, library and function names,
Python parameter names, reprs of internal objects."""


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
    assert not INTERNALS.search(error.partition(": error: ")[2]), error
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
    import sailopt.plotting

    def failing_save(fig, path):
        Path(path).write_bytes(b"half a png")
        raise failure

    monkeypatch.setattr(sailopt.plotting, "save_figure", failing_save)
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
    """The last of the mission's six files fails: the five before it are not left, nor the new folder."""
    import sailopt.plotting

    def failing_figure(result, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(sailopt.plotting, "plot_mission_timeseries", failing_figure)
    with pytest.raises(OSError, match="disk full"):
        main(["mission", "--start", "45.5,-5.0", "--goal", "45.48,-5.03", "--depart", "2025-11-29T06:00Z",
              "--nodes", "300", "--quiet", "--out", "run"])
    assert not (workdir / "run").exists()


# ----------------------------------------------------------------------------- generated bad files
#
# Every input file kind, broken in every way we know, given to every command that reads it. A
# generator ``write(stem)`` makes one bad file (or folder) in the working folder and returns its
# name; "missing" returns a name it did not create. The test checks exit 2, one stderr line that
# names the file and says what is wrong in the user's words, and that no file was written.


@functools.cache
def _sample_messages() -> tuple[bytes, ...]:
    """The shipped sample's GRIB messages, as bytes (u then v per step)."""
    import eccodes

    data, out = SAMPLE.read_bytes(), []
    with open(SAMPLE, "rb") as stream:
        while (handle := eccodes.codes_grib_new_from_file(stream)) is not None:
            offset, length = int(eccodes.codes_get(handle, "offset")), int(eccodes.codes_get(handle, "totalLength"))
            out.append(data[offset:offset + length])
            eccodes.codes_release(handle)
    return tuple(out)


def _garbage(size: int = 4096) -> bytes:
    return np.random.default_rng(14).bytes(size)


def _raw(suffix: str, make):
    """A file of the bytes ``make()`` returns."""
    def write(stem: str) -> str:
        Path(f"{stem}{suffix}").write_bytes(make())
        return f"{stem}{suffix}"
    return write


def _text(suffix: str, content: str | bytes):
    """A file of ``content`` (UTF-8 if text)."""
    return _raw(suffix, lambda: content.encode() if isinstance(content, str) else content)


def _json(suffix: str, value):
    return _text(suffix, json.dumps(value))


def _truncated(fraction: float):
    """The shipped sample cut after ``fraction`` of its bytes (at least 3)."""
    return _raw(".grb2", lambda: SAMPLE.read_bytes()[:max(3, int(SAMPLE.stat().st_size * fraction))])


def _messages(select):
    """A GRIB file of the sample's messages ``select(messages)`` returns, as bytes."""
    return _raw(".grb2", lambda: b"".join(select(_sample_messages())))


def _long_section(message: bytes, number: int = 4) -> bytes:
    """A GRIB2 message whose section ``number`` claims 64 KiB more than it holds."""
    data, position = bytearray(message), 16
    while data[position + 4] != number:
        position += int.from_bytes(data[position:position + 4], "big")
    data[position + 1] += 1
    return bytes(data)


def _packed_bits(message: bytes, bits: int) -> bytes:
    """A GRIB2 message whose values claim ``bits`` bits each (section 5, octet 20): eccodes aborts above 64."""
    data, position = bytearray(message), 16
    while data[position + 4] != 5:
        position += int.from_bytes(data[position:position + 4], "big")
    data[position + 19] = bits
    return bytes(data)


def _edited_grib(edit, count: int = 4):
    """The sample's first ``count`` messages, each passed through ``edit(handle)`` (eccodes keys)."""
    def make() -> bytes:
        import eccodes

        out = []
        for message in _sample_messages()[:count]:
            handle = eccodes.codes_new_from_message(message)
            edit(handle)
            out.append(eccodes.codes_get_message(handle))
            eccodes.codes_release(handle)
        return b"".join(out)
    return _raw(".grb2", make)


def _set(**keys):
    def edit(handle):
        import eccodes

        for key, value in keys.items():
            eccodes.codes_set(handle, key, value)
    return edit


def _all_missing(handle):
    import eccodes

    eccodes.codes_set(handle, "packingType", "grid_simple")
    eccodes.codes_set(handle, "bitmapPresent", 1)
    eccodes.codes_set_values(handle, np.full(eccodes.codes_get(handle, "numberOfValues"),
                                             float(eccodes.codes_get(handle, "missingValue"))))


def _scaled(factor: float):
    def edit(handle):
        import eccodes

        values = eccodes.codes_get_values(handle)
        eccodes.codes_set(handle, "packingType", "grid_simple")
        eccodes.codes_set_values(handle, values * factor)
    return edit


def _netcdf(*, variables=("u10", "v10"), lat=None, times=2, values=1.0, units="m s-1", cut=None, garbage=False):
    """A small netCDF3 forecast of ``variables`` on (time, lat, lon), ``times`` steps 6 h apart (0 h
    apart if negative); ``cut`` keeps that many bytes, ``garbage`` replaces all but the header."""
    def write(stem: str) -> str:
        import xarray as xr

        name = f"{stem}.nc"
        lats = np.arange(44.0, 47.0, 0.5) if lat is None else np.asarray(lat, dtype=float)
        lons = np.arange(-6.0, -3.0, 0.5)
        time = np.datetime64("2026-01-15T00", "ns") + np.arange(abs(times)) * np.timedelta64(6 if times > 0 else 0, "h")
        shape = (time.size, lats.size, lons.size)
        data = {var: (("time", "lat", "lon"), np.full(shape, values), {"units": units}) for var in variables}
        xr.Dataset(data, coords={"time": time, "lat": lats, "lon": lons}).to_netcdf(name, engine="scipy")
        content = Path(name).read_bytes()
        Path(name).write_bytes(content[:64] + _garbage(512) if garbage else content[:cut])
        return name
    return write


def _missing(suffix: str):
    return lambda stem: f"{stem}{suffix}"


def _folder(suffix: str, *files: tuple[str, bytes]):
    """A folder, holding ``files`` (name, bytes)."""
    def write(stem: str) -> str:
        Path(f"{stem}{suffix}").mkdir()
        for name, content in files:
            (Path(f"{stem}{suffix}") / name).write_bytes(content)
        return f"{stem}{suffix}"
    return write


def _unreadable(suffix: str, content: bytes):
    def write(stem: str) -> str:
        path = Path(f"{stem}{suffix}")
        path.write_bytes(content)
        path.chmod(0)
        return path.name
    return write


def _path_problems(suffix: str, content: bytes) -> list[tuple[str, object, str]]:
    """Bad paths, whatever the file kind: missing, a folder, unreadable (``content`` but mode 000)."""
    return [
        ("missing", _missing(suffix), "not found|no such file"),
        ("folder", _folder(suffix), "folder|directory"),
        ("unreadable", _unreadable(suffix, content), "cannot read|permission"),
    ]


GOOD_POLAR = POLAR.read_text()
GOOD_ORC = {"sailnumber": "X1", "name": "Test", "boat": {"type": "T40"},
            "vpp": {"speeds": [6, 10], "angles": [52, 90, 150], "52": [4.0, 5.0], "90": [6.0, 7.0],
                    "150": [5.0, 6.5], "beat_angle": [45, 42], "beat_vmg": [3.0, 4.0],
                    "run_angle": [160, 170], "run_vmg": [4.5, 5.8]}}


def _orc(**vpp):
    return [{**GOOD_ORC, "vpp": {**GOOD_ORC["vpp"], **vpp}}]


# (id, generator(name) -> file name, regex the message must match: what is wrong)
FORECASTS = [
    ("grib-cut-3-bytes", _truncated(0.0), "not a GRIB or netCDF"),
    ("grib-cut-1pc", _truncated(0.01), "corrupt or truncated"),
    ("grib-cut-half", _truncated(0.5), "corrupt or truncated"),
    ("grib-cut-before-end", _truncated(0.9999), "corrupt or truncated"),
    ("random-bytes", _raw(".grb2", _garbage), "not a GRIB or netCDF"),
    ("grib-header-then-garbage", _raw(".grb2", lambda: b"GRIB" + _garbage()), "corrupt or truncated"),
    ("grib-bad-message-inside", _messages(lambda m: [*m[:4], b"GRIB" + bytes(200), *m[4:8]]), "corrupt"),
    ("grib-section-too-long", _messages(lambda m: [m[0], _long_section(m[1]), *m[2:4]]), "do not add up"),
    ("grib-93-bit-values", _messages(lambda m: [m[0], _packed_bits(m[1], 93), *m[2:4]]), "93 bits"),
    ("grib-no-wind", _edited_grib(_set(parameterCategory=0, parameterNumber=0, level=2)), "no 10 m wind"),
    ("grib-wind-at-100m", _edited_grib(_set(level=100)), "no 10 m wind"),
    ("grib-u-only", _messages(lambda m: m[0:8:2]), "between u and v"),
    ("grib-nan-only", _edited_grib(_all_missing), "wind is missing"),
    ("grib-implausible-speeds", _edited_grib(_scaled(100.0)), "implausible"),  # GRIB has no units to get wrong
    ("netcdf-no-wind", _netcdf(variables=("t2m",)), "no variable 'u10'"),
    ("netcdf-u-only", _netcdf(variables=("u10",)), "no variable 'v10'"),
    ("netcdf-nan-wind", _netcdf(values=np.nan), "wind is missing"),
    ("netcdf-kelvin", _netcdf(units="K"), "units 'K'"),
    ("netcdf-400-knots", _netcdf(values=400.0, units="knots"), "implausible"),
    # beside the sample (second file), a grid of another shape is the first thing wrong
    ("netcdf-irregular-lat", _netcdf(lat=[44.0, 44.5, 45.5, 46.0]), "regularly spaced|inconsistent grid"),
    ("netcdf-one-lat", _netcdf(lat=[45.0]), "at least 2|inconsistent grid"),
    ("netcdf-repeated-time", _netcdf(times=-2), "appears twice|inconsistent grid"),
    ("netcdf-cut", _netcdf(cut=300), "unreadable netCDF"),
    ("netcdf-garbage", _netcdf(garbage=True), "unreadable netCDF"),
    ("hdf5-garbage", _raw(".nc", lambda: b"\x89HDF\r\n\x1a\n" + _garbage(512)), "unreadable netCDF"),
    ("empty-folder", _folder(""), "no forecast file"),
    ("folder-of-junk", _folder("", ("junk.grb2", _garbage())), "not a GRIB or netCDF"),
    ("missing", _missing(".grb2"), "no such file"),
    ("unreadable", _unreadable(".grb2", SAMPLE.read_bytes()), "cannot read"),
]

POLARS = [
    ("empty", _text(".pol", ""), "empty"),
    ("blank-lines", _text(".pol", "\n \n\t\n"), "empty"),
    ("header-only", _text(".pol", "TWA\\TWS\t6\t10\n"), "at least 2 TWA rows"),
    ("one-row", _text(".pol", "TWA\\TWS\t6\t10\n90\t5\t6\n"), "at least 2 TWA rows"),
    ("no-header", _text(".pol", "40\t3\t4\t5\n90\t5\t6\t7\n"), "header"),
    ("header-no-tws", _text(".pol", "TWA\\TWS\n40\n90\n"), "no TWS column"),
    ("tws-text", _text(".pol", "TWA\\TWS\tsix\t10\n40\t3\t4\n90\t5\t6\n"), "'six' is not a number"),
    ("tws-repeated", _text(".pol", "TWA\\TWS\t10\t10\n40\t3\t4\n90\t5\t6\n"), "TWS .*increasing"),
    ("tws-negative", _text(".pol", "TWA\\TWS\t-6\t10\n40\t3\t4\n90\t5\t6\n"), "TWS .*>= 0"),
    ("cell-text", _text(".pol", "TWA\\TWS\t6\t10\n40\t3\tfast\n90\t5\t6\n"), "'fast' is not a number"),
    ("cell-nan", _text(".pol", "TWA\\TWS\t6\t10\n40\t3\tnan\n90\t5\t6\n"), "'nan' is not a number"),
    ("cell-inf", _text(".pol", "TWA\\TWS\t6\t10\n40\t3\tinf\n90\t5\t6\n"), "'inf' is not a number"),
    ("speed-negative", _text(".pol", "TWA\\TWS\t6\t10\n40\t3\t-4\n90\t5\t6\n"), "boat speeds must lie in"),
    ("speed-not-knots", _text(".pol", "TWA\\TWS\t6\t10\n40\t3\t400\n90\t5\t6\n"), "boat speeds must lie in"),
    ("row-too-long", _text(".pol", "TWA\\TWS\t6\t10\n40\t3\t4\t5\n90\t5\t6\n"), "3 speeds but the header has 2"),
    ("last-row-short", _text(".pol", "TWA\\TWS\t6\t10\n40\t3\t4\n90\t5\n"), "blank cell"),
    ("angle-181", _text(".pol", "TWA\\TWS\t6\t10\n40\t3\t4\n181\t5\t6\n"), r"TWA 181 must be within \[0, 180\]"),
    ("angle-negative", _text(".pol", "TWA\\TWS\t6\t10\n-10\t3\t4\n90\t5\t6\n"), r"TWA -10 must be within"),
    ("angles-unsorted", _text(".pol", "TWA\\TWS\t6\t10\n90\t5\t6\n40\t3\t4\n"), "above the previous row"),
    ("angles-repeated", _text(".pol", "TWA\\TWS\t6\t10\n40\t3\t4\n40\t5\t6\n"), "above the previous row"),
    ("expedition-odd-cells", _text(".pol", "6 40 3 90 5\n10 40 4 90\n"), "expected 'TWS TWA1 BSP1"),
    ("expedition-angles-unsorted", _text(".pol", "6 90 5 40 3\n"), "TWAs must be strictly increasing"),
    ("expedition-tws-unsorted", _text(".pol", "10 40 4 90 6\n6 40 3 90 5\n"), "above the previous line"),
    ("binary", _text(".pol", b"TWA\\TWS\t6\t10\n\x00\x01\x02" + _garbage(200)), "binary|not a polar"),
    ("latin-1-junk", _text(".pol", "Polar of the Bateau \xe9t\xe9\n40\t3\t4\n".encode("latin-1")), "header"),
    ("utf-16", _text(".pol", "TWA\\TWS\t6\t10\n40\t3\t4\n90\t5\t6\n".encode("utf-16")), "binary|not a polar|header"),
    ("json-without-boat", _json(".json", [GOOD_ORC]), "--boat|record"),
    ("a-forecast", _raw(".pol", SAMPLE.read_bytes), "binary|not a polar"),
    *_path_problems(".pol", GOOD_POLAR.encode()),
]

ORC_FILES = [
    ("not-json", _text(".json", "TWA\\TWS\t6\t10\n"), "not a JSON file"),
    ("not-utf-8", _text(".json", b'[{"name": "\xe9t\xe9"}]'), "not a JSON file|UTF-8"),
    ("not-a-list", _json(".json", {"records": []}), "list of ORC records"),
    ("list-of-numbers", _json(".json", [1, 2]), "list of ORC records"),
    ("no-match", _json(".json", [{**GOOD_ORC, "sailnumber": "Y2", "boat": {}, "name": "Other"}]), "no ORC record"),
    ("two-matches", _json(".json", [GOOD_ORC, GOOD_ORC]), "2 ORC records match"),
    ("no-vpp", _json(".json", [{k: v for k, v in GOOD_ORC.items() if k != "vpp"}]), "vpp"),
    ("vpp-no-speeds", _json(".json", [{**GOOD_ORC, "vpp": {k: v for k, v in GOOD_ORC["vpp"].items() if k != "speeds"}}]),
     "speeds"),
    ("vpp-a-list", _json(".json", [{**GOOD_ORC, "vpp": [1, 2]}]), "vpp"),
    ("speed-text", _json(".json", _orc(**{"90": [6.0, "fast"]})), "vpp|number"),
    ("speed-negative", _json(".json", _orc(**{"90": [6.0, -7.0]})), ">= 0"),
    ("speed-nan", _text(".json", json.dumps(_orc(**{"90": [6.0, float("nan")]}))), "finite"),
    ("row-short", _json(".json", _orc(**{"90": [6.0]})), "'90' has 1 values for 2 speeds"),
    ("beat-angle-95", _json(".json", _orc(beat_angle=[45, 95])), "beat angles"),
    ("angle-200", _json(".json", _orc(angles=[52, 90, 200], **{"200": [5.0, 6.5]})), r"angle|\[0, 180\]"),
    ("speeds-empty", _json(".json", _orc(speeds=[], **{a: [] for a in ("52", "90", "150", "beat_angle", "beat_vmg",
                                                                       "run_angle", "run_vmg")})), "speed"),
    ("speeds-repeated", _json(".json", _orc(speeds=[10, 10])), "speed"),
    *_path_problems(".json", json.dumps([GOOD_ORC]).encode()),
]

GOOD_PARAMS = (REPO / "sailopt" / "data" / "robotic_sailboat_params.toml").read_bytes()
PARAMS = [
    ("unknown-key", _text(".toml", "mass_kg = 40.0\nsail_aera_m2 = 2.0\n"), "unknown boat parameter 'sail_aera_m2'"),
    ("nan", _text(".toml", "mass_kg = nan\n"), "mass_kg must be finite"),
    ("inf-json", _text(".json", '{"sail_area_m2": Infinity}'), "sail_area_m2 must be finite"),
    ("negative", _text(".toml", "mass_kg = -40.0\n"), "mass_kg must be > 0"),
    ("zero", _json(".json", {"rudder_area_m2": 0}), "rudder_area_m2 must be > 0"),
    ("out-of-range", _text(".toml", "keel_stall_deg = 120.0\n"), "keel_stall_deg must be within"),
    ("wrong-sign", _text(".toml", "rudder_x_m = 0.6\n"), "rudder_x_m must be negative"),
    ("text-value", _text(".toml", 'mass_kg = "heavy"\n'), 'mass_kg must be a number, got "heavy"'),
    ("bool-value", _json(".json", {"mass_kg": True}), "mass_kg must be a number, got true"),
    ("null-value", _text(".json", '{"mass_kg": null}'), "mass_kg must be a number, got null"),
    ("list-value", _json(".json", {"mass_kg": [40]}), "mass_kg must be a number"),
    ("name-number", _json(".json", {"name": 7}), "name must be"),
    ("toml-syntax", _text(".toml", "mass_kg = = 3\n"), "malformed"),
    ("json-syntax", _text(".json", '{"mass_kg": 40,}'), "malformed"),
    ("json-a-list", _json(".json", [1, 2]), "table of"),
    ("toml-as-json", _text(".json", "mass_kg = 40.0\n"), "malformed"),
    ("wrong-suffix", _text(".yaml", "mass_kg: 40.0\n"), r"\.toml or \.json"),
    ("empty-json", _text(".json", ""), "malformed|empty"),
    ("not-utf-8", _text(".toml", b'name = "\xe9t\xe9"\n'), "UTF-8"),
    ("binary", _text(".toml", b"\x00\x01" + _garbage(100)), "malformed|UTF-8|binary"),
    *_path_problems(".toml", GOOD_PARAMS),
]

GAINS = [
    ("unknown-key", _text(".toml", "k_p = 0.5\nkp = 1.0\n"), "unknown controller gain 'kp'"),
    ("nan", _text(".toml", "k_p = nan\n"), "k_p must not be NaN"),
    ("nan-json", _text(".json", '{"k_d": NaN}'), "k_d must not be NaN"),
    ("negative", _text(".toml", "k_d = -1.5\n"), "k_d must be finite and > 0"),
    ("zero", _json(".json", {"dt": 0}), "dt must be finite and > 0"),
    ("inf", _text(".toml", "lam = inf\n"), "lam must be finite"),
    ("out-of-range", _text(".toml", "eps = 3.0\n"), "eps must lie in"),
    ("tau-negative", _text(".toml", "tau_blend = -1.0\n"), "tau_blend must be finite and >= 0"),
    ("text-value", _text(".toml", 'k_p = "fast"\n'), 'k_p must be a number, got "fast"'),
    ("bool-value", _json(".json", {"k_p": True}), "k_p must be a number, got true"),
    ("anti-windup-number", _json(".json", {"anti_windup": 1}), "anti_windup must be true or false, got 1"),
    ("table", _text(".toml", "[gains]\nk_p = 0.5\n"), "unknown controller gain 'gains'"),
    ("toml-syntax", _text(".toml", "k_p = = 0.5\n"), "gains file"),
    ("json-syntax", _text(".json", '{"k_p": 0.5,}'), "gains file"),
    ("json-a-list", _json(".json", [0.5]), "table of"),
    ("empty-json", _text(".json", ""), "gains file"),
    ("wrong-suffix", _text(".yaml", "k_p: 0.5\n"), r"\.toml or \.json"),
    ("not-utf-8", _text(".toml", b"# r\xe9glages\nk_p = 0.5\n"), "UTF-8"),
    ("binary", _text(".json", b"\x00\x01" + _garbage(100)), "UTF-8|gains file"),
    *_path_problems(".toml", b"k_p = 0.5\n"),
]

OBSTACLES = [
    ("not-json", _text(".geojson", "POINT (1 2)\n"), "not valid JSON"),
    ("not-geojson", _json(".geojson", [1, 2]), "Feature|GeoJSON"),
    ("point-without-radius", _json(".geojson", {"type": "FeatureCollection", "features": [
        {"type": "Feature", "properties": {}, "geometry": {"type": "Point", "coordinates": [-5, 46]}}]}), "radius_m"),
    ("point-radius-negative", _json(".geojson", {"type": "FeatureCollection", "features": [
        {"type": "Feature", "properties": {"radius_m": -5}, "geometry": {"type": "Point", "coordinates": [-5, 46]}}]}),
     "radius"),
    ("line-one-point", _json(".geojson", {"type": "FeatureCollection", "features": [
        {"type": "Feature", "properties": {}, "geometry": {"type": "LineString", "coordinates": [[-5, 46]]}}]}),
     "2 vertices"),
    ("coordinates-text", _json(".geojson", {"type": "FeatureCollection", "features": [
        {"type": "Feature", "properties": {}, "geometry": {"type": "LineString", "coordinates": [["a", "b"], [1, 2]]}}]}),
     "coordinates"),
    ("latitude-99", _json(".geojson", {"type": "FeatureCollection", "features": [
        {"type": "Feature", "properties": {"radius_m": 5}, "geometry": {"type": "Point", "coordinates": [-5, 99]}}]}),
     "bad centre"),
    ("unknown-geometry", _json(".geojson", {"type": "Feature", "properties": {},
                                            "geometry": {"type": "Circle", "coordinates": [-5, 46]}}), "Circle"),
    *_path_problems(".geojson", b"{}"),
]

_START_GOAL = ["--start", "47.3,-3.6", "--goal", "43.7,-8.3"]
_MISSION_POINTS = ["--start", "45.5,-5.0", "--goal", "45.38,-4.85"]
# (command id, argv with "{}" for the bad file): every option of every command that reads a file
READERS = {
    "forecast": (FORECASTS, [
        ("info", ["info", "{}", "--json"]),
        ("wind", ["wind", "{}", "--at", "46,-5", "--time", "2026-01-15T00:00Z"]),
        ("route", ["route", "--grib", "{}", *_START_GOAL, "--out", "r.gpx", "--plot", "map.png"]),
        ("route-second-file", ["route", "--grib", str(SAMPLE), "{}", *_START_GOAL, "--out", "r.gpx"]),
        ("sweep", [*SWEEP[:2], "{}", *SWEEP[3:], "--out", "runs.csv"]),
        ("mission", ["mission", "--grib", "{}", *_MISSION_POINTS, "--out", "run"]),
    ]),
    "polar": (POLARS, [
        ("info", ["info", "{}"]),
        ("polar", ["polar", "{}", "--tws", "10", "--twa", "90", "--out", "p.pol", "--plot", "p.png"]),
        ("route", ["route", "--polar", "{}", "--out", "r.gpx"]),
        ("sweep", [*SWEEP[:4], "{}", *SWEEP[5:], "--out", "runs.csv"]),
        ("mission", ["mission", "--polar", "{}", "--out", "run"]),
    ]),
    "orc": (ORC_FILES, [
        ("info", ["info", "{}", "--boat", "X1"]),
        ("polar", ["polar", "{}", "--boat", "x1", "--tws", "10", "--twa", "90", "--out", "p.pol"]),
    ]),
    "params": (PARAMS, [
        ("simulate-steady", ["simulate", "--scenario", "steady", "--params", "{}", "--json"]),
        ("simulate-fig6", [*FIG6, "--params", "{}", "--log", "log.csv", "--plot", "fig.png"]),
        ("polar-from-model", ["polar", "--from-model", "--params", "{}", "--out", "p.pol"]),
        ("mission", ["mission", "--params", "{}", "--out", "run"]),
    ]),
    "gains": (GAINS, [
        ("simulate-fig7", ["simulate", "--scenario", "fig7", "--gains", "{}", "--log", "log.csv"]),
        ("mission", ["mission", "--gains", "{}", "--out", "run"]),
        ("export-controller", ["export-controller", "--out", "c", "--gains", "{}"]),
    ]),
    "obstacles": (OBSTACLES, [
        ("route", ["route", "--obstacles", "{}", "--out", "r.gpx"]),
    ]),
}


ACCEPTED = {("polar", "a-forecast", "info")}  # info describes a forecast whatever its name


def _file_cases():
    for kind, (files, commands) in READERS.items():
        for file_id, write, what in files:
            for command_id, argv in commands:
                if (kind, file_id, command_id) in ACCEPTED:
                    continue
                marks = ()
                if file_id == "unreadable":
                    marks = pytest.mark.skipif(os.geteuid() == 0, reason="root reads files whatever their mode")
                yield pytest.param(kind, file_id, write, what, argv, id=f"{kind}-{file_id}-{command_id}", marks=marks)


FILE_CASES = list(_file_cases())


@pytest.mark.parametrize(("kind", "file_id", "write", "what", "argv"), FILE_CASES)
def test_bad_file_exits_2_with_one_line_naming_it(kind, file_id, write, what, argv, workdir, capsys):
    name = write(file_id)
    before = sorted(p.name for p in workdir.rglob("*"))
    try:
        code = main([*(arg.replace("{}", name) for arg in argv), "--quiet"])
    except SystemExit as done:
        code = done.code
    captured = capsys.readouterr()
    assert code == 2, captured.err
    assert captured.out == "", captured.out
    lines = captured.err.splitlines()
    assert len(lines) == 1, captured.err
    (error,) = lines
    assert error.startswith("sailopt: error: "), error
    assert name in error, error
    said = error.removeprefix("sailopt: error: ").replace(name, "FILE")  # what is said of the file
    assert re.search(what, said, re.IGNORECASE), error
    assert not INTERNALS.search(said), error
    assert sorted(p.name for p in workdir.rglob("*")) == before  # nothing written, nothing half-written


def _header_length(message: bytes) -> int:
    """Bytes of a GRIB2 message before its data representation section (5): sections 0 to 4."""
    position = 16
    while message[position + 4] != 5:
        position += int.from_bytes(message[position:position + 4], "big")
    return position


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(changes=st.lists(st.tuples(st.integers(0, 3), st.floats(0, 1, exclude_max=True), st.integers(0, 255)),
                        min_size=1, max_size=4))
def test_garbled_grib_headers_fail_in_one_line(changes, tmp_path):
    """Bytes of sections 0-4 (what eccodes parses before the data) changed anywhere: the forecast
    is read, or refused in one line naming it; never a traceback, never a crash of eccodes.

    Sections 5-7 are left alone: eccodes itself aborts on some garbled packing parameters.
    """
    messages = [bytearray(message) for message in _sample_messages()[:4]]
    headers = [_header_length(message) for message in _sample_messages()[:4]]
    for index, where, value in changes:
        messages[index][int(where * headers[index])] = value
    path = tmp_path / "garbled.grb2"
    path.write_bytes(b"".join(messages))
    err, out = io.StringIO(), io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
        code = main(["info", str(path), "--json", "--quiet"])
    lines = err.getvalue().splitlines()
    if code == 0:
        assert lines == [] and json.loads(out.getvalue())["kind"] == "grib"
    else:
        assert code == 2 and len(lines) == 1 and "garbled.grb2" in lines[0], err.getvalue()
        assert not INTERNALS.search(lines[0].partition(": error: ")[2]), lines[0]
