"""Route map (after the paper's Fig. 3): roadmap, coastline, wind and currents at departure, route coloured by speed.

Longitudes are drawn in [-180, 180] (the axes' data coordinates are ordinary longitudes, whatever
convention the forecast stores), except on a map spanning the antimeridian, which is drawn in
[0, 360) so that it stays continuous; the tick labels follow the same rule.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle
from matplotlib.ticker import FuncFormatter

from sailopt.plotting._figure import check_axes, counted, new_figure, root_figure
from sailopt.routing.route import Route
from sailopt.timeutil import format_utc
from sailopt.units import KNOT_MS, wrap_180, wrap_360

__all__ = ["plot_route_map"]

MAX_GRAPH_EDGES = 20_000
"""Largest number of roadmap edges drawn; larger roadmaps are randomly subsampled."""

COAST_GRID = 400
"""Samples per axis of the land mask contoured for the coastline."""

MAX_ARROWS = 18
"""Largest number of wind arrows per axis."""

CURRENT_ARROWS = MAX_ARROWS - 1
"""Current arrows per axis: at the centres of the wind arrows' grid cells, so the two never overlap."""

CURRENT_SCALE_MIN_KN = 0.5
"""Current arrows are scaled so that the 95th percentile of their speeds spans their spacing, as if
that speed were at least this, kn (so a 1 kn key is at most two spacings long)."""

CURRENT_COLOUR = "#3f6f6a"
"""Muted dark teal of the current arrows (the wind's are a light tab:blue)."""

MOTOR_COLOUR = "tab:red"
"""Colour of the dashed line over the segments sailed under engine."""


def plot_route_map(
    route: Route,
    *,
    wind: Any = None,
    currents: Any = None,
    graph: Any = None,
    coastline: bool = True,
    title: str | None = None,
    ax: Any = None,
) -> Figure:
    """Draw the route on a latitude/longitude map.

    Parameters
    ----------
    route : Route
        The route; drawn coloured by its speed over the ground (knots, with a colour bar labelled
        "boat speed" in still water, "speed over ground" when the route meets a current), with
        start, via points, goal, tacks (x) and gybes (o) marked. Segments with time under engine
        (``motor_s > 0``) are overdrawn with a dashed red line, in the legend as
        "under engine (x.x h)" with the route's total engine hours.
    wind : sailopt.weather.WindField, optional
        Forecast; its wind at the departure time is drawn as arrows pointing downwind (knots,
        with a 10 kn key).
    currents : sailopt.weather.CurrentField, optional
        Surface current; its current at the **departure time** (the field's ``hold`` applies to a
        departure outside its time span) is drawn as muted dark teal arrows pointing the way the
        water flows, on a regular grid of at most :data:`CURRENT_ARROWS` per axis over the map
        (staggered from the wind arrows), in knots, with a 1 kn key. Points outside the field or
        whose interpolation needs a land or no-data cell get no arrow (whatever the field's
        ``nan_as_zero``).
    graph : sailopt.routing.graph.Graph, optional
        Roadmap; its edges are drawn as thin grey lines (at most :data:`MAX_GRAPH_EDGES`).
    coastline : bool
        Draw land from the ``global_land_mask`` package (contour of ``globe.is_land``).
    title : str, optional
        Axes title (default: duration, distance, tacks, gybes and departure).
    ax : matplotlib.axes.Axes, optional
        Axes to draw into (its limits, aspect and labels are set; a colour bar is added beside
        it); default a new 8 x 7 in figure, 120 dpi.

    Returns
    -------
    matplotlib.figure.Figure
        The figure holding the axes.
    """
    lat_min, lat_max, lon_min, lon_max = _extent(route, graph)
    shift = _lon_shift(lon_min, lon_max)
    lon_min, lon_max = lon_min + shift, lon_max + shift
    own = ax is None
    if own:
        ax = new_figure((8.0, 7.0), 120).add_subplot(1, 1, 1)
    else:
        check_axes(ax)
    ax.set_xlim(lon_min, lon_max)
    ax.set_ylim(lat_min, lat_max)
    # equal-area look: one degree of longitude is cos(latitude) as long as one of latitude
    ax.set_aspect(1.0 / np.cos(np.radians(0.5 * (lat_min + lat_max))))
    ax.xaxis.set_major_formatter(FuncFormatter(_lon_formatter(lon_min, lon_max)))
    ax.set_xlabel("longitude (deg)")
    ax.set_ylabel("latitude (deg)")
    if coastline:
        _draw_land(ax, lat_min, lat_max, lon_min, lon_max)
    if graph is not None:
        _draw_graph(ax, graph, shift)
    wind_key = wind is not None and _draw_wind(ax, wind, route.depart, shift, lat_min, lat_max, lon_min, lon_max)
    if currents is not None:
        _draw_currents(ax, currents, route.depart, shift, (lat_min, lat_max, lon_min, lon_max), right=wind_key)
    _draw_route(ax, route, shift)
    ax.set_title(title if title is not None else (
        f"{route.duration_s / 3600:.1f} h, {route.distance_m / 1852:.1f} nm, {counted(route.tacks, 'tack')}, "
        f"{counted(route.gybes, 'gybe')}; departure {format_utc(route.depart)}"
    ), fontsize=10)
    fig = root_figure(ax.figure)
    if own:
        fig.tight_layout()
    return fig


