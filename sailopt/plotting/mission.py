"""A sailed mission (:func:`sailopt.closed_loop.run_mission`): the map of the planned route against the
sailed track, and the time series of the steering and the speeds.

The map is drawn in longitudes in [-180, 180) whatever convention the forecast stores (tick
labels in degrees W/E); the time series are decimated to at most :data:`MAX_LINE_POINTS` points
per line, so that a mission of hours at the simulator's 20 Hz stays quick to draw.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np
from matplotlib.figure import Figure, SubFigure
from matplotlib.ticker import FuncFormatter, MaxNLocator

from sailopt.errors import ArgumentError
from sailopt.frames import true_wind_angle
from sailopt.plotting._figure import check_axes, counted, finish, new_figure, root_figure, target_figure
from sailopt.units import KNOT_MS, ms_to_kn, wrap_180

if TYPE_CHECKING:
    from sailopt.boat import Polar
    from sailopt.closed_loop import MissionResult

__all__ = ["MAX_LINE_POINTS", "plot_mission_map", "plot_mission_timeseries"]

MAX_LINE_POINTS = 20_000
"""Largest number of points per time-series line; longer series are drawn every k-th sample."""

SAILED_COLOUR = "tab:red"
"""Colour of the sailed manoeuvres (the planned ones are black)."""

WIND_COLOUR = "darkorange"
"""Colour of the wind arrows and their labels (the sailed track is tab:blue)."""

WIND_ARROW_WIDTH = 0.12
"""Length of the strongest wind arrow on the map, as a fraction of the axes' width."""

MANOEUVRE_STYLE = {"tack": ("x", "tab:red", "--"), "gybe": ("o", "tab:purple", "--")}
"""Per manoeuvre kind: map marker, colour of the sailed ones, and line style of their time-series mark."""


