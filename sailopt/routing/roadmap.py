"""One roadmap of the paper's §II-A: biased sea samples in a region, grown by OMPL, linked in numpy.

:func:`build_roadmap` turns the route points (start, via points, goal), a forecast and a
:class:`~sailopt.routing.region.Region` (ellipses round the legs, or a corridor round a route)
into a :class:`~sailopt.routing.graph.Graph`:

1. the route points are validated (sea, outside obstacles, inside the forecast);
2. nodes are sampled in the region at ``spacing_m`` (a Poisson sample of density
   ``1 / spacing_m**2``, uniform on the sphere, plus a share near coasts and obstacles), kept
   where they are at sea, outside obstacles and inside the forecast grid; OMPL's PRM holds them
   as its milestones, served by its valid-state sampler. PRM connects no neighbours itself
   (``setMaxNearestNeighbors(0)``): its motion checks would be Python callbacks on edges the
   numpy pass below builds anyway, so OMPL's role is the sampler and milestone store, and
   all of its work is used;
3. every node is linked to its nearest neighbours within ``radius_m`` (at most
   :data:`NEIGHBOUR_CAP` times as many as a uniform sample has there on average), found with a KD-tree on unit vectors (chord length is monotonic in
   great-circle length, so the query is exact); edges may be longer than the wind grid's
   resolution, because the one route physics (:func:`~sailopt.routing.kernels.sail_leg`) sails
   them in pieces no longer than it: the paper's bound is kept on the pieces;
4. candidates touching land (every land-raster cell the segment passes through) or meeting an
   obstacle are rejected, vectorised in chunks;
5. ``keep`` edges given by the caller (the previous stage's route) are added as they are.

:mod:`sailopt.routing.passage` chains roadmaps from coarse to fine along a passage.
"""

from __future__ import annotations

import logging
import math
import time as _time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from scipy.spatial import cKDTree

from sailopt.errors import ArgumentError, NoRouteError, SailoptError
from sailopt.geo import EARTH_RADIUS_M, LocalProjection, distance_m
from sailopt.routing.graph import Graph
from sailopt.routing.land import M_PER_DEG_LAT, LandMask
from sailopt.routing.obstacles import Obstacles
from sailopt.routing.region import Region, unit_vectors

if TYPE_CHECKING:
    from sailopt.weather import WindField

_LOG = logging.getLogger(__name__)

Progress = Callable[[str, int, int], None]
"""``progress(stage, done, total)``; stages ``"land"``, ``"sample"``, ``"pairs"``, ``"check"``, ``"graph"``."""

_EDGE_CHUNK = 500_000
"""Candidate edges checked against land and obstacles per chunk."""

NEIGHBOUR_CAP = 2.0
"""A node links to at most this × ``pi * radius**2 / spacing**2`` nearest neighbours (nodes packed
near coasts do not multiply the edges; more links can come from nodes that count it among theirs)."""

LAND_PIECE_M = 20_000.0
"""Longest straight piece an edge is cut into for the land and obstacle tests, m (over 20 km a
great circle and the straight lat/lon line between its ends differ by metres, far below a
land cell of ~0.9 km)."""

_BOX_SAMPLES = 20_000
"""Points sampled to find the region's lat/lon box."""

_MAX_BATCHES = 20
"""Poisson batches tried before a region is declared to hold no valid node."""


class InvalidPointError(SailoptError, ValueError):
    """A route point is on land, inside an obstacle or outside the forecast; the message names it."""


@dataclass(frozen=True)
class SamplingBias:
    """The share of roadmap nodes drawn near coasts and obstacles, and how near.

    Parameters
    ----------
    coast : float
        Nodes near coasts and obstacles (an anchor on a coast cell or obstacle boundary in the
        region plus a Gaussian offset), as a fraction of the region's uniform nodes.
    coast_sigma_frac : float
        Standard deviation of the offset around an anchor, as a fraction of the link radius.
    """

    coast: float = 0.3
    coast_sigma_frac: float = 0.25

    def __post_init__(self) -> None:
        if not (math.isfinite(self.coast) and self.coast >= 0):
            raise ArgumentError(f"the coast share must be >= 0, got {self.coast}")
        if not (math.isfinite(self.coast_sigma_frac) and self.coast_sigma_frac > 0):
            raise ArgumentError(f"the coast spread must be positive, got {self.coast_sigma_frac}")


