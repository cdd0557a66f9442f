"""The closed-loop scenarios drawn as the paper's Figs. 6 and 7 (:func:`sailopt.closed_loop.run_scenario`)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from matplotlib.figure import Figure, SubFigure

from sailopt.frames import nwu_to_enu
from sailopt.plotting._figure import finish, target_figure
from sailopt.units import wrap_pi

if TYPE_CHECKING:
    from sailopt.closed_loop import ScenarioResult

__all__ = ["plot_scenario"]

ERROR_YLIM_DEG = 15.0
"""Half range of the course and heading error panels, degrees."""


def plot_scenario(result: ScenarioResult, *, fig: Figure | SubFigure | None = None) -> Figure:
    """Draw a scenario like the paper's Figs. 6 and 7.

    Panels: the trajectories (east/north, m, with the line to the waypoint and each
    controller's largest crosstrack error in the legend), and over the first
    ``2 TRANSIENT_S`` seconds the course error and the heading error (both against
    ``gamma_r``, degrees, clipped to ±15°) and the rudder angle (degrees) of every controller;
    a dotted line marks the end of the early phase of the rudder metric.

    Parameters
    ----------
    result : sailopt.closed_loop.ScenarioResult
        Output of :func:`sailopt.closed_loop.run_scenario`.
    fig : matplotlib.figure.Figure or SubFigure, optional
        Empty figure to draw the four panels into; default a new 13 x 8 in figure, 110 dpi.

    Returns
    -------
    matplotlib.figure.Figure
        The figure (four axes: track, course error, heading error, rudder).
    """
    from sailopt.closed_loop.scenarios import RUDDER_TV_WINDOW_S, TRANSIENT_S

    fig = target_figure(fig, (13.0, 8.0), 110)
    grid = fig.add_gridspec(3, 2, width_ratios=(1.0, 1.3))
    track = fig.add_subplot(grid[:, 0])
    ax_course, ax_heading, ax_rudder = (fig.add_subplot(grid[i, 1]) for i in range(3))
    we, wn = nwu_to_enu(*result.waypoint_nwu)
    track.plot([0.0, float(we)], [0.0, float(wn)], "k--", lw=0.8, label="line to waypoint")
    track.plot([float(we)], [float(wn)], "k*", ms=10)
    horizon = 2.0 * TRANSIENT_S
    for run in result.runs.values():
        ds = run.dataset
        east, north = nwu_to_enu(ds["x"].values, ds["y"].values)
        track.plot(east, north, label=f"{run.name} (max xte {run.max_crosstrack_m:.0f} m)")
        sub = round(ds.attrs["control_period_s"] / ds.attrs["dt_s"])
        t_c = ds["control_time"].values
        keep = t_c <= horizon
        idx = np.arange(t_c.size)[keep] * sub
        gamma_r = ds["log_gamma_r"].values[keep]
        ax_course.plot(t_c[keep], np.degrees(wrap_pi(ds["course"].values[idx] - gamma_r)), lw=0.9, label=run.name)
        ax_heading.plot(t_c[keep], np.degrees(wrap_pi(ds["psi"].values[idx] - gamma_r)), lw=0.9, label=run.name)
        ax_rudder.plot(t_c[keep], np.degrees(ds["log_delta_r"].values[keep]), lw=0.9, label=run.name)
    track.set_xlabel("east (m)")
    track.set_ylabel("north (m)")
    track.set_aspect("equal", adjustable="datalim")
    track.legend(fontsize=8)
    track.set_title(
        f"{result.scenario}: wind {result.wind_speed_ms:g} m/s from {result.wind_from_deg:g}°, "
        f"waypoint {result.distance_m:g} m at {result.waypoint_bearing_deg:g}° (TWA {result.twa_deg:.0f}°)",
        fontsize=9,
    )
    for ax, label in ((ax_course, "course − γ_r (deg)"), (ax_heading, "heading − γ_r (deg)"),
                      (ax_rudder, "rudder δ_r (deg)")):
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
        ax.axvline(RUDDER_TV_WINDOW_S, color="grey", lw=0.6, ls=":")
    ax_course.set_ylim(-ERROR_YLIM_DEG, ERROR_YLIM_DEG)
    ax_heading.set_ylim(-ERROR_YLIM_DEG, ERROR_YLIM_DEG)
    ax_course.legend(fontsize=8, loc="upper right")
    ax_rudder.set_xlabel("time (s)")
    return finish(fig)