def plot_mission_map(result: MissionResult, *, wind: Any = None, wind_times: int = 3, ax: Any = None) -> Figure:
    """Draw the planned route against the sailed track on a latitude/longitude map.

    The planned legs (the route points the boat sailed to, ``result.route`` at
    ``result.leg_points``) are a dashed black line with markers, the route's planned tacks (x)
    and gybes (o) black hollow markers; the sailed track is a solid line, the sailed tacks (x)
    and gybes (o) red and purple; start (green dot) and goal (red star). Longitudes are drawn in
    [-180, 180) (tick labels in °W/°E, latitudes in °N/°S), with the equal-area aspect
    1/cos(latitude). The title gives the planned and sailed hours and the tacks and gybes
    planned and sailed.

    Parameters
    ----------
    result : sailopt.closed_loop.MissionResult
        Output of :func:`sailopt.closed_loop.run_mission`.
    wind : sailopt.weather.WindField, optional
        Forecast; its wind at ``wind_times`` instants spread evenly from departure to the end of
        the sailed track is drawn as arrows at the boat's position then, pointing downwind (the
        strongest :data:`WIND_ARROW_WIDTH` of the axes' width long), each labelled with its UTC
        time (HH:MM) and speed (kn). Instants where the boat is outside the forecast get none.
    wind_times : int
        Number of wind arrows, >= 1 (one: at departure).
    ax : matplotlib.axes.Axes, optional
        Axes to draw into (its aspect, labels and title are set); default a new 8 x 7 in
        figure, 120 dpi.

    Returns
    -------
    matplotlib.figure.Figure
        The figure holding the axes.

    Raises
    ------
    sailopt.errors.ArgumentError
        ``ax`` is not a rectilinear Axes, or ``wind_times`` is not an integer >= 1.
    """
    if isinstance(wind_times, bool) or not isinstance(wind_times, int | np.integer) or wind_times < 1:
        raise ArgumentError(f"wind_times must be an integer >= 1, got {wind_times!r}")
    own = ax is None
    if own:
        ax = new_figure((8.0, 7.0), 120).add_subplot(1, 1, 1)
    else:
        check_axes(ax)
    route = result.route
    legs = np.asarray(result.leg_points, dtype=int)
    route_lon = wrap_180(np.asarray(route.lon, dtype=float))
    route_lat = np.asarray(route.lat, dtype=float)
    ax.plot(route_lon[legs], route_lat[legs], "o--", color="k", ms=3.5, lw=0.9, zorder=4, label="planned legs")
    for kind, (marker, _, _) in MANOEUVRE_STYLE.items():
        at = np.flatnonzero(np.asarray(route.manoeuvres) == kind)
        if at.size:
            ax.plot(route_lon[at], route_lat[at], marker, color="k", ms=8, mew=1.2, mfc="none", zorder=6,
                    label=f"planned {kind}s ({at.size})")
    ax.plot(result.track_lon, result.track_lat, "-", color="tab:blue", lw=1.1, zorder=5, label="sailed track")
    lat, lon = result.manoeuvre_lat_lon()
    kinds = np.array([m.kind for m in result.manoeuvres], dtype=str)
    for kind, (marker, colour, _) in MANOEUVRE_STYLE.items():
        at = kinds == kind
        if at.any():
            ax.plot(lon[at], lat[at], marker, color=colour, ms=5, mew=1.0, mfc="none", zorder=7,
                    label=f"sailed {kind}s ({int(at.sum())})")
    ax.plot(route_lon[0], route_lat[0], "o", color="tab:green", ms=8, zorder=8, label="start")
    ax.plot(route_lon[-1], route_lat[-1], "*", color="tab:red", ms=13, zorder=8, label="goal")
    mid_lat = 0.5 * (min(route_lat.min(), result.track_lat.min()) + max(route_lat.max(), result.track_lat.max()))
    ax.set_aspect(1.0 / math.cos(math.radians(mid_lat)), adjustable="datalim")
    ax.xaxis.set_major_formatter(FuncFormatter(_hemisphere_label("E", "W", wrap=True)))
    ax.yaxis.set_major_formatter(FuncFormatter(_hemisphere_label("N", "S", wrap=False)))
    ax.set_xlabel("longitude")
    ax.set_ylabel("latitude")
    ax.grid(True, alpha=0.3)
    if wind is not None:
        _draw_wind_along_track(ax, result, wind, wind_times)
    ax.legend(loc="best", fontsize=8)
    ax.set_title(
        f"planned {result.planned_duration_s / 3600:.2f} h, sailed {result.sailed_duration_s / 3600:.2f} h"
        f"{'' if result.reached else ' (goal not reached)'}\n"
        f"tacks {route.tacks} planned, {np.count_nonzero(kinds == 'tack')} sailed; "
        f"gybes {route.gybes} planned, {np.count_nonzero(kinds == 'gybe')} sailed",
        fontsize=10,
    )
    fig = root_figure(ax.figure)
    if own:
        fig.tight_layout()
    return fig


