"""Polar diagram: boat speed against true wind angle, one curve per true wind speed (the paper's Fig. 2)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import matplotlib
import numpy as np
from matplotlib.figure import Figure

from sailopt.boat.polar import Polar
from sailopt.plotting._figure import check_axes, new_figure, root_figure

__all__ = ["plot_polar"]

DEFAULT_CURVES = 6
"""Number of TWS curves :func:`plot_polar` draws when none are given."""


def plot_polar(
    polar: Polar,
    *,
    tws_kn: Sequence[float] | None = None,
    title: str | None = None,
    ax: Any = None,
) -> Figure:
    """Draw a polar diagram.

    Both halves are drawn (the polar is symmetric), 0° TWA at the top, angles clockwise, boat
    speed in knots as the radius, one curve per TWS. The no-go zones at the middle plotted TWS
    (closer to the wind than the beat angle, further from it than the run angle) are shaded red,
    as the "sailing directions to avoid" of the reference paper's Fig. 2.

    Parameters
    ----------
    polar : Polar
        The polar to draw.
    tws_kn : sequence of float, optional
        True wind speeds of the curves, knots. Default: up to :data:`DEFAULT_CURVES` positive TWS
        columns of the table, evenly spread.
    title : str, optional
        Axes title. Default: the polar's name.
    ax : matplotlib.axes.Axes, optional
        Polar axes (``projection="polar"``) to draw into; default a new 7 x 7 in figure, 120 dpi.

    Returns
    -------
    matplotlib.figure.Figure
        The figure holding the axes.
    """
    if ax is None:
        ax = new_figure((7.0, 7.0), 120).add_subplot(projection="polar")
    else:
        check_axes(ax, "polar")
    if tws_kn is None:
        columns = polar.tws_kn[polar.tws_kn > 0]
        picks = np.unique(np.round(np.linspace(0, columns.size - 1, min(DEFAULT_CURVES, columns.size))).astype(int))
        speeds = columns[picks]
    else:
        speeds = np.asarray(tws_kn, dtype=float).ravel()
    twa = np.linspace(0.0, 180.0, 721)
    theta = np.radians(np.concatenate([twa, 360.0 - twa[::-1]]))
    ax.set_theta_zero_location("N")
    ax.set_theta_direction(-1)
    colours = matplotlib.colormaps["viridis"](np.linspace(0.0, 0.9, max(speeds.size, 1)))
    rmax = 0.0
    for tws, colour in zip(speeds, colours, strict=False):
        bsp = polar.speed_kn(tws, twa)
        rmax = max(rmax, float(np.nanmax(bsp)))
        ax.plot(theta, np.concatenate([bsp, bsp[::-1]]), color=colour, lw=1.6, label=f"TWS {tws:g} kn")
    rmax = 1.1 * rmax if rmax > 0 else 1.0
    if speeds.size:
        middle = float(np.sort(speeds)[speeds.size // 2])
        beat, run = (float(a) for a in polar.no_go_deg(middle))
        for k, (start, stop) in enumerate(((-beat, beat), (run, 360.0 - run))):
            span = np.radians(np.linspace(start, stop, 100))
            label = f"to avoid at TWS {middle:g} kn" if k == 0 else None
            ax.fill_between(span, 0.0, rmax, color="red", alpha=0.18, lw=0, label=label)
    ax.set_ylim(0.0, rmax)
    ax.set_thetagrids(np.arange(0, 360, 30), [f"{a if a <= 180 else 360 - a}°" for a in range(0, 360, 30)])
    ax.set_rlabel_position(97.5)
    ax.yaxis.set_major_formatter(lambda r, _pos: f"{r:g} kn")
    ax.tick_params(axis="y", labelsize=8)
    ax.set_title(title if title is not None else (polar.name or "polar"), pad=18)
    ax.legend(loc="upper left", bbox_to_anchor=(0.98, 1.05), fontsize=8, frameon=False)
    return root_figure(ax.figure)
