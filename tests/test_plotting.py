"""sailopt.plotting: every figure function returns a Figure with the expected artists, draws into a
given axes or figure, never switches the matplotlib backend; save_figure writes atomically."""

from __future__ import annotations

import os
from pathlib import Path

import matplotlib
import numpy as np
import pandas as pd
import pytest
from matplotlib._pylab_helpers import Gcf
from matplotlib.collections import LineCollection, PolyCollection
from matplotlib.figure import Figure
from matplotlib.quiver import Quiver

from sailopt.boat import robotic_sailboat_polar
from sailopt.closed_loop import MissionResult, run_scenario
from sailopt.dynamics import BoatParams
from sailopt.errors import ArgumentError
from sailopt.frames import nwu_to_enu
from sailopt.plotting import (
    plot_mission,
    plot_polar,
    plot_route_map,
    plot_scenario,
    plot_simulation,
    plot_sweep,
    save_figure,
)
from sailopt.routing.evaluate import evaluate_path
from sailopt.routing.graph import Graph
from sailopt.sim import HeadingHoldController, Sensors, Simulator, UniformWind
from sailopt.units import wrap_180
from sailopt.weather import WindField

REPO = Path(__file__).resolve().parents[1]
DEPART = np.datetime64("2026-03-04T06:00:00")
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
OTHER_BACKEND = "svg"
"""A backend the tests set before each plot call, which no plot function may switch away from."""


@pytest.fixture(autouse=True)
def backend_is_kept():
    """Each test runs under another backend than the default; the plot functions must not change it,
    nor open pyplot figures."""
    before = matplotlib.get_backend()
    matplotlib.use(OTHER_BACKEND)
    figures = Gcf.get_num_fig_managers()
    yield
    assert matplotlib.get_backend() == OTHER_BACKEND
    assert Gcf.get_num_fig_managers() == figures
    matplotlib.use(before)


def _wind(lon_range):
    return WindField.uniform(6.0, 300.0, lat_range=(42.0, 45.0), lon_range=lon_range,
                             time_range=(DEPART, DEPART + np.timedelta64(3, "D")), resolution_deg=0.5)


def _route(lon, wind, lat=(43.0, 43.05, 43.0, 43.1, 43.15), via_index=()):
    return evaluate_path(np.asarray(lat, float), np.asarray(lon, float), wind, robotic_sailboat_polar(), DEPART,
                         60.0, 40.0, via_index=list(via_index))


def _route_segments(ax):
    """Points (lon, lat) of the route's speed-coloured LineCollection."""
    coloured = [c for c in ax.collections if isinstance(c, LineCollection) and c.get_array() is not None]
    assert len(coloured) == 1
    segments = coloured[0].get_segments()
    return np.vstack([segments[0][:1], *(s[1:] for s in segments)])


# ----------------------------------------------------------------------------- polar


def test_polar_draws_one_curve_per_wind_speed():
    polar = robotic_sailboat_polar()
    fig = plot_polar(polar, tws_kn=[6.0, 10.0, 14.0], title="robot")
    assert isinstance(fig, Figure)
    (ax,) = fig.axes
    assert ax.name == "polar" and ax.get_title() == "robot"
    assert [line.get_label() for line in ax.get_lines()] == ["TWS 6 kn", "TWS 10 kn", "TWS 14 kn"]
    curve = ax.get_lines()[1].get_ydata()
    twa = np.linspace(0.0, 180.0, 721)
    np.testing.assert_allclose(curve[:721], polar.speed_kn(10.0, twa))
    np.testing.assert_allclose(curve[721:], curve[:721][::-1])  # both halves
    assert sum(isinstance(c, PolyCollection) for c in ax.collections) == 2  # the two no-go zones


def test_polar_default_curves_and_title():
    polar = robotic_sailboat_polar()
    ax = plot_polar(polar).axes[0]
    positive = int(np.count_nonzero(polar.tws_kn > 0))
    assert len(ax.get_lines()) == min(6, positive)
    assert ax.get_title() == (polar.name or "polar")


def test_polar_draws_into_the_given_axes():
    fig = Figure()
    ax = fig.add_subplot(1, 2, 2, projection="polar")
    other = fig.add_subplot(1, 2, 1)
    assert plot_polar(robotic_sailboat_polar(), tws_kn=[8.0], ax=ax) is fig
    assert len(ax.get_lines()) == 1 and not other.get_lines()
    with pytest.raises(ArgumentError, match="polar"):
        plot_polar(robotic_sailboat_polar(), ax=other)


