"""Least-time route search on a directed roadmap: the paper's adjusted, time-dependent Dijkstra (§II-A).

Cost model (shared with :func:`sailopt.routing.evaluate.evaluate_path`)
------------------------------------------------------------------------
* A segment (directed edge) is sailed with :func:`sailopt.routing.kernels.sail_leg`, the one
  route physics: on its great circle, in pieces of at most the wind grid's resolution and a
  few minutes (:func:`~sailopt.routing.kernels.piece_limits`), each timed with the wind where
  and when the boat sails it. A segment with a piece in the no-go zone or a calm at that time,
  or a piece outside the forecast's span or grid, cannot be used (infinite cost).
* Between consecutive segments the paper's ``t(seg_{i-1}, seg_i) = f`` is added at the node
  joining them, before the second segment. Every piece is labelled by its wind side (sign of
  the TWA: starboard or port) and by upwind (``|TWA| < 90°``) or downwind, so ``f`` depends on
  the label of the first segment's last piece and the second one's start only: same side,
  nothing; side change with both upwind, a tack (the bow crosses the wind); both downwind, a
  gybe (the stern crosses); one upwind and one downwind, the boat may turn either way, so
  ``f = min(tack, gybe)``. There is no manoeuvre before the first segment. At a via point the
  boat sails on: the manoeuvre rule applies across it.
* Lengths are recomputed from the node positions with the evaluator's own kernel, so a found
  route's duration equals ``evaluate_path`` of its nodes to the last bit; ``Graph.length_m`` and
  ``bearing_rad`` are not read.

Algorithm
---------
Label-setting Dijkstra on the earliest arrival time over the states (node, label): 4 per node,
so memory is O(n + m), goal-directed as A* (states settled by arrival plus the great-circle
distance to the leg's target at the highest boat speed the forecast allows, a consistent
bound: the result is Dijkstra's, with fewer states settled). From a settled state (node ``u``, label ``l``) reached at ``t``, an edge
``e`` reaches ``(v, l_e)`` at
``sail_leg(e, t, l)``, with the label of the edge's last piece. This is exact under the FIFO
assumption — leaving a state later never arrives earlier — which a steady wind (any spatial
variation) satisfies exactly and a changing wind need not (a boat that waits for a shift can
arrive first); docs/route-physics.md measures how often it fails on real forecasts and what
waiting would gain. The inner loop
is compiled with numba over CSR arrays with an indexed binary heap (decrease-key), times in
float64 seconds since 1970.

Multi-leg routes (start -> via ... -> goal): leg ``k + 1`` starts from *all* labels reached at
waypoint ``k`` with their arrival times (a multi-source search), so the combined route is
optimal over the labels, not greedy per leg. Intermediate legs run until the 4 labels of their
target are settled (or nothing is left); the last leg stops at the first settled goal label.
"""

from __future__ import annotations

import dataclasses
import itertools
import logging
import time as _time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from sailopt.errors import ArgumentError, NoRouteError
from sailopt.geo import distance_m
from sailopt.routing import kernels
from sailopt.routing.conditions import LIMIT_FIELDS
from sailopt.routing.defaults import DEFAULT_GYBE_TIME_S, DEFAULT_TACK_TIME_S
from sailopt.routing.evaluate import check_manoeuvre_times, epoch_seconds, evaluate_path
from sailopt.routing.route import Route
from sailopt.timeutil import format_utc
from sailopt.units import NAUTICAL_MILE_M

if TYPE_CHECKING:
    from sailopt.boat import Polar
    from sailopt.routing.conditions import SailingConditions
    from sailopt.routing.graph import Graph
    from sailopt.weather import WindField

logger = logging.getLogger(__name__)

_N = kernels.N_LABELS


@dataclass(frozen=True)
class SearchStats:
    """Counters of one leg of the search.

    Attributes
    ----------
    settled : int
        States (node, label) settled.
    out_of_time, out_of_area, no_go, calm : int
        Edge relaxations rejected because a piece of the segment would be sailed outside the
        forecast span or its grid, in the no-go zone, or with too little wind.
    no_headway, no_current, current_time : int
        Rejected because a current is too strong against the segment, the currents have no data
        there, or the currents' time span does not cover it.
    max_tws_kn, max_gust_kn, max_wave_m, max_lat, min_lat : int
        Rejected by each hard limit (named as the :class:`~sailopt.routing.conditions.SailingConditions` field).
    """

    settled: int
    out_of_time: int
    out_of_area: int
    no_go: int
    calm: int
    no_headway: int = 0
    no_current: int = 0
    current_time: int = 0
    max_tws_kn: int = 0
    max_gust_kn: int = 0
    max_wave_m: int = 0
    max_lat: int = 0
    min_lat: int = 0

    def limits(self) -> dict[str, int]:
        """Rejections by each hard limit that rejected any, most first.

        Returns
        -------
        dict of str to int
            Limit field name to the number of rejected edge relaxations.
        """
        counts = {name: getattr(self, name) for name in LIMIT_FIELDS if getattr(self, name)}
        return dict(sorted(counts.items(), key=lambda item: -item[1]))


