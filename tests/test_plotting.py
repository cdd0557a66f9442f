"""sailopt.plotting: every figure function returns a Figure with the expected artists, draws into a
given axes or figure, never switches the matplotlib backend; save_figure writes atomically."""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path

import matplotlib
import numpy as np
import pandas as pd
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from matplotlib._pylab_helpers import Gcf
from matplotlib.collections import LineCollection, PolyCollection
from matplotlib.figure import Figure
from matplotlib.quiver import Quiver

from sailopt.boat import robotic_sailboat_polar
from sailopt.closed_loop import run_mission, run_scenario
from sailopt.dynamics import BoatParams
from sailopt.errors import ArgumentError
from sailopt.frames import nwu_to_enu, true_wind_angle
from sailopt.plotting import (
    plot_mission_map,
    plot_mission_timeseries,
    plot_polar,
    plot_route_map,
    plot_scenario,
    plot_simulation,
    plot_sweep,
    save_figure,
)
from sailopt.plotting.mission import MAX_LINE_POINTS
from sailopt.routing.evaluate import evaluate_path
from sailopt.routing.graph import Graph
from sailopt.sim import HeadingHoldController, Sensors, Simulator, UniformWind
from sailopt.units import KNOT_MS, wrap_180
from sailopt.weather import WindField, open_forecast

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

MARKERS = {"tack": "x", "gybe": "o"}
MISSION_SAMPLE = REPO / "weather_samples" / "gfs-0p25-biscay-2025112906.grb2"


@pytest.fixture(scope="module")
def biscay_forecast():
    """The shipped GFS sample (longitudes 0..360 as GFS stores them)."""
    return open_forecast([MISSION_SAMPLE])


@pytest.fixture(scope="module")
def mission(biscay_forecast):
    """A real 3 km beat on the sample, with a planned tack (route longitudes near 355°E)."""
    return run_mission(biscay_forecast, robotic_sailboat_polar(), (45.5, -5.0), (45.48, -5.015),
                       biscay_forecast.time[0])


def _lines(ax):
    return {line.get_label(): line for line in ax.get_lines()}


def _degrees_east(label):
    """Parse a tick label like "5.04°W", "3°E" or "0°" into degrees east."""
    value = float(label.rstrip("EW").rstrip("°"))
    return -value if label.endswith("W") else value


def _at_times(t_s, x_h):
    """Indices of the samples of ``t_s`` (s) drawn at ``x_h`` (h), checked to be samples of it."""
    idx = np.searchsorted(t_s, x_h * 3600.0 - 1e-6)
    np.testing.assert_allclose(t_s[idx] / 3600.0, x_h, rtol=0, atol=1e-12)
    return idx


