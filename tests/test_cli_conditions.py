"""The routing command line's currents, limits, realism options and routing options file."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from sailopt.cli import main

SAMPLE = Path(__file__).resolve().parents[1] / "weather_samples" / "gfs-synthetic-biscay-0p25.grb2"
QUICK = ("route", "--grib", str(SAMPLE), "--start", "47.3,-3.6", "--goal", "46.0,-5.5", "--nodes", "300",
         "--no-refine", "--quiet")


def _route(capsys, *argv: str) -> dict:
    assert main([*QUICK, *argv, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def _fails(capsys, *argv: str) -> str:
    assert main([*QUICK, *argv]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    return err


def test_a_wind_limit_under_the_whole_forecast_is_named(capsys):
    err = _fails(capsys, "--max-tws", "2")
    assert "max_tws_kn" in err


def test_a_goal_beyond_a_latitude_limit_is_refused(capsys):
    err = _fails(capsys, "--max-lat", "46.5")  # the start is at 47.3N
    assert "max_lat" in err and "start" in err


def test_gust_and_wave_limits_need_them_in_the_forecast(capsys):
    assert "max_gust_kn" in _fails(capsys, "--max-gust", "30")
    assert "max_wave_m" in _fails(capsys, "--max-wave", "3")


def test_motoring_and_efficiency_reach_the_route(capsys):
    base = _route(capsys)
    slow = _route(capsys, "--efficiency", "0.8")
    assert slow["duration_s"] > base["duration_s"]
    motor = _route(capsys, "--motor-below", "4", "--motor-speed", "6")
    assert motor["motor_s"] > 0
    assert motor["conditions"]["motor"] == {"below_kn": 4.0, "speed_kn": 6.0}
    assert sum(w["motor_s"] or 0.0 for w in motor["waypoints"]) == pytest.approx(motor["motor_s"])
    assert _fails(capsys, "--motor-below", "4").count("motor_speed_kn") == 1


def test_an_options_file_sets_what_the_command_line_does_not(capsys, tmp_path):
    options = tmp_path / "limits.toml"
    options.write_text("nodes = 300\ntack_time_s = 120.0\nefficiency = 0.8\nmax_lat = 48.0\n", encoding="utf-8")
    from_file = _route(capsys, "--options", str(options))
    assert from_file["tack_time_s"] == 120.0
    assert from_file["conditions"]["efficiency"]["efficiency"] == 0.8
    assert from_file["conditions"]["limits"] == {"max_lat": 48.0}
    overridden = _route(capsys, "--options", str(options), "--tack-time", "30", "--efficiency", "1")
    assert overridden["tack_time_s"] == 30.0
    assert overridden["conditions"]["efficiency"]["efficiency"] == 1.0


@pytest.mark.parametrize(("text", "words"), [
    ("max_twss = 20\n", ["max_twss", "unknown"]),
    ("max_tws_kn = -3\n", ["max_tws_kn"]),
    ("max_tws_kn = 'strong'\n", ["max_tws_kn"]),
    ("nodes = [1, 2\n", ["invalid TOML"]),
    ("currents = 'nowhere.nc'\n", ["nowhere.nc"]),
    ("currents_hold = 'yes'\n", ["currents_hold"]),
])
def test_a_bad_options_file_is_one_clear_error(capsys, tmp_path, text, words):
    options = tmp_path / "bad.toml"
    options.write_text(text, encoding="utf-8")
    err = _fails(capsys, "--options", str(options))
    assert all(word in err for word in words), err
    assert str(options) in err or "nowhere.nc" in err


def test_currents_without_hold_or_outside_their_area_are_clear_errors(capsys, shared_data):
    duacs = shared_data / "currents" / "duacs-global-geostrophic"
    err = _fails(capsys, "--currents", str(duacs))  # one analysis of 2019: not the forecast's time
    assert "currents' time span" in err and "--currents-hold" in err
    assert "need --currents" in _fails(capsys, "--currents-hold")


def test_routes_in_real_currents_report_them(capsys, shared_data, tmp_path):
    duacs = shared_data / "currents" / "duacs-global-geostrophic"
    csv = tmp_path / "route.csv"
    report = _route(capsys, "--currents", str(duacs), "--currents-hold", "--currents-gaps-still", "--out", str(csv))
    assert report["conditions"]["currents"]["hold"] is True
    assert report["conditions"]["currents"]["files"][0].endswith(".nc")
    speeds = np.array([w["current_ms"] for w in report["waypoints"][:-1]])
    assert np.all(speeds >= 0) and np.max(speeds) > 0.01  # Biscay's altimetric currents are weak, not zero
    header = csv.read_text(encoding="utf-8").splitlines()[0]
    for column in ("heading_deg", "stw_ms", "current_ms", "current_deg", "motor_s"):
        assert column in header


def test_the_mission_sails_in_currents_but_refuses_an_engine(capsys, tmp_path):
    import xarray as xr

    lat = np.arange(40.0, 50.01, 0.5)
    lon = np.arange(-10.0, 0.01, 0.5)
    zeros = np.zeros((1, lat.size, lon.size))
    path = tmp_path / "still.nc"
    xr.Dataset({"uo": (("time", "lat", "lon"), zeros, {"units": "m/s"}),
                "vo": (("time", "lat", "lon"), zeros, {"units": "m/s"})},
               coords={"time": [np.datetime64("2026-01-15T00", "ns")], "lat": lat, "lon": lon}).to_netcdf(path)
    passage = ["mission", "--grib", str(SAMPLE), "--start", "47.3,-3.6", "--goal", "47.2,-3.7", "--json"]
    assert main([*passage, "--motor-below", "2", "--motor-speed", "5"]) == 2
    assert "no engine" in capsys.readouterr().err
    assert main(passage) == 0
    still = json.loads(capsys.readouterr().out)
    assert main([*passage, "--currents", str(path), "--currents-hold"]) == 0
    slack = json.loads(capsys.readouterr().out)  # a current of zero everywhere: the same passage
    assert slack["reached"] and still["reached"]
    assert slack["planned_duration_s"] == pytest.approx(still["planned_duration_s"], rel=5e-3)