"""Time series of a simulation (:meth:`sailopt.sim.Simulator.run`): track, heading and course, speed,
leeway and heel, rudder and sail, apparent wind."""

from __future__ import annotations

import numpy as np
import xarray as xr
from matplotlib.figure import Figure, SubFigure

from sailopt.plotting._figure import finish, target_figure

__all__ = ["plot_simulation"]


def plot_simulation(ds: xr.Dataset, *, title: str = "", fig: Figure | SubFigure | None = None) -> Figure:
    """Draw six panels (2 x 3) of a simulation run.

    Panels: the track (east/north, m); heading ψ and course (deg, NWU, counter-clockwise from
    north); true and measured speed (m/s); leeway and heel (deg); rudder, boom and sheet (deg);
    apparent wind angle (deg) with its speed on a second axis (m/s); times in s.

    Parameters
    ----------
    ds : xarray.Dataset
        Result of :meth:`sailopt.sim.Simulator.run`.
    title : str
        Figure title (none when empty).
    fig : matplotlib.figure.Figure or SubFigure, optional
        Empty figure to draw the panels into; default a new 15 x 8 in figure, 100 dpi.

    Returns
    -------
    matplotlib.figure.Figure
        The figure (six axes plus the twin axis of the apparent wind speed).
    """
    fig = target_figure(fig, (15.0, 8.0), 100)
    t = ds["time"].values
    axes = fig.subplots(2, 3)
    ax = axes[0, 0]
    ax.plot(-ds["y"].values, ds["x"].values)  # east, north
    ax.set_xlabel("east (m)")
    ax.set_ylabel("north (m)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_title("track")
    ax = axes[0, 1]
    ax.plot(t, np.degrees(ds["psi"].values), label="heading ψ")
    ax.plot(t, np.degrees(ds["course"].values), label="course")
    ax.set_ylabel("deg (NWU, CCW from north)")
    ax.legend()
    ax = axes[0, 2]
    ax.plot(t, ds["speed"].values, label="|v|")
    ax.plot(ds["control_time"].values, np.hypot(ds["meas_vx"].values, ds["meas_vy"].values), ".", ms=1,
            label="measured |v|")
    ax.set_ylabel("m/s")
    ax.legend()
    ax = axes[1, 0]
    ax.plot(t, np.degrees(ds["leeway"].values), label="leeway")
    ax.plot(t, np.degrees(ds["heel"].values), label="heel")
    ax.set_ylabel("deg")
    ax.legend()
    ax = axes[1, 1]
    ax.plot(t, np.degrees(ds["delta_r"].values), label="rudder δr")
    ax.plot(t, np.degrees(ds["boom"].values), label="boom")
    ax.plot(t, np.degrees(ds["delta_s"].values), "--", label="sheet δs")
    ax.set_ylabel("deg")
    ax.legend()
    ax = axes[1, 2]
    ax.plot(t, np.degrees(ds["awa"].values), label="AWA")
    ax.set_ylabel("deg")
    ax2 = ax.twinx()
    ax2.plot(t, ds["aws"].values, color="C1", label="AWS")
    ax2.set_ylabel("m/s")
    ax.legend(loc="upper left")
    for ax in axes.ravel()[1:]:
        ax.set_xlabel("time (s)")
        ax.grid(True, alpha=0.3)
    if title:
        fig.suptitle(title)
    return finish(fig)