def test_mission_map_draws_planned_legs_track_and_manoeuvres_in_plus_minus_180(mission):
    r = mission
    assert np.max(r.route.lon) > 180.0  # the route really is in the forecast's 0..360
    fig = plot_mission_map(r)
    (ax,) = fig.axes
    lines = _lines(ax)
    legs = r.route.lon[r.leg_points]
    np.testing.assert_allclose(lines["planned legs"].get_xdata(), legs - 360.0)
    np.testing.assert_allclose(lines["planned legs"].get_ydata(), r.route.lat[r.leg_points])
    assert lines["planned legs"].get_linestyle() == "--"
    np.testing.assert_array_equal(lines["sailed track"].get_xdata(), r.track_lon)
    np.testing.assert_array_equal(lines["sailed track"].get_ydata(), r.track_lat)
    kinds = [m.kind for m in r.manoeuvres]
    lat, lon = r.manoeuvre_lat_lon()
    assert r.route.tacks >= 1 and kinds.count("tack") >= 1
    for kind in ("tack", "gybe"):
        planned = np.flatnonzero(r.route.manoeuvres == kind)
        assert planned.size == getattr(r.route, f"{kind}s")
        sailed = [i for i, k in enumerate(kinds) if k == kind]
        marks = {label: line for label, line in lines.items() if label.startswith(f"sailed {kind}s")}
        if sailed:
            (mark,) = marks.values()
            assert mark.get_label() == f"sailed {kind}s ({len(sailed)})" and mark.get_marker() == MARKERS[kind]
            np.testing.assert_allclose(mark.get_xdata(), lon[sailed])
            np.testing.assert_allclose(mark.get_ydata(), lat[sailed])
        else:
            assert not marks
        if planned.size:
            np.testing.assert_allclose(lines[f"planned {kind}s ({planned.size})"].get_xdata(),
                                       r.route.lon[planned] - 360.0)
    np.testing.assert_allclose(lines["start"].get_xdata(), r.route.lon[:1] - 360.0)
    np.testing.assert_allclose(lines["goal"].get_xdata(), r.route.lon[-1:] - 360.0)
    fig.canvas.draw()
    ticks = [_degrees_east(t.get_text()) for t in ax.get_xticklabels() if t.get_text()]
    assert len(ticks) >= 3 and all(-180.0 <= x < 180.0 for x in ticks)
    assert all(t.get_text().endswith("°W") for t in ax.get_xticklabels() if t.get_text())
    x_min, x_max = ax.get_xlim()
    assert -5.1 < x_min < x_max < -4.9
    mid = 0.5 * (min(r.route.lat.min(), r.track_lat.min()) + max(r.route.lat.max(), r.track_lat.max()))
    assert ax.get_aspect() == pytest.approx(1.0 / np.cos(np.radians(mid)))
    assert ax.get_title() == (
        f"planned {r.planned_duration_s / 3600:.2f} h, sailed {r.sailed_duration_s / 3600:.2f} h"
        f"{'' if r.reached else ' (goal not reached)'}\n"
        f"tacks {r.route.tacks} planned, {kinds.count('tack')} sailed; "
        f"gybes {r.route.gybes} planned, {kinds.count('gybe')} sailed")
    assert not any(isinstance(c, Quiver) for c in ax.collections)  # no wind given


def test_mission_map_draws_the_wind_along_the_track(mission, biscay_forecast):
    r = mission
    fig = Figure(figsize=(12.0, 6.0))
    left, right = fig.subplots(1, 2)
    assert plot_mission_map(r, wind=biscay_forecast, wind_times=4, ax=right) is fig
    assert not left.get_lines() and not left.collections
    (quiver,) = [c for c in right.collections if isinstance(c, Quiver)]
    assert quiver.N == 4
    t = r.dataset["time"].values
    at = np.searchsorted(t, np.linspace(0.0, t[-1], 4))
    assert at[0] == 0 and at[-1] == t.size - 1
    np.testing.assert_allclose(quiver.get_offsets(), np.c_[r.track_lon[at], r.track_lat[at]])
    when = r.track_time[at].astype("datetime64[s]")
    wind = biscay_forecast.sample(when, r.track_lat[at], r.track_lon[at])
    np.testing.assert_allclose(quiver.U, wind.u / KNOT_MS)  # pointing downwind (u east, v north)
    np.testing.assert_allclose(quiver.V, wind.v / KNOT_MS)
    labels = [text.get_text() for text in right.texts]
    assert labels == [f"{str(w)[11:16]}Z {s / KNOT_MS:.0f} kn" for w, s in zip(when, wind.tws, strict=True)]
    assert labels[0].startswith("06:00Z")  # departure at the forecast's first time, 06 UTC
    one = plot_mission_map(r, wind=biscay_forecast, wind_times=1).axes[0]
    (quiver,) = [c for c in one.collections if isinstance(c, Quiver)]
    np.testing.assert_allclose(quiver.get_offsets(), [[r.track_lon[0], r.track_lat[0]]])
    for bad in (0, -2, 2.5, True):
        with pytest.raises(ArgumentError, match="wind_times"):
            plot_mission_map(r, wind=biscay_forecast, wind_times=bad)
    with pytest.raises(ArgumentError, match="Axes"):
        plot_mission_map(r, ax=Figure())


@pytest.fixture(scope="module")
def lon_label(mission):
    """The map's longitude tick formatter."""
    return plot_mission_map(mission).axes[0].xaxis.get_major_formatter()


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.floats(-180.0, 180.0, exclude_max=True), st.integers(-2, 2))
def test_mission_map_longitude_labels_read_back_in_plus_minus_180(lon_label, lon, turns):
    value = _degrees_east(lon_label(lon + 360.0 * turns, 0))
    assert -180.0 <= value <= 180.0
    assert float(wrap_180(value - lon)) == pytest.approx(0.0, abs=1e-3)