# ----------------------------------------------------------------------------- route map


@pytest.fixture(scope="module")
def biscay_route():
    """A route stored in 0-360 longitudes, as the GFS forecast gives them."""
    wind = _wind((354.0, 357.0))
    return _route([355.0, 355.1, 355.2, 355.3, 355.35], wind, via_index=[2]), wind


def test_route_map_draws_the_route_in_plus_minus_180(biscay_route):
    route, wind = biscay_route
    lat = np.r_[43.0, 43.15, np.linspace(43.0, 43.15, 10)]
    lon = np.r_[355.0, 355.35, np.linspace(355.0, 355.35, 10)]
    graph = Graph.from_edges(lat, lon, np.arange(11), np.arange(1, 12))
    fig = plot_route_map(route, wind=wind, graph=graph, title="test")
    assert isinstance(fig, Figure)
    ax, colorbar = fig.axes
    assert colorbar.get_ylabel() == "boat speed (kn)" and ax.get_title() == "test"
    np.testing.assert_allclose(_route_segments(ax), np.c_[wrap_180(route.lon), route.lat])
    x_min, x_max = ax.get_xlim()
    assert -5.1 < x_min < x_max < -4.6
    labels = {line.get_label(): line for line in ax.get_lines()}
    assert {"start", "goal", "via"} <= set(labels)
    np.testing.assert_allclose(labels["goal"].get_xdata(), wrap_180(route.lon[-1:]))
    assert any(isinstance(c, Quiver) for c in ax.collections)  # the wind at departure
    edges = [c for c in ax.collections if isinstance(c, LineCollection) and c.get_array() is None]
    assert len(edges) == 1 and len(edges[0].get_segments()) == 11
    np.testing.assert_allclose(edges[0].get_segments()[0][:, 0], wrap_180(lon[[0, 1]]))


def test_route_map_stays_continuous_across_the_antimeridian():
    wind = _wind((178.0, 183.0))
    route = _route([179.6, 179.9, 180.2, 180.5, 180.7], wind)
    ax = plot_route_map(route, coastline=False).axes[0]
    np.testing.assert_allclose(_route_segments(ax), np.c_[route.lon, route.lat])
    assert ax.xaxis.get_major_formatter()(181.0, 0) == "181"
    west = _route([-180.4, -180.1, -179.8, -179.5, -179.3], _wind((-182.0, -177.0)))
    ax = plot_route_map(west, coastline=False).axes[0]
    np.testing.assert_allclose(_route_segments(ax)[:, 0], west.lon + 360.0)


def test_route_map_draws_into_the_given_axes(biscay_route):
    route, _ = biscay_route
    fig = Figure(figsize=(10.0, 5.0))
    left, right = fig.subplots(1, 2)
    assert plot_route_map(route, coastline=False, ax=right) is fig
    assert not left.collections and not left.get_lines()
    np.testing.assert_allclose(_route_segments(right), np.c_[wrap_180(route.lon), route.lat])
    assert len(fig.axes) == 3  # the two plus the colour bar
    with pytest.raises(ArgumentError, match="Axes"):
        plot_route_map(route, ax="not an axes")


# ----------------------------------------------------------------------------- simulation


@pytest.fixture(scope="module")
def simulation():
    return Simulator(BoatParams.robotic_sailboat(), UniformWind(4.0, 270.0), HeadingHoldController(0.0),
                     sensors=Sensors(seed=1)).run([0, 0, 0, 0.5, 0, 0], 10.0)


def test_simulation_has_six_panels_and_the_track(simulation):
    ds = simulation
    fig = plot_simulation(ds, title="run")
    assert len(fig.axes) == 7  # 2 x 3 and the apparent wind speed's twin axis
    assert fig.get_suptitle() == "run"
    track = fig.axes[0].get_lines()[0]
    np.testing.assert_allclose(track.get_xdata(), -ds["y"].values)
    np.testing.assert_allclose(track.get_ydata(), ds["x"].values)
    assert [line.get_label() for line in fig.axes[4].get_lines()] == ["rudder δr", "boom", "sheet δs"]
    assert not plot_simulation(ds).get_suptitle()


def test_simulation_draws_into_the_given_figure(simulation):
    fig = Figure(figsize=(12.0, 10.0))
    top, bottom = fig.subfigures(2, 1)
    assert plot_simulation(simulation, fig=bottom) is fig
    assert len(bottom.axes) == 7 and not top.axes
    with pytest.raises(ArgumentError, match="empty"):
        plot_simulation(simulation, fig=bottom)


