"""The one way sailopt writes a figure to a file: atomically, in the format its suffix names."""

from __future__ import annotations

import os
from pathlib import Path

from matplotlib.backend_bases import FigureCanvasBase
from matplotlib.figure import Figure

from sailopt.errors import ArgumentError
from sailopt.fileio import atomic_path

__all__ = ["image_suffixes", "save_figure"]


def image_suffixes() -> tuple[str, ...]:
    """File suffixes matplotlib writes (``.png``, ``.svg``, ``.pdf``, ...), lower case with the dot."""
    return tuple(f".{kind}" for kind in sorted(FigureCanvasBase.get_supported_filetypes()))


def save_figure(fig: Figure, path: str | os.PathLike) -> Path:
    """Write ``fig`` to ``path``, in the format named by its suffix, atomically.

    The figure is written to a temporary file in the same folder, which then replaces ``path``,
    so a failure leaves no partial file (and an existing ``path`` as it was). The resolution is
    the figure's ``dpi``; the bounding box is trimmed to the drawn artists (``bbox_inches="tight"``,
    0.1 in of padding), as Jupyter shows the figure.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure, e.g. from one of the ``plot_*`` functions.
    path : str or os.PathLike
        Output file; its suffix (``.png``, ``.svg``, ``.pdf``, ... any of :func:`image_suffixes`,
        case-insensitive) selects the format.

    Returns
    -------
    pathlib.Path
        ``path``.

    Raises
    ------
    sailopt.errors.ArgumentError
        If ``fig`` is not a Figure or the suffix names no image format; nothing is written.
    OSError
        If the folder is missing or not writable; nothing is written.
    """
    if not isinstance(fig, Figure):
        raise ArgumentError(f"fig must be a matplotlib Figure, got {type(fig).__name__}")
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in image_suffixes():
        raise ArgumentError(f"cannot tell the image format of {os.fspath(path)!r}: "
                            f"use one of {', '.join(image_suffixes())}")
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format=suffix[1:], dpi="figure", bbox_inches="tight", pad_inches=0.1)
    return path