@dataclass(frozen=True)
class RoadmapStats:
    """Sizes and timings of a roadmap build.

    Attributes
    ----------
    n_nodes : int
        Nodes in the graph (sampled nodes, kept nodes and route points).
    n_sampled : int
        Nodes sampled in the region (OMPL's milestones).
    n_edges : int
        Undirected edges (the graph holds twice as many directed edges).
    n_candidates : int
        Node pairs linked before the land and obstacle checks.
    n_rejected_land : int
        Candidates touching land.
    n_rejected_obstacles : int
        Candidates (not on land) meeting an obstacle.
    mean_degree : float
        Mean number of neighbours per node.
    n_isolated : int
        Nodes without any edge.
    spacing_m : float
        Mean node spacing of the uniform sample, m (its density is ``1 / spacing_m**2``).
    radius_m : float
        Longest link between sampled nodes, m.
    region : str
        ``"ellipse"`` (round the legs) or ``"capsule"`` (a corridor round a route).
    bounds : tuple of float
        ``(lat_min, lat_max, lon_min, lon_max)`` of the region, clipped to the forecast, degrees
        (forecast convention).
    timings_s : dict of str to float
        Wall time of each stage, s (``"ompl"``: PRM's growth, within ``"sample"``), and ``"total"``.
    """

    n_nodes: int
    n_sampled: int
    n_edges: int
    n_candidates: int
    n_rejected_land: int
    n_rejected_obstacles: int
    mean_degree: float
    n_isolated: int
    spacing_m: float
    radius_m: float
    region: str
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


def region_bounds(region: Region, lon0: float, wind: Any) -> tuple[float, float, float, float]:
    """The region's ``(lat_min, lat_max, lon_min, lon_max)``, degrees, in the forecast's longitude
    convention (``lon0``: its first longitude), clipped to the forecast grid."""
    lat, lon = region.sample(_BOX_SAMPLES / region.cap_area_m2, np.random.default_rng(0))
    lat = np.concatenate([lat, region.lat])
    lon = _forecast_lon(np.concatenate([lon, region.lon]), float(region.lon[0]), lon0)
    pad = region.size_m.max() / M_PER_DEG_LAT * 0.05
    box = [float(lat.min()) - pad, float(lat.max()) + pad, float(lon.min()) - pad, float(lon.max()) + pad]
    box[0], box[1] = max(box[0], float(wind.lat[0]), -89.0), min(box[1], float(wind.lat[-1]), 89.0)
    if not wind.is_global:
        box[2], box[3] = max(box[2], float(wind.lon[0])), min(box[3], float(wind.lon[-1]))
    return box[0], box[1], box[2], box[3]