def _check_bearings(ax, ds):
    """Heading, COG and gamma_r of ``ds`` drawn on ``ax`` as compass bearings, continuous through north."""
    t = ds["time"].values
    lines = _lines(ax)
    heading = lines["heading"]
    idx = _at_times(t, heading.get_xdata())
    y = heading.get_ydata()
    np.testing.assert_allclose(wrap_180(y + np.degrees(ds["psi"].values[idx])), 0.0, atol=1e-9)
    assert np.max(np.abs(np.diff(y))) < 90.0  # unwrapped: no jump through north
    cog = lines["course over ground"]
    np.testing.assert_array_equal(cog.get_xdata(), heading.get_xdata())
    assert np.all(np.abs(cog.get_ydata() - y) <= 180.0)
    np.testing.assert_allclose(wrap_180(cog.get_ydata() + np.degrees(ds["cog"].values[idx])), 0.0, atol=1e-9)
    gamma = lines["course reference γ_r"]
    ctrl = _at_times(ds["control_time"].values, gamma.get_xdata())
    np.testing.assert_allclose(wrap_180(gamma.get_ydata() + np.degrees(ds["log_gamma_r"].values[ctrl])), 0.0,
                               atol=1e-9)
    assert np.all(np.abs(gamma.get_ydata() - np.interp(gamma.get_xdata(), heading.get_xdata(), y)) <= 180.0)


def test_mission_timeseries_panels_share_the_sailed_hours(mission):
    r = mission
    ds = r.dataset
    t = ds["time"].values
    hours = r.sailed_duration_s / 3600.0
    fig = plot_mission_timeseries(r)
    axes = fig.axes
    assert len(axes) == 4
    bearing, twa, rudder, speed = axes
    assert all(speed.get_shared_x_axes().joined(speed, ax) for ax in axes)
    assert speed.get_xlim() == pytest.approx((0.0, hours))
    assert t.size > MAX_LINE_POINTS  # so the lines are decimated
    for ax in axes:
        for line in ax.get_lines():
            x = np.asarray(line.get_xdata(), float)
            assert x.size <= MAX_LINE_POINTS + 1
            assert np.nanmin(x) == 0.0
            if line.get_label() == "course reference γ_r":
                assert np.nanmax(x) == pytest.approx(hours, abs=ds.attrs["control_period_s"] / 3600.0)
            else:
                assert np.nanmax(x) == hours
    _check_bearings(bearing, ds)
    assert bearing.yaxis.get_major_formatter()(450.0, 0) == "90"
    angle = _lines(twa)["true wind angle"]
    keep = np.isfinite(angle.get_xdata())
    idx = _at_times(t, np.asarray(angle.get_xdata())[keep])
    expected = np.degrees(true_wind_angle(ds["psi"].values[idx], ds["wind_x"].values[idx], ds["wind_y"].values[idx]))
    np.testing.assert_allclose(np.asarray(angle.get_ydata())[keep], expected)
    assert np.any(expected > 0) and np.any(expected < 0)  # both tacks sailed
    assert "no-go limits" not in _lines(twa)
    (line,) = rudder.get_lines()
    idx = _at_times(t, line.get_xdata())
    np.testing.assert_allclose(line.get_ydata(), np.degrees(ds["delta_r"].values[idx]))
    boat, wind = speed.get_lines()
    assert (boat.get_label(), wind.get_label()) == ("boat speed", "true wind speed")
    idx = _at_times(t, wind.get_xdata())
    np.testing.assert_allclose(wind.get_ydata(), np.hypot(ds["wind_x"].values[idx], ds["wind_y"].values[idx]))
    marks = {c.get_label(): c for c in bearing.collections if isinstance(c, LineCollection)}
    tacks = np.array([m.time_s for m in r.manoeuvres if m.kind == "tack"]) / 3600.0
    np.testing.assert_allclose([s[0, 0] for s in marks["sailed tack"].get_segments()], tacks)
    switches = np.flatnonzero(np.diff(ds["log_waypoint_index"].values)) + 1
    assert switches.size == len(r.legs) - 1 >= 1
    np.testing.assert_allclose([s[0, 0] for s in marks["leg switch"].get_segments()],
                               ds["control_time"].values[switches] / 3600.0)
    events = switches.size + len(r.manoeuvres)
    assert sum(len(c.get_segments()) for c in marks.values()) == events
    for ax in axes[1:]:  # every panel has the marks, the legend only the top one's
        assert all(c.get_label().startswith("_") for c in ax.collections)
        assert sum(len(c.get_segments()) for c in ax.collections if isinstance(c, LineCollection)) == events


