"""The PRM roadmap of the paper's §II-A: biased sea samples grown by OMPL, densely linked in numpy.

:func:`build_roadmap` turns the route points (start, via points, goal), a forecast and a polar
into a :class:`~sailopt.routing.graph.Graph`:

1. the route points are validated (sea, outside obstacles, inside the forecast);
2. OMPL's PRM grows ``nodes`` milestones from a biased sampler (uniform over the box, near
   coasts and obstacles, and in the corridor along the legs), with the sailing-time objective
   (the search's segment rule at the reference time) weighing its edges;
3. every pair of nodes closer than ``max_edge_m`` (by default the wind grid resolution — the
   paper: "segment length should be not higher than wind grid resolution") becomes a candidate
   edge, found with a KD-tree on unit vectors (chord length is monotonic in great-circle length,
   so the query is exact);
4. candidates touching land (every land-raster cell the segment passes through) or meeting an obstacle are
   rejected, vectorised in chunks.

PRM's own k-nearest edges are not used as graph edges: every valid one no longer than
``max_edge_m`` is in the dense set already, and longer ones break the paper's length bound.
"""

from __future__ import annotations

import logging
import math
import time as _time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from scipy.spatial import cKDTree

from sailopt.errors import NoRouteError, SailoptError
from sailopt.geo import (
    EARTH_RADIUS_M,
    LocalProjection,
    distance_m,
)
from sailopt.routing import kernels
from sailopt.routing.evaluate import epoch_seconds
from sailopt.routing.graph import Graph
from sailopt.routing.land import M_PER_DEG_LAT, LandMask
from sailopt.routing.obstacles import Obstacles

_LOG = logging.getLogger(__name__)

Progress = Callable[[str, int, int], None]
"""``progress(stage, done, total)``; stages ``"land"``, ``"sample"``, ``"pairs"``, ``"check"``, ``"graph"``."""

_EDGE_CHUNK = 500_000
"""Candidate edges checked against land and obstacles per chunk."""

_LOW_DEGREE = 6.0
"""Mean degree below which the roadmap is reported as too sparse."""


class InvalidPointError(SailoptError, ValueError):
    """A route point is on land, inside an obstacle or outside the forecast; the message names it."""


@dataclass(frozen=True)
class SamplingBias:
    """Mixture weights and spreads of the roadmap sampler.

    Parameters
    ----------
    uniform : float
        Weight of uniform samples over the box.
    coast : float
        Weight of samples near coasts and obstacles (an anchor on a coast cell or obstacle
        boundary plus a Gaussian offset); moved to ``uniform`` when there is none.
    corridor : float
        Weight of samples near the legs between consecutive route points.
    coast_sigma_frac : float
        Standard deviation of the offset around a coast/obstacle anchor, as a fraction of
        ``max_edge_m``.
    corridor_sigma_frac : float
        Standard deviation of the lateral offset from a leg, as a fraction of the leg length
        (at least ``max_edge_m``).
    """

    uniform: float = 0.5
    coast: float = 0.3
    corridor: float = 0.2
    coast_sigma_frac: float = 0.25
    corridor_sigma_frac: float = 0.15

    def __post_init__(self) -> None:
        weights = (self.uniform, self.coast, self.corridor)
        if any(not (math.isfinite(w) and w >= 0) for w in weights) or sum(weights) <= 0:
            raise ValueError(f"sampling weights must be >= 0 with a positive sum, got {weights}")
        if not (self.coast_sigma_frac > 0 and self.corridor_sigma_frac > 0):
            raise ValueError("sampling spreads must be positive")


