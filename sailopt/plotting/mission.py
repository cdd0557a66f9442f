"""A sailed mission (:func:`sailopt.closed_loop.run_mission`): planned route against sailed track."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from matplotlib.figure import Figure, SubFigure

from sailopt.plotting._figure import finish, target_figure

if TYPE_CHECKING:
    from sailopt.closed_loop import MissionResult

__all__ = ["plot_mission"]


def plot_mission(result: MissionResult, *, fig: Figure | SubFigure | None = None) -> Figure:
    """Draw the planned route against the sailed track, the crosstrack error and the speeds.

    Panels: the map (longitude/latitude, degrees: route points dashed, sailed track solid,
    planned and sailed hours in the title), the planner's crosstrack error (m) and the boat
    and true wind speeds (m/s) against the time since departure (h).

    Parameters
    ----------
    result : sailopt.closed_loop.MissionResult
        Output of :func:`sailopt.closed_loop.run_mission`.
    fig : matplotlib.figure.Figure or SubFigure, optional
        Empty figure to draw the three panels into; default a new 13 x 6.5 in figure, 110 dpi.

    Returns
    -------
    matplotlib.figure.Figure
        The figure (three axes: map, crosstrack, speeds).
    """
    ds = result.dataset
    fig = target_figure(fig, (13.0, 6.5), 110)
    grid = fig.add_gridspec(2, 2, width_ratios=(1.0, 1.3))
    ax_map = fig.add_subplot(grid[:, 0])
    ax_xte = fig.add_subplot(grid[0, 1])
    ax_speed = fig.add_subplot(grid[1, 1], sharex=ax_xte)
    route = result.route
    ax_map.plot(route.lon, route.lat, "o--", color="k", ms=4, lw=0.8, label="planned route")
    ax_map.plot(result.track_lon, result.track_lat, color="C0", lw=1.0, label="sailed track")
    ax_map.set_aspect(1.0 / math.cos(math.radians(float(np.mean(route.lat)))), adjustable="datalim")
    ax_map.set_xlabel("longitude (°)")
    ax_map.set_ylabel("latitude (°)")
    ax_map.legend(fontsize=8)
    ax_map.set_title(
        f"planned {result.planned_duration_s / 3600:.2f} h, sailed {result.sailed_duration_s / 3600:.2f} h"
        f"{'' if result.reached else ' (not reached)'}",
        fontsize=9,
    )
    t_h = ds["control_time"].values / 3600.0
    ax_xte.plot(t_h, ds["log_crosstrack"].values, lw=0.8)
    ax_xte.set_ylabel("crosstrack (m)")
    ax_speed.plot(ds["time"].values / 3600.0, ds["speed"].values, lw=0.6, label="boat speed")
    ax_speed.plot(ds["time"].values / 3600.0, np.hypot(ds["wind_x"].values, ds["wind_y"].values), lw=0.8,
                  label="true wind speed")
    ax_speed.set_ylabel("m/s")
    ax_speed.set_xlabel("time since departure (h)")
    ax_speed.legend(fontsize=8)
    for ax in (ax_xte, ax_speed):
        ax.grid(True, alpha=0.3)
    return finish(fig)
