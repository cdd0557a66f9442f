"""A passage's roadmaps from coarse to fine: ellipses round its legs, then corridors round the best route.

Why (measured, docs/ocean-routing.md): a roadmap that fills the forecast's box at the density
the paper's edge bound needs grows with the box's area over the grid resolution squared, and a
fixed node count fails on long passages. Here the size follows the passage:

1. **Coarse stage.** ``nodes`` nodes in the ellipses round the legs (paths up to ``1 + detour``
   times each leg; :func:`~sailopt.routing.region.passage_region`), each linked to its
   neighbours within the radius at which the default node count gives
   :data:`COARSE_NEIGHBOURS` links per node (:func:`links_per_node`: more nodes, more links at
   the same radius). The area grows with the passage's length squared and so does the radius:
   the coarse graph has the same number of edges along the route and the same heading
   resolution for a 20 nm or a 2000 nm passage. Its edges may be far longer than the wind grid's
   resolution: the route physics sails them in pieces no longer than it.
2. **Corridor stages.** Around the best route of the previous stage, a corridor of half-width
   :data:`CORRIDOR_WIDTH` × the previous link radius is sampled with half that radius and
   :data:`CORRIDOR_NEIGHBOURS` links per node (at the default node count), with the previous
   route's nodes and edges kept, so each stage's route is at least as fast as the one before.
   Stages stop once the link radius is at most :data:`FINE_RADIUS` × the grid resolution (or the
   passage's own length scale, for short passages). Node counts follow from the corridor's area.

If the coarse stage finds no route because the goal is cut off (land, obstacles), it is built
again with the next, larger detour of :data:`DETOURS`.
"""

from __future__ import annotations

import logging
import math
import time as _time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from sailopt.errors import ArgumentError, NoRouteError
from sailopt.routing.conditions import SailingConditions
from sailopt.routing.defaults import DEFAULT_NODES, MAX_NODES
from sailopt.routing.land import LandMask
from sailopt.routing.obstacles import Obstacles
from sailopt.routing.region import corridor_region, passage_region
from sailopt.routing.roadmap import (
    InvalidPointError,
    Roadmap,
    build_roadmap,
    default_max_edge_m,
    point_labels,
    region_bounds,
)
from sailopt.routing.route import Route
from sailopt.routing.search import fastest_route

_LOG = logging.getLogger(__name__)

DETOURS = (0.5, 1.5, 4.0)
"""Extra path length per leg the coarse region allows, as a fraction of the leg, tried in turn
while the goal is cut off (0.5: the ellipse holds every path up to 1.5 × the great circle; 4.0
is for coastal passages round a peninsula, e.g. Biscay to the Mediterranean round Iberia)."""

MIN_SLACK_M = 20_000.0
"""Least extra path length of a leg's ellipse, m (short legs still get room round headlands)."""

COARSE_NEIGHBOURS = 30.0
"""Mean links per node of the coarse stage at the default node count."""

CORRIDOR_NEIGHBOURS = 30.0
"""Mean links per node of a corridor stage at the default node count."""

MIN_NEIGHBOURS = 12.0
"""Fewest mean links per node of any stage (a small ``nodes`` widens the links instead)."""

CORRIDOR_WIDTH = 2.0
"""Half-width of a corridor, in link radii of the stage before it."""

FINE_RADIUS = 1.5
"""Corridor stages stop once the link radius is at most this × the wind grid's resolution."""

WIDENING_REASONS = frozenset({"target enclosed", "no sailable sequence", "current too strong"})
""":class:`~sailopt.errors.NoRouteError` reasons for which a larger detour is tried: the
roadmap's edges do not lead to the waypoint (or none of those that do can be sailed), and the
reasons ``"blocked by ..."`` of the hard limits (:func:`widens`)."""


def widens(error: NoRouteError) -> bool:
    """Whether a larger detour may find the route ``error`` says the search could not.

    Parameters
    ----------
    error : NoRouteError
        The search's error.

    Returns
    -------
    bool
        True for the reasons of :data:`WIDENING_REASONS` and for a hard limit blocking the way.
    """
    reason = getattr(error, "reason", None) or ""
    return reason in WIDENING_REASONS or reason.startswith("blocked by ")


@dataclass(frozen=True)
class StageStats:
    """One roadmap stage of a passage.

    Attributes
    ----------
    region : str
        ``"ellipse"`` (the coarse stage) or ``"capsule"`` (a corridor).
    nodes, edges : int
        Graph nodes and undirected edges.
    spacing_m, radius_m : float
        Node spacing and longest link, m.
    duration_s : float
        The stage's graph route, s.
    roadmap_s, search_s : float
        Wall time of the roadmap build and of the search, s.
    ompl_s : float
        Of ``roadmap_s``, the time in OMPL (PRM growing its milestones), s.
    """

    region: str
    nodes: int
    edges: int
    spacing_m: float
    radius_m: float
    duration_s: float
    roadmap_s: float
    search_s: float
    ompl_s: float


@dataclass(frozen=True)
class PassageRoute:
    """The graph route of a passage and the roadmaps it was refined through.

    Attributes
    ----------
    route : Route
        The last stage's graph route.
    roadmap : Roadmap
        The last stage's roadmap.
    stages : tuple of StageStats
        Every stage, coarse first.
    """

    route: Route
    roadmap: Roadmap
    stages: tuple[StageStats, ...]


def links_per_node(neighbours: float, nodes: int) -> float:
    """Mean links per node of a stage with ``neighbours`` at the default node count: as many times
    more as ``nodes`` is above it, and at least :data:`MIN_NEIGHBOURS`."""
    return max(float(neighbours) * nodes / DEFAULT_NODES, MIN_NEIGHBOURS)


def fine_radius_m(wind: Any, passage_m: float) -> float:
    """Link radius at which corridor stages stop, m: :data:`FINE_RADIUS` × the grid resolution,
    or a 30th of the passage when that is shorter (a short passage on a coarse grid)."""
    return min(FINE_RADIUS * default_max_edge_m(wind.resolution_deg), passage_m / 30.0)


@dataclass(frozen=True, eq=False)
class CoarseRoadmap:
    """The coarse stage's roadmap with what the corridor stages after it reuse.

    Attributes
    ----------
    roadmap : Roadmap
    land : LandMask or None
        The land mask of the coarse region, which holds every corridor.
    passage_m : float
        Summed great-circle length of the legs, m.
    nodes : int
        The node count asked for (it sets every stage's density).
    seconds : float
        Wall time of the build, s.
    """

    roadmap: Roadmap
    land: LandMask | None
    passage_m: float
    nodes: int
    seconds: float


MIN_LEG_M = 1.0
"""Shortest distance between consecutive route points (start, via points, goal), m."""


def check_points(points: Sequence[tuple[float, float]]) -> np.ndarray:
    """The route points as an ``(n, 2)`` array of (lat, lon) degrees, checked.

    Parameters
    ----------
    points : sequence of (float, float)
        Start, via points and goal, (lat, lon) degrees.

    Returns
    -------
    numpy.ndarray, shape (n, 2)
        The points as floats, (lat, lon) degrees, unchanged.

    Raises
    ------
    InvalidPointError
        Fewer than two points, a point that is not a finite (lat, lon) pair with ``|lat| <= 90``,
        or two consecutive points closer than :data:`MIN_LEG_M`.
    """
    try:
        pts = np.asarray(points, dtype=float)
    except (TypeError, ValueError):
        raise InvalidPointError(f"route points must be (lat, lon) pairs in degrees, got {points!r}") from None
    if pts.ndim != 2 or pts.shape[1] != 2 or pts.shape[0] < 2:
        raise InvalidPointError(f"a route needs a start and a goal, each a (lat, lon) pair, got {points!r}")
    labels = ["the start", *(f"via point {k}" for k in range(1, len(pts) - 1)), "the goal"]
    for label, (lat, lon) in zip(labels, pts):
        if not (np.isfinite(lat) and np.isfinite(lon) and abs(lat) <= 90.0):
            raise InvalidPointError(f"{label} ({lat:g}, {lon:g}) is not a position: latitude within -90..90, both finite")
    close = np.flatnonzero(_leg_lengths(pts) < MIN_LEG_M)
    if close.size:
        k = int(close[0])
        raise InvalidPointError(f"{labels[k + 1]} is the same position as {labels[k]}: "
                                f"consecutive route points must be at least {MIN_LEG_M:g} m apart")
    return pts