@dataclass(frozen=True)
class RoadmapStats:
    """Sizes and timings of a roadmap build.

    Attributes
    ----------
    n_nodes : int
        Nodes in the graph (sampled nodes plus route points).
    n_sampled : int
        Nodes grown by OMPL.
    n_edges : int
        Undirected edges kept (the graph holds twice as many directed edges).
    n_candidates : int
        Node pairs within ``max_edge_m``.
    n_rejected_land : int
        Candidates touching land.
    n_rejected_obstacles : int
        Candidates (not on land) meeting an obstacle.
    n_ompl_edges : int
        Edges of OMPL's own PRM roadmap (not used as graph edges).
    mean_degree : float
        Mean number of neighbours per node.
    n_isolated : int
        Nodes without any edge.
    max_edge_m : float
        Longest allowed edge, m.
    bounds : tuple of float
        ``(lat_min, lat_max, lon_min, lon_max)`` of the sampling box, degrees (forecast convention).
    timings_s : dict of str to float
        Wall time of each stage, s, and ``"total"``.
    """

    n_nodes: int
    n_sampled: int
    n_edges: int
    n_candidates: int
    n_rejected_land: int
    n_rejected_obstacles: int
    n_ompl_edges: int
    mean_degree: float
    n_isolated: int
    max_edge_m: float
    bounds: tuple[float, float, float, float]
    timings_s: dict[str, float] = field(default_factory=dict)


@dataclass(frozen=True, eq=False)
class Roadmap:
    """A roadmap graph and how it was built.

    Attributes
    ----------
    graph : Graph
        Directed graph; ``graph.names`` maps ``"start"``, ``"via1"``..., ``"goal"`` to nodes.
    stats : RoadmapStats
    """

    graph: Graph
    stats: RoadmapStats


def point_labels(n_points: int) -> list[str]:
    """Graph names of route points: ``["start", "via1", ..., "goal"]``."""
    return ["start", *(f"via{k}" for k in range(1, n_points - 1)), "goal"]


def _label_text(label: str) -> str:
    return f"via {label[3:]}" if label.startswith("via") else label


def default_max_edge_m(resolution_deg: float) -> float:
    """The paper's edge-length bound: the wind grid resolution along a meridian, m (1° = 111.2 km)."""
    return float(resolution_deg) * M_PER_DEG_LAT


def _unit_vectors(lat: np.ndarray, lon: np.ndarray) -> np.ndarray:
    phi, lmb = np.radians(lat), np.radians(lon)
    return np.stack([np.cos(phi) * np.cos(lmb), np.cos(phi) * np.sin(lmb), np.sin(phi)], axis=1)