def _extent(route: Route, graph: Any) -> tuple[float, float, float, float]:
    lats, lons = [route.lat], [route.lon]
    if graph is not None and graph.n_nodes:
        lats.append(np.asarray(graph.lat))
        lons.append(np.asarray(graph.lon))
    lat = np.concatenate(lats)
    lon = np.concatenate(lons)
    pad_lat = max(0.05 * float(np.ptp(lat)), 0.02)
    pad_lon = max(0.05 * float(np.ptp(lon)), 0.02)
    return (max(float(lat.min()) - pad_lat, -90.0), min(float(lat.max()) + pad_lat, 90.0),
            float(lon.min()) - pad_lon, float(lon.max()) + pad_lon)


def _lon_shift(lon_min: float, lon_max: float) -> float:
    """Multiple of 360° that moves the map into [-180, 180], or into [0, 360) across the antimeridian."""
    mid = 0.5 * (lon_min + lon_max)
    shift = float(wrap_180(mid)) - mid
    if lon_min + shift < -180.0 or lon_max + shift > 180.0:
        shift = float(wrap_360(mid)) - mid
    return float(360.0 * round(shift / 360.0))


def _lon_formatter(lon_min: float, lon_max: float):
    """Tick labels in -180..180, or 0..360 when the map spans the antimeridian (continuous there)."""
    crosses = np.floor((lon_min + 180.0) / 360.0) != np.floor((lon_max + 180.0) / 360.0)

    def label(x: float, _pos: int) -> str:
        value = x % 360.0 if crosses else (x + 180.0) % 360.0 - 180.0
        if abs(value - round(value)) < 1e-9:
            value = round(value)
        return f"{value:g}".replace("-", "\u2212")

    return label


def _draw_land(ax: Any, lat_min: float, lat_max: float, lon_min: float, lon_max: float) -> None:
    from global_land_mask import globe

    lat = np.linspace(lat_min, lat_max, COAST_GRID)
    lon = np.linspace(lon_min, lon_max, COAST_GRID)
    glon, glat = np.meshgrid(lon, lat)
    land = globe.is_land(glat, wrap_180(glon)).astype(float)
    if land.min() == land.max():
        if land.max() > 0:
            ax.set_facecolor("#e8dcc0")
        return
    ax.contourf(lon, lat, land, levels=[0.5, 1.5], colors=["#e8dcc0"], zorder=0)
    ax.contour(lon, lat, land, levels=[0.5], colors=["#7a6a4f"], linewidths=0.8, zorder=1)


def _draw_graph(ax: Any, graph: Any, shift: float) -> None:
    src = graph.src()
    dst = np.asarray(graph.dst)
    once = np.flatnonzero(src < dst)
    if once.size > MAX_GRAPH_EDGES:
        once = np.sort(np.random.default_rng(0).choice(once, MAX_GRAPH_EDGES, replace=False))
    lat, lon = np.asarray(graph.lat), np.asarray(graph.lon) + shift
    segments = np.stack([np.c_[lon[src[once]], lat[src[once]]], np.c_[lon[dst[once]], lat[dst[once]]]], axis=1)
    ax.add_collection(LineCollection(segments, colors="0.7", linewidths=0.3, alpha=0.6, zorder=2))
    ax.plot(lon, lat, ".", color="0.5", markersize=1.0, zorder=2)


def _draw_wind(ax: Any, wind: Any, when: np.datetime64, shift: float, lat_min, lat_max, lon_min, lon_max) -> bool:
    """Wind arrows at ``when`` with their key (top left); whether any were drawn."""
    lat = np.linspace(lat_min, lat_max, MAX_ARROWS)
    lon = np.linspace(lon_min, lon_max, MAX_ARROWS)
    glon, glat = np.meshgrid(lon, lat)
    # sampled in the route's own longitudes (the forecast's convention), drawn shifted
    sample = wind.sample(np.datetime64(when, "s"), glat, glon - shift, mask=True)
    if not np.any(sample.inside):
        return False
    q = ax.quiver(glon, glat, sample.u / KNOT_MS, sample.v / KNOT_MS, color="tab:blue", alpha=0.6,
                  zorder=3, width=0.003)
    # the key sits inside the axes (top left, on a white patch) so the layout never clips it
    ax.quiverkey(q, 0.04, 0.965, 10.0, "wind at departure: 10 kn", labelpos="E", coordinates="axes",
                 fontproperties={"size": 8}, zorder=8)
    ax.add_patch(Rectangle((0.005, 0.935), 0.33, 0.06, transform=ax.transAxes, facecolor="white",
                           edgecolor="0.6", linewidth=0.5, alpha=0.85, zorder=7.5))
    return True