class _NodeSampler:
    """Deterministic batches of valid nodes (x, y in m of the domain's projection) in a region.

    A batch is a Poisson sample of the region at density ``1 / spacing_m**2``, plus ``coast`` as
    many points round the coast and obstacle anchors inside the region, in random order, kept
    where valid (sea, outside obstacles, inside the forecast grid and the region). The first batch
    is the roadmap's node set; :meth:`draw` serves it in order, then further batches (OMPL may ask
    for a few more states than it keeps).
    """

    def __init__(self, domain: _Domain, region: Region, spacing_m: float, coast_sigma_m: float,
                 coast: float, seed: int) -> None:
        self._rng = np.random.default_rng(seed)
        self._domain, self._region, self._spacing_m = domain, region, spacing_m
        self._coast, self._sigma = coast, coast_sigma_m
        anchors_lat, anchors_lon = [np.empty(0)], [np.empty(0)]
        if domain.land is not None:
            la, lo = domain.land.coast_points(*domain.box)
            anchors_lat.append(la)
            anchors_lon.append(lo)
        if domain.obstacles is not None:
            la, lo = domain.obstacles.boundary_points(step_m=1000.0)
            anchors_lat.append(la)
            anchors_lon.append(lo)
        a_lat, a_lon = np.concatenate(anchors_lat), np.concatenate(anchors_lon)
        inside = region.contains(a_lat, a_lon) if a_lat.size else np.zeros(0, bool)
        self._ax, self._ay = domain.proj.forward(a_lat[inside], a_lon[inside])
        self._queue = [self.batch()]
        self._first = int(self._queue[0][0].size)

    @property
    def first_size(self) -> int:
        """Nodes in the first batch: the roadmap's node count."""
        return self._first

    def batch(self, fraction: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
        """Valid nodes of one Poisson sample at ``fraction`` of the density (x, y in m)."""
        rng, domain, proj = self._rng, self._domain, self._domain.proj
        for _ in range(_MAX_BATCHES):
            lat, lon = self._region.sample(fraction / self._spacing_m**2, rng)
            x, y = proj.forward(lat, _forecast_lon(lon, proj.lon0_deg, float(domain.wind.lon[0])))
            if self._ax.size and self._coast > 0:
                n_near = rng.poisson(self._coast * x.size)
                k = rng.integers(0, self._ax.size, n_near)
                x = np.concatenate([x, self._ax[k] + rng.normal(0.0, self._sigma, n_near)])
                y = np.concatenate([y, self._ay[k] + rng.normal(0.0, self._sigma, n_near)])
            order = rng.permutation(x.size)
            x, y = x[order], y[order]
            lat, lon = proj.inverse(x, y)
            ok = domain.valid(lat, lon) & self._region.contains(lat, lon)
            if ok.any():
                return x[ok], y[ok]
        raise NoRouteError("no node of the roadmap's region is at sea, outside the obstacles and inside "
                           "the forecast: the passage is enclosed by land or obstacles")

    def draw(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        """The next ``n`` nodes."""
        while (have := sum(q[0].size for q in self._queue)) < n:
            self._queue.append(self.batch(min(1.0, max(n - have, 256) / max(self._first, 1))))
        x = np.concatenate([q[0] for q in self._queue])
        y = np.concatenate([q[1] for q in self._queue])
        self._queue = [(x[n:], y[n:])]
        return x[:n], y[:n]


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
    wind: WindField,
    region: Region,
    spacing_m: float,
    radius_m: float,
    seed: int = 0,
    obstacles: Obstacles | None = None,
    land: LandMask | Literal["globe"] | None = "globe",
    land_margin_m: float = 0.0,
    time: Any = None,
    bias: SamplingBias | None = None,
    keep: tuple[np.ndarray, np.ndarray] | None = None,
    progress: Progress | None = None,
) -> Roadmap:
    """Build one roadmap for a passage through ``points``, with nodes in ``region``.

    Parameters
    ----------
    points : sequence of (lat, lon)
        Start, via points, goal, degrees (any longitude convention); at least two. They are
        nodes of the graph, named ``"start"``, ``"via1"``..., ``"goal"``.
    wind : sailopt.weather.WindField
        Forecast; nodes are kept inside its grid.
    region : Region
        Where nodes are sampled.
    spacing_m : float
        Mean node spacing, m: the uniform sample has ``area / spacing_m**2`` nodes.
    radius_m : float
        Longest link between two nodes, m (each node links to its nearest within it, at most
        :data:`NEIGHBOUR_CAP` times the mean count of the uniform sample).
    seed : int
        Seed of the sampler; equal seeds give equal roadmaps.
    obstacles : Obstacles, optional
        Circles, lines and exclusion zones to avoid.
    land : LandMask, "globe" or None
        Land to avoid: a prepared mask, ``"globe"`` for global-land-mask over the region's box
        (with ``land_margin_m``), or None for open water.
    land_margin_m : float
        Safety margin from land, m (only with ``land="globe"``).
    time : np.datetime64, optional
        Reference time of the forecast check; default the first forecast time.
    bias : SamplingBias, optional
        Share of nodes near coasts and obstacles; default :class:`SamplingBias()`.
    keep : (lat, lon), optional
        A path (degrees) whose nodes and consecutive edges are added as they are, whatever their
        length (the previous stage's route, so a finer stage never loses it).
    progress : callable, optional
        ``progress(stage, done, total)``.

    Returns
    -------
    Roadmap

    Raises
    ------
    sailopt.errors.ArgumentError
        Malformed points, a non-positive spacing or radius, or an unknown ``land``.
    InvalidPointError
        A route point is on land, inside an obstacle or outside the forecast.
    NoRouteError
        A route point has no edge (the region is too sparse there, or enclosed by land).
    """
    t_start = _time.perf_counter()
    timings: dict[str, float] = {}
    report: Progress = progress if progress is not None else _no_progress
    pts = _checked_points(points)
    layout = _Layout(spacing_m, radius_m, seed, SamplingBias() if bias is None else bias)
    if isinstance(land, str) and land != "globe":
        raise ArgumentError(f"land must be a LandMask, 'globe' or None, got {land!r}")
    labels = point_labels(pts.shape[0])
    time_ref = wind.time[0] if time is None else np.datetime64(time, "ns")
    lon0 = float(wind.lon[0])
    p_lat = pts[:, 0]
    p_lon = _forecast_lon(pts[:, 1], pts[0, 1], lon0)
    box = region_bounds(region, lon0, wind)

    report("land", 0, 1)
    with _timed(timings, "land"):
        land = LandMask.from_globe(*box, margin_m=land_margin_m) if isinstance(land, str) else land
        domain = _Domain(box, land, obstacles, wind, time_ref)
    report("land", 1, 1)
    _validate_points(labels, p_lat, p_lon, domain)

    with _timed(timings, "sample"):
        nodes = _nodes(domain, region, layout, keep, p_lat, p_lon, report)
        timings["ompl"] = nodes.ompl_s

    report("pairs", 0, 1)
    with _timed(timings, "pairs"):
        i, j = _link(nodes.lat, nodes.lon, layout.radius_m, layout.most_neighbours)
    report("pairs", 1, 1)

    with _timed(timings, "check"):
        edges = _edges(domain, nodes, i, j, report)

    with _timed(timings, "graph"):
        graph, degree = _graph(nodes, edges, labels, layout.radius_m)
    report("graph", 1, 1)
    timings["total"] = _time.perf_counter() - t_start
    return Roadmap(graph, _stats(nodes, edges, degree, layout, region, box, timings))


def _no_progress(stage: str, done: int, total: int) -> None:
    """The default ``progress``: reports nothing."""


@contextmanager
def _timed(timings: dict[str, float], stage: str) -> Iterator[None]:
    """Record the wall time of the block as ``timings[stage]``, s."""
    t0 = _time.perf_counter()
    yield
    timings[stage] = _time.perf_counter() - t0


@dataclass(frozen=True)
class _Layout:
    """How densely a roadmap samples and links its region (the settings of :func:`build_roadmap`).

    ``spacing_m``: mean node spacing of the uniform sample, m; ``radius_m``: longest link, m;
    ``seed``: the sampler's seed; ``bias``: the share of nodes near coasts and obstacles.
    """

    spacing_m: float
    radius_m: float
    seed: int
    bias: SamplingBias

    def __post_init__(self) -> None:
        for name, value in (("spacing_m", self.spacing_m), ("radius_m", self.radius_m)):
            if not (math.isfinite(value) and value > 0):
                raise ArgumentError(f"{name} must be positive, got {value}")

    @property
    def most_neighbours(self) -> int:
        """Most links per node: :data:`NEIGHBOUR_CAP` times a uniform sample's mean count within the
        radius, 8 at least."""
        return max(8, math.ceil(NEIGHBOUR_CAP * math.pi * (self.radius_m / self.spacing_m) ** 2))


def _checked_points(points: Sequence[tuple[float, float]]) -> np.ndarray:
    """The route points as an ``(n, 2)`` float array of (lat, lon), degrees; refuses fewer than two or non-finite."""
    pts = np.asarray(points, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 2 or pts.shape[0] < 2 or not np.all(np.isfinite(pts)):
        raise ArgumentError("points must be a sequence of at least two finite (lat, lon) pairs")
    return pts


@dataclass(frozen=True, eq=False)
class _Nodes:
    """The roadmap's nodes: ``lat``, ``lon`` (degrees, forecast convention), the sampled ones first
    (``n_sampled``), then the kept path's new ones, then the route points; ``kept`` the node of each
    kept-path point, in order; ``ompl_s`` OMPL's growth time, s."""

    lat: np.ndarray
    lon: np.ndarray
    n_sampled: int
    kept: np.ndarray
    ompl_s: float

    @property
    def size(self) -> int:
        """Number of nodes."""
        return int(self.lat.size)


def _nodes(domain: _Domain, region: Region, layout: _Layout, keep: tuple[np.ndarray, np.ndarray] | None,
           p_lat: np.ndarray, p_lon: np.ndarray, report: Progress) -> _Nodes:
    """All the nodes: those sampled in ``region`` (:func:`_grow_nodes`), the kept path's and the route points'
    (``p_lat``, ``p_lon``, degrees, last)."""
    s_lat, s_lon, ompl_s = _grow_nodes(domain, region, layout, report)
    k_lat, k_lon, k_new, k_ref = _kept_path(keep, p_lat, p_lon, float(domain.wind.lon[0]))
    lat = np.concatenate([s_lat, k_lat[k_new], p_lat])
    lon = np.concatenate([s_lon, k_lon[k_new], p_lon])
    n_sampled, n = s_lat.size, lat.size
    k_ids = np.where(k_new, n_sampled + np.cumsum(k_new) - 1, np.where(k_ref >= 0, n - p_lat.size + k_ref, -1))
    repeats = k_ids < 0
    k_ids[repeats] = k_ids[-1 - k_ref[repeats]]  # the first occurrence is a new node or a route point
    return _Nodes(lat, lon, int(n_sampled), k_ids, ompl_s)


@dataclass(frozen=True, eq=False)
class _Edges:
    """Undirected edges ``(i, j)`` of the roadmap, and how many of the ``n_candidates`` linked pairs the land
    (``n_land``) and the obstacles (``n_obstacles``) rejected."""

    i: np.ndarray
    j: np.ndarray
    n_candidates: int
    n_land: int
    n_obstacles: int


def _edges(domain: _Domain, nodes: _Nodes, i: np.ndarray, j: np.ndarray, report: Progress) -> _Edges:
    """The candidate pairs ``(i, j)`` clear of land and obstacles (:func:`_sea_edges`), plus the kept path's own
    edges (already sailed by a previous stage)."""
    ok, n_land, n_obs = _sea_edges(domain, nodes.lat, nodes.lon, i, j, report)
    n_candidates = int(i.size)
    i, j = i[ok], j[ok]
    k_ids = nodes.kept
    if k_ids.size > 1:
        moves = k_ids[:-1] != k_ids[1:]
        i, j = np.concatenate([i, k_ids[:-1][moves]]), np.concatenate([j, k_ids[1:][moves]])
    return _Edges(i, j, n_candidates, n_land, n_obs)


def _graph(nodes: _Nodes, edges: _Edges, labels: list[str], radius_m: float) -> tuple[Graph, np.ndarray]:
    """The directed graph (both directions of every edge) with the route points named by ``labels``, and the
    nodes' degrees; refuses a route point without an edge (within ``radius_m``, m)."""
    n, i, j = nodes.size, edges.i, edges.j
    degree = np.bincount(np.concatenate([i, j]), minlength=n)
    names = {label: n - len(labels) + k for k, label in enumerate(labels)}
    for label, node in names.items():
        if degree[node] == 0:
            raise NoRouteError(
                f"{_label_text(label)} has no sea edge within {radius_m:.0f} m; "
                f"use more nodes"
            )
    graph = Graph.from_edges(nodes.lat, nodes.lon, np.concatenate([i, j]), np.concatenate([j, i]), names=names)
    return graph, degree


def _stats(nodes: _Nodes, edges: _Edges, degree: np.ndarray, layout: _Layout, region: Region,
           box: tuple[float, float, float, float], timings: dict[str, float]) -> RoadmapStats:
    """The build's :class:`RoadmapStats` (logged at INFO)."""
    n = nodes.size
    mean_degree = float(degree.mean())
    n_isolated = int((degree == 0).sum())
    _LOG.info("roadmap (%s): %d nodes, %d edges, mean degree %.1f, %d isolated nodes (spacing %.0f m, links <= %.0f m)",
              region.kind, n, edges.i.size, mean_degree, n_isolated, layout.spacing_m, layout.radius_m)
    return RoadmapStats(
        n_nodes=n, n_sampled=nodes.n_sampled, n_edges=int(edges.i.size), n_candidates=edges.n_candidates,
        n_rejected_land=edges.n_land, n_rejected_obstacles=edges.n_obstacles, mean_degree=mean_degree,
        n_isolated=n_isolated, spacing_m=float(layout.spacing_m), radius_m=float(layout.radius_m), region=region.kind,
        bounds=box, timings_s=timings,
    )


def _kept_path(keep: tuple[np.ndarray, np.ndarray] | None, p_lat: np.ndarray, p_lon: np.ndarray,
               lon0: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The kept path's positions, which of them are new nodes, and for each other one the route point it is
    (>= 0) or ``-1 -`` the index of the kept point it repeats."""
    if keep is None:
        return np.empty(0), np.empty(0), np.zeros(0, bool), np.zeros(0, np.int64)
    k_lat = np.asarray(keep[0], dtype=float)
    k_lon = _forecast_lon(np.asarray(keep[1], dtype=float), float(p_lon[0]), lon0)
    same = (np.abs(k_lat[:, None] - p_lat[None, :]) < 1e-9) & (np.abs(k_lon[:, None] - p_lon[None, :]) < 1e-9)
    again = (np.abs(k_lat[:, None] - k_lat[None, :]) < 1e-9) & (np.abs(k_lon[:, None] - k_lon[None, :]) < 1e-9)
    first = np.argmax(again, axis=1)  # a path through one point twice (it may wait out a shift) has one node there
    return k_lat, k_lon, ~same.any(axis=1) & (first == np.arange(k_lat.size)), np.where(same.any(axis=1),
                                                                                     np.argmax(same, axis=1), -1 - first)


def _grow_nodes(domain: _Domain, region: Region, layout: _Layout,
                report: Progress) -> tuple[np.ndarray, np.ndarray, float]:
    """The region's sampled nodes (lat, lon), as OMPL's PRM milestones in sampling order, and OMPL's time, s."""
    from sailopt.routing.ompl_adapter import grow_roadmap

    bias = layout.bias
    sampler = _NodeSampler(domain, region, layout.spacing_m, bias.coast_sigma_frac * layout.radius_m, bias.coast,
                           layout.seed)
    proj = domain.proj
    lat_min, lat_max, lon_min, lon_max = domain.box
    bx, by = proj.forward(np.array([lat_min, lat_max, lat_min, lat_max]), np.array([lon_min, lon_min, lon_max, lon_max]))
    ompl_map = grow_roadmap(
        bounds=(float(bx.min()), float(bx.max()), float(by.min()), float(by.max())),
        is_valid=domain.scalar_valid(),
        draw=sampler.draw,
        nodes=sampler.first_size,
        max_neighbours=0,  # the links are built in numpy (see the module docstring)
        progress=report,
    )
    lat, lon = proj.inverse(ompl_map.x, ompl_map.y)
    return lat, lon, ompl_map.grow_s


def _link(lat: np.ndarray, lon: np.ndarray, radius_m: float, most: int) -> tuple[np.ndarray, np.ndarray]:
    """Undirected candidate edges ``(i, j)``, ``i < j``: each node's ``most`` nearest neighbours within ``radius_m``."""
    xyz = unit_vectors(lat, lon)
    chord = 2.0 * math.sin(min(radius_m / (2.0 * EARTH_RADIUS_M), math.pi / 2))
    k = min(most + 1, lat.size)
    dist, nbr = cKDTree(xyz).query(xyz, k=k, distance_upper_bound=chord * (1 + 1e-9))
    src = np.repeat(np.arange(lat.size, dtype=np.int64), k).reshape(lat.size, k)
    found = np.isfinite(dist) & (nbr != src)
    a, b = src[found], nbr[found].astype(np.int64)
    a, b = np.minimum(a, b), np.maximum(a, b)
    key = np.unique(a * lat.size + b)
    i, j = key // lat.size, key % lat.size
    short = distance_m(lat[i], lon[i], lat[j], lon[j]) <= radius_m
    return i[short], j[short]


def _sea_edges(domain: _Domain, lat: np.ndarray, lon: np.ndarray, i: np.ndarray, j: np.ndarray,
               report: Progress) -> tuple[np.ndarray, int, int]:
    """Which candidate edges stay clear of land and obstacles, with the counts rejected by each.

    An edge is tested along its great circle, as the boat sails it: cut into straight pieces of
    at most :data:`LAND_PIECE_M` (the land raster and the obstacles test straight lines, which
    a long edge's great circle leaves by kilometres).
    """
    keep = np.ones(i.size, dtype=bool)
    n_land = n_obs = 0
    xyz = unit_vectors(lat, lon)
    chunk = max(1, _EDGE_CHUNK // 4)
    for start in range(0, i.size, chunk):
        sl = slice(start, start + chunk)
        a, b = i[sl], j[sl]
        owner, la1, lo1, la2, lo2 = _great_circle_pieces(xyz, lat, lon, a, b)
        ok = np.ones(a.size, dtype=bool)
        if domain.land is not None:
            hit = domain.land.segments_on_land(la1, lo1, la2, lo2)
            ok &= np.bincount(owner[hit], minlength=a.size) == 0
            n_land += int((~ok).sum())
        if domain.obstacles is not None:
            idx = np.flatnonzero(ok[owner])
            hit = domain.obstacles.segments_blocked(la1[idx], lo1[idx], la2[idx], lo2[idx])
            blocked = np.bincount(owner[idx[hit]], minlength=a.size) > 0
            n_obs += int((blocked & ok).sum())
            ok &= ~blocked
        keep[sl] = ok
        report("check", min(start + chunk, i.size), i.size)
    return keep, n_land, n_obs


def _great_circle_pieces(xyz: np.ndarray, lat: np.ndarray, lon: np.ndarray, a: np.ndarray,
                         b: np.ndarray) -> tuple[np.ndarray, ...]:
    """Edges ``a -> b`` cut along their great circles into pieces of at most :data:`LAND_PIECE_M`.

    Returns each piece's edge (index into ``a``) and its ends (degrees; longitudes continuous
    with ``lon[a]``).
    """
    u, v = xyz[a], xyz[b]
    angle = np.arctan2(np.linalg.norm(np.cross(u, v), axis=1), np.sum(u * v, axis=1))
    count = np.maximum(1, np.ceil(angle * EARTH_RADIUS_M / LAND_PIECE_M).astype(np.int64))
    owner = np.repeat(np.arange(a.size), count)
    first = np.cumsum(count) - count
    k = np.arange(owner.size) - first[owner]
    f1, f2 = k / count[owner], (k + 1) / count[owner]

    def point(f: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        om = angle[owner]
        sin_om = np.sin(om)
        safe = sin_om > 1e-12
        wa = np.where(safe, np.sin((1 - f) * om) / np.where(safe, sin_om, 1.0), 1 - f)
        wb = np.where(safe, np.sin(f * om) / np.where(safe, sin_om, 1.0), f)
        p = wa[:, None] * u[owner] + wb[:, None] * v[owner]
        p_lat = np.degrees(np.arcsin(np.clip(p[:, 2] / np.linalg.norm(p, axis=1), -1.0, 1.0)))
        p_lon = np.degrees(np.arctan2(p[:, 1], p[:, 0]))
        ref = lon[a][owner]
        return p_lat, ref + (np.mod(p_lon - ref + 180.0, 360.0) - 180.0)

    single = count[owner] == 1
    la1, lo1 = point(f1)
    la2, lo2 = point(f2)
    # pieces that are whole edges keep the nodes' own coordinates (no round-off at the ends)
    la1[single], lo1[single] = lat[a][owner[single]], lon[a][owner[single]]
    la2[single], lo2[single] = lat[b][owner[single]], lon[b][owner[single]]
    return owner, la1, lo1, la2, lo2
