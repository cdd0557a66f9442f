"""A boat polar from the 3-DOF model: steady states over a TWS x TWA grid with the best sail.

Each column (one true wind speed) is swept from the run (180 deg) up towards the wind, each
point warm-started from its neighbour (:func:`sailopt.sim.steady.steady_state`). The first
angle without a forward equilibrium marks the no-go zone: it and every angle closer to the
wind get speed 0 (the no-go zone is taken to be one sector from head to wind). Columns are
independent and can run in worker processes.

Heading or course angles (``angle=``). By default (``"heading"``) a row's TWA is the angle
between the *heading* and the true wind, the angle the model is solved at. The boat then makes
good a course over ground (in still water) of heading + leeway, at the speed ``|v|`` through
the water: close hauled that course is 6-9 deg further from the wind, so a router reading the
heading table as course angles (as routers do) plans beats the boat cannot make good. With
``"course"`` a row's TWA is the angle between that course and the wind
(:func:`course_angle_deg`) and its speed is ``|v|`` at the heading that makes this course
(:func:`course_steady_state`). The heading -> course map of a column is sampled every
:data:`HEADING_STEP_DEG` from the run towards the wind (a heading sweep as above). Pinching
towards the no-go edge, leeway grows faster than the heading falls, so the course angle has a
minimum, the smallest course angle the boat can make good (found by a bounded 1-D search
between the samples next to the smallest sampled one); course rows below it get speed 0. From
that heading to the run the map is increasing, and each row's heading is found by a 1-D root
find (Brent) between the two samples bracketing its course (the highest-heading bracket, which
is the fastest), each evaluation warm-started from the bracket's sample. Near the run the
leeway is to windward (up to ~3 deg), so the dead run (heading 180 deg) makes a course of
178-179 deg, the largest reachable; a course row above it is made good by gybing between that
course on either gybe, at speed ``|v| cos(180 - c_max) / cos(180 - TWA)`` (``c_max`` the
largest reachable course angle), within 0.2 % of ``|v|``.

With ``vmg_angles=True`` the model's own best upwind and downwind VMG angles of every column
(found by a bounded 1-D search around the best grid row; VMG ``= speed x cos(TWA)`` of the
table's angle, heading or course) are added as rows, so that a router interpolating the table
sees the boat's real pointing ability and running angle, not only
the grid's. Every angle is rounded to :data:`TWA_DECIMALS` decimals *before* solving and
a VMG angle within :data:`VMG_MERGE_DEG` of a row already in the table adds none, so the rows
are strictly increasing and each row is exactly the angle it was solved at (merging or
rounding only when writing would make a beat angle of 34.96 deg a second "35.0" row). Speeds are rounded to
:data:`BSP_DECIMALS` decimals of a knot, which keeps written tables readable.

``python -m sailopt.sim.polar_from_model [--course] [OUT.pol]`` regenerates the shipped heading
table ``sailopt/data/robotic_sailboat.pol`` (with ``--course`` the course table
``sailopt/data/robotic_sailboat_course.pol``), or writes ``OUT.pol``, from
``sailopt/data/robotic_sailboat_params.toml``.
"""

from __future__ import annotations

import argparse
import logging
import math
import os
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import TypeVar

import numpy as np
from numpy.typing import ArrayLike
from scipy.optimize import brentq, minimize_scalar

from sailopt.boat import ROBOTIC_SAILBOAT_COURSE_POLAR_PATH, ROBOTIC_SAILBOAT_POLAR_PATH, Polar, write_opencpn
from sailopt.dynamics import DATA_PARAMS_PATH, BoatParams
from sailopt.fileio import atomic_path
from sailopt.sim.steady import SteadyState, steady_state
from sailopt.units import kn_to_ms, ms_to_kn

__all__ = [
    "ANGLES",
    "BSP_DECIMALS",
    "DEFAULT_TWA_DEG",
    "DEFAULT_TWS_KN",
    "HEADING_STEP_DEG",
    "TWA_DECIMALS",
    "VMG_MERGE_DEG",
    "course_angle_deg",
    "course_steady_state",
    "polar_from_model",
    "write_model_polar",
]

logger = logging.getLogger(__name__)

_T = TypeVar("_T")

DEFAULT_TWS_KN = (0.0, 2.0, 4.0, 6.0, 8.0, 10.0, 12.0, 14.0, 16.0, 18.0, 20.0)
"""Default true wind speeds of the generated polar, knots (those of the shipped table)."""

DEFAULT_TWA_DEG = tuple(float(a) for a in range(0, 181, 5))
"""Default true wind angles of the generated polar, degrees: 0-180 every 5."""

ANGLES = ("heading", "course")
"""What a generated table's TWA measures from: the boat's heading, or its course over ground."""

TWA_DECIMALS = 1
"""Decimals (degrees) to which every TWA row is rounded before it is solved."""

BSP_DECIMALS = 3
"""Decimals (knots) to which the boat speeds are rounded."""

HEADING_STEP_DEG = 2.5
"""Step (degrees) of the heading sweep that samples a column's heading -> course map."""

_VMG_XTOL_DEG = 0.05
"""Tolerance (degrees) of the bounded search for the best VMG angles."""

_COURSE_XTOL_DEG = 1e-6
"""Tolerance (degrees of heading) of the root find of a course row and of the smallest course's search."""

VMG_MERGE_DEG = 1.0
"""A best VMG angle closer than this (degrees) to a row already in the table adds no row (VMG is
flat at its optimum: a degree off costs ~0.01 % of it)."""


def course_angle_deg(state: SteadyState) -> float:
    """Angle between the course over ground (still water) of a steady state and the true wind.

    The course is heading + leeway (NWU, counter-clockwise) and the wind comes from heading -
    TWA, so the signed course angle is ``twa_deg + leeway_deg``, wrapped into [-180, 180).

    Parameters
    ----------
    state : SteadyState
        A feasible steady state.

    Returns
    -------
    float
        Unsigned course angle to the true wind, degrees in [0, 180].

    Raises
    ------
    ValueError
        If ``state`` is not feasible (it has no course).
    """
    if not state.feasible:
        raise ValueError(f"no course in the no-go zone (infeasible steady state at TWA {state.twa_deg} deg)")
    return abs((state.twa_deg + state.leeway_deg + 180.0) % 360.0 - 180.0)


def _twa_grid(twa_deg: ArrayLike) -> list[float]:
    """The TWA rows, rounded to :data:`TWA_DECIMALS`; ValueError unless strictly increasing in [0, 180]."""
    twa = np.round(np.asarray(twa_deg, dtype=float), TWA_DECIMALS)
    if twa.ndim != 1 or twa.size < 2 or not np.all(np.isfinite(twa)):
        raise ValueError(f"twa_deg must be a 1-D array of >= 2 finite angles, got {twa_deg!r}")
    if twa[0] < 0 or twa[-1] > 180 or np.any(np.diff(twa) <= 0):
        raise ValueError(
            f"twa_deg must be strictly increasing within [0, 180] after rounding to {TWA_DECIMALS} decimal(s), "
            f"got {twa.tolist()}"
        )
    return [float(a) for a in twa]


def _sweep(params: BoatParams, tws_ms: float, twa_deg: Sequence[float]) -> list[SteadyState | None]:
    """Steady states at each angle of one true wind speed (None in the no-go zone)."""
    states: list[SteadyState | None] = [None] * len(twa_deg)
    guess: SteadyState | None = None
    for j in sorted(range(len(twa_deg)), key=lambda k: -twa_deg[k]):
        if twa_deg[j] <= 0.0:
            break
        state = steady_state(params, tws_ms, twa_deg[j], initial_guess=guess)
        if not state.feasible:
            break
        states[j] = guess = state
    return states


class _CourseMap:
    """The heading -> course map of one true wind speed, from the smallest course angle to the run.

    ``states`` are steady states at increasing headings: the one of the smallest course angle,
    then the sampled headings above it up to 180 deg; ``courses`` their course angles.
    """

    def __init__(self, params: BoatParams, tws_ms: float) -> None:
        self.params, self.tws_ms = params, tws_ms
        grid = np.arange(0.0, 180.0 + HEADING_STEP_DEG / 2, HEADING_STEP_DEG)
        sampled = [s for s in _sweep(params, tws_ms, [float(h) for h in grid]) if s is not None]
        self.states: list[SteadyState] = []
        if sampled:
            k = min(range(len(sampled)), key=lambda i: course_angle_deg(sampled[i]))
            lowest = self._smallest_course(sampled, k)
            self.states = [lowest, *(s for s in sampled[k:] if s.twa_deg > lowest.twa_deg)]
        self.courses = [course_angle_deg(s) for s in self.states]

    def _smallest_course(self, sampled: list[SteadyState], k: int) -> SteadyState:
        """The state of the smallest course angle, searched between the samples next to ``sampled[k]``."""
        lo = sampled[max(k - 1, 0)].twa_deg
        hi = sampled[min(k + 1, len(sampled) - 1)].twa_deg
        if hi <= lo:
            return sampled[k]

        def course(heading: float) -> float:
            state = steady_state(self.params, self.tws_ms, heading, initial_guess=sampled[k])
            return course_angle_deg(state) if state.feasible else math.inf

        res = minimize_scalar(course, bounds=(lo, hi), method="bounded", options={"xatol": _COURSE_XTOL_DEG})
        if not res.fun < course_angle_deg(sampled[k]):
            return sampled[k]
        return steady_state(self.params, self.tws_ms, float(res.x), initial_guess=sampled[k])

    def state(self, course_deg: float) -> SteadyState | None:
        """The fastest steady state making good ``course_deg``, or None when no heading makes it."""
        if not self.states or not self.courses[0] <= course_deg <= self.courses[-1]:
            return None
        i = max(i for i in range(len(self.states)) if self.courses[i] <= course_deg)
        if self.courses[i] == course_deg:
            return self.states[i]
        guess = self.states[i]

        def miss(heading: float) -> float:
            state = steady_state(self.params, self.tws_ms, heading, initial_guess=guess)
            if not state.feasible:
                raise RuntimeError(f"no steady state at TWS {self.tws_ms} m/s, heading TWA {heading} deg, "
                                   "between two feasible headings")
            return course_angle_deg(state) - course_deg

        heading = brentq(miss, self.states[i].twa_deg, self.states[i + 1].twa_deg, xtol=_COURSE_XTOL_DEG)
        return steady_state(self.params, self.tws_ms, heading, initial_guess=guess)

    def speed_ms(self, course_deg: float) -> float:
        """Speed (m/s) made good along ``course_deg``: 0 in the no-go zone, gybing above the largest course."""
        if self.states and course_deg > self.courses[-1]:
            run = self.states[-1]
            return run.speed_ms * math.cos(math.radians(180.0 - self.courses[-1])) / math.cos(
                math.radians(180.0 - course_deg))
        state = self.state(course_deg)
        return 0.0 if state is None else state.speed_ms


def course_steady_state(params: BoatParams, tws_ms: float, course_deg: float) -> SteadyState | None:
    """The fastest steady state whose course over ground makes a given angle with the true wind.

    The heading is found by a root find on the column's heading -> course map (see the module
    docstring); the state is on starboard tack (mirror it for port).

    Parameters
    ----------
    params : BoatParams
        Boat parameters.
    tws_ms : float
        True wind speed, m/s (> 0).
    course_deg : float
        Unsigned angle between the course over ground and the true wind, degrees in [0, 180].

    Returns
    -------
    SteadyState or None
        The steady state at the heading (its ``twa_deg``, degrees) that makes the course, with
        :func:`course_angle_deg` equal to ``course_deg``; None when no heading makes it (below
        the smallest course angle, or above the dead run's course).

    Raises
    ------
    ValueError
        If ``course_deg`` is not within [0, 180] or ``tws_ms`` is not positive and finite.
    """
    if not 0.0 <= course_deg <= 180.0:
        raise ValueError(f"course_deg must lie within [0, 180], got {course_deg}")
    return _CourseMap(params, float(tws_ms)).state(float(course_deg))


def _column(params: BoatParams, tws_ms: float, twa_deg: Sequence[float]) -> np.ndarray:
    """Boat speed (m/s) at each heading angle of one true wind speed (0 in the no-go zone)."""
    return np.array([0.0 if s is None else s.speed_ms for s in _sweep(params, tws_ms, twa_deg)])


def _course_column(params: BoatParams, tws_ms: float, twa_deg: Sequence[float]) -> np.ndarray:
    """Speed (m/s) made good at each course angle of one true wind speed (0 in the no-go zone)."""
    course_map = _CourseMap(params, tws_ms)
    return np.array([course_map.speed_ms(a) for a in twa_deg])


def _best_vmg_angle(twa_deg: Sequence[float], speeds: Sequence[float], speed_at: Callable[[float, int], float],
                    upwind: bool) -> float | None:
    """The best upwind (downwind) VMG angle near the best grid row, degrees, or None.

    ``speeds`` are the speeds (m/s) of the rows ``twa_deg`` (0 in the no-go zone) and
    ``speed_at(angle, j)`` the speed at any angle, warm-started from row ``j``.
    """
    sign = 1.0 if upwind else -1.0
    rows = [j for j, v in enumerate(speeds) if v > 0 and (twa_deg[j] <= 90.0) == upwind]
    if not rows:
        return None
    best = max(rows, key=lambda j: sign * speeds[j] * math.cos(math.radians(twa_deg[j])))
    lo = twa_deg[best - 1] if best > 0 else twa_deg[best]
    hi = twa_deg[best + 1] if best + 1 < len(twa_deg) else twa_deg[best]
    if hi <= lo:
        return twa_deg[best]

    def neg_vmg(angle: float) -> float:
        return -sign * speed_at(angle, best) * math.cos(math.radians(angle))

    res = minimize_scalar(neg_vmg, bounds=(lo, hi), method="bounded", options={"xatol": _VMG_XTOL_DEG})
    angle = float(res.x) if res.fun < neg_vmg(twa_deg[best]) else twa_deg[best]
    return round(angle, TWA_DECIMALS)


def _both_vmg_angles(twa_deg: Sequence[float], speeds: Sequence[float],
                     speed_at: Callable[[float, int], float]) -> list[float]:
    """Best upwind and downwind VMG angles (those that exist), degrees; arguments as :func:`_best_vmg_angle`."""
    found = (_best_vmg_angle(twa_deg, speeds, speed_at, upwind) for upwind in (True, False))
    return [a for a in found if a is not None]


def _vmg_angles(params: BoatParams, tws_ms: float, twa_deg: Sequence[float]) -> list[float]:
    """Best upwind and downwind VMG heading angles of one true wind speed, degrees (those that exist)."""
    states = _sweep(params, tws_ms, twa_deg)

    def speed_at(angle: float, j: int) -> float:
        return steady_state(params, tws_ms, angle, initial_guess=states[j]).speed_ms

    return _both_vmg_angles(twa_deg, [0.0 if s is None else s.speed_ms for s in states], speed_at)


def _course_vmg_angles(params: BoatParams, tws_ms: float, twa_deg: Sequence[float]) -> list[float]:
    """Best upwind and downwind VMG course angles of one true wind speed, degrees (those that exist).

    Only steady courses count: gybing above the largest course angle makes good no more VMG
    than that course, so the best downwind angle is at most the largest course (rounded).
    """
    course_map = _CourseMap(params, tws_ms)

    def speed_at(angle: float, _j: int) -> float:
        state = course_map.state(angle)
        return 0.0 if state is None else state.speed_ms

    return _both_vmg_angles(twa_deg, [speed_at(a, 0) for a in twa_deg], speed_at)


_SOLVERS = {"heading": (_column, _vmg_angles), "course": (_course_column, _course_vmg_angles)}
"""Column and VMG-angle functions of each kind of angle of :data:`ANGLES`."""


def _merge_angles(rows: Sequence[float], extra: Sequence[float]) -> list[float]:
    """``rows`` plus each of ``extra`` (in order) at least :data:`VMG_MERGE_DEG` from every row kept so far."""
    kept = list(rows)
    for angle in extra:
        if min(abs(angle - r) for r in kept) >= VMG_MERGE_DEG:
            kept.append(angle)
    return sorted(kept)


def _map(fun: Callable[[BoatParams, float, list[float]], _T], params: BoatParams, speeds: list[float], twa: list[float],
         workers: int) -> list[_T]:
    """``fun(params, s, twa)`` for each wind speed ``s``, in worker processes if asked."""
    if workers > 1 and len(speeds) > 1:
        with ProcessPoolExecutor(max_workers=min(workers, len(speeds))) as pool:
            return list(pool.map(fun, [params] * len(speeds), speeds, [twa] * len(speeds)))
    return [fun(params, s, twa) for s in speeds]


def polar_from_model(
    params: BoatParams | None = None,
    tws_kn: ArrayLike = DEFAULT_TWS_KN,
    twa_deg: ArrayLike = DEFAULT_TWA_DEG,
    *,
    angle: str = "heading",
    vmg_angles: bool = False,
    workers: int = 1,
    name: str | None = None,
) -> Polar:
    """Generate a polar from the model's steady states.

    Parameters
    ----------
    params : BoatParams, optional
        Boat parameters (default: the shipped robotic sailboat).
    tws_kn : array_like
        True wind speeds, knots, strictly increasing, >= 0 (a 0 column is all zeros).
    twa_deg : array_like
        True wind angles, degrees, within [0, 180]; rounded to :data:`TWA_DECIMALS` decimals,
        after which they must be strictly increasing.
    angle : {"heading", "course"}
        What the TWA rows measure from: the heading (the angle the model is solved at), or the
        course over ground, heading + leeway (each row solved at the heading that makes it; see
        the module docstring).
    vmg_angles : bool
        Also solve at each column's best upwind and downwind VMG angle (rounded likewise;
        dropped when within :data:`VMG_MERGE_DEG` of a row).
    workers : int
        Worker processes (1 = in this process).
    name : str, optional
        Polar name (default: the parameter set's name).

    Returns
    -------
    sailopt.boat.Polar
        Boat speed through the water (with ``angle="course"``: made good along the course in
        still water), knots rounded to :data:`BSP_DECIMALS` decimals, shape (rows, len(tws_kn)).

    Raises
    ------
    ValueError
        If ``twa_deg`` is not strictly increasing within [0, 180] after rounding, or ``angle``
        is not one of :data:`ANGLES`.
    """
    if angle not in _SOLVERS:
        raise ValueError(f"angle must be one of {ANGLES}, got {angle!r}")
    column, vmg = _SOLVERS[angle]
    params = BoatParams() if params is None else params
    tws = np.asarray(tws_kn, dtype=float)
    twa = _twa_grid(twa_deg)
    start = time.perf_counter()
    tws_ms = [float(s) for s in kn_to_ms(tws)]
    jobs = [s for s in tws_ms if s > 0]
    if vmg_angles:
        extra = sorted(a for found in _map(vmg, params, jobs, twa, workers) for a in found)
        twa = _merge_angles(twa, extra)
    it = iter(_map(column, params, jobs, twa, workers))
    bsp = np.stack([next(it) if s > 0 else np.zeros(len(twa)) for s in tws_ms], axis=1)
    elapsed = time.perf_counter() - start
    logger.info("polar from model (%s angles): %d x %d points in %.2f s (%d worker(s))", angle, len(twa), len(tws),
                elapsed, workers)
    source = f"sailopt.sim.polar_from_model ({params.name}{', course angles' if angle == 'course' else ''})"
    return Polar(tws_kn=tws, twa_deg=np.asarray(twa), bsp_kn=np.round(ms_to_kn(bsp), BSP_DECIMALS),
                 name=name or params.name, source=source)


def write_model_polar(polar: Polar, path: str | os.PathLike, params_file: str | os.PathLike, *,
                      angle: str = "heading") -> Path:
    """Write a generated polar as an OpenCPN table after a line saying how it was made, atomically.

    Parameters
    ----------
    polar : Polar
        A polar from :func:`polar_from_model`.
    path : str or os.PathLike
        Destination file.
    params_file : str or os.PathLike
        The parameter file it was generated from (its name goes into the description).
    angle : {"heading", "course"}
        The ``angle`` it was generated with (the description says what TWA is).

    Returns
    -------
    pathlib.Path
        ``path``.

    Raises
    ------
    ValueError
        If ``angle`` is not one of :data:`ANGLES`.
    """
    if angle not in _SOLVERS:
        raise ValueError(f"angle must be one of {ANGLES}, got {angle!r}")
    path = Path(path)
    if angle == "heading":
        description = (
            f"# {path.stem}: generated by sailopt.sim.polar_from_model from {Path(params_file).name} "
            "(steady states of the 3-DOF model with the best sail; rows include each column's best VMG angles). "
            "TWS and boat speed in knots, TWA in degrees."
        )
    else:
        description = (
            f"# {path.stem}: generated by sailopt.sim.polar_from_model --course from {Path(params_file).name} "
            "(steady states of the 3-DOF model with the best sail, each at the heading whose course over ground, "
            "heading + leeway, makes the row's TWA; rows include each column's best VMG course angles). "
            "TWA is the COURSE angle: between the course over ground and the true wind, in degrees. "
            "TWS and speed (|v|, made good along the course in still water) in knots."
        )
    with atomic_path(path) as tmp:
        table = write_opencpn(polar, tmp).read_text(encoding="utf-8")
        tmp.write_text(f"{description}\n{table}", encoding="utf-8", newline="\n")
    return path


def main(argv: Sequence[str] | None = None) -> Path:
    """Regenerate the shipped heading (or, with --course, course) polar, or write it elsewhere."""
    parser = argparse.ArgumentParser(prog="python -m sailopt.sim.polar_from_model", description=main.__doc__)
    parser.add_argument("out", nargs="?", type=Path, default=None,
                        help="output .pol file (default: the shipped table of the chosen kind)")
    parser.add_argument("--course", action="store_true",
                        help="TWA rows are course-over-ground angles (heading + leeway), not heading angles")
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1, help="worker processes")
    args = parser.parse_args(argv)
    angle = "course" if args.course else "heading"
    out = args.out or (ROBOTIC_SAILBOAT_COURSE_POLAR_PATH if args.course else ROBOTIC_SAILBOAT_POLAR_PATH)
    polar = polar_from_model(BoatParams.from_file(DATA_PARAMS_PATH), angle=angle, vmg_angles=True,
                             workers=args.workers)
    out = write_model_polar(polar, out, DATA_PARAMS_PATH, angle=angle)
    logger.info("wrote %s (%d x %d, max %.3f kn)", out, *polar.bsp_kn.shape, float(polar.bsp_kn.max()))
    return out


if __name__ == "__main__":
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    main()