def plot_mission_timeseries(result: MissionResult, *, polar: Polar | None = None,
                            fig: Figure | SubFigure | None = None) -> Figure:
    """Draw the steering and the speeds of a sailed mission against the hours since departure.

    Four stacked panels sharing the time axis (h): (a) heading, course over ground and the
    course reference γ_r as compass bearings (degrees; drawn continuous through north: the
    heading unwrapped, the other two within ±180° of it, tick labels modulo 360); (b) the
    signed true wind angle of the heading (degrees, + = wind over starboard; the line is broken
    where it jumps across ±180°), with the polar's no-go limits when ``polar`` is given;
    (c) the rudder angle (degrees); (d) the boat speed through the water and the true wind
    speed (m/s). Vertical lines mark the sailed tacks (red dashed), gybes (purple dashed) and
    the leg switches (grey dotted, where the planner's waypoint index changes). Every line has
    at most :data:`MAX_LINE_POINTS` points (every k-th sample, the last one kept).

    Parameters
    ----------
    result : sailopt.closed_loop.MissionResult
        Output of :func:`sailopt.closed_loop.run_mission`.
    polar : Polar, optional
        The polar of the mission; its upwind and downwind no-go limits
        (:meth:`~sailopt.boat.Polar.no_go_deg`) at the sailed true wind speed are drawn on both
        sides in panel (b).
    fig : matplotlib.figure.Figure or SubFigure, optional
        Empty figure to draw the four panels into; default a new 11 x 10 in figure, 110 dpi.

    Returns
    -------
    matplotlib.figure.Figure
        The figure (four axes sharing x: bearings, true wind angle, rudder, speeds).

    Raises
    ------
    sailopt.errors.ArgumentError
        ``fig`` is not an empty Figure or SubFigure.
    """
    ds = result.dataset
    fig = target_figure(fig, (11.0, 10.0), 110)
    ax_bearing, ax_twa, ax_rudder, ax_speed = fig.subplots(4, 1, sharex=True)
    t = ds["time"].values
    t_ctrl = ds["control_time"].values
    step = _decimated(t.size)
    ctrl = _decimated(t_ctrl.size)
    hours, hours_ctrl = t[step] / 3600.0, t_ctrl[ctrl] / 3600.0
    # (a) bearings: the heading unwrapped, COG and gamma_r drawn within ±180° of it
    heading = np.unwrap(_bearing_deg(ds["psi"].values), period=360.0)
    cog = heading + wrap_180(_bearing_deg(ds["cog"].values) - heading)
    heading_ctrl = np.interp(t_ctrl, t, heading)
    gamma_r = heading_ctrl + wrap_180(_bearing_deg(ds["log_gamma_r"].values) - heading_ctrl)
    ax_bearing.plot(hours, heading[step], lw=0.8, label="heading")
    ax_bearing.plot(hours, cog[step], lw=0.8, label="course over ground")
    ax_bearing.plot(hours_ctrl, gamma_r[ctrl], lw=0.8, ls="--", color="k", label="course reference γ_r")
    # ticks at divisors of 360 (15, 30, 45, 90...), so that the labels modulo 360 stay in order
    ax_bearing.yaxis.set_major_locator(MaxNLocator(nbins=8, steps=[1.5, 3.0, 4.5, 9.0]))
    ax_bearing.yaxis.set_major_formatter(FuncFormatter(lambda y, _pos: f"{round(y % 360.0, 6):g}"))
    ax_bearing.set_ylabel("bearing (deg)")
    # (b) true wind angle of the heading
    wind_x, wind_y = ds["wind_x"].values, ds["wind_y"].values
    twa = np.degrees(true_wind_angle(ds["psi"].values[step], wind_x[step], wind_y[step]))
    ax_twa.plot(*_broken_at_jumps(hours, twa), lw=0.8, label="true wind angle")
    tws = np.hypot(wind_x, wind_y)
    if polar is not None:
        upwind, downwind = polar.no_go_deg(ms_to_kn(tws[step]))
        for sign in (1.0, -1.0):
            ax_twa.plot(hours, sign * upwind, color="0.4", lw=0.8, ls=":",
                        label="no-go limits" if sign > 0 else "_nolegend_")
            ax_twa.plot(hours, sign * downwind, color="0.4", lw=0.8, ls=":", label="_nolegend_")
    ax_twa.set_ylim(-185.0, 185.0)
    ax_twa.set_yticks(np.arange(-180.0, 181.0, 45.0))
    ax_twa.set_ylabel("TWA (deg, + starboard)")
    # (c) rudder, (d) speeds
    ax_rudder.plot(hours, np.degrees(ds["delta_r"].values[step]), lw=0.8, label="rudder δ_r")
    ax_rudder.set_ylabel("rudder (deg)")
    ax_speed.plot(hours, ds["speed"].values[step], lw=0.8, label="boat speed")
    ax_speed.plot(hours, tws[step], lw=0.8, label="true wind speed")
    ax_speed.set_ylabel("speed (m/s)")
    ax_speed.set_xlabel("time since departure (h)")
    _mark_events(result, (ax_bearing, ax_twa, ax_rudder, ax_speed))
    for ax in (ax_bearing, ax_twa, ax_rudder, ax_speed):
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper right", fontsize=7)
    ax_speed.set_xlim(hours[0], hours[-1])
    kinds = [m.kind for m in result.manoeuvres]
    legs = len(result.legs)
    fig.suptitle(
        f"sailed {result.sailed_duration_s / 3600:.2f} h over {counted(legs, 'leg')}, "
        f"{counted(kinds.count('tack'), 'tack')}, {counted(kinds.count('gybe'), 'gybe')}"
        f"{'' if result.reached else ' (goal not reached)'}",
        fontsize=10,
    )
    return finish(fig)


