"""Departure and ensemble sweeps on Dask: equality with plan_route, failures, a real cluster.

Workers that die: test_sweep_faults.py.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import logging
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import xarray as xr

from sailopt.boat import robotic_sailboat_polar
from sailopt.errors import NoRouteError, OutOfDomainError, SailoptError
from sailopt.plotting import plot_sweep, save_figure
from sailopt.routing.obstacles import LineObstacle, Obstacles
from sailopt.routing.passage import DETOURS, coarse_roadmap
from sailopt.routing.planner import plan_route
from sailopt.routing.search import fastest_route
from sailopt.routing.sweep import (
    LOOPBACK_HTTP,
    RUN_COLUMNS,
    SweepError,
    departure_times,
    parse_duration,
    run_sweep,
)
from sailopt.weather import open_forecast
from sailopt.weather.windfield import WindField

distributed = pytest.importorskip("distributed")

REPO = Path(__file__).resolve().parents[1]
SAMPLE = REPO / "weather_samples" / "gfs-synthetic-biscay-0p25.grb2"
POINTS = [(46.0, -6.0), (45.2, -7.5)]
NODES = 300
WINDOW = {"depart_from": "2026-01-15T00:00Z", "depart_to": "2026-01-16T00:00Z", "every": "12h"}

CLUSTER_TIMEOUT_S = 60.0


# ----------------------------------------------------------------------------- durations


@pytest.mark.parametrize(
    ("text", "seconds"),
    [("6h", 21600), ("90min", 5400), ("PT6H", 21600), ("P1DT12H", 129600), ("1h30min", 5400),
     ("2d", 172800), ("PT90M", 5400), ("pt1h30m", 5400), ("P1W", 604800), ("45s", 45), (" 1.5h ", 5400),
     ("PT0.5H", 1800), ("3 hours", 10800)],
)
def test_parse_duration(text: str, seconds: int) -> None:
    value = parse_duration(text)
    assert value == np.timedelta64(seconds, "s")
    assert value.dtype == np.dtype("timedelta64[s]")


@pytest.mark.parametrize("text", ["", "6", "h", "6x", "P", "PT", "P1M", "P1Y", "P1DT", "0h", "PT0S", "0.5s",
                                  "-6h", "6h-", "six hours", "PT6H30"])
def test_parse_duration_rejects(text: str) -> None:
    with pytest.raises(SweepError, match="duration"):
        parse_duration(text)
    assert issubclass(SweepError, SailoptError)


def test_departure_times() -> None:
    got = departure_times("2026-01-15T00:00Z", "2026-01-15T13:00Z", "6h")
    assert got.tolist() == [np.datetime64(f"2026-01-15T{h:02d}:00:00") for h in (0, 6, 12)]
    assert departure_times(np.datetime64("2026-01-15T00:00"), "2026-01-15T00:00", "PT1H").size == 1
    assert departure_times("2026-01-15T02:00+02:00", "2026-01-15T01:00Z", np.timedelta64(30, "m")).size == 3
    with pytest.raises(SweepError, match="before"):
        departure_times("2026-01-16", "2026-01-15", "6h")
    with pytest.raises(SweepError, match="more than"):
        departure_times("2026-01-01", "2026-12-31", "1min")
    with pytest.raises(SweepError, match="depart_from"):
        departure_times("yesterday", "2026-01-15", "6h")


# ----------------------------------------------------------------------------- fixtures


def _perturbed(field: WindField, rotate_deg: float, scale: float) -> WindField:
    c, s = np.cos(np.radians(rotate_deg)), np.sin(np.radians(rotate_deg))
    u = scale * (c * field.u - s * field.v)
    v = scale * (s * field.u + c * field.v)
    return WindField.from_arrays(field.lat, field.lon, field.time, u, v)


@pytest.fixture(scope="module")
def polar():
    return robotic_sailboat_polar()


@pytest.fixture(scope="module")
def members(tmp_path_factory) -> dict[str, Path]:
    """Member files: two perturbations, one starting 6 h late, a corrupt file and one on another grid."""
    folder = tmp_path_factory.mktemp("members")
    base = open_forecast(SAMPLE)
    files = {}
    for name, field in (
        ("m1", _perturbed(base, 15.0, 1.1)),
        ("m2", _perturbed(base, -15.0, 0.9)),
        ("late", _perturbed(base, 5.0, 1.0)),
    ):
        if name == "late":
            keep = slice(2, None)  # 3-hourly steps: starts at 2026-01-15T06
            field = WindField.from_arrays(field.lat, field.lon, field.time[keep], field.u[keep], field.v[keep])
        files[name] = folder / f"{name}.nc"
        field.to_dataset().to_netcdf(files[name], engine="h5netcdf")
    files["bad"] = folder / "bad.nc"
    files["bad"].write_bytes(files["m1"].read_bytes()[:4000])  # truncated HDF5
    cropped = WindField.from_arrays(base.lat[4:], base.lon, base.time, base.u[:, 4:], base.v[:, 4:])
    files["cropped"] = folder / "cropped.nc"
    cropped.to_dataset().to_netcdf(files["cropped"], engine="h5netcdf")
    return files


@pytest.fixture(scope="module")
def client():
    """An in-process LocalCluster with one single-thread worker: cheap to start in every xdist worker.

    One thread, so that no two refinements (IPOPT) run at once in this process; the tests with
    worker processes are the scheduler/worker one and those of test_sweep_faults.py.
    """
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None,
                                  scheduler_kwargs=LOOPBACK_HTTP) as cluster, distributed.Client(cluster) as client:
        yield client


@pytest.fixture(scope="module")
def sweep(client, members, polar):
    order = ["m1", "m2", "late", "bad", "cropped"]
    return run_sweep(SAMPLE, polar, POINTS, members=[members[k] for k in order], nodes=NODES,
                     client=client, **WINDOW)


def _run(sweep, member: str | Path, depart: str) -> pd.Series:
    runs = sweep.runs
    rows = runs[(runs["member"] == str(member)) & (runs["depart"] == pd.Timestamp(np.datetime64(depart)))]
    assert len(rows) == 1
    return rows.iloc[0]


# ----------------------------------------------------------------------------- LocalCluster


def test_each_run_equals_plan_route(sweep, members, polar) -> None:
    assert tuple(sweep.runs.columns) == RUN_COLUMNS
    assert len(sweep.runs) == 3 * 6
    assert sweep.workers == 1
    checked = 0
    for member in (SAMPLE, members["m1"], members["m2"], members["late"]):
        wind = open_forecast(member)
        for depart in ("2026-01-15T00:00", "2026-01-15T12:00", "2026-01-16T00:00"):
            row = _run(sweep, member, depart)
            if member == members["late"] and depart.endswith("15T00:00"):
                continue  # before that member's first step: checked below
            plan = plan_route(wind, polar, POINTS, np.datetime64(depart), nodes=NODES)
            assert row["error"] is None
            assert row["duration_s"] == plan.route.duration_s
            assert row["graph_duration_s"] == plan.graph_route.duration_s
            assert row["distance_m"] == plan.route.distance_m
            assert (row["tacks"], row["gybes"]) == (plan.route.tacks, plan.route.gybes)
            assert row["arrive"] == pd.Timestamp(plan.route.arrive)
            checked += 1
    assert checked == 11
    durations = sweep.runs.loc[sweep.runs["member"].isin([str(members["m1"]), str(members["m2"])]), "duration_s"]
    assert durations.nunique() == durations.size  # the members do differ


def test_departure_outside_a_member_is_only_that_run(sweep, members) -> None:
    row = _run(sweep, members["late"], "2026-01-15T00:00")
    assert "outside the forecast" in row["error"] and np.isnan(row["duration_s"]) and pd.isna(row["arrive"])
    table = sweep.by_departure()
    assert table["routed"].tolist() == [3, 4, 4]
    assert table["eligible"].tolist() == [False, True, True]
    best = sweep.best
    eligible = table[table["eligible"]]
    assert best.depart == np.datetime64(eligible["median_s"].idxmin(), "s")
    assert best.duration_s == eligible["median_s"].min() and best.members == 4
    assert best.min_duration_s <= best.duration_s <= best.max_duration_s


def test_bad_member_reported_by_name_others_complete(sweep, members) -> None:
    for name, fragment in (("bad", "unreadable netCDF"), ("cropped", "grid")):
        rows = sweep.runs[sweep.runs["member"] == str(members[name])]
        assert len(rows) == 3
        assert all(str(members[name]) in error and fragment in error for error in rows["error"])
        assert rows["duration_s"].isna().all()
    good = sweep.runs[~sweep.runs["member"].isin([str(members["bad"]), str(members["cropped"])])]
    assert good["error"].isna().sum() == len(good) - 1  # only "late" at its too-early departure


def test_bad_member_is_logged(client, members, polar, caplog) -> None:
    with caplog.at_level(logging.WARNING, logger="sailopt.routing.sweep"):
        result = run_sweep(SAMPLE, polar, POINTS, members=[members["bad"]], nodes=NODES, client=client,
                           depart_from="2026-01-15T00:00", depart_to="2026-01-15T00:00", every="1h")
    assert any(str(members["bad"]) in message for message in caplog.messages)
    assert result.best is not None and result.best.members == 1  # a member failing everywhere disqualifies nothing


def test_a_run_enclosed_in_the_first_region_is_widened_as_plan_route_does(client, polar, tmp_path) -> None:
    # A wall across the first region round the points, open to the north of it in the forecast's
    # grid: on the shared coarse roadmap the goal is enclosed, plan_route widens its region; so
    # must the sweep.
    base = open_forecast(SAMPLE)
    lat, lon = (base.lat >= 44.0) & (base.lat <= 48.0), (base.lon >= 351.0) & (base.lon <= 356.0)
    crop = WindField.from_arrays(base.lat[lat], base.lon[lon], base.time, base.u[:, lat][:, :, lon],
                                 base.v[:, lat][:, :, lon])
    forecast = tmp_path / "crop.nc"
    crop.to_dataset().to_netcdf(forecast, engine="h5netcdf")
    wall = Obstacles(lines=(LineObstacle([44.0, 47.5], [-6.75, -6.75], "wall"),))
    window = {"depart_from": "2026-01-15T00:00Z", "depart_to": "2026-01-15T12:00Z", "every": "12h"}
    result = run_sweep(forecast, polar, POINTS, nodes=1000, obstacles=wall, client=client, **window)
    wind = open_forecast(forecast)
    first_box = coarse_roadmap(wind, POINTS, nodes=1000, detour=DETOURS[0], seed=0, obstacles=wall, land_margin_m=0.0,
                               time=np.datetime64(window["depart_from"][:-1])).roadmap
    assert dataclasses.replace(result.roadmap, timings_s={}) == dataclasses.replace(first_box.stats, timings_s={})
    for depart, row in zip(("2026-01-15T00:00", "2026-01-15T12:00"), result.runs.itertuples(), strict=True):
        with pytest.raises(NoRouteError, match="target enclosed"):
            fastest_route(first_box.graph, wind, polar, np.datetime64(depart),
                          [first_box.graph.names["start"], first_box.graph.names["goal"]])
        plan = plan_route(wind, polar, POINTS, np.datetime64(depart), nodes=1000, obstacles=wall)
        assert plan.route.lat.max() > 47.5  # round the wall's northern end
        assert row.error is None
        assert row.duration_s == plan.route.duration_s
        assert row.graph_duration_s == plan.graph_route.duration_s


def test_no_departure_routes(client, polar, tmp_path) -> None:
    result = run_sweep(SAMPLE, polar, POINTS, nodes=NODES, client=client,
                       depart_from="2026-01-22T12:00", depart_to="2026-01-22T21:00", every="9h")
    assert result.runs["error"].str.contains("no route").all()
    assert result.best is None and result.to_dict()["best"] is None
    assert not result.by_departure()["eligible"].any()
    assert save_figure(plot_sweep(result), tmp_path / "empty.png").stat().st_size > 0


def test_to_dict_is_json(sweep, members) -> None:
    data = json.loads(json.dumps(sweep.to_dict(), allow_nan=False))
    assert len(data["runs"]) == len(sweep.runs)
    first = data["runs"][0]
    assert set(first) >= {"depart", "member", "duration_s", "arrive", "error"}
    assert first["depart"] == "2026-01-15T00:00:00Z" and first["member"] == str(SAMPLE)
    bad = [r for r in data["runs"] if r["member"] == str(members["bad"])]
    assert all(r["duration_s"] is None and "bad.nc" in r["error"] for r in bad)
    assert data["best"]["depart"].endswith("Z") and data["best"]["duration_s"] == sweep.best.duration_s
    assert data["roadmap"]["nodes"] == sweep.roadmap.n_nodes
    assert abs(sweep.roadmap.n_nodes - NODES) < 5 * NODES**0.5 + 2  # a Poisson set of NODES expected, plus the ends


def test_write_csv_nc_and_plot(sweep, tmp_path) -> None:
    csv = sweep.write(tmp_path / "sweep.csv")
    table = pd.read_csv(csv)
    assert list(table.columns) == list(RUN_COLUMNS) and len(table) == len(sweep.runs)
    np.testing.assert_array_equal(table["duration_s"].to_numpy(), sweep.runs["duration_s"].to_numpy())
    assert table["depart"].iloc[0] == "2026-01-15T00:00:00Z"

    nc = sweep.write(tmp_path / "sweep.nc")
    with xr.open_dataset(nc, engine="h5netcdf") as ds:
        assert ds["duration_s"].dims == ("depart", "member")
        assert ds["member"].values.tolist() == list(pd.unique(sweep.runs["member"]))
        grid = sweep.runs["duration_s"].to_numpy().reshape(ds["duration_s"].shape)
        np.testing.assert_array_equal(ds["duration_s"].values, grid)
        assert ds.attrs["best_depart"] == sweep.to_dict()["best"]["depart"]
        assert (ds["error"].values != "").sum() == sweep.runs["error"].notna().sum()

    with pytest.raises(SweepError, match=r"\.csv or \.nc"):
        sweep.write(tmp_path / "sweep.xlsx")
    png = save_figure(plot_sweep(sweep), tmp_path / "sweep.png")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["sweep.csv", "sweep.nc", "sweep.png"]


def test_argument_errors(client, polar, monkeypatch) -> None:
    with pytest.raises(OutOfDomainError, match="outside the forecast"):
        run_sweep(SAMPLE, polar, POINTS, nodes=NODES, client=client,
                  depart_from="2026-01-22T00:00", depart_to="2026-01-23T06:00", every="6h")
    with pytest.raises(SweepError, match="not both"):
        run_sweep(SAMPLE, polar, POINTS, nodes=NODES, client=client, scheduler="tcp://127.0.0.1:1", **WINDOW)
    monkeypatch.setattr("sailopt.routing.sweep.CONNECT_TIMEOUT_S", 1.0)
    started = time.perf_counter()
    with pytest.raises(SweepError, match="cannot connect"):
        run_sweep(SAMPLE, polar, POINTS, nodes=NODES, scheduler="tcp://127.0.0.1:1", **WINDOW)
    assert time.perf_counter() - started < 20.0


# ----------------------------------------------------------------------------- dask processes


@contextlib.contextmanager
def dask_processes(folder: Path, *worker_options: str) -> Iterator[tuple[str, subprocess.Popen]]:
    """``dask scheduler`` and one single-thread ``dask worker`` on 127.0.0.1, started in ``folder``.

    Yields the scheduler address and the worker process once the worker has joined.
    """
    scheduler_file = folder / "scheduler.json"
    log = open(folder / "dask.log", "wb")  # noqa: SIM115 - closed below
    dask = [sys.executable, "-m", "dask"]
    procs = [subprocess.Popen([*dask, "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                               "--scheduler-file", str(scheduler_file)], cwd=folder, stdout=log, stderr=log)]
    try:
        deadline = time.monotonic() + CLUSTER_TIMEOUT_S
        while not scheduler_file.is_file() or not scheduler_file.read_text().strip().endswith("}"):
            if time.monotonic() > deadline or procs[0].poll() is not None:
                pytest.fail(f"dask scheduler did not start: {(folder / 'dask.log').read_text()[-2000:]}")
            time.sleep(0.1)
        address = json.loads(scheduler_file.read_text())["address"]
        assert address.startswith("tcp://127.0.0.1:")
        procs.append(subprocess.Popen([*dask, "worker", address, "--host", "127.0.0.1", "--nthreads", "1",
                                       "--no-dashboard", "--death-timeout", "60", *worker_options,
                                       "--local-directory", str(folder / "worker")],
                                      cwd=folder, stdout=log, stderr=log))
        with distributed.Client(address, timeout=CLUSTER_TIMEOUT_S) as probe:
            probe.wait_for_workers(1, timeout=CLUSTER_TIMEOUT_S)
        yield address, procs[1]
    finally:
        for proc in reversed(procs):
            proc.terminate()
            try:
                proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(timeout=10)
        log.close()


@pytest.fixture
def loopback_scheduler(tmp_path):
    """A scheduler and a worker (with its nanny) in processes on 127.0.0.1; yields the scheduler address."""
    with dask_processes(tmp_path, "--nworkers", "1") as (address, _):
        yield address


def test_sweep_through_dask_scheduler_and_worker(loopback_scheduler, sweep, members, polar) -> None:
    result = run_sweep(SAMPLE, polar, POINTS, members=[members["m1"]], nodes=NODES,
                       scheduler=loopback_scheduler, workers=1, **WINDOW)
    assert result.workers == 1
    expected = sweep.runs[sweep.runs["member"].isin([str(SAMPLE), str(members["m1"])])].reset_index(drop=True)
    pd.testing.assert_frame_equal(result.runs, expected)


def test_import_is_light() -> None:
    code = "import sys, sailopt.routing.sweep; print(sorted(m for m in ('dask', 'distributed', 'ompl') if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, check=True)
    assert out.stdout.strip() == "[]"