class _Domain:
    """The navigable area: box, land, obstacles and forecast, with vectorised and scalar tests."""

    def __init__(self, box: tuple[float, float, float, float], land: LandMask | None,
                 obstacles: Obstacles | None, wind: Any, time: Any) -> None:
        self.box = box
        self.land = land
        self.obstacles = obstacles if obstacles is not None and len(obstacles) else None
        self.wind = wind
        self.time = time
        lat_min, lat_max, lon_min, lon_max = box
        self.proj = LocalProjection(0.5 * (lat_min + lat_max), 0.5 * (lon_min + lon_max))

    def valid(self, lat: np.ndarray, lon: np.ndarray) -> np.ndarray:
        lat_min, lat_max, lon_min, lon_max = self.box
        ok = (lat >= lat_min) & (lat <= lat_max) & (lon >= lon_min) & (lon <= lon_max)
        ok &= self.wind.contains(self.time, lat, lon)
        if self.land is not None:
            ok &= ~self.land.is_land(lat, lon)
        if self.obstacles is not None:
            ok &= ~self.obstacles.contains(lat, lon)
        return ok

    def scalar_valid(self) -> Callable[[float, float], bool]:
        """``is_valid(x, y)`` on plain floats for OMPL's motion checks (box, land raster, obstacles)."""
        lat0, lon0 = self.proj.lat0_deg, self.proj.lon0_deg
        ky = math.radians(1.0) * EARTH_RADIUS_M
        kx = ky * math.cos(math.radians(lat0))
        lat_min, lat_max, lon_min, lon_max = self.box
        land = self.land
        if land is not None:
            raster = land.blocked_bytes()
            n_rows, n_cols = land.land.shape
            la0, lo0, step = land.lat0_deg, land.lon0_deg, land.step_deg
        obstacles = self.obstacles

        def is_valid(x: float, y: float) -> bool:
            lat = lat0 + y / ky
            lon = lon0 + x / kx
            if not (lat_min <= lat <= lat_max and lon_min <= lon <= lon_max):
                return False
            if land is not None:
                row = int((lat - la0) // step)
                col = int(((lon - lo0) % 360.0) // step)
                if not (0 <= row < n_rows and 0 <= col < n_cols) or raster[row * n_cols + col]:
                    return False
            return obstacles is None or not bool(obstacles.contains(lat, lon))

        return is_valid


def _forecast_lon(lon: np.ndarray, ref: float, lon0: float) -> np.ndarray:
    """Longitudes unwrapped around ``ref`` and shifted so ``ref`` lies in [lon0, lon0 + 360)."""
    ref_f = lon0 + (ref - lon0) % 360.0
    return ref_f + (np.mod(np.asarray(lon, dtype=float) - ref + 180.0, 360.0) - 180.0)


def _make_draw(domain: _Domain, points_lat: np.ndarray, points_lon: np.ndarray, bias: SamplingBias,
               max_edge_m: float, seed: int) -> Callable[[int], tuple[np.ndarray, np.ndarray]]:
    """The biased, deterministic batch sampler ``draw(n) -> (x, y)`` of valid states (m)."""
    rng = np.random.default_rng(seed)
    proj = domain.proj
    lat_min, lat_max, lon_min, lon_max = domain.box
    anchors_lat, anchors_lon = [np.empty(0)], [np.empty(0)]
    if domain.land is not None:
        la, lo = domain.land.coast_points(lat_min, lat_max, lon_min, lon_max)
        anchors_lat.append(la)
        anchors_lon.append(lo)
    if domain.obstacles is not None:
        la, lo = domain.obstacles.boundary_points(step_m=1000.0)
        anchors_lat.append(la)
        anchors_lon.append(lo)
    ax, ay = proj.forward(np.concatenate(anchors_lat), np.concatenate(anchors_lon))
    px, py = proj.forward(points_lat, points_lon)
    leg_len = np.hypot(np.diff(px), np.diff(py))
    weights = np.array([bias.uniform, bias.coast if ax.size else 0.0, bias.corridor if leg_len.sum() > 0 else 0.0])
    weights = weights / weights.sum() if weights.sum() > 0 else np.array([1.0, 0.0, 0.0])
    bx, by = proj.forward(np.array([lat_min, lat_max, lat_min, lat_max]), np.array([lon_min, lon_min, lon_max, lon_max]))
    x_lo, x_hi, y_lo, y_hi = bx.min(), bx.max(), by.min(), by.max()
    coast_sigma = bias.coast_sigma_frac * max_edge_m
    leg_p = leg_len / leg_len.sum() if leg_len.sum() > 0 else None

    def candidates(n: int) -> tuple[np.ndarray, np.ndarray]:
        kind = rng.choice(3, size=n, p=weights)
        x = rng.uniform(x_lo, x_hi, n)
        y = rng.uniform(y_lo, y_hi, n)
        near = np.flatnonzero(kind == 1)
        if near.size:
            k = rng.integers(0, ax.size, near.size)
            x[near] = ax[k] + rng.normal(0.0, coast_sigma, near.size)
            y[near] = ay[k] + rng.normal(0.0, coast_sigma, near.size)
        lane = np.flatnonzero(kind == 2)
        if lane.size:
            leg = rng.choice(leg_len.size, size=lane.size, p=leg_p)
            t = rng.uniform(0.0, 1.0, lane.size)
            ux, uy = (px[leg + 1] - px[leg]) / leg_len[leg], (py[leg + 1] - py[leg]) / leg_len[leg]
            off = rng.normal(0.0, 1.0, lane.size) * np.maximum(bias.corridor_sigma_frac * leg_len[leg], max_edge_m)
            x[lane] = px[leg] + t * (px[leg + 1] - px[leg]) - uy * off
            y[lane] = py[leg] + t * (py[leg + 1] - py[leg]) + ux * off
        return x, y

    def draw(n: int) -> tuple[np.ndarray, np.ndarray]:
        xs, ys, have, tried = [], [], 0, 0
        while have < n:
            batch = max(1024, 2 * (n - have))
            x, y = candidates(batch)
            lat, lon = proj.inverse(x, y)
            ok = domain.valid(lat, lon)
            xs.append(x[ok])
            ys.append(y[ok])
            have += int(ok.sum())
            tried += batch
            if tried > 200 * n + 100_000 and have < 0.01 * tried:
                raise NoRouteError(f"the sampling box {domain.box} is almost all land or obstacles "
                                   f"({have} valid of {tried} samples)")
        return np.concatenate(xs)[:n], np.concatenate(ys)[:n]

    return draw


def _validate_points(labels: list[str], lat: np.ndarray, lon: np.ndarray, domain: _Domain) -> None:
    inside = domain.wind.contains(domain.time, lat, lon)
    on_land = domain.land.is_land(lat, lon) if domain.land is not None else np.zeros(lat.shape, bool)
    in_obs = domain.obstacles.contains(lat, lon) if domain.obstacles is not None else np.zeros(lat.shape, bool)
    for k, label in enumerate(labels):
        where = f"{_label_text(label)} ({lat[k]:.4f}, {((lon[k] + 180.0) % 360.0) - 180.0:.4f})"
        if not inside[k]:
            raise InvalidPointError(f"{where} is outside the forecast domain at {domain.time}")
        if on_land[k]:
            margin = domain.land.margin_m
            raise InvalidPointError(f"{where} is on land" + (f" or within {margin:g} m of it" if margin else ""))
        if in_obs[k]:
            raise InvalidPointError(f"{where} is inside an obstacle")


def build_roadmap(
    points: Sequence[tuple[float, float]],
    *,
    wind: Any,
    polar: Any,
    nodes: int = 3000,
    seed: int = 0,
    obstacles: Obstacles | None = None,
    land: LandMask | Literal["globe"] | None = "globe",
    land_margin_m: float = 0.0,
    margin_deg: float = 1.0,
    max_edge_m: float | None = None,
    time: Any = None,
    bias: SamplingBias | None = None,
    planner: Literal["PRM", "PRMstar"] = "PRM",
    ompl_objective: Literal["length", "time"] = "time",
    progress: Progress | None = None,
) -> Roadmap:
    """Build the routing roadmap for a passage through ``points``.

    Parameters
    ----------
    points : sequence of (lat, lon)
        Start, via points, goal, degrees (any longitude convention); at least two.
    wind : sailopt.weather.WindField
        Forecast; nodes are kept inside its grid, and its resolution bounds the edge length.
    polar : sailopt.boat.Polar
        Boat polar, for the sailing-time objective of OMPL's PRM.
    nodes : int
        Number of nodes sampled by OMPL (the route points come on top).
    seed : int
        Seed of the sampler; equal seeds give equal roadmaps.
    obstacles : Obstacles, optional
        Circles, lines and exclusion zones to avoid.
    land : LandMask, "globe" or None
        Land to avoid: a prepared mask, ``"globe"`` for global-land-mask over the box (with
        ``land_margin_m``), or None for open water.
    land_margin_m : float
        Safety margin from land, m (only with ``land="globe"``).
    margin_deg : float
        Margin around the route points' bounding box, degrees; the box is clipped to the forecast.
    max_edge_m : float, optional
        Longest edge, m; default the wind grid resolution along a meridian (0.25° → 27.8 km).
    time : np.datetime64, optional
        Reference time of the wind for the objective and the forecast check; default the first
        forecast time.
    bias : SamplingBias, optional
        Sampler mixture; default :class:`SamplingBias()`.
    planner : {"PRM", "PRMstar"}
        OMPL roadmap planner.
    ompl_objective : {"length", "time"}
        Objective PRM weighs its own edges with while the roadmap grows: the sailing time at the
        reference time by the search's own compiled segment rule (default; a Python callback
        of a few µs per PRM edge) or OMPL's path length. The nodes, and therefore the graph,
        are the same either way: PRM's edges are not kept.
    progress : callable, optional
        ``progress(stage, done, total)``.

    Returns
    -------
    Roadmap

    Raises
    ------
    InvalidPointError
        A route point is on land, inside an obstacle or outside the forecast.
    NoRouteError
        A route point has no edge (too few nodes for the area, or enclosed by land).
    """
    t_start = _time.perf_counter()
    timings: dict[str, float] = {}
    report: Progress = progress if progress is not None else (lambda stage, done, total: None)
    pts = np.asarray(points, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 2 or pts.shape[0] < 2 or not np.all(np.isfinite(pts)):
        raise ValueError("points must be a sequence of at least two finite (lat, lon) pairs")
    if nodes < 1:
        raise ValueError(f"nodes must be >= 1, got {nodes}")
    if not margin_deg >= 0:
        raise ValueError(f"margin_deg must be >= 0, got {margin_deg}")
    labels = point_labels(pts.shape[0])
    time_ref = wind.time[0] if time is None else np.datetime64(time, "ns")
    max_edge = default_max_edge_m(wind.resolution_deg) if max_edge_m is None else float(max_edge_m)
    if not max_edge > 0:
        raise ValueError(f"max_edge_m must be positive, got {max_edge_m}")
    bias = SamplingBias() if bias is None else bias
    if ompl_objective not in ("length", "time"):
        raise ValueError(f"ompl_objective must be 'length' or 'time', got {ompl_objective!r}")

    p_lat = pts[:, 0]
    p_lon = _forecast_lon(pts[:, 1], pts[0, 1], float(wind.lon[0]))
    box = (
        max(float(p_lat.min()) - margin_deg, float(wind.lat[0]), -89.0),
        min(float(p_lat.max()) + margin_deg, float(wind.lat[-1]), 89.0),
        float(p_lon.min()) - margin_deg,
        float(p_lon.max()) + margin_deg,
    )
    if not wind.is_global:
        box = (box[0], box[1], max(box[2], float(wind.lon[0])), min(box[3], float(wind.lon[-1])))

    report("land", 0, 1)
    t0 = _time.perf_counter()
    if isinstance(land, str):
        if land != "globe":
            raise ValueError(f"land must be a LandMask, 'globe' or None, got {land!r}")
        land = LandMask.from_globe(*box, margin_m=land_margin_m)
    domain = _Domain(box, land, obstacles, wind, time_ref)
    timings["land"] = _time.perf_counter() - t0
    report("land", 1, 1)
    _validate_points(labels, p_lat, p_lon, domain)

    from sailopt.routing.ompl_adapter import grow_roadmap

    t0 = _time.perf_counter()
    proj = domain.proj
    ky = math.radians(1.0) * EARTH_RADIUS_M
    kx = ky * math.cos(math.radians(proj.lat0_deg))

    w_args = kernels.wind_arrays(wind)
    p_args = kernels.polar_arrays(polar)
    t_ref = float(epoch_seconds(time_ref))
    pieces = kernels.piece_limits(wind)

    def motion_cost(x1: float, y1: float, x2: float, y2: float) -> float:
        # the search's own compiled leg physics, on plain floats
        return kernels.segment_time(t_ref, proj.lat0_deg + y1 / ky, proj.lon0_deg + x1 / kx,
                                    proj.lat0_deg + y2 / ky, proj.lon0_deg + x2 / kx, *pieces, *w_args, *p_args)

    bx, by = proj.forward(np.array(box[:2] * 2), np.array([box[2], box[2], box[3], box[3]]))
    ompl_map = grow_roadmap(
        bounds=(float(bx.min()), float(bx.max()), float(by.min()), float(by.max())),
        is_valid=domain.scalar_valid(),
        draw=_make_draw(domain, p_lat, p_lon, bias, max_edge, seed),
        nodes=nodes,
        motion_cost=motion_cost if ompl_objective == "time" else None,
        planner=planner,
        progress=report,
    )
    s_lat, s_lon = proj.inverse(ompl_map.x, ompl_map.y)
    lat = np.concatenate([s_lat, p_lat])
    lon = np.concatenate([s_lon, p_lon])
    n = lat.size
    timings["sample"] = _time.perf_counter() - t0

    report("pairs", 0, 1)
    t0 = _time.perf_counter()
    chord = 2.0 * math.sin(min(max_edge / (2.0 * EARTH_RADIUS_M), math.pi / 2))
    pairs = cKDTree(_unit_vectors(lat, lon)).query_pairs(chord * (1 + 1e-9), output_type="ndarray").astype(np.int64)
    i, j = pairs[:, 0], pairs[:, 1]
    short = distance_m(lat[i], lon[i], lat[j], lon[j]) <= max_edge
    i, j = i[short], j[short]
    timings["pairs"] = _time.perf_counter() - t0
    report("pairs", 1, 1)

    t0 = _time.perf_counter()
    keep = np.ones(i.size, dtype=bool)
    n_land = n_obs = 0
    for start in range(0, i.size, _EDGE_CHUNK):
        sl = slice(start, start + _EDGE_CHUNK)
        a, b = i[sl], j[sl]
        ok = np.ones(a.size, dtype=bool)
        if land is not None:
            ok &= ~land.segments_on_land(lat[a], lon[a], lat[b], lon[b])
            n_land += int((~ok).sum())
        if domain.obstacles is not None:
            idx = np.flatnonzero(ok)
            hit = domain.obstacles.segments_blocked(lat[a[idx]], lon[a[idx]], lat[b[idx]], lon[b[idx]])
            ok[idx[hit]] = False
            n_obs += int(hit.sum())
        keep[sl] = ok
        report("check", min(start + _EDGE_CHUNK, i.size), i.size)
    i, j = i[keep], j[keep]
    timings["check"] = _time.perf_counter() - t0

    t0 = _time.perf_counter()
    degree = np.bincount(np.concatenate([i, j]), minlength=n)
    names = {label: nodes + k for k, label in enumerate(labels)}
    for label, node in names.items():
        if degree[node] == 0:
            raise NoRouteError(
                f"{_label_text(label)} has no sea edge within {max_edge:.0f} m; "
                f"use more nodes or a longer max_edge_m"
            )
    graph = Graph.from_edges(lat, lon, np.concatenate([i, j]), np.concatenate([j, i]), names=names)
    timings["graph"] = _time.perf_counter() - t0
    report("graph", 1, 1)
    timings["total"] = _time.perf_counter() - t_start

    mean_degree = float(degree.mean())
    n_isolated = int((degree == 0).sum())
    log = _LOG.warning if mean_degree < _LOW_DEGREE or n_isolated > 0.01 * n else _LOG.info
    log("roadmap: %d nodes, %d edges, mean degree %.1f, %d isolated nodes (max edge %.0f m)%s",
        n, i.size, mean_degree, n_isolated, max_edge,
        "; too sparse for the area: use more nodes" if log is _LOG.warning else "")
    stats = RoadmapStats(
        n_nodes=n, n_sampled=nodes, n_edges=int(i.size), n_candidates=int(keep.size),
        n_rejected_land=n_land, n_rejected_obstacles=n_obs, n_ompl_edges=int(ompl_map.edges.shape[0]),
        mean_degree=mean_degree, n_isolated=n_isolated, max_edge_m=max_edge, bounds=box, timings_s=timings,
    )
    return Roadmap(graph, stats)
