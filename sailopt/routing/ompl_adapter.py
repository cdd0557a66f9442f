"""The only module of sailopt that imports OMPL (lazily, inside functions).

The planning problem is 2-D: a :class:`ompl.base.RealVectorStateSpace` over (x east, y north) in
metres of a :class:`~sailopt.geo.LocalProjection`. The caller supplies plain-Python callables:

* ``is_valid(x, y) -> bool`` — the state validity check (sea, outside obstacles), on floats;
* ``draw(n) -> (x, y)`` — ``n`` valid samples from a deterministic, biased distribution, drawn
  vectorised in numpy; they feed OMPL through a :class:`ompl.base.ValidStateSampler` installed
  with ``si.setValidStateSamplerAllocator``;
* ``motion_cost(x1, y1, x2, y2) -> float`` — the time (s) to sail a motion, wrapped in an
  :class:`ompl.base.OptimizationObjective` (state cost 0, infinite in the no-go zone).

OMPL notes (see ``design/ARCHITECTURE.md``): ``PRM.solve()`` hangs with a Python objective, so
the roadmap is grown with ``growRoadmap(seconds)`` slices until it holds the requested number of
milestones; OMPL objects stay local to one function call and no Python subclass keeps a
reference to the ``SpaceInformation``.

Determinism: ``growRoadmap`` draws its states only from the valid state sampler, which serves
``draw``'s samples in order, and PlannerData lists vertices in insertion order, so the first
``nodes`` vertices are the first ``nodes`` draws whatever the timing. ``ompl.util.RNG.setSeed``
is not used: OMPL accepts it only once per process, before any planner exists.
"""

from __future__ import annotations

import itertools
import logging
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np

from sailopt.errors import ArgumentError, NoRouteError, SailoptError

_LOG = logging.getLogger(__name__)

PLANNERS_ROADMAP = ("PRM", "PRMstar")
"""Roadmap planners accepted by :func:`grow_roadmap`."""

PLANNERS_OPTIMAL = ("RRTstar", "BITstar", "FMT", "PRMstar")
"""Optimal planners accepted by :func:`solve_optimal` (PRMstar is grown, never ``solve``d)."""

_STALL_S = 30.0
"""Growing stops with an error when no milestone was added for this long (s)."""


class OmplError(SailoptError, RuntimeError):
    """OMPL is missing or failed in a way the caller cannot fix by changing inputs."""


@dataclass(frozen=True, eq=False)
class OmplRoadmap:
    """Vertices and edges of an OMPL roadmap, extracted into numpy.

    Attributes
    ----------
    x, y : numpy.ndarray, shape (n,)
        Vertex positions in the caller's projection, m, in insertion (= sampling) order.
    edges : numpy.ndarray of int64, shape (k, 2)
        Undirected roadmap edges among those vertices, ``edges[:, 0] < edges[:, 1]``.
    planner : str
        Name of the planner that grew the roadmap.
    grow_s : float
        Wall time spent growing, s.
    """

    x: np.ndarray
    y: np.ndarray
    edges: np.ndarray
    planner: str
    grow_s: float


@lru_cache(maxsize=1)
def _import_ompl() -> tuple[Any, Any]:
    """OMPL's base and geometric modules; OMPL's console log is limited to warnings and errors."""
    try:
        from ompl import base as ob
        from ompl import geometric as og
        from ompl import util as ou
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise OmplError(f"OMPL is not available ({exc}); install the 'ompl' wheel") from exc
    ou.setLogLevel(ou.LogLevel.LOG_WARN)
    return ob, og


@lru_cache(maxsize=1)
def _classes() -> tuple[type, type, type]:
    """The Python subclasses of OMPL's validity checker, sampler and objective (built once)."""
    ob, _ = _import_ompl()

    class ValidityChecker(ob.StateValidityChecker):
        """Calls ``is_valid(x, y)`` on the two state coordinates."""

        def __init__(self, si: Any, is_valid: Callable[[float, float], bool]) -> None:
            super().__init__(si)
            self._is_valid = is_valid

        def isValid(self, state: Any) -> bool:
            return bool(self._is_valid(state[0], state[1]))

    class BufferedSampler(ob.ValidStateSampler):
        """Serves states from a shared buffer refilled by ``draw(batch)``."""

        def __init__(self, si: Any, buffer: _SampleBuffer) -> None:
            super().__init__(si)
            self._buffer = buffer

        def sample(self, state: Any) -> bool:
            state[0], state[1] = self._buffer.next()
            return True

        def sampleNear(self, state: Any, near: Any, distance: float) -> bool:
            return self.sample(state)

    class TimeObjective(ob.OptimizationObjective):
        """Cost of a motion = ``motion_cost(x1, y1, x2, y2)`` (s); state cost 0."""

        def __init__(self, si: Any, motion_cost: Callable[[float, float, float, float], float],
                     heuristic: Callable[[float, float, float, float], float] | None) -> None:
            super().__init__(si)
            self._motion_cost = motion_cost
            self._heuristic = heuristic
            self.setCostThreshold(ob.Cost(0.0))

        def stateCost(self, state: Any) -> Any:
            return ob.Cost(0.0)

        def motionCost(self, s1: Any, s2: Any) -> Any:
            return ob.Cost(float(self._motion_cost(s1[0], s1[1], s2[0], s2[1])))

        def motionCostHeuristic(self, s1: Any, s2: Any) -> Any:
            if self._heuristic is None:
                return ob.Cost(0.0)
            return ob.Cost(float(self._heuristic(s1[0], s1[1], s2[0], s2[1])))

    return ValidityChecker, BufferedSampler, TimeObjective


class _SampleBuffer:
    """In-order queue of samples from ``draw``, refilled in batches."""

    def __init__(self, draw: Callable[[int], tuple[np.ndarray, np.ndarray]], first: int, batch: int) -> None:
        self._draw = draw
        self._batch = batch
        self._items: list[tuple[float, float]] = []
        self._pos = 0
        self.history: list[tuple[float, float]] = []
        """Every sample served, in order: PRM makes each one a milestone."""
        self._refill(first)

    def _refill(self, n: int) -> None:
        x, y = self._draw(n)
        self._items = list(zip(np.asarray(x, dtype=float).tolist(), np.asarray(y, dtype=float).tolist()))
        self._pos = 0
        if not self._items:
            raise NoRouteError("the roadmap sampler found no valid sea state")

    def next(self) -> tuple[float, float]:
        if self._pos >= len(self._items):
            self._refill(self._batch)
        item = self._items[self._pos]
        self._pos += 1
        self.history.append(item)
        return item


def _space_information(bounds: tuple[float, float, float, float], is_valid: Callable[[float, float], bool],
                       check_step_m: float) -> tuple[Any, Any]:
    """RealVectorStateSpace over ``bounds = (x_min, x_max, y_min, y_max)`` and its SpaceInformation."""
    ob, _ = _import_ompl()
    x_min, x_max, y_min, y_max = (float(b) for b in bounds)
    if not (x_min < x_max and y_min < y_max):
        raise ArgumentError(f"empty planning bounds {bounds}")
    space = ob.RealVectorStateSpace(2)
    rv_bounds = ob.RealVectorBounds(2)
    rv_bounds.setLow(0, x_min)
    rv_bounds.setHigh(0, x_max)
    rv_bounds.setLow(1, y_min)
    rv_bounds.setHigh(1, y_max)
    space.setBounds(rv_bounds)
    si = ob.SpaceInformation(space)
    checker_cls, _, _ = _classes()
    si.setStateValidityChecker(checker_cls(si, is_valid))
    extent = space.getMaximumExtent()
    si.setStateValidityCheckingResolution(min(1.0, max(check_step_m / extent, 1e-6)))
    return space, si


def grow_roadmap(
    *,
    bounds: tuple[float, float, float, float],
    is_valid: Callable[[float, float], bool],
    draw: Callable[[int], tuple[np.ndarray, np.ndarray]],
    nodes: int,
    motion_cost: Callable[[float, float, float, float], float] | None = None,
    planner: str = "PRM",
    max_neighbours: int = 10,
    check_step_m: float = 2000.0,
    progress: Callable[[str, int, int], None] | None = None,
) -> OmplRoadmap:
    """Grow an OMPL PRM roadmap with biased samples until it holds ``nodes`` milestones.

    Parameters
    ----------
    bounds : tuple of float
        ``(x_min, x_max, y_min, y_max)`` of the state space, m.
    is_valid : callable
        ``is_valid(x, y) -> bool``, the state validity check used on PRM's motions.
    draw : callable
        ``draw(n) -> (x, y)``: arrays of valid states (m), in a deterministic order.
    nodes : int
        Number of milestones wanted (>= 1); extra milestones of the last growth slice are cut.
    motion_cost : callable, optional
        ``motion_cost(x1, y1, x2, y2) -> float`` (s); when given it becomes the planner's
        optimisation objective (so PRM weighs its edges by sailing time), else OMPL's path length.
    planner : {"PRM", "PRMstar"}
        Roadmap planner.
    max_neighbours : int
        Neighbours PRM tries to connect each new milestone to (PRM only).
    check_step_m : float
        Spacing of OMPL's validity checks along motions, m.
    progress : callable, optional
        ``progress("sample", done, total)`` after each growth slice.

    Returns
    -------
    OmplRoadmap
    """
    if planner not in PLANNERS_ROADMAP:
        raise ArgumentError(f"planner must be one of {PLANNERS_ROADMAP}, got {planner!r}")
    if nodes < 1:
        raise ArgumentError(f"nodes must be >= 1, got {nodes}")
    ob, og = _import_ompl()
    _, sampler_cls, objective_cls = _classes()
    _, si = _space_information(bounds, is_valid, check_step_m)
    buffer = _SampleBuffer(draw, first=nodes, batch=max(256, nodes // 20))
    si.setValidStateSamplerAllocator(lambda si_: sampler_cls(si_, buffer))
    si.setup()
    pdef = ob.ProblemDefinition(si)
    objective = None if motion_cost is None else objective_cls(si, motion_cost, None)
    if objective is not None:
        pdef.setOptimizationObjective(objective)
    prm = og.PRM(si) if planner == "PRM" else og.PRMstar(si)
    if planner == "PRM":
        prm.setMaxNearestNeighbors(int(max_neighbours))
    prm.setProblemDefinition(pdef)
    prm.setup()

    t0 = time.perf_counter()

    def grow_until(target: int) -> int:
        last_change, have, slice_s = time.perf_counter(), int(prm.milestoneCount()), 0.001
        while have < target:
            before = time.perf_counter()
            prm.growRoadmap(slice_s)
            now = time.perf_counter()
            new_count = int(prm.milestoneCount())
            if new_count > have:
                rate = (new_count - have) / max(now - before, 1e-6)
                slice_s = float(np.clip(0.9 * (target - new_count) / rate, 0.001, 0.5))
                last_change = now
            elif now - last_change > _STALL_S:
                raise OmplError(f"{planner} added no milestone in {_STALL_S:.0f} s ({have} of {target})")
            have = new_count
            if progress is not None:
                progress("sample", min(have, nodes), nodes)
        return have

    count = grow_until(nodes)
    grow_s = time.perf_counter() - t0
    if count != len(buffer.history):
        raise OmplError(f"{planner} holds {count} milestones but the sampler served {len(buffer.history)} states")
    # Milestone i is the i-th sample served (growRoadmap adds every sampled state), so positions
    # come from the sampler, in order. PRM's PlannerData lists only milestones that have an edge
    # and renumbers them, so its vertices are mapped back to milestones by their coordinates.
    xy = np.array(buffer.history[:nodes], dtype=float)
    index = {item: i for i, item in enumerate(buffer.history[:nodes])}
    data = ob.PlannerData(si)
    prm.getPlannerData(data)
    milestone = np.array(
        [index.get((v[0], v[1]), -1) for v in (data.getVertex(k).getState() for k in range(data.numVertices()))],
        dtype=np.int64,
    )
    pairs = [np.empty((0, 2), dtype=np.int64)]
    for k in np.flatnonzero(milestone >= 0):
        nbrs = milestone[np.asarray(data.getEdges(int(k)), dtype=np.int64)]
        nbrs = nbrs[nbrs > milestone[k]]
        pairs.append(np.stack([np.full(nbrs.size, milestone[k]), nbrs], axis=1))
    edges = np.unique(np.concatenate(pairs), axis=0)
    _LOG.info("%s grew %d milestones (%d kept, %d edges) in %.2f s", planner, count, nodes, edges.shape[0], grow_s)
    return OmplRoadmap(xy[:, 0].copy(), xy[:, 1].copy(), edges, planner, grow_s)


def solve_optimal(
    *,
    bounds: tuple[float, float, float, float],
    is_valid: Callable[[float, float], bool],
    start: tuple[float, float],
    goal: tuple[float, float],
    motion_cost: Callable[[float, float, float, float], float],
    heuristic: Callable[[float, float, float, float], float] | None = None,
    planner: str = "RRTstar",
    seconds: float = 1.0,
    goal_radius_m: float = 1.0,
    range_m: float | None = None,
    check_step_m: float = 2000.0,
) -> tuple[np.ndarray, float]:
    """Solve a single query with an OMPL optimal planner under the time objective.

    Termination is OMPL's built-in ``timedPlannerTerminationCondition(seconds)`` (a Python
    condition is not needed). Not for the PRM family, whose ``solve`` hangs with a Python
    objective: use :func:`grow_roadmap` there.

    Parameters
    ----------
    bounds : tuple of float
        ``(x_min, x_max, y_min, y_max)`` of the state space, m.
    is_valid : callable
        ``is_valid(x, y) -> bool``.
    start, goal : tuple of float
        (x, y), m.
    motion_cost : callable
        ``motion_cost(x1, y1, x2, y2) -> float`` (s).
    heuristic : callable, optional
        Admissible lower bound of ``motion_cost`` (e.g. distance / the boat's top speed).
    planner : {"RRTstar", "BITstar", "FMT"}
        OMPL planner.
    seconds : float
        Planning time, s.
    goal_radius_m : float
        Goal tolerance, m.
    range_m : float, optional
        Longest motion the planner tries (RRTstar's range), m; default OMPL's choice.
    check_step_m : float
        Spacing of validity checks along motions, m.

    Returns
    -------
    path : numpy.ndarray, shape (k, 2)
        Waypoints (x, y), m, from start to goal.
    cost : float
        Objective cost of the path (s).

    Raises
    ------
    NoRouteError
        No exact solution of finite cost within ``seconds``.
    """
    if planner not in PLANNERS_OPTIMAL or planner == "PRMstar":
        raise ArgumentError(f"planner must be one of RRTstar, BITstar, FMT; got {planner!r}")
    ob, og = _import_ompl()
    _, _, objective_cls = _classes()
    space, si = _space_information(bounds, is_valid, check_step_m)
    si.setup()
    pdef = ob.ProblemDefinition(si)
    s, g = space.allocState(), space.allocState()
    s[0], s[1] = float(start[0]), float(start[1])
    g[0], g[1] = float(goal[0]), float(goal[1])
    pdef.setStartAndGoalStates(s, g, float(goal_radius_m))
    objective = objective_cls(si, motion_cost, heuristic)
    pdef.setOptimizationObjective(objective)
    algo = getattr(og, planner)(si)
    if range_m is not None and hasattr(algo, "setRange"):
        algo.setRange(float(range_m))
    algo.setProblemDefinition(pdef)
    algo.setup()
    status = algo.solve(ob.timedPlannerTerminationCondition(float(seconds)))
    if not pdef.hasExactSolution():
        raise NoRouteError(f"{planner} found no path in {seconds:g} s ({status})")
    path = pdef.getSolutionPath()
    states = [path.getState(i) for i in range(path.getStateCount())]
    xy = np.array([(st[0], st[1]) for st in states], dtype=float)
    cost = math.fsum(objective.motionCost(a, b).value() for a, b in itertools.pairwise(states))
    if not math.isfinite(cost):
        raise NoRouteError(f"{planner} found only paths through the no-go zone in {seconds:g} s")
    return xy, cost
