"""The command line's JSON contract and its handling of bad input."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import eccodes
import numpy as np
import pytest

from sailopt.boat import ROBOTIC_SAILBOAT_POLAR_PATH, read_polar
from sailopt.cli import main

SAMPLE_GRIB = Path(__file__).resolve().parents[1] / "weather_samples" / "gfs-synthetic-biscay-0p25.grb2"


def run_json(capsys, *argv: str) -> dict:
    assert main([*argv, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def eccodes_messages(path: Path) -> list[dict]:
    """Keys and values of every 10 m wind message of a GRIB, read with eccodes alone."""
    messages = []
    with path.open("rb") as stream:
        while (handle := eccodes.codes_grib_new_from_file(stream)) is not None:
            try:
                if eccodes.codes_get(handle, "shortName") in ("10u", "10v"):
                    messages.append(
                        {
                            "short": eccodes.codes_get(handle, "shortName"),
                            "valid": np.datetime64(
                                f"{eccodes.codes_get(handle, 'validityDate')}"[:4]
                                + "-" + f"{eccodes.codes_get(handle, 'validityDate')}"[4:6]
                                + "-" + f"{eccodes.codes_get(handle, 'validityDate')}"[6:8]
                                + f"T{eccodes.codes_get(handle, 'validityTime'):04d}"[:3] + ":"
                                + f"{eccodes.codes_get(handle, 'validityTime'):04d}"[2:]
                            ),
                            "values": eccodes.codes_get_values(handle),
                            "lats": eccodes.codes_get_array(handle, "distinctLatitudes"),
                            "lons": eccodes.codes_get_array(handle, "distinctLongitudes"),
                        }
                    )
            finally:
                eccodes.codes_release(handle)
    return messages


def test_info_grib_json_matches_eccodes(capsys):
    report = run_json(capsys, "info", str(SAMPLE_GRIB))
    messages = eccodes_messages(SAMPLE_GRIB)
    u_messages = [m for m in messages if m["short"] == "10u"]
    assert report["kind"] == "grib"
    assert report["steps"] == len(u_messages)
    assert report["time_start"] == str(min(m["valid"] for m in u_messages)) + ":00Z"
    assert report["time_end"] == str(max(m["valid"] for m in u_messages)) + ":00Z"
    lats = u_messages[0]["lats"]
    lons = (u_messages[0]["lons"] + 180.0) % 360.0 - 180.0
    assert report["lat_min"] == pytest.approx(lats.min())
    assert report["lat_max"] == pytest.approx(lats.max())
    assert report["lon_min"] == pytest.approx(lons.min())
    assert report["lon_max"] == pytest.approx(lons.max())
    assert report["resolution_deg"] == pytest.approx(0.25)
    by_time = {}
    for message in messages:
        by_time.setdefault(message["valid"], {})[message["short"]] = message["values"]
    max_speed = max(np.hypot(uv["10u"], uv["10v"]).max() for uv in by_time.values())
    assert report["max_tws_ms"] == pytest.approx(max_speed, rel=1e-5)


def test_info_polar_json(capsys):
    polar = read_polar(ROBOTIC_SAILBOAT_POLAR_PATH)
    report = run_json(capsys, "info", str(ROBOTIC_SAILBOAT_POLAR_PATH), "--tws", "10")
    assert report["kind"] == "polar"
    assert report["tws_kn"] == pytest.approx(list(polar.tws_kn))
    assert report["twa_deg"] == pytest.approx(list(polar.twa_deg))
    assert report["beat_angle_deg"] == pytest.approx(float(polar.beat_angle_deg(10.0)))
    assert report["run_angle_deg"] == pytest.approx(float(polar.run_angle_deg(10.0)))
    assert 0 < report["beat_angle_deg"] < 90 < report["run_angle_deg"] <= 180


def test_wind_json_at_a_grid_node(capsys):
    messages = eccodes_messages(SAMPLE_GRIB)
    u0 = next(m for m in messages if m["short"] == "10u")
    v0 = next(m for m in messages if m["short"] == "10v" and m["valid"] == u0["valid"])
    lats, lons = u0["lats"], u0["lons"]
    row, col = len(lats) // 2, len(lons) // 3
    lon = (lons[col] + 180.0) % 360.0 - 180.0
    report = run_json(capsys, "wind", str(SAMPLE_GRIB), "--at", f"{lats[row]},{lon}", "--time", str(u0["valid"]) + "Z")
    index = row * len(lons) + col
    assert report["u_ms"] == pytest.approx(u0["values"][index], abs=1e-4)
    assert report["v_ms"] == pytest.approx(v0["values"][index], abs=1e-4)
    assert report["tws_ms"] == pytest.approx(np.hypot(report["u_ms"], report["v_ms"]))
    expected_from = np.degrees(np.arctan2(-report["u_ms"], -report["v_ms"])) % 360.0
    assert report["twd_deg"] == pytest.approx(expected_from, abs=1e-6)


def test_polar_speed_json(capsys, shared_data):
    path = shared_data / "polars" / "opencpn" / "Class_40.pol"
    report = run_json(capsys, "polar", str(path), "--tws", "10", "--twa", "90")
    # Class_40.pol: row TWA 90, column TWS 10 read straight from the table.
    expected = float(read_polar(path).speed_kn(10.0, 90.0))
    assert report["speed_kn"] == pytest.approx(expected)
    assert report["speed_kn"] > 5.0
    assert run_json(capsys, "polar", str(path), "--tws", "10", "--twa", "-90")["speed_kn"] == report["speed_kn"]


def test_polar_plot_is_a_png(tmp_path, capsys):
    out = tmp_path / "polar.png"
    assert main(["polar", "--plot", str(out)]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize(
    "argv",
    [
        ["info", "does-not-exist.grb2"],
        ["wind", "does-not-exist.grb2", "--at", "45,-5", "--time", "2026-01-15T00:00Z"],
        ["wind", str(SAMPLE_GRIB), "--at", "10,-5", "--time", "2026-01-15T00:00Z"],
        ["wind", str(SAMPLE_GRIB), "--at", "45,-5", "--time", "1999-01-01T00:00Z"],
        ["polar", "does-not-exist.pol", "--tws", "10", "--twa", "90"],
        ["polar", "--tws", "10"],
        ["polar"],
    ],
)
def test_bad_input_is_one_line_and_exit_2(argv, capsys):
    assert exit_code(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("sailopt: error:")


@pytest.mark.parametrize(
    "argv",
    [
        ["wind", str(SAMPLE_GRIB), "--at", "45;-5", "--time", "2026-01-15T00:00Z"],
        ["wind", str(SAMPLE_GRIB), "--at", "95,-5", "--time", "2026-01-15T00:00Z"],
        ["wind", str(SAMPLE_GRIB), "--at", "45,-5", "--time", "tomorrow"],
    ],
)
def test_malformed_arguments_exit_2_with_usage(argv, capsys):
    assert exit_code(argv) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and "error: argument" in err.strip().splitlines()[-1]


def exit_code(argv: list[str]) -> int:
    """Exit code of the CLI, whether it returns it or argparse raises SystemExit."""
    try:
        return main(argv)
    except SystemExit as stop:
        return int(stop.code)


def test_bad_plot_path_leaves_no_file(tmp_path, capsys):
    out = tmp_path / "missing-dir" / "polar.png"
    assert main(["polar", "--plot", str(out)]) == 2
    assert not out.exists() and not out.parent.exists()
    assert "polar.png" in capsys.readouterr().err


def test_not_a_grib_names_the_file(tmp_path, capsys):
    junk = tmp_path / "junk.grb2"
    junk.write_bytes(b"\x00\x01binary garbage" * 100)
    assert main(["info", str(junk)]) == 2
    err = capsys.readouterr().err
    assert "junk.grb2" in err and len(err.strip().splitlines()) == 1


def test_entry_point_runs_without_traceback():
    done = subprocess.run(
        [sys.executable, "-m", "sailopt.cli", "info", "no-such-file"], capture_output=True, text=True, check=False
    )
    assert done.returncode == 2
    assert done.stderr.startswith("sailopt: error:") and "Traceback" not in done.stderr


def test_export_controller_writes_a_buildable_folder(tmp_path, capsys):
    out = tmp_path / "controller"
    report = run_json(capsys, "export-controller", "--out", str(out))
    names = {Path(name).name for name in report["files"]}
    assert {"Makefile", "controller_demo.c", "sailopt_controller.h", "sailopt_controller.c", "sailopt_gains.h"} <= names
    assert all((out / name).is_file() for name in names)
    assert not [p for p in out.iterdir() if p.name.startswith(".export-")]  # no scratch left behind


def test_export_controller_bad_gains_writes_nothing(tmp_path, capsys):
    gains = tmp_path / "gains.toml"
    gains.write_text("k_p = 1.0\nno_such_gain = 2.0\n")
    out = tmp_path / "controller"
    assert exit_code(["export-controller", "--out", str(out), "--gains", str(gains)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "no_such_gain" in err
    assert not out.exists() or not any(out.iterdir())


def test_simulate_steady_is_mirror_symmetric_and_matches_the_model(capsys):
    from sailopt.dynamics import BoatParams
    from sailopt.sim import steady_state

    port = run_json(capsys, "simulate", "--scenario", "steady", "--wind-speed", "4", "--twa", "-75")
    starboard = run_json(capsys, "simulate", "--scenario", "steady", "--wind-speed", "4", "--twa", "75")
    direct = steady_state(BoatParams.robotic_sailboat(), 4.0, 75.0)
    assert starboard["speed_ms"] == pytest.approx(direct.speed_ms, rel=1e-9)
    assert port["speed_ms"] == pytest.approx(starboard["speed_ms"], rel=1e-6)
    assert port["leeway_deg"] == pytest.approx(starboard["leeway_deg"], rel=1e-5)
    assert port["rudder_deg"] == pytest.approx(-starboard["rudder_deg"], rel=1e-5, abs=1e-6)
    assert 0.0 < starboard["leeway_deg"] < 15.0 and starboard["heel_deg"] > 0.0


def test_simulate_steady_in_the_no_go_zone_has_no_speed(capsys):
    report = run_json(capsys, "simulate", "--scenario", "steady", "--wind-speed", "4", "--twa", "10")
    assert report["feasible"] is False and report["speed_ms"] == 0.0 and report["leeway_deg"] is None


def test_polar_from_model_writes_the_model_polar(tmp_path, capsys):
    from sailopt.sim.polar_from_model import polar_from_model

    out = tmp_path / "boat.pol"
    report = run_json(capsys, "polar", "--from-model", "--out", str(out), "--tws", "8", "--twa", "90")
    written = read_polar(out)
    assert written == polar_from_model()
    assert report["speed_kn"] == pytest.approx(float(written.speed_kn(8.0, 90.0)))


def test_polar_from_model_rejects_a_polar_file(capsys):
    assert exit_code(["polar", str(ROBOTIC_SAILBOAT_POLAR_PATH), "--from-model", "--out", "x.pol"]) == 2
    assert "--from-model" in capsys.readouterr().err


def test_simulate_log_replays_through_the_exported_c(tmp_path, capsys):
    import csv
    import shutil

    if shutil.which("make") is None or shutil.which("cc") is None:
        pytest.skip("needs make and cc")
    log = tmp_path / "fig7.csv"
    report = run_json(
        capsys, "simulate", "--scenario", "fig7", "--controller", "switching", "--distance", "300", "--log", str(log)
    )
    assert report["controllers"]["switching"]["duration_s"] > 0
    gains = tmp_path / "fig7.gains.toml"
    assert log.is_file() and gains.is_file()
    with log.open() as stream:
        header = next(csv.reader(stream))
    from sailopt.control import CSV_LOG_COLUMNS

    assert tuple(header) == tuple(CSV_LOG_COLUMNS)  # exactly the demo's inputs plus delta_r
    out = tmp_path / "c"
    assert main(["export-controller", "--out", str(out), "--gains", str(gains)]) == 0
    subprocess.run(["make", "-s", "-C", str(out)], check=True, capture_output=True)
    replay = subprocess.run(
        [str(out / "controller_demo")], input=log.read_text(), capture_output=True, text=True, check=True
    )
    c_rows = list(csv.DictReader(replay.stdout.splitlines()))
    py_rows = list(csv.DictReader(log.read_text().splitlines()))
    assert len(c_rows) == len(py_rows) > 100
    worst = max(abs(float(c["delta_r"]) - float(p["delta_r"])) for c, p in zip(c_rows, py_rows, strict=True))
    assert worst < 1e-9


def test_default_export_replays_a_default_simulation(tmp_path, capsys):
    """One default gain set: ``export-controller`` without ``--gains`` compiles in exactly the gains a
    default ``simulate`` runs with (Fig. 6's course controller: V_crit 0.5 m/s, the default)."""
    import csv
    import shutil

    from sailopt.control import ControllerGains

    if shutil.which("make") is None or shutil.which("cc") is None:
        pytest.skip("needs make and cc")
    log = tmp_path / "fig6.csv"
    run_json(capsys, "simulate", "--scenario", "fig6", "--controller", "course", "--distance", "300", "--log", str(log))
    assert ControllerGains.from_file(tmp_path / "fig6.gains.toml") == ControllerGains()
    out = tmp_path / "c"
    assert main(["export-controller", "--out", str(out)]) == 0
    subprocess.run(["make", "-s", "-C", str(out)], check=True, capture_output=True)
    replay = subprocess.run([str(out / "controller_demo")], input=log.read_text(), capture_output=True, text=True,
                            check=True)
    c_rows = list(csv.DictReader(replay.stdout.splitlines()))
    py_rows = list(csv.DictReader(log.read_text().splitlines()))
    assert len(c_rows) == len(py_rows) > 100
    assert max(abs(float(c["delta_r"]) - float(p["delta_r"])) for c, p in zip(c_rows, py_rows, strict=True)) < 1e-9


def test_simulate_fig6_course_beats_heading_on_crosstrack(capsys):
    report = run_json(capsys, "simulate", "--scenario", "fig6", "--distance", "1500", "--wind-speed", "5")
    runs = report["controllers"]
    assert set(runs) == {"course", "heading"}
    assert runs["course"]["max_crosstrack_m"] < 0.3 * runs["heading"]["max_crosstrack_m"]
    assert runs["heading"]["vcrit_ms"] > 1e6 and runs["course"]["vcrit_ms"] == pytest.approx(0.5)
    assert all(run["reached"] for run in runs.values())


def test_simulate_gains_file_overrides_the_closed_loop_defaults(tmp_path, capsys):
    from sailopt.closed_loop import run_scenario
    from sailopt.control import ControllerGains

    paper = tmp_path / "paper.toml"
    paper.write_text("tau_blend = 0.0\n")
    argv = ("simulate", "--scenario", "fig7", "--controller", "switching", "--distance", "300")
    default = run_json(capsys, *argv)["controllers"]["switching"]
    report = run_json(capsys, *argv, "--gains", str(paper))["controllers"]["switching"]
    expected = run_scenario(
        "fig7", ["switching"], distance_m=300.0, gains=ControllerGains(tau_blend=0.0)
    ).runs["switching"]
    assert report["rudder_tv_first5s_rad"] == pytest.approx(expected.rudder_tv_first5s_rad, rel=1e-12)
    assert report["rudder_tv_first5s_rad"] > default["rudder_tv_first5s_rad"]  # the paper's blend is busier
    bad = tmp_path / "bad.toml"
    bad.write_text("tau_blend = -1.0\n")
    assert exit_code([*argv, "--gains", str(bad)]) == 2
    assert "tau_blend" in capsys.readouterr().err
    assert exit_code([*argv, "--gains", str(tmp_path / "missing.toml")]) == 2
    assert "not found" in capsys.readouterr().err


def test_simulate_rejects_a_controller_the_scenario_lacks(capsys):
    assert exit_code(["simulate", "--scenario", "fig6", "--controller", "switching"]) == 2
    assert "switching" in capsys.readouterr().err


def test_mission_json_contract(tmp_path, capsys):
    out = tmp_path / "mission"
    out.mkdir()
    report = run_json(capsys, "mission", "--nodes", "300", "--out", str(out))
    for key in ("planned_duration_s", "sailed_duration_s", "max_crosstrack_m", "reached"):
        assert key in report
    assert report["reached"] is True
    assert 0.7 < report["sailed_duration_s"] / report["planned_duration_s"] < 1.3
    assert (out / "track.gpx").is_file() and (out / "route.gpx").is_file()


def test_sweep_json_names_the_best_departure(tmp_path, capsys):
    out = tmp_path / "sweep.csv"
    report = run_json(
        capsys, "sweep", "--grib", str(SAMPLE_GRIB), "--polar", str(ROBOTIC_SAILBOAT_POLAR_PATH),
        "--start", "45.5,-5.0", "--goal", "45.3,-4.8", "--depart-from", "2026-01-15T00:00Z",
        "--depart-to", "2026-01-15T12:00Z", "--every", "PT6H", "--workers", "1", "--nodes", "300",
        "--no-refine", "--out", str(out),
    )
    runs = report["runs"]
    assert [run["depart"] for run in runs] == ["2026-01-15T00:00:00Z", "2026-01-15T06:00:00Z", "2026-01-15T12:00:00Z"]
    best = min(runs, key=lambda run: run["duration_s"])
    assert report["best"]["depart"] == best["depart"]
    assert report["best"]["duration_s"] == pytest.approx(best["duration_s"])
    assert out.is_file() and len(out.read_text().splitlines()) == 4


def test_sweep_rejects_a_bad_duration(capsys):
    argv = ["sweep", "--grib", str(SAMPLE_GRIB), "--polar", str(ROBOTIC_SAILBOAT_POLAR_PATH), "--start", "45.5,-5",
            "--goal", "45.3,-4.8", "--depart-from", "2026-01-15", "--depart-to", "2026-01-16", "--every", "often"]
    assert exit_code(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "often" in err