# ----------------------------------------------------------------------------- scenario


@pytest.fixture(scope="module")
def scenario():
    return run_scenario("fig6", max_duration_s=10.0)


def test_scenario_has_track_and_three_time_panels(scenario):
    fig = plot_scenario(scenario)
    track, course, heading, rudder = fig.axes
    lines = track.get_lines()
    assert lines[0].get_label() == "line to waypoint"
    run = scenario.runs["course"]
    east, north = nwu_to_enu(run.dataset["x"].values, run.dataset["y"].values)
    by_label = {line.get_label(): line for line in lines}
    np.testing.assert_allclose(by_label[f"course (max xte {run.max_crosstrack_m:.0f} m)"].get_xdata(), east)
    np.testing.assert_allclose(by_label[f"course (max xte {run.max_crosstrack_m:.0f} m)"].get_ydata(), north)
    for ax in (course, heading):
        assert [line.get_label() for line in ax.get_lines() if not line.get_label().startswith("_")] == [
            "course", "heading"]
        assert ax.get_ylim() == (-15.0, 15.0)
    np.testing.assert_allclose(rudder.get_lines()[0].get_ydata(), np.degrees(run.dataset["log_delta_r"].values))
    fig = Figure()
    assert plot_scenario(scenario, fig=fig) is fig and len(fig.axes) == 4


# ----------------------------------------------------------------------------- mission


def _mission(simulation, route, reached):
    ds = simulation.assign(log_crosstrack=("control_time", np.linspace(0.0, 3.0, simulation.sizes["control_time"])))
    track_lat = np.linspace(route.lat[0], route.lat[-1], 50)
    track_lon = np.linspace(route.lon[0], route.lon[-1], 50)
    return MissionResult(
        route=route, origin=(float(route.lat[0]), float(route.lon[0])), waypoints_nwu=np.zeros((route.n_waypoints, 2)),
        reached=reached, planned_duration_s=float(route.duration_s), sailed_duration_s=float(route.duration_s) + 60.0,
        planned_arrival=route.arrive, sailed_arrival=route.arrive, sailed_distance_m=float(route.distance_m),
        legs=(), invalid_samples=0, planner_holds=0, track_lat=track_lat, track_lon=track_lon,
        track_time=np.full(50, DEPART), dataset=ds,
    )


def test_mission_has_map_crosstrack_and_speeds(simulation, biscay_route):
    route, _ = biscay_route
    result = _mission(simulation, route, reached=False)
    fig = plot_mission(result)
    ax_map, ax_xte, ax_speed = fig.axes
    planned, sailed = ax_map.get_lines()
    np.testing.assert_allclose(planned.get_xdata(), route.lon)
    np.testing.assert_allclose(sailed.get_ydata(), result.track_lat)
    assert ax_map.get_title().endswith("(not reached)")
    np.testing.assert_allclose(ax_xte.get_lines()[0].get_ydata(), result.dataset["log_crosstrack"].values)
    assert [line.get_label() for line in ax_speed.get_lines()] == ["boat speed", "true wind speed"]
    assert ax_speed.get_shared_x_axes().joined(ax_xte, ax_speed)
    fig = Figure()
    assert plot_mission(_mission(simulation, route, reached=True), fig=fig) is fig
    assert not fig.axes[0].get_title().endswith("(not reached)")


# ----------------------------------------------------------------------------- sweep


def _sweep(durations_h):
    from sailopt.routing.sweep import RUN_COLUMNS, SweepResult

    rows = []
    departs = pd.date_range("2026-01-15", periods=len(durations_h), freq="6h").to_numpy(dtype="datetime64[s]")
    for depart, per_member in zip(departs, durations_h, strict=True):
        for k, hours in enumerate(per_member):
            ok = hours is not None
            seconds = hours * 3600.0 if ok else np.nan
            rows.append({
                "depart": depart, "member": f"m{k}.nc", "duration_s": seconds,
                "arrive": depart + np.timedelta64(int(seconds), "s") if ok else np.datetime64("NaT"),
                "distance_m": 1e5 if ok else np.nan, "tacks": 0, "gybes": 0,
                "graph_duration_s": seconds, "error": None if ok else "no route",
            })
    runs = pd.DataFrame(rows, columns=list(RUN_COLUMNS))
    return SweepResult(runs=runs, roadmap=None, timings_s={}, workers=1)