def coarse_roadmap(
    wind: Any,
    points: Sequence[tuple[float, float]],
    *,
    nodes: int,
    detour: float,
    seed: int,
    obstacles: Obstacles | None,
    land_margin_m: float,
    time: Any,
    land: LandMask | str | None = "globe",
    progress: Callable[[str, int, int], None] | None = None,
) -> CoarseRoadmap:
    """The coarse stage: ``nodes`` nodes in the ellipses round the legs (see the module notes).

    ``land`` is a :class:`LandMask`, ``"globe"`` (global-land-mask over the region) or None;
    ``time`` the forecast time the route points are checked at.
    """
    if isinstance(nodes, bool) or int(nodes) != nodes or not 1 <= nodes <= MAX_NODES:
        raise ArgumentError(f"nodes must be a whole number from 1 to {MAX_NODES}, got {nodes!r}")
    if isinstance(seed, bool) or int(seed) != seed or seed < 0:
        raise ArgumentError(f"seed must be a whole number >= 0, got {seed!r}")
    t0 = _time.perf_counter()
    pts = check_points(points)
    region = passage_region(pts[:, 0], pts[:, 1], detour, MIN_SLACK_M)
    # the density follows ``nodes``; the radius follows the passage (the same for any nodes >= 1200)
    spacing = math.sqrt(region.area_m2(np.random.default_rng(seed)) / nodes)
    radius = spacing * math.sqrt(links_per_node(COARSE_NEIGHBOURS, nodes) / math.pi)
    if land == "globe":
        land = LandMask.from_globe(*region_bounds(region, float(wind.lon[0]), wind), margin_m=land_margin_m)
    roadmap = build_roadmap(pts, wind=wind, region=region, radius_m=radius, spacing_m=spacing,
                            seed=seed, obstacles=obstacles, land=land, land_margin_m=land_margin_m, time=time,
                            progress=progress)
    return CoarseRoadmap(roadmap, land, float(_leg_lengths(pts).sum()), int(nodes), _time.perf_counter() - t0)


