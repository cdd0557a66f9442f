"""Global path planning in one call: the passage's roadmaps and their adjusted Dijkstra, then the refinement."""

from __future__ import annotations

import time as _time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from sailopt.errors import OutOfDomainError
from sailopt.routing.evaluate import epoch_seconds
from sailopt.routing.options import RoutingOptions, routing_options
from sailopt.routing.passage import StageStats, route_passage
from sailopt.routing.refine import RefineResult, refine_route
from sailopt.routing.roadmap import Roadmap
from sailopt.routing.route import Route
from sailopt.timeutil import format_utc
from sailopt.weather.windfield import to_epoch_seconds

if TYPE_CHECKING:
    from sailopt.boat import Polar
    from sailopt.weather import CurrentField, WindField


@dataclass(frozen=True)
class RoutePlan:
    """A computed route with the roadmap it was found on.

    Parameters
    ----------
    route : Route
        The least-time route: the refined one when refinement succeeded and was faster, else
        the graph route.
    roadmap : Roadmap
        The last stage's graph and build statistics.
    graph_route : Route
        The route found on the last roadmap by the adjusted Dijkstra.
    stages : tuple of StageStats
        The roadmap stages, coarse first (:mod:`sailopt.routing.passage`).
    refinement : RefineResult or None
        The continuous refinement's outcome (None when it was not asked for).
    timings_s : dict of str to float
        Wall time of ``"roadmap"`` (every stage's build), ``"search"`` (every stage's search and
        evaluation), ``"refine"`` and ``"total"``, s.
    """

    route: Route
    roadmap: Roadmap
    graph_route: Route
    stages: tuple[StageStats, ...]
    refinement: RefineResult | None
    timings_s: dict[str, float]


def departure_seconds(wind: WindField, depart: Any) -> float:
    """``depart`` in seconds since 1970, checked to fall within the forecast (before its last time).

    Parameters
    ----------
    wind : sailopt.weather.WindField
        The forecast.
    depart : numpy.datetime64, str or float
        Departure time, UTC (ISO 8601 text or seconds since 1970).

    Returns
    -------
    float
        The departure, s since 1970.

    Raises
    ------
    OutOfDomainError
        The departure is outside the forecast's time span.
    """
    start_s = epoch_seconds(depart)
    first, last = (float(t) for t in wind.time[[0, -1]].astype("datetime64[ns]").astype(np.int64) / 1e9)
    if not first <= start_s < last:
        raise OutOfDomainError(
            f"departure {format_utc(np.datetime64(int(start_s), 's'))} is outside the forecast "
            f"({format_utc(wind.time[0])} .. {format_utc(wind.time[-1])})"
        )
    return start_s


def plan_route(
    wind: WindField,
    polar: Polar,
    points: Sequence[tuple[float, float]],
    depart: Any,
    options: RoutingOptions | None = None,
    *,
    progress: Callable[[str, int, int], None] | None = None,
    **settings: Any,
) -> RoutePlan:
    """Least-time route from ``points[0]`` through the via points to ``points[-1]``.

    Parameters
    ----------
    wind : sailopt.weather.WindField
        Forecast; each segment sees the wind at the time the boat reaches it.
    polar : sailopt.boat.Polar
        Boat polar.
    points : sequence of (lat, lon)
        Start, via points, goal, degrees.
    depart : numpy.datetime64, str or float
        Departure time, UTC (ISO 8601 text or seconds since 1970).
    options : RoutingOptions, optional
        Nodes, seed, tack and gybe times, obstacles, land margin, refinement, and the sailing
        conditions (currents, limits, efficiency, motoring)
        (default :class:`~sailopt.routing.options.RoutingOptions`).
    progress : callable, optional
        ``progress(stage, done, total)``: the roadmap build's stages, then ``"search"`` and
        ``"refine"``.
    **settings
        Fields of :class:`~sailopt.routing.options.RoutingOptions` (``nodes=1500``, ...) or of
        its :class:`~sailopt.routing.conditions.SailingConditions` (``currents=...``,
        ``max_tws_kn=30``, ...) overriding those of ``options``.

    Returns
    -------
    RoutePlan
        The route, its roadmap and stages, the refinement's outcome and the timings.

    Raises
    ------
    OutOfDomainError
        The departure is outside the forecast's time span, or the currents' when they are not held.
    sailopt.errors.ArgumentError
        A setting out of its range or unknown (:class:`~sailopt.routing.options.RoutingOptions`).
    sailopt.routing.roadmap.InvalidPointError
        A route point is not a position, is on land, inside an obstacle or outside the forecast
        area, or is the same as the point before it.
    NoRouteError
        No route exists (goal cut off even with the largest detour of
        :data:`~sailopt.routing.passage.DETOURS`, too little wind, forecast too short, a hard
        limit or a current blocking the way: its ``reason`` names it).
    """
    options = routing_options(options, settings)
    options.conditions.check_forecast(wind)
    options.conditions.check_points(points)
    start_s = departure_seconds(wind, depart)
    _check_currents_time(options.conditions.currents, start_s)
    t0 = _time.perf_counter()
    passage = route_passage(wind, polar, points, start_s, nodes=options.nodes, seed=options.seed,
                            obstacles=options.obstacles, land_margin_m=options.land_margin_m,
                            tack_time_s=options.tack_time_s, gybe_time_s=options.gybe_time_s,
                            conditions=options.conditions, progress=progress)
    graph_route = passage.route
    t2 = _time.perf_counter()
    refinement = None
    if options.refine:
        if progress is not None:
            progress("refine", 0, 1)
        refinement = refine_graph_route(graph_route, wind, polar, options)
    t3 = _time.perf_counter()
    roadmap_s = sum(st.roadmap_s for st in passage.stages)
    return RoutePlan(
        route=refinement.route if refinement is not None else graph_route,
        roadmap=passage.roadmap,
        graph_route=graph_route,
        stages=passage.stages,
        refinement=refinement,
        timings_s={"roadmap": roadmap_s, "search": t2 - t0 - roadmap_s, "refine": t3 - t2, "total": t3 - t0},
    )


def _check_currents_time(currents: CurrentField | None, start_s: float) -> None:
    """Raise when the departure is outside the currents' time span and they are not held."""
    if currents is None or currents.hold:
        return
    first, last = currents.time_span
    if not to_epoch_seconds(first) <= start_s <= to_epoch_seconds(last):
        raise OutOfDomainError(
            f"departure {format_utc(np.datetime64(int(start_s), 's'))} is outside the currents' time span "
            f"({format_utc(first)} .. {format_utc(last)}); hold them (hold=True, --currents-hold) to use the "
            "nearest time step")


def refine_graph_route(graph_route: Route, wind: WindField, polar: Polar, options: RoutingOptions) -> RefineResult:
    """The continuous refinement of ``graph_route`` exactly as :func:`plan_route` applies it (the sweeps share it)."""
    return refine_route(
        graph_route,
        wind,
        polar,
        obstacles=options.obstacles,
        land_margin_m=options.land_margin_m,
        tack_time_s=options.tack_time_s,
        gybe_time_s=options.gybe_time_s,
        conditions=options.conditions,
    )