def fastest_route(
    graph: Graph,
    wind: WindField,
    polar: Polar,
    depart: Any,
    waypoints: Sequence[int],
    tack_time_s: float = DEFAULT_TACK_TIME_S,
    gybe_time_s: float = DEFAULT_GYBE_TIME_S,
    *,
    conditions: SailingConditions | None = None,
) -> Route:
    """Least-time route through the roadmap from ``waypoints[0]`` via the inner ones to ``waypoints[-1]``.

    Parameters
    ----------
    graph : sailopt.routing.graph.Graph
        Directed roadmap (CSR).
    wind : sailopt.weather.WindField
        Forecast.
    polar : sailopt.boat.Polar
        Boat polar.
    depart : numpy.datetime64, str or float
        Departure time (UTC; ISO 8601 text or seconds since 1970-01-01T00:00Z).
    waypoints : sequence of int
        Graph nodes: start, via points in order, goal (at least 2; consecutive ones distinct).
    tack_time_s, gybe_time_s : float
        Time lost per tack and per gybe, s.
    conditions : SailingConditions, optional
        Currents, hard limits, efficiency and motoring (default: still water, none of them).

    Returns
    -------
    Route
        Evaluated with :func:`~sailopt.routing.evaluate.evaluate_path` along the found nodes;
        ``node_index`` holds the nodes, ``search_duration_s`` the search's own cost and
        ``timings`` the wall-clock seconds of ``prepare_s`` (edge geometry), ``search_s`` (all
        legs), ``evaluate_s`` and ``total_s``.

    Raises
    ------
    NoRouteError
        A waypoint cannot be reached. Attributes: ``reason`` (``"target enclosed"`` when no
        sequence of edges leads to it whatever the wind; else ``"blocked by max_tws_kn, ..."``
        naming the hard limits that rejected segments, ``"current too strong"``, ``"outside the
        currents' data"``, ``"forecast too short"``, ``"no wind"``, ``"outside forecast area"`` or
        ``"no sailable sequence"``), ``leg``, ``target_node``,
        ``closest_node``, ``closest_lat``, ``closest_lon``, ``closest_time`` (the settled node
        nearest the target and when it was reached), ``closest_distance_m`` and ``stats``.
    sailopt.errors.ArgumentError
        Malformed waypoints or manoeuvre times (a ``ValueError``).
    """
    t_begin = _time.perf_counter()
    tack_s, gybe_s = check_manoeuvre_times(tack_time_s, gybe_time_s)
    nodes = _check_waypoints(waypoints, graph.n_nodes)
    t0 = epoch_seconds(depart)
    env = kernels.sailing_env(wind, polar, conditions)
    lat = np.ascontiguousarray(graph.lat, dtype=np.float64)
    lon = np.ascontiguousarray(graph.lon, dtype=np.float64)
    indptr = np.ascontiguousarray(graph.indptr, dtype=np.int64)
    dst = np.ascontiguousarray(graph.dst, dtype=np.int32)
    xyz = kernels.node_vectors(lat, lon)
    geometry = (xyz, kernels.edge_lengths(xyz, indptr, dst), *kernels.piece_limits(wind))
    bound = kernels.speed_bound_ms(wind, polar, conditions)
    t_prepared = _time.perf_counter()

    legs = []
    sources = (np.array([nodes[0]], np.int64), np.array([-1], np.int64), np.array([t0]))
    for leg, target in enumerate(nodes[1:]):
        last = leg == len(nodes) - 2
        dist, pred, counts = kernels.dijkstra_leg(
            indptr, dst, *geometry, env, tack_s, gybe_s, *sources, target, not last, bound
        )
        stats = SearchStats(*(int(c) for c in counts))
        reached = dist[target * _N : (target + 1) * _N]
        logger.debug("leg %d to node %d: %s; labels reached %s", leg, target, stats, np.isfinite(reached))
        if not np.any(np.isfinite(reached)):
            enclosed = not _linked(indptr, dst, sources[0], target)
            raise _no_route(lat, lon, dist, sources, leg, target, stats, enclosed)
        legs.append((sources, pred))
        labels = np.flatnonzero(np.isfinite(reached))
        sources = (np.full(labels.size, target, np.int64), labels.astype(np.int64), reached[labels])
    t_searched = _time.perf_counter()

    final = int(np.argmin(reached))
    path, via = _reconstruct(legs, nodes[-1] * _N + final)
    search_duration = float(reached[final]) - t0
    route = evaluate_path(lat[path], lon[path], wind, polar, t0, tack_s, gybe_s, via_index=via, conditions=conditions)
    t_end = _time.perf_counter()
    if abs(route.duration_s - search_duration) > 1e-6:
        logger.warning(
            "search cost %.9f s and evaluated duration %.9f s disagree", search_duration, route.duration_s
        )
    timings = {
        "prepare_s": t_prepared - t_begin,
        "search_s": t_searched - t_prepared,
        "evaluate_s": t_end - t_searched,
        "total_s": t_end - t_begin,
    }
    logger.info(
        "route over %d nodes / %d edges: %.1f h, %d tacks, %d gybes; search %.3f s",
        graph.n_nodes, graph.n_edges, route.duration_s / 3600, route.tacks, route.gybes, timings["search_s"],
    )
    return dataclasses.replace(route, node_index=path, search_duration_s=search_duration, timings=timings)