def test_sweep_draws_eta_and_passage_by_departure():
    result = _sweep([(30.0, 34.0), (None, None), (28.0, 29.0)])
    fig = plot_sweep(result)
    ax_eta, ax_dur = fig.axes
    median, best = ax_dur.get_lines()
    np.testing.assert_allclose(median.get_ydata(), [32.0, 28.5])  # hours; the departure that never routed is left out
    assert median.get_label() == "median across members" and best.get_label() == "best departure"
    np.testing.assert_allclose(best.get_ydata(), [28.5])
    assert sum(isinstance(c, PolyCollection) for c in ax_dur.collections) == 1  # the min-max band
    assert ax_eta.get_title().startswith("best departure 2026-01-15T12:00:00Z: 28.5 h")
    assert plot_sweep(result, title="mine").axes[0].get_title() == "mine"
    fig = Figure()
    assert plot_sweep(result, fig=fig) is fig and len(fig.axes) == 2


def test_sweep_without_a_route():
    fig = plot_sweep(_sweep([(None,), (None,)]))
    assert fig.axes[0].get_title() == "no departure routed"
    assert fig.axes[1].get_lines()[0].get_xydata().size == 0


# ----------------------------------------------------------------------------- save_figure


@pytest.fixture(scope="module")
def small_figure():
    fig = Figure(figsize=(2.0, 2.0), dpi=50)
    fig.add_subplot().plot([0, 1], [1, 0])
    return fig


def test_save_writes_png_and_svg(small_figure, tmp_path):
    png = save_figure(small_figure, tmp_path / "a.png")
    assert png == tmp_path / "a.png" and isinstance(png, Path)
    assert png.stat().st_size > 0 and png.read_bytes()[:8] == PNG_MAGIC
    svg = save_figure(small_figure, str(tmp_path / "b.SVG"))
    assert b"<svg" in svg.read_bytes()[:500]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.png", "b.SVG"]


@pytest.mark.parametrize("name", ["figure.xyz", "figure", "figure.gpx"])
def test_save_refuses_an_unknown_suffix(small_figure, tmp_path, name):
    with pytest.raises(ArgumentError, match="image format"):
        save_figure(small_figure, tmp_path / name)
    assert list(tmp_path.iterdir()) == []


def test_save_leaves_nothing_when_the_folder_is_missing_or_not_a_folder(small_figure, tmp_path):
    with pytest.raises(FileNotFoundError):
        save_figure(small_figure, tmp_path / "missing" / "a.png")
    (tmp_path / "file").write_text("x")
    with pytest.raises(NotADirectoryError):
        save_figure(small_figure, tmp_path / "file" / "a.png")
    assert [p.name for p in tmp_path.iterdir()] == ["file"]


@pytest.mark.skipif(os.name != "posix" or os.geteuid() == 0, reason="needs a folder this user cannot write")
def test_save_leaves_nothing_in_a_read_only_folder(small_figure, tmp_path):
    folder = tmp_path / "ro"
    folder.mkdir()
    folder.chmod(0o500)
    try:
        with pytest.raises(PermissionError):
            save_figure(small_figure, folder / "a.png")
        assert list(folder.iterdir()) == []
    finally:
        folder.chmod(0o700)


def test_save_failure_keeps_the_old_file(small_figure, tmp_path, monkeypatch):
    target = tmp_path / "a.png"
    target.write_bytes(b"old")

    def broken(path, **kwargs):
        Path(path).write_bytes(b"half")
        raise OSError("disk full")

    monkeypatch.setattr(small_figure, "savefig", broken)
    with pytest.raises(OSError, match="disk full"):
        save_figure(small_figure, target)
    assert target.read_bytes() == b"old"
    assert [p.name for p in tmp_path.iterdir()] == ["a.png"]


def test_save_needs_a_figure(tmp_path):
    with pytest.raises(ArgumentError, match="Figure"):
        save_figure(object(), tmp_path / "a.png")
    assert list(tmp_path.iterdir()) == []


# ----------------------------------------------------------------------------- layering


def test_the_core_never_imports_plotting():
    core = [REPO / "sailopt" / name for name in ("weather", "boat", "routing", "control", "sim", "local")]
    files = [path for folder in core for path in folder.rglob("*.py")] + [REPO / "sailopt" / "dynamics.py"]
    assert len(files) > 20
    offenders = [str(path.relative_to(REPO)) for path in files
                 if "sailopt.plotting" in path.read_text(encoding="utf-8")
                 or "import matplotlib" in path.read_text(encoding="utf-8")]
    assert offenders == []
