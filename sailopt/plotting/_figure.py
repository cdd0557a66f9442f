"""Figure plumbing shared by the plot modules: new Agg-backed figures, the root figure of an axes.

Figures are :class:`matplotlib.figure.Figure` objects with their own
:class:`~matplotlib.backends.backend_agg.FigureCanvasAgg`: no pyplot state, no backend switch. In
Jupyter such a figure is shown inline when it is a cell's value or passed to ``display``.
"""

from __future__ import annotations

from typing import Any

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure, SubFigure

from sailopt.errors import ArgumentError


def new_figure(figsize: tuple[float, float], dpi: float) -> Figure:
    """A new figure of ``figsize`` inches at ``dpi`` dots per inch, drawn on an Agg canvas."""
    fig = Figure(figsize=figsize, dpi=dpi)
    FigureCanvasAgg(fig)
    return fig


def root_figure(fig: Figure | SubFigure) -> Figure:
    """The top-level :class:`Figure` holding ``fig`` (itself when it is one)."""
    while not isinstance(fig, Figure):
        fig = fig.figure
    return fig


def target_figure(fig: Figure | SubFigure | None, figsize: tuple[float, float], dpi: float) -> Figure | SubFigure:
    """``fig`` checked to be an empty figure or subfigure, or a new one of ``figsize`` and ``dpi``."""
    if fig is None:
        return new_figure(figsize, dpi)
    if not isinstance(fig, Figure | SubFigure):
        raise ArgumentError(f"fig must be a matplotlib Figure or SubFigure, got {type(fig).__name__}")
    if fig.axes:
        raise ArgumentError(f"fig must be empty: it already has {len(fig.axes)} axes")
    return fig


def finish(fig: Figure | SubFigure) -> Figure:
    """Apply ``tight_layout`` to a top-level figure without a layout engine; return the root figure."""
    if isinstance(fig, Figure) and fig.get_layout_engine() is None:
        fig.tight_layout()
    return root_figure(fig)


def check_axes(ax: Any, projection: str = "rectilinear") -> None:
    """Raise :class:`~sailopt.errors.ArgumentError` unless ``ax`` is a matplotlib Axes of ``projection``."""
    from matplotlib.axes import Axes

    if not isinstance(ax, Axes):
        raise ArgumentError(f"ax must be a matplotlib Axes, got {type(ax).__name__}")
    if ax.name != projection:
        raise ArgumentError(f"ax must have projection {projection!r}, got {ax.name!r}")


def counted(n: int, noun: str) -> str:
    """``"1 tack"``, ``"3 tacks"``: a count and its noun, plural unless one (titles)."""
    return f"{n} {noun}{'' if n == 1 else 's'}"