def corridor_stages(
    coarse: CoarseRoadmap,
    wind: Any,
    polar: Any,
    points: Sequence[tuple[float, float]],
    depart_s: float,
    *,
    seed: int,
    obstacles: Obstacles | None,
    land_margin_m: float,
    tack_time_s: float,
    gybe_time_s: float,
    conditions: SailingConditions | None = None,
    progress: Callable[[str, int, int], None] | None = None,
) -> PassageRoute:
    """Search the coarse roadmap, then each corridor round the route found (see the module notes).

    Raises
    ------
    NoRouteError
        From the coarse roadmap's search (the corridors keep the route before them).
    """
    pts = np.asarray(points, dtype=float)
    labels = point_labels(len(pts))
    time = np.datetime64(int(depart_s), "s")

    def search(roadmap: Roadmap) -> tuple[Route, float]:
        t0 = _time.perf_counter()
        if progress is not None:
            progress("search", 0, 1)
        names = roadmap.graph.names
        route = fastest_route(roadmap.graph, wind, polar, depart_s, [names[k] for k in labels],
                              tack_time_s, gybe_time_s, conditions=conditions)
        return route, _time.perf_counter() - t0

    roadmap = coarse.roadmap
    route, search_s = search(roadmap)
    stages = [_stage(roadmap, route, coarse.seconds, search_s)]
    radius = roadmap.stats.radius_m
    while radius > fine_radius_m(wind, coarse.passage_m):
        t0 = _time.perf_counter()
        region = corridor_region(route.lat, route.lon, CORRIDOR_WIDTH * radius)
        radius /= 2.0
        roadmap = build_roadmap(pts, wind=wind, region=region, radius_m=radius,
                                spacing_m=radius * math.sqrt(math.pi / links_per_node(CORRIDOR_NEIGHBOURS, coarse.nodes)),
                                seed=seed,
                                obstacles=obstacles, land=coarse.land, land_margin_m=land_margin_m, time=time,
                                keep=(route.lat, route.lon), progress=progress)
        roadmap_s = _time.perf_counter() - t0
        route, search_s = search(roadmap)
        stages.append(_stage(roadmap, route, roadmap_s, search_s))
    for k, st in enumerate(stages):
        _LOG.info("stage %d (%s): %d nodes, %d edges, links <= %.1f km: %.3f h", k, st.region, st.nodes, st.edges,
                  st.radius_m / 1e3, st.duration_s / 3600)
    return PassageRoute(route, roadmap, tuple(stages))


def route_passage(
    wind: Any,
    polar: Any,
    points: Sequence[tuple[float, float]],
    depart_s: float,
    *,
    nodes: int,
    seed: int,
    obstacles: Obstacles | None,
    land_margin_m: float,
    tack_time_s: float,
    gybe_time_s: float,
    conditions: SailingConditions | None = None,
    progress: Callable[[str, int, int], None] | None = None,
) -> PassageRoute:
    """The least-time graph route of a passage: :func:`coarse_roadmap`, then :func:`corridor_stages`.

    Parameters are those of :func:`~sailopt.routing.planner.plan_route` (``depart_s`` in seconds
    since 1970). The coarse roadmap is built again with the next detour of :data:`DETOURS` while
    its search fails for a reason that :func:`widens`.

    Raises
    ------
    sailopt.errors.ArgumentError
        ``nodes`` not from 1 to :data:`~sailopt.routing.defaults.MAX_NODES`, or a negative ``seed``.
    sailopt.routing.roadmap.InvalidPointError
        A route point is not a position, is on land, inside an obstacle or outside the forecast
        area, or is the same as the point before it.
    NoRouteError
        No route exists, even with the largest detour of :data:`DETOURS`.
    """
    time = np.datetime64(int(depart_s), "s")

    def attempt(detour: float) -> PassageRoute:
        coarse = coarse_roadmap(wind, points, nodes=nodes, detour=detour, seed=seed, obstacles=obstacles,
                                land_margin_m=land_margin_m, time=time, progress=progress)
        return corridor_stages(coarse, wind, polar, points, depart_s, seed=seed, obstacles=obstacles,
                               land_margin_m=land_margin_m, tack_time_s=tack_time_s, gybe_time_s=gybe_time_s,
                               conditions=conditions, progress=progress)

    for detour in DETOURS[:-1]:
        try:
            return attempt(detour)
        except NoRouteError as error:
            if not widens(error):
                raise
            _LOG.warning("no route with paths up to %.1f x each leg; widening the roadmap's region", 1 + detour)
    return attempt(DETOURS[-1])


def _stage(roadmap: Roadmap, route: Route, roadmap_s: float, search_s: float) -> StageStats:
    s = roadmap.stats
    return StageStats(s.region, s.n_nodes, s.n_edges, s.spacing_m, s.radius_m, route.duration_s, roadmap_s, search_s,
                      s.timings_s["ompl"])


def _leg_lengths(pts: np.ndarray) -> np.ndarray:
    from sailopt.geo import distance_m

    return distance_m(pts[:-1, 0], pts[:-1, 1], pts[1:, 0], pts[1:, 1])