def _check_waypoints(waypoints: Sequence[int], n_nodes: int) -> list[int]:
    nodes = [int(w) for w in waypoints]
    if len(nodes) < 2:
        raise ArgumentError(f"need at least a start and a goal node, got {nodes}")
    bad = [w for w in nodes if not 0 <= w < n_nodes]
    if bad:
        raise ArgumentError(f"waypoint nodes {bad} are not in the graph (0..{n_nodes - 1})")
    for a, b in itertools.pairwise(nodes):
        if a == b:
            raise ArgumentError(f"consecutive waypoints are the same node {a}")
    return nodes


def _reconstruct(legs: list, state: int) -> tuple[np.ndarray, tuple[int, ...]]:
    """Walk the predecessor chains back from the goal state; returns the nodes and via-point indices."""
    backwards: list[int] = []
    via_back: list[int] = []
    for (src_node, src_label, _), pred in reversed(legs):
        while True:
            p = int(pred[state])
            if p >= 0:
                backwards.append(state // _N)
                state = p
                continue
            q = -1 - p
            if src_label[q] < 0:
                backwards.extend((state // _N, int(src_node[q])))
            else:
                via_back.append(len(backwards))
            break
    n = len(backwards)
    return np.array(backwards[::-1], dtype=np.int64), tuple(n - 1 - i for i in reversed(via_back))


def _lon180(lon: float) -> float:
    """Longitude in [-180, 180) for messages (the graph keeps the forecast's convention)."""
    return (float(lon) + 180.0) % 360.0 - 180.0


def _linked(indptr: np.ndarray, dst: np.ndarray, sources: np.ndarray, target: int) -> bool:
    """Whether any sequence of graph edges, whatever the wind, leads from a source node to ``target``."""
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import breadth_first_order

    n = indptr.size - 1
    edges = csr_matrix((np.ones(dst.size, dtype=np.int8), dst, indptr), shape=(n, n))
    return any(target in breadth_first_order(edges, int(s), directed=True, return_predecessors=False)
               for s in np.unique(sources))


def _no_route(lat, lon, dist, sources, leg, target, stats: SearchStats, enclosed: bool) -> NoRouteError:
    best = dist.reshape(-1, _N).min(axis=1)
    reached = np.flatnonzero(np.isfinite(best))
    # sources first: a source node re-reached later by a loop keeps its departure time
    cand = np.concatenate([sources[0], reached])
    when = np.concatenate([sources[2], best[reached]])
    gap = distance_m(lat[cand], lon[cand], lat[target], lon[target])
    i = int(np.argmin(gap))
    limits = stats.limits()
    if enclosed:
        reason = "target enclosed"
        detail = "no sequence of roadmap edges leads to it, whatever the wind"
    elif limits:
        reason = "blocked by " + ", ".join(limits)
        detail = "segments rejected by the limits: " + ", ".join(f"{name} {n}" for name, n in limits.items())
    elif stats.no_headway:
        reason = "current too strong"
        detail = f"{stats.no_headway} segments meet a current too strong to make way against"
    elif stats.current_time or stats.no_current:
        reason = "outside the currents' data"
        detail = (f"{stats.no_current} segments need currents where the file has none, {stats.current_time} "
                  "lie outside its time span")
    elif stats.out_of_time:
        reason = "forecast too short"
        detail = f"{stats.out_of_time} segments would start after the forecast ends"
    elif stats.calm:
        reason = "no wind"
        detail = f"{stats.calm} segments have too little wind to sail"
    elif stats.out_of_area:
        reason = "outside forecast area"
        detail = f"{stats.out_of_area} segments leave the forecast's grid"
    else:
        reason = "no sailable sequence"
        detail = "the roadmap's edges that lead to it cannot be sailed in this wind"
    closest_time = np.datetime64(round(float(when[i])), "s")
    err = NoRouteError(
        f"no route to waypoint {leg + 1} (node {target} at {lat[target]:.4f}, {_lon180(lon[target]):.4f}): {reason} "
        f"({detail}; {stats.no_go} segments in the no-go zone). Closest point reached: node {int(cand[i])} at "
        f"{lat[cand[i]]:.4f}, {_lon180(lon[cand[i]]):.4f}, {gap[i] / NAUTICAL_MILE_M:.1f} nm from the target, "
        f"at {format_utc(closest_time)}"
    )
    err.reason = reason
    err.leg = leg
    err.target_node = int(target)
    err.closest_node = int(cand[i])
    err.closest_lat = float(lat[cand[i]])
    err.closest_lon = float(lon[cand[i]])
    err.closest_time = closest_time
    err.closest_distance_m = float(gap[i])
    err.stats = stats
    return err