def test_mission_timeseries_bearings_stay_continuous_through_north(mission):
    """The mission turned so that its headings straddle north (bearings on both sides of 0/360)."""
    ds = mission.dataset
    turn = np.radians(np.median(np.mod(-np.degrees(ds["psi"].values), 360.0)))
    turned = ds.assign(psi=ds["psi"] + turn, cog=ds["cog"] + turn, log_gamma_r=ds["log_gamma_r"] + turn)
    bearings = np.mod(-np.degrees(turned["psi"].values), 360.0)
    assert np.any(bearings < 5.0) and np.any(bearings > 355.0)
    fig = plot_mission_timeseries(dataclasses.replace(mission, dataset=turned))
    _check_bearings(fig.axes[0], turned)


def test_mission_timeseries_true_wind_angle_breaks_across_180(mission):
    """The mission with the wind reversed: its tacks become gybes, through a TWA of ±180°."""
    ds = mission.dataset
    reversed_wind = ds.assign(wind_x=-ds["wind_x"], wind_y=-ds["wind_y"])
    twa = np.degrees(true_wind_angle(ds["psi"].values, -ds["wind_x"].values, -ds["wind_y"].values))
    assert np.any(twa > 170.0) and np.any(twa < -170.0)
    fig = plot_mission_timeseries(dataclasses.replace(mission, dataset=reversed_wind))
    line = _lines(fig.axes[1])["true wind angle"]
    x, y = np.asarray(line.get_xdata(), float), np.asarray(line.get_ydata(), float)
    assert np.array_equal(np.isnan(x), np.isnan(y)) and np.isnan(y).any()
    steps = np.abs(np.diff(y))
    assert np.nanmax(steps) < 180.0  # every jump across ±180° is a break, not a vertical stroke
    drawn = np.isfinite(y)
    idx = _at_times(ds["time"].values, x[drawn])
    np.testing.assert_allclose(y[drawn], twa[idx])


def test_mission_timeseries_draws_the_no_go_limits_and_into_the_given_figure(mission):
    r = mission
    polar = robotic_sailboat_polar()
    fig = Figure(figsize=(12.0, 12.0))
    top, bottom = fig.subfigures(2, 1)
    assert plot_mission_timeseries(r, polar=polar, fig=bottom) is fig
    assert len(bottom.axes) == 4 and not top.axes
    twa = bottom.axes[1]
    limits = [line for line in twa.get_lines() if line.get_linestyle() == ":"]
    assert len(limits) == 4 and limits[0].get_label() == "no-go limits"
    ds = r.dataset
    idx = _at_times(ds["time"].values, limits[0].get_xdata())
    tws_kn = np.hypot(ds["wind_x"].values[idx], ds["wind_y"].values[idx]) / KNOT_MS
    upwind, downwind = polar.no_go_deg(tws_kn)
    for line, expected in zip(limits, (upwind, downwind, -upwind, -downwind), strict=True):
        np.testing.assert_allclose(line.get_ydata(), expected)
    with pytest.raises(ArgumentError, match="empty"):
        plot_mission_timeseries(r, fig=bottom)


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


@pytest.mark.parametrize(("n", "text"), [(0, "0 tacks"), (1, "1 tack"), (2, "2 tacks")])
def test_titles_count_in_the_singular_for_one(n, text):
    from sailopt.plotting._figure import counted

    assert counted(n, "tack") == text
