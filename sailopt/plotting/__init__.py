"""Figures: one module per figure, each function drawing into a new or given figure and returning it.

Every ``plot_*`` function takes the data and either ``ax=`` (one-axes figures: :func:`plot_polar`,
:func:`plot_route_map`, :func:`plot_mission_map`) or ``fig=`` (multi-panel figures:
:func:`plot_simulation`, :func:`plot_scenario`, :func:`plot_mission_timeseries`,
:func:`plot_sweep`; an empty :class:`~matplotlib.figure.Figure` or ``SubFigure``), and returns
the :class:`matplotlib.figure.Figure`. They use ``Figure`` objects directly, never pyplot nor
``matplotlib.use``, so they never change a session's backend; in Jupyter a returned figure shows
inline when it is the cell's value or passed to ``display``. :func:`save_figure` writes one to a
file atomically. Nothing in the core (weather, boat, routing, control, sim, local, dynamics)
imports this package.

Example
-------
>>> from sailopt.plotting import plot_polar, save_figure
>>> save_figure(plot_polar(polar), "polar.png")  # doctest: +SKIP
"""

from sailopt.plotting.mission import plot_mission_map, plot_mission_timeseries
from sailopt.plotting.polar import plot_polar
from sailopt.plotting.route_map import plot_route_map
from sailopt.plotting.save import save_figure
from sailopt.plotting.scenario import plot_scenario
from sailopt.plotting.simulation import plot_simulation
from sailopt.plotting.sweep import plot_sweep

__all__ = [
    "plot_mission_map",
    "plot_mission_timeseries",
    "plot_polar",
    "plot_route_map",
    "plot_scenario",
    "plot_simulation",
    "plot_sweep",
    "save_figure",
]