def _draw_currents(ax: Any, currents: Any, when: np.datetime64, shift: float,
                   extent: tuple[float, float, float, float], right: bool) -> None:
    """Current arrows at ``when`` where the field has data, with a 1 kn key (top right when ``right``)."""
    lat_min, lat_max, lon_min, lon_max = extent
    edges_lat = np.linspace(lat_min, lat_max, CURRENT_ARROWS + 1)
    edges_lon = np.linspace(lon_min, lon_max, CURRENT_ARROWS + 1)
    glon, glat = np.meshgrid(0.5 * (edges_lon[:-1] + edges_lon[1:]), 0.5 * (edges_lat[:-1] + edges_lat[1:]))
    # land and no-data cells stay NaN (nan_as_zero=False) and are left out, as are points off the field
    sample = currents.sample(np.datetime64(when, "s"), glat, glon - shift, mask=True, nan_as_zero=False)
    keep = np.isfinite(sample.u) & np.isfinite(sample.v)
    if not np.any(keep):
        return
    u_kn, v_kn = sample.u[keep] / KNOT_MS, sample.v[keep] / KNOT_MS
    # an arrow at the 95th percentile of the speeds is as long as the arrows' spacing (in the axes'
    # width; the box's height over its width is the aspect times the latitude span over the
    # longitude span), only the fastest few longer; a weak field is drawn as if that speed were
    # CURRENT_SCALE_MIN_KN, so that weak currents look weak
    height = float(ax.get_aspect()) * (lat_max - lat_min) / (lon_max - lon_min)
    spacing = min(1.0, height) / CURRENT_ARROWS
    scale = max(float(np.percentile(np.hypot(u_kn, v_kn), 95.0)), CURRENT_SCALE_MIN_KN) / spacing
    q = ax.quiver(glon[keep], glat[keep], u_kn, v_kn, color=CURRENT_COLOUR, alpha=0.8, zorder=3, width=0.0025,
                  scale=scale, scale_units="width")
    # the key's arrow ends at X (label to its right), on a white patch inside the axes
    key = 1.0 / scale
    width = 0.34 + key
    left = 0.995 - width if right else 0.005
    ax.quiverkey(q, left + 0.01 + key, 0.965, 1.0, "current at departure: 1 kn", labelpos="E",
                 coordinates="axes", fontproperties={"size": 8}, zorder=8)
    ax.add_patch(Rectangle((left, 0.935), width, 0.06, transform=ax.transAxes, facecolor="white",
                           edgecolor="0.6", linewidth=0.5, alpha=0.85, zorder=7.5))


def _draw_route(ax: Any, route: Route, shift: float) -> None:
    lon = route.lon + shift
    points = np.c_[lon, route.lat]
    segments = np.stack([points[:-1], points[1:]], axis=1)
    speed_kn = route.speed_ms[:-1] / KNOT_MS
    lines = LineCollection(segments, cmap="viridis", linewidths=2.5, zorder=5)
    lines.set_array(speed_kn)
    ax.add_collection(lines)
    in_current = bool(np.any(route.current_ms[:-1] > 0))
    ax.figure.colorbar(lines, ax=ax, shrink=0.8, label="speed over ground (kn)" if in_current else "boat speed (kn)")
    motor = np.flatnonzero(route.motor_s[:-1] > 0)
    if motor.size:
        # one line, the motored segments separated by NaN gaps
        x = np.full(3 * motor.size, np.nan)
        y = np.full(3 * motor.size, np.nan)
        x[0::3], x[1::3] = lon[motor], lon[motor + 1]
        y[0::3], y[1::3] = route.lat[motor], route.lat[motor + 1]
        ax.plot(x, y, color=MOTOR_COLOUR, linestyle=(0, (3.0, 2.0)), linewidth=1.6, zorder=5.5,
                label=f"under engine ({route.motor_total_s / 3600:.1f} h)")
    ax.plot(lon[0], route.lat[0], "o", color="tab:green", markersize=8, zorder=6, label="start")
    ax.plot(lon[-1], route.lat[-1], "*", color="tab:red", markersize=12, zorder=6, label="goal")
    if route.via_index:
        via = list(route.via_index)
        ax.plot(lon[via], route.lat[via], "s", color="tab:orange", markersize=7, zorder=6, label="via")
    for kind, marker in (("tack", "x"), ("gybe", "o")):
        at = np.flatnonzero(route.manoeuvres == kind)
        if at.size:
            ax.plot(lon[at], route.lat[at], marker, color="k", markersize=5, zorder=7,
                    markerfacecolor="none", label=f"{kind} ({at.size})")
    ax.legend(loc="lower right", fontsize=8)