def _bearing_deg(yaw_rad: np.ndarray) -> np.ndarray:
    """Compass bearing (degrees clockwise from north, [0, 360)) of an NWU yaw (rad, CCW from north)."""
    return np.mod(-np.degrees(yaw_rad), 360.0)


def _decimated(n: int) -> np.ndarray:
    """Indices of every k-th of ``n`` samples, the last included, at most about :data:`MAX_LINE_POINTS`."""
    every = max(1, math.ceil(n / MAX_LINE_POINTS))
    return np.unique(np.r_[np.arange(0, n, every), n - 1]) if n else np.arange(0)


def _broken_at_jumps(x: np.ndarray, angle_deg: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``x`` and ``angle_deg`` with a NaN point inserted wherever the angle jumps by more than 180°."""
    jumps = np.flatnonzero(np.abs(np.diff(angle_deg)) > 180.0) + 1
    return np.insert(x, jumps, np.nan), np.insert(angle_deg, jumps, np.nan)


def _mark_events(result: MissionResult, axes: tuple[Any, ...]) -> None:
    """Vertical lines at the sailed tacks and gybes and the leg switches (labelled in the top panel)."""
    ds = result.dataset
    waypoint = ds["log_waypoint_index"].values
    switches = ds["control_time"].values[1:][np.diff(waypoint) != 0] / 3600.0
    events = [(switches, "0.5", ":", "leg switch")]
    for kind, (_, colour, style) in MANOEUVRE_STYLE.items():
        times = np.array([m.time_s for m in result.manoeuvres if m.kind == kind]) / 3600.0
        events.append((times, colour, style, f"sailed {kind}"))
    for i, ax in enumerate(axes):
        for times, colour, style, label in events:
            if times.size:
                ax.vlines(times, 0.0, 1.0, transform=ax.get_xaxis_transform(), colors=colour, linestyles=style,
                          linewidths=0.7, alpha=0.7, label=label if i == 0 else "_nolegend_")


def _draw_wind_along_track(ax: Any, result: MissionResult, wind: Any, count: int) -> None:
    """Wind arrows (pointing downwind) at ``count`` instants along the track, labelled with time and speed."""
    t = result.dataset["time"].values
    when_s = np.linspace(0.0, float(t[-1]), count) if count > 1 else np.zeros(1)
    at = np.minimum(np.searchsorted(t, when_s), t.size - 1)
    lat, lon = result.track_lat[at], result.track_lon[at]
    times = result.track_time[at].astype("datetime64[s]")
    sample = wind.sample(times, lat, lon, mask=True)
    inside = np.asarray(sample.inside, dtype=bool)
    if not inside.any():
        return
    u_kn, v_kn = sample.u[inside] / KNOT_MS, sample.v[inside] / KNOT_MS
    speed_kn = np.hypot(u_kn, v_kn)
    scale = max(float(speed_kn.max()), 1e-9) / WIND_ARROW_WIDTH
    ax.quiver(lon[inside], lat[inside], u_kn, v_kn, color=WIND_COLOUR, alpha=0.8, zorder=9, width=0.006,
              scale=scale, scale_units="width", pivot="middle")
    ax.margins(WIND_ARROW_WIDTH)  # room for the arrows at the track's ends
    for x, y, when, kn in zip(lon[inside], lat[inside], times[inside], speed_kn, strict=True):
        ax.annotate(f"{str(when)[11:16]}Z {kn:.0f} kn", (x, y), xytext=(6, -12), textcoords="offset points",
                    fontsize=8, color=WIND_COLOUR, zorder=9,
                    bbox={"boxstyle": "round,pad=0.15", "facecolor": "white", "edgecolor": "none", "alpha": 0.7})


def _hemisphere_label(positive: str, negative: str, *, wrap: bool):
    """Tick label ``"5.04°W"`` / ``"3°E"`` / ``"0°"`` of a coordinate (wrapped into [-180, 180) when ``wrap``)."""

    def label(value: float, _pos: int) -> str:
        value = float(wrap_180(value)) if wrap else value
        value = round(value, 9)
        if value == 0.0:
            return "0°"
        return f"{abs(value):g}°{positive if value > 0 else negative}"

    return label
