"""A departure/ensemble sweep (:func:`sailopt.routing.sweep.run_sweep`): ETA and passage time by departure."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import pandas as pd
from matplotlib.figure import Figure, SubFigure

from sailopt.plotting._figure import finish, target_figure
from sailopt.timeutil import format_utc

if TYPE_CHECKING:
    from sailopt.routing.sweep import SweepResult

__all__ = ["plot_sweep"]


def plot_sweep(result: SweepResult, *, title: str | None = None, fig: Figure | SubFigure | None = None) -> Figure:
    """Draw ETA and passage time against departure time.

    Top panel: estimated arrival (UTC; median across members, with the minimum–maximum band
    when a departure routed through several members); bottom panel: passage time, hours,
    likewise. The best departure is starred; departures where no member routed are left out.

    Parameters
    ----------
    result : sailopt.routing.sweep.SweepResult
        The sweep.
    title : str, optional
        Title of the top panel (default: the best departure, its median passage in hours and
        the number of members).
    fig : matplotlib.figure.Figure or SubFigure, optional
        Empty figure to draw the two panels into; default a new 8 x 6 in figure, 120 dpi.

    Returns
    -------
    matplotlib.figure.Figure
        The figure (two axes sharing the departure axis: ETA, passage time).
    """
    table = result.by_departure()
    table = table[table["routed"] > 0]
    depart = table.index.to_numpy(dtype="datetime64[s]")
    fig = target_figure(fig, (8.0, 6.0), 120)
    ax_eta, ax_dur = fig.subplots(2, 1, sharex=True)
    several = bool((table["routed"] > 1).any())
    best = result.best
    panels = (
        (ax_eta, "ETA (UTC)", lambda d, s: d + np.round(s).astype("timedelta64[s]")),
        (ax_dur, "passage time (h)", lambda d, s: s / 3600.0),
    )
    for ax, label, to_y in panels:
        if several:
            ax.fill_between(depart, to_y(depart, table["min_s"].to_numpy()), to_y(depart, table["max_s"].to_numpy()),
                            color="tab:blue", alpha=0.2, label="min–max across members")
        ax.plot(depart, to_y(depart, table["median_s"].to_numpy()), "o-", color="tab:blue", ms=3,
                label="median across members" if several else "passage")
        if best is not None:
            k = table.index.get_loc(pd.Timestamp(best.depart))
            at = slice(k, k + 1)
            ax.plot(depart[at], to_y(depart[at], table["median_s"].to_numpy()[at]), "*", color="tab:red", ms=14,
                    label="best departure")
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    ax_dur.set_xlabel("departure (UTC)")
    ax_eta.legend(loc="best", fontsize=8)
    fig.autofmt_xdate()
    best_text = (f"best departure {format_utc(best.depart)}: {best.duration_s / 3600:.1f} h "
                 f"(median of {best.members})" if best is not None else "no departure routed")
    ax_eta.set_title(title if title is not None else best_text, fontsize=10)
    return finish(fig)
