"""Route refinement: polish a roadmap route into a locally optimal continuous one (CasADi + IPOPT).

A graph route zig-zags around the true optimum because its turning points are random roadmap
nodes. :func:`refine_route` moves those turning points (and the times the boat reaches them)
continuously to minimise the arrival time, then re-checks the result with the exact tools of
the router and keeps whichever route is valid and faster.

The nonlinear program
---------------------
Waypoints ``P_0 .. P_n`` of the graph route (start ``P_0``, goal ``P_n`` and via points stay
fixed), arrival times ``t_1 .. t_n`` (hours after departure, ``t_0 = 0``).

Variables
    ``lat_k, lon_k`` (degrees) of every movable waypoint, boxed within ``trust_radius_m`` of the
    graph position, inside the forecast grid and the land raster; ``t_k`` (h), and the times of
    the pieces inside every leg, within the forecast span.
Cost
    ``t_n``: the arrival time.
Leg model (the route physics of :func:`sailopt.routing.kernels.sail_leg`, with smooth interpolants)
    Leg ``k`` (``P_k -> P_{k+1}``, great-circle length ``L_k``) is cut into ``m_k`` pieces of
    equal length, :data:`PROGRAM_PIECES_PER_STEP` per forecast step (or step of the currents, when
    shorter) of its time under way on the starting route (the physics' own pieces,
    ``kernels.piece_limits``, on a leg the physics found unsailable, and on every leg when the
    coarse program's result is not faster). Piece ``j``
    covers the fractions ``a_j .. b_j`` of the leg between the times ``tau_j`` and ``tau_{j+1}``
    (``tau_0 = t_k + f_k``, after the graph route's manoeuvre ``f_k`` at ``P_k``; the last one is
    ``t_{k+1}``). At the piece's middle
    (on the great circle, at its own course there) and at its middle time, the wind ``(u, v)``
    comes from a cubic B-spline of the forecast over (time, lat, lon), cropped to the reachable
    box and time span; the true wind angle on the leg's own side is
    ``a = pi + atan2(-s_k sin d, -cos d)`` with ``d = twd - course`` and ``s_k = +-1`` the graph
    leg's tack (continuous through dead downwind, cut only at dead upwind); the boat speed ``v``
    comes from a cubic B-spline of the polar over (TWA, TWS) (:func:`polar_interpolant`).
Constraints
    * dynamics of every piece ``(tau_{j+1} - tau_j) v = (b_j - a_j) L_k`` (the implicit midpoint
      rule of the pieces the check sails with the explicit one);
    * no-go zone at every piece: ``beat(tws) - 0.5° <= a <= min(run(tws) + 10°, 179.9°)`` with
      ``beat`` and ``run`` the polar's best-VMG angles (B-splines over TWS), and
      :data:`EDGE_MARGIN_DEG` inside the TWAs the polar has speed at (:func:`_sailing_bounds`),
      which also keeps the tack side ``s_k``: a leg the wind would turn into the no-go zone while
      the boat sails it cannot be chosen;
    * duration of every piece: ``0 <= tau_{j+1} - tau_j <=`` :data:`PIECE_STRETCH` times the
      piece duration its leg was cut with (its value on the starting route when that is longer),
      so that the wind at a piece's middle stands for the wind along it. Without it a one-piece
      leg of a few minutes on the graph route grew into one of hours (the legs are bounded only
      by ``max_piece_m``), sampled at its middle alone: on an upwind passage through a front (the
      wind backing 70° in 6 h) every refined route had a leg whose start the wind had turned into
      the no-go zone;
    * ``min_leg_m <= L_k <= (1 - 1e-3) max_piece_m``, so the evaluator never splits a refined
      leg (the margin covers IPOPT's constraint tolerance);
    * land and obstacles: at points spaced ``sample_step_m`` along every leg that can reach
      them, a smooth signed distance to the nearest land or obstacle cell (Euclidean distance
      transform of the land raster with the obstacles burnt in, subsampled 2x, Gaussian-smoothed,
      cubic B-spline) must stay above ``land_margin_m`` plus a buffer (half a sample step and
      four raster cells), or above its value on the graph route when that is smaller. When the
      exact check below still finds land, the program is solved once more with 3x denser
      samples, twice the buffer and the raster not subsampled (whose 2x subsampling smooths
      islets away: the Molene archipelago, ~1 km off a refined leg).

Sailing conditions
------------------
With ``conditions`` (:class:`~sailopt.routing.conditions.SailingConditions`, whose module notes
hold the conventions) every exact sailing and the fine-step check take them as given, and the
program models them as the route physics does:

* **Polar**: the boat's, ``conditions.boat_polar(polar)`` (efficiency applied).
* **Currents**: a cubic B-spline of the current over the program's box and span
  (:func:`current_interpolant`) is subtracted from the wind: the polar is read in the wind over
  the water. Each piece gets a variable drift angle ``d`` (heading = course + ``d``, within
  ±90°) held by the current triangle ``s sin d + b = 0`` as an equality; its speed over the
  ground ``s cos d + a`` makes good its length in its duration and stays above
  :data:`SOG_MIN_MS`; the no-go margins are those of the heading. The starting drift angles are
  the triangle's roots at the starting route (scanned and bisected: :func:`_start_drift`).
  Measured against the alternative of unrolling fixed-point steps ``d <- asin(-b / s(c + d))``
  in every piece: three steps are within 1e-6 of the root (relative speed over the ground,
  median of random cases) but 10-100% off where the cross current exceeds half the boat speed
  near the beat angle (the robotic boat), and on upwind test passages in a 0.6 m/s cross
  current their program promised 5-6% more than the physics then gave (the variable's: 0.04-1.1%),
  and their refined routes were 5% slower.
* **Currents without data** (land, gaps, off the grid, out of the span and not held) are still
  water in the spline. With the field's ``nan_as_zero`` that is the physics' own rule; without
  it the physics cannot sail there, so a refined route that goes there is refused by the exact
  check (the refinement then keeps the graph route or an earlier accepted result). A held field
  (``hold``) is constant beyond its span, as in the physics.
* **Limits**: ``max_lat`` and ``min_lat`` bound the waypoints' boxes (inside by a piece's
  great-circle bulge, :func:`_lat_inset`, so the leg's middles obey them too);
  ``max_tws_kn`` bounds the wind over the water at every piece's middle and end, and
  ``max_gust_kn`` and ``max_wave_m`` bound B-splines of the forecast's ``gust`` and
  ``wave_height`` there (missing values as 0: they break no limit, as in the physics), each
  :data:`LIMIT_INSET` inside the limit (the physics samples every few minutes: a leg ending at
  the limit would cross it in its great-circle bulge). As with the no-go margins, a violation
  at the starting route may stay, never grow.
* **Motoring**: the speed through the water switches smoothly (a logistic in the polar's speed,
  :data:`MOTOR_BLEND_KN` wide) from the polar's to ``motor_speed_kn`` below ``motor_below_kn``.
  The no-go margins stay those of sailing (a piece the starting route motors in the no-go zone
  may stay there, not go deeper); the exact physics, which motors anywhere, has the last word.
* Without currents, wind, gust or wave limits and engine (``conditions`` None or
  ``SailingConditions()``, or only an efficiency or latitude limits) the program is the
  still-water one above, expression for expression.

Dropping the graph's excursions
-------------------------------
The program keeps the graph route's tack and gybe structure, but a roadmap route often has
extra short excursions onto the other side and back, each costing its full manoeuvre time.
After the structure-keeping solve (from its result when accepted, else from the graph route
itself), runs of legs on one side are tried shortest first: the run's legs are moved, with their own vectors, onto a neighbouring run on the same
side (the one beyond the adjacent opposite run with fewer legs; the waypoints in between
shift by the run's displacement; start, goal and via points stay). An interior run so loses
its pair of manoeuvres, a run at either end its single one. The moved polyline is sailed
exactly; when it is already faster than the current best (in a steady wind it is, by the
manoeuvre times saved) the program is solved again from it (its waypoints, tack sides,
manoeuvres and times), and the result replaces the current best only when it passes the
acceptance below and is faster. First all the moves are made at once, without solving: runs
are moved, shortest first, while the moved polyline sails faster exactly and stays clear of land
and obstacles; that polyline is itself a candidate (it needs no solve), and the program is solved
once from it (a zig-zag upwind graph route with ten excursions needs one solve, not ten). Then,
from an accepted route only, greedily, one run at a time: after every gain the
runs are listed again; at most ``MANOEUVRE_SOLVES`` solves in all, sharing as many IPOPT
iterations as the first solve took (``DROP_MIN_ITERATIONS`` at least).
The refined route may therefore have fewer manoeuvres than the graph route, never more.

Acceptance
----------
The solver's last iterate is sailed by :func:`sailopt.routing.evaluate.evaluate_path` (the
search's physics, with ``max_piece_m`` and the sailing conditions) and every leg is checked with
:meth:`LandMask.segments_on_land` (exact on the land raster, as the roadmap's edges are) and
:meth:`Obstacles.segments_blocked`. It replaces the graph route only when it is valid, faster
in that physics, and faster in the independent fine-step check
(:func:`sailopt.routing.sailcheck.sail_check`) than the graph route is there; any solver error
returns the graph route.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import time as _time
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from scipy.interpolate import make_interp_spline
from scipy.ndimage import distance_transform_edt, gaussian_filter

from sailopt.errors import ArgumentError, ArgumentTypeError, NoRouteError
from sailopt.geo import EARTH_RADIUS_M, distance_m, distance_m_casadi, intermediate_points, leg_point_casadi
from sailopt.routing.conditions import STILL_WATER, SailingConditions
from sailopt.routing.evaluate import check_manoeuvre_times, evaluate_path
from sailopt.routing.kernels import STATUS_CURRENT_TIME, STATUS_NO_CURRENT, piece_limits
from sailopt.routing.land import GLOBE_STEP_DEG, M_PER_DEG_LAT, LandMask
from sailopt.routing.obstacles import Obstacles
from sailopt.routing.route import Route
from sailopt.routing.sailcheck import sail_check
from sailopt.units import KNOT_MS
from sailopt.weather.windfield import to_epoch_seconds

if TYPE_CHECKING:
    from sailopt.boat import Polar
    from sailopt.weather import CurrentField, WindField

_LOG = logging.getLogger(__name__)

BEAT_SLACK_DEG = 0.5
"""Allowed pinching below the polar's best-VMG upwind angle, degrees."""

RUN_MARGIN_DEG = 10.0
"""Allowed sailing deeper than the polar's best-VMG downwind angle, degrees."""

MAX_TWA_DEG = 179.9
"""Largest true wind angle of a refined leg, degrees: keeps every leg on its own side of dead downwind."""

EDGE_MARGIN_DEG = 2.5
"""How far inside the polar's sailing range (the TWAs with speed; at the top only where that ends
short of 180°) the program keeps every piece, degrees. A polar cut at an angle has its best-VMG
angle at the cut: a piece there, a little off in the program's smooth wind or turned by it within
the piece, is becalmed in the physics. Measured on eight downwind GFS passages of the course polar
with no speed 0.001° beyond 175° (the mission's dead-run cut): with 1° one refined route kept a
becalmed leg and four needed a second solve; with 2.5° none (each 1.3-2.9% faster than the graph)."""

LAND_ATTEMPTS = 2
"""Solves tried when the refined route touches land or an obstacle (each with 3x denser samples, 2x buffer,
the land raster not subsampled)."""

PHYSICS_ATTEMPTS = 2
"""Extra solves when a refined leg cannot be sailed in the route physics (the wind turns into the
no-go zone between the program's pieces): that leg and its neighbours are then cut into the
physics' own pieces (``kernels.piece_limits``) and the program is solved again."""

_LAND_REJECTION = "rejected: refined route touches"

_LAND_COARSEN = 2
"""Land raster cells merged per axis for the smooth distance of the program (1 when solved again for land)."""

_DEG = math.pi / 180.0
_HELD_COLUMNS = 3
"""Columns, at the table's spacing, over which the splines hold the polar's edge values (then clamped)."""

_SPLINE_POINTS = 4
"""Fewest grid points per axis that CasADi's cubic B-spline accepts."""

POLAR_SPLINE_KNOTS = 4
"""Points per polar table cell (TWA, TWS) the program's polar spline goes through, interpolated
bilinearly as the route physics does. Through the table's own points the cubic spline rose up to
3.0% above the bilinear polar (Class 40; 0.39% on average above the beat angle), where the
program is drawn to; with 4 points per cell at most 0.5%, 0.02% on average. On the 1050 nm GFS
passage Ushant -> Madeira the refinement then gains 0.64% instead of 0.50%."""

WIND_SPLINE_KNOTS = (3, 1, 1)
"""Points per forecast cell (time, lat, lon) the program's wind spline goes through, interpolated
as the route physics does (linear in time), so the smooth spline stays close to the physics' wind
between valid times. Through the valid times alone, a cubic spline in time misses a front's
linear veer between two steps: on the GFS 2026-03-04 Biscay passage (Class 40) the program then
promised 2.5% that the physics could not sail, and no refinement was accepted; with 3 points
per step it gains 0.47% (western approaches: 1.2%), checked by the fine-step sailing. Denser
splines (6 per step, or 2 per cell in space) gain up to 0.1% more there but make the default
route's refinement 2-3x slower."""

DENSE_MAX_PIECES = 200
"""Largest program (in pieces) solved again with the physics' own pieces when the first one is not
faster. Its cost grows with the pieces (IPOPT's Hessian of the wind spline calls: ~0.1 ms per
piece and iteration) and on ocean passages it was rarely faster: on a 1050 nm GFS passage (490
pieces) the second solve took 40-80 s and was not faster either."""

MANOEUVRE_SOLVES = 5
"""Most extra solves spent dropping the graph route's tack/gybe excursions (see :func:`refine_route`)."""

DROP_MIN_ITERATIONS = 100
"""IPOPT iterations that all the solves dropping excursions share: as many as the first solve
took, at least this many (and at most ``max_iter``). In a changing wind a moved excursion rarely
pays: on the shipped sample, five solves of single moved runs (600 iterations each, 26 s apiece)
gained nothing over the first solve (352 iterations, 14 s)."""


@dataclass(frozen=True, eq=False)
class RefineResult:
    """Outcome of :func:`refine_route`.

    Parameters
    ----------
    route : Route
        The better valid route: ``refined_route`` when ``improved``, else ``graph_route``.
    graph_route : Route
        The route given to :func:`refine_route`.
    refined_route : Route or None
        The refined route, exactly evaluated, whether accepted or not; None when the solver failed
        or its result could not be sailed.
    improved : bool
        Whether the refined route replaced the graph route.
    graph_duration_s : float
        Duration of the graph route, s.
    refined_duration_s : float or None
        Exact duration of the refined route, s; None when there is none.
    reason : str
        Why the refined route was accepted or rejected.
    solver_stats : mapping
        ``status`` (IPOPT's return status), ``success``, ``iterations``, ``nlp_duration_s`` (the
        program's own arrival time, s), ``variables``, ``constraints``, ``land_samples``,
        ``wall_s`` (total refinement wall time, s), ``piece_m`` (longest refined leg, m) and
        ``program_waypoints`` (the graph route's waypoints once its legs longer than ``piece_m``
        are cut: the refined route's); the solver entries are absent when no program was solved, and
        ``status`` is "moved polyline, not solved" when the returned route is the graph route with
        its excursions dropped, accepted without a solve (the other entries are the failed solve's).
        The solver entries describe the solve of the returned refined route. With
        ``drop_excursions`` (and a tack or gybe time above 0) also ``manoeuvre_solves`` (extra solves spent
        dropping excursions), ``manoeuvre_candidates_screened`` (candidates not solved: their
        moved polyline was not faster, or could not be sailed), ``pairs_removed`` (interior
        excursions dropped, two manoeuvres each),
        ``end_manoeuvres_removed`` (excursions dropped at either end, one each) and
        ``manoeuvres_removed`` (the graph route's tacks + gybes minus the refined route's).
    """

    route: Route
    graph_route: Route
    refined_route: Route | None
    improved: bool
    graph_duration_s: float
    refined_duration_s: float | None
    reason: str
    solver_stats: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        for name in ("route", "graph_route"):
            if not isinstance(getattr(self, name), Route):
                raise ArgumentTypeError(f"RefineResult.{name} must be a Route")
        if self.refined_route is not None and not isinstance(self.refined_route, Route):
            raise ArgumentTypeError("RefineResult.refined_route must be a Route or None")
        if self.improved and (self.refined_route is None or self.route is not self.refined_route):
            raise ArgumentError("an improved RefineResult must return its refined route")
        if not self.improved and self.route is not self.graph_route:
            raise ArgumentError("a RefineResult that did not improve must return the graph route")
        if (self.refined_route is None) != (self.refined_duration_s is None):
            raise ArgumentError("refined_duration_s must be given exactly when refined_route is")
        if not (math.isfinite(self.graph_duration_s) and self.graph_duration_s >= 0):
            raise ArgumentError(f"graph_duration_s must be finite and >= 0, got {self.graph_duration_s!r}")
        if not isinstance(self.reason, str) or not self.reason:
            raise ArgumentError("reason must be a non-empty str")
        object.__setattr__(self, "graph_duration_s", float(self.graph_duration_s))
        if self.refined_duration_s is not None:
            object.__setattr__(self, "refined_duration_s", float(self.refined_duration_s))
        object.__setattr__(self, "solver_stats", MappingProxyType(dict(self.solver_stats)))

    @property
    def gain_s(self) -> float:
        """Time saved by the returned route over the graph route, s (0 when not improved)."""
        return self.graph_duration_s - self.route.duration_s


class _Rejected(Exception):
    """Internal: the refinement cannot go on; the message is the reason."""


class _Unsailable(_Rejected):
    """Internal: leg ``leg`` of the program's result cannot be sailed in the route physics."""

    def __init__(self, message: str, leg: int) -> None:
        super().__init__(message)
        self.leg = leg


# --------------------------------------------------------------------------- interpolants


def _refine_axis(axis: np.ndarray, values: np.ndarray, dim: int, per_cell: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """Linearly interpolated points: ``per_cell`` per grid cell, and at least 4 in all (the B-spline's minimum)."""
    if axis.size >= _SPLINE_POINTS and per_cell == 1:
        return axis, values
    if axis.size >= _SPLINE_POINTS:
        steps = np.arange(per_cell) / per_cell
        new = np.concatenate([(axis[:-1, None] + steps[None, :] * np.diff(axis)[:, None]).ravel(), axis[-1:]])
    else:
        new = np.linspace(axis[0], axis[-1], max(_SPLINE_POINTS, (axis.size - 1) * per_cell + 1))
    i = np.clip(np.searchsorted(axis, new, side="right") - 1, 0, axis.size - 2)
    w = (new - axis[i]) / (axis[i + 1] - axis[i])
    shape = [1] * values.ndim
    shape[dim] = new.size
    w = w.reshape(shape)
    lo = np.take(values, i, axis=dim)
    hi = np.take(values, i + 1, axis=dim)
    return new, lo + w * (hi - lo)


def _bspline(name: str, axes: list[np.ndarray], values: np.ndarray) -> Any:
    """Interpolating cubic (not-a-knot) tensor B-spline of grid values ``(n1, .., nd, ncomp)`` as a CasADi Function.

    The same spline as ``casadi.interpolant(name, "bspline", ...)``, but with the coefficients
    fitted by SciPy one axis at a time, which is orders of magnitude faster on 3-D grids. It
    evaluates to zero outside the grid.
    """
    import casadi as ca

    coeffs = values
    knots = []
    for d, axis in enumerate(axes):
        spline = make_interp_spline(axis, np.moveaxis(coeffs, d, 0), k=3)
        coeffs = np.moveaxis(spline.c, 0, d)
        knots.append(spline.t.tolist())
    return ca.Function.bspline(name, knots, _casadi_values(coeffs).tolist(), [3] * len(axes), values.shape[-1], {})


def _casadi_values(values: np.ndarray) -> np.ndarray:
    """Grid values ``(n1, .., nd, ncomp)`` in CasADi's layout: component fastest, then axis 1, 2, ..."""
    order = (*range(values.ndim - 2, -1, -1), values.ndim - 1)
    return np.transpose(values, order).ravel()


def wind_interpolant(wind: Any, t0_s: float, t1_s: float, box: tuple[float, float, float, float]) -> Any:
    """A cubic B-spline of the forecast wind over a time span and a box, as a CasADi Function.

    Parameters
    ----------
    wind : sailopt.weather.WindField
        Forecast (at least two valid times).
    t0_s, t1_s : float
        Time span to cover, s since 1970-01-01T00:00Z; the crop takes the valid times around it.
    box : tuple of float
        ``(lat_min, lat_max, lon_min, lon_max)`` to cover, degrees, longitudes continuous in any
        convention (the crop takes the grid cells around it; periodic grids wrap).

    Returns
    -------
    fn : casadi.Function
        ``fn([t_h, lat_deg, lon_deg]) -> [u, v]`` (m/s), ``t_h`` in hours after ``t0_s``, with
        ``lon_deg`` in the convention of ``box``. Zero outside the cropped grid.
    domain : tuple of float
        ``(t_h_max, lat_min, lat_max, lon_min, lon_max)``: the covered span and box.
    """
    return _grid_interpolant(wind, (wind.u, wind.v), "sailopt_wind", t0_s, t1_s, box)


def _grid_interpolant(wind: Any, arrays: tuple[Any, ...], name: str, t0_s: float, t1_s: float,
                      box: tuple[float, float, float, float], *, nan_as_zero: bool = False) -> Any:
    """A cubic B-spline of grids of the forecast's shape (``arrays``, one component each) cropped as
    :func:`wind_interpolant` crops the wind; NaN cells of the crop are 0 with ``nan_as_zero``."""
    w_time = to_epoch_seconds(wind.time)
    if w_time.size < 2:
        raise _Rejected("the forecast has a single valid time")
    k0 = int(np.clip(np.searchsorted(w_time, t0_s, side="right") - 1, 0, w_time.size - 2))
    k1 = int(np.clip(np.searchsorted(w_time, t1_s, side="left"), k0 + 1, w_time.size - 1))
    lat_min, lat_max, lon_min, lon_max = box
    dlat, dlon = wind.lat_step_deg, wind.lon_step_deg
    j0 = int(np.clip(math.floor((lat_min - wind.lat[0]) / dlat), 0, wind.lat.size - 2))
    j1 = int(np.clip(math.ceil((lat_max - wind.lat[0]) / dlat), j0 + 1, wind.lat.size - 1))
    # grid columns in the box's convention: lon = wind.lon[0] + i * dlon + 360 * m
    if wind.is_global:
        shift = 360.0 * math.floor((lon_min - wind.lon[0]) / 360.0)
    else:  # the turn nearest the box: a box reaching west of the first column is not a turn away
        shift = 360.0 * round((0.5 * (lon_min + lon_max) - 0.5 * (wind.lon[0] + wind.lon[-1])) / 360.0)
    i0 = math.floor((lon_min - wind.lon[0] - shift) / dlon)
    i1 = math.ceil((lon_max - wind.lon[0] - shift) / dlon)
    if wind.is_global:
        cols = np.arange(i0, max(i1, i0 + 1) + 1) % wind.lon.size
        lon_axis = wind.lon[0] + shift + dlon * np.arange(i0, max(i1, i0 + 1) + 1)
    else:
        i0 = int(np.clip(i0, 0, wind.lon.size - 2))
        i1 = int(np.clip(i1, i0 + 1, wind.lon.size - 1))
        cols = np.arange(i0, i1 + 1)
        lon_axis = wind.lon[cols] + shift
    t_axis = (w_time[k0 : k1 + 1] - t0_s) / 3600.0
    lat_axis = np.asarray(wind.lat[j0 : j1 + 1], dtype=float)
    values = np.stack(
        [np.asarray(c, dtype=float)[k0 : k1 + 1, j0 : j1 + 1][:, :, cols] for c in arrays], axis=-1
    )
    if nan_as_zero:
        values = np.nan_to_num(values, nan=0.0)
    t_axis, values = _refine_axis(t_axis, values, 0, WIND_SPLINE_KNOTS[0])
    lat_axis, values = _refine_axis(lat_axis, values, 1, WIND_SPLINE_KNOTS[1])
    lon_axis, values = _refine_axis(np.asarray(lon_axis, dtype=float), values, 2, WIND_SPLINE_KNOTS[2])
    fn = _bspline(name, [t_axis, lat_axis, lon_axis], values)
    domain = (float(t_axis[-1]), float(lat_axis[0]), float(lat_axis[-1]), float(lon_axis[0]), float(lon_axis[-1]))
    return fn, domain


CURRENT_SPLINE_MAX_NODES = 256
"""Most grid nodes per axis of the program's current spline; a finer current grid (HF radar)
over a large box is subsampled to this many (every k-th node)."""


def current_interpolant(currents: CurrentField, t0_s: float, t1_s: float,
                        box: tuple[float, float, float, float]) -> tuple[Any, int]:
    """A cubic B-spline of the surface current over a time span and a box, as a CasADi Function.

    The spline goes through the current at the field's own grid nodes around the box (one node
    beyond it, within the grid; every k-th node when more than :data:`CURRENT_SPLINE_MAX_NODES`
    per axis would be needed) and at its valid times within the span and the span's two ends,
    interpolated in time as :func:`wind_interpolant` does. The nodes are sampled with
    :meth:`CurrentField.sample` and the field's own ``hold``; nodes without data (land, gaps:
    either component NaN, as the route physics reads them; outside its time span when it is not
    held) are taken as still water, and so is everything beyond the grid (the spline is zero
    there). With ``nan_as_zero`` that is the rule of the route physics; without it the physics
    cannot sail there, and a refined route that goes there is refused by the exact check.

    Parameters
    ----------
    currents : sailopt.weather.CurrentField
        Surface current.
    t0_s, t1_s : float
        Time span to cover, s since 1970-01-01T00:00Z.
    box : tuple of float
        ``(lat_min, lat_max, lon_min, lon_max)`` to cover, degrees, longitudes continuous in any
        convention.

    Returns
    -------
    fn : casadi.Function
        ``fn([t_h, lat_deg, lon_deg]) -> [u, v]`` (m/s, eastward and northward), ``t_h`` in hours
        after ``t0_s``, ``lon_deg`` in the convention of ``box``. Zero outside the nodes.
    gaps : int
        Nodes (times x latitudes x longitudes) without data (either component NaN, or outside the
        field's span when it is not held), taken as still water.
    """
    lat_min, lat_max, lon_min, lon_max = box
    c_lat, c_lon = np.asarray(currents.lat, dtype=float), np.asarray(currents.lon, dtype=float)
    dlat = float(c_lat[1] - c_lat[0]) if c_lat.size > 1 else float(currents.resolution_deg)
    dlon = float(c_lon[1] - c_lon[0]) if c_lon.size > 1 else float(currents.resolution_deg)

    def nodes(axis: np.ndarray, step: float, low: float, high: float, periodic: bool) -> np.ndarray:
        """The grid's own values ``axis[k]`` (past its end ``+ 360`` per turn when ``periodic``) one node
        beyond ``low..high``; within the grid unless periodic (nodes beyond it would read as still
        water and bend the spline inside it)."""
        k0, k1 = math.floor((low - axis[0]) / step) - 1, math.ceil((high - axis[0]) / step) + 1
        if not periodic:
            k0, k1 = max(k0, 0), min(k1, axis.size - 1)
        stride = max(1, math.ceil((k1 - k0 + 1) / CURRENT_SPLINE_MAX_NODES))
        ks = np.arange(k0, k1 + 1, stride)
        if ks.size and ks[-1] != k1:
            ks = np.append(ks, k1)
        return axis[ks % axis.size] + 360.0 * (ks // axis.size)

    lat_axis = nodes(c_lat, dlat, lat_min, lat_max, False)
    # the grid's columns in the box's convention (the turn nearest the box, as for the wind)
    periodic = currents.is_global
    shift = 0.0 if periodic else 360.0 * round((0.5 * (lon_min + lon_max) - 0.5 * (c_lon[0] + c_lon[-1])) / 360.0)
    lon_axis = nodes(c_lon + shift, dlon, lon_min, lon_max, periodic)
    if lat_axis.size < 2 or lon_axis.size < 2:  # the box misses the grid: still water (or no data) throughout
        return _bspline("sailopt_current", [np.arange(4.0), np.arange(4.0), np.arange(4.0)], np.zeros((4, 4, 4, 2))), 0
    t1_s = max(float(t1_s), float(t0_s) + 3600.0)
    c_time = to_epoch_seconds(currents.time)
    times = np.concatenate([[t0_s], c_time[(c_time > t0_s) & (c_time < t1_s)], [t1_s]])
    sample = currents.sample(times[:, None, None], lat_axis[None, :, None], lon_axis[None, None, :], mask=True,
                             nan_as_zero=False)
    values = np.stack([sample.u, sample.v], axis=-1)
    missing = np.isnan(values).any(axis=-1)  # a node missing either component has no current (as in the physics)
    values[missing] = 0.0
    t_axis, values = _refine_axis((times - t0_s) / 3600.0, values, 0, WIND_SPLINE_KNOTS[0])
    lat_axis, values = _refine_axis(lat_axis, values, 1)
    lon_axis, values = _refine_axis(lon_axis, values, 2)
    return _bspline("sailopt_current", [t_axis, lat_axis, lon_axis], values), int(missing.sum())


_MIN_ROW_GAP_DEG = 1e-6
"""Rows of the polar spline closer than this (degrees) to the row before are left out (the spline's
points must be distinct; a table may have rows that float noise alone tells apart)."""


def _polar_rows(polar: Any, tws_kn: np.ndarray) -> np.ndarray:
    """TWA rows of the polar spline: the table's from 5° below its lowest beat angle over ``tws_kn``, to 180°
    (rows within :data:`_MIN_ROW_GAP_DEG` of the one before left out)."""
    beat = polar.beat_angle_deg(tws_kn)
    lowest_beat = float(np.min(beat[tws_kn > 0])) if np.any(tws_kn > 0) else 0.0
    rows = np.asarray(polar.twa_deg, dtype=float)
    first = rows[rows <= lowest_beat - 5.0]
    lo_row = float(first[-1]) if first.size else float(rows[0])
    rows = rows[rows >= lo_row]
    if rows[-1] < 180.0:
        rows = np.concatenate([rows, [180.0]])
    kept = [rows[0]]
    for row in rows[1:]:
        if row - kept[-1] >= _MIN_ROW_GAP_DEG:
            kept.append(row)
    kept[-1] = rows[-1]
    return np.asarray(kept)


_RANGE_STEP_DEG = 0.01
"""Spacing of the TWA grid (degrees, table rows added) on which :func:`_range_edges` finds the sailing range."""


def _range_edges(polar: Any, tws_kn: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Where the program's view of the polar's sailing range begins and ends at each TWS of ``tws_kn``
    (knots), degrees: :data:`EDGE_MARGIN_DEG` above the smallest TWA with speed and not below the
    first table row with speed (the cell before it ramps up from none, which a cubic spline
    cannot follow: it would ring beyond it); likewise at the largest TWA with speed where that is
    short of 180° (else 180). The range is found on a grid of :data:`_RANGE_STEP_DEG` with the
    table rows added (so within it); 0 and 180 where there is no speed at all."""
    tws = np.asarray(tws_kn, dtype=float)[:, None]
    rows = np.asarray(polar.twa_deg, dtype=float)
    grid = np.union1d(np.arange(round(180.0 / _RANGE_STEP_DEG) + 1) * _RANGE_STEP_DEG, rows)
    moving, sailing_rows = polar.speed_kn(tws, grid[None, :]) > 0.0, polar.speed_kn(tws, rows[None, :]) > 0.0
    some = moving.any(axis=1)

    def last(mask: np.ndarray) -> np.ndarray:
        return mask.shape[1] - 1 - np.argmax(mask[:, ::-1], axis=1)

    low = np.maximum(grid[np.argmax(moving, axis=1)] + EDGE_MARGIN_DEG, rows[np.argmax(sailing_rows, axis=1)])
    highest = grid[last(moving)]
    high = np.where(highest < 180.0, np.minimum(highest - EDGE_MARGIN_DEG, rows[last(sailing_rows)]), 180.0)
    return np.where(some, low, 0.0), np.where(some, high, 180.0)


def polar_interpolant(polar: Any) -> Any:
    """Cubic B-spline of the polar, as a CasADi Function.

    The boat speed spline interpolates the polar (with :meth:`Polar.speed_kn`'s rules) at its
    table rows from a little below its lowest beat angle up to 180° (and
    :data:`POLAR_SPLINE_KNOTS` points per cell), mirrored beyond 180° so it is smooth through dead
    downwind; below that row it falls linearly to 0 at 0° (the no-go zone is kept out by the
    constraints, not by the spline). At each TWS, closer than :data:`EDGE_MARGIN_DEG` to the edges
    of the TWAs with speed, it takes the polar's value at that distance: a polar cut at an angle
    (no speed 0.001° beyond it) has a step there, through which the cubic spline swung by
    hundreds of knots; the constraints keep the program that far inside
    (:func:`_sailing_bounds`). Above the last TWS column the table is held (over three more
    columns, then the TWS is clamped).

    Parameters
    ----------
    polar : sailopt.boat.Polar

    Returns
    -------
    casadi.Function
        ``speed([twa_deg, tws_kn]) -> bsp_kn`` for TWA in [0, 360] (symmetric about 180°).
    """
    import casadi as ca

    cols = np.asarray(polar.tws_kn, dtype=float)
    if cols[0] > 0:
        cols = np.concatenate([[0.0], cols])
    step = cols[-1] - cols[-2] if cols.size > 1 else cols[-1]
    tws = np.concatenate([cols, cols[-1] + step * np.arange(1, _HELD_COLUMNS + 1)])
    rows = _polar_rows(polar, tws)
    twa_axis = _refine_axis(rows, np.zeros((rows.size, 1)), 0, POLAR_SPLINE_KNOTS)[0]
    tws_axis = _refine_axis(tws, np.zeros((tws.size, 1)), 0, POLAR_SPLINE_KNOTS)[0]
    low, high = _range_edges(polar, tws_axis)
    table = polar.speed_kn(tws_axis[None, :], np.clip(twa_axis[:, None], low[None, :], high[None, :]))
    if rows[0] > 0:
        below = np.linspace(0.0, rows[0], 3 * POLAR_SPLINE_KNOTS + 1)[:-1]
        below_values = below[:, None] / rows[0] * table[:1]
    else:
        below, below_values = np.empty(0), np.empty((0, tws_axis.size))
    grid = np.concatenate([below, twa_axis, 360.0 - twa_axis[-2::-1], 360.0 - below[::-1]])
    values = np.vstack([below_values, table, table[-2::-1], below_values[::-1]])
    table_fn = _bspline("sailopt_polar_table", [grid, tws_axis], values[:, :, None])
    q = ca.MX.sym("q", 2)
    return ca.Function("sailopt_polar", [q], [table_fn(ca.vertcat(q[0], ca.fmin(ca.fmax(q[1], 0.0), tws[-1])))])


def _column_spline(name: str, values: np.ndarray, positive: np.ndarray, step: float) -> Any:
    """``fn(tws_kn)``: a cubic B-spline (CasADi Function) through ``values`` at the TWS columns ``positive``
    (knots), held over :data:`_HELD_COLUMNS` columns of ``step`` (knots) either side, then clamped."""
    import casadi as ca

    axis = np.concatenate([positive[0] - step * np.arange(_HELD_COLUMNS, 0, -1), positive,
                           positive[-1] + step * np.arange(1, _HELD_COLUMNS + 1)])
    held = np.concatenate([np.full(_HELD_COLUMNS, values[0]), values, np.full(_HELD_COLUMNS, values[-1])])
    fn = _bspline(f"sailopt_{name}_table", [axis], held[:, None])
    w = ca.MX.sym("w")
    return ca.Function(f"sailopt_{name}", [w], [fn(ca.fmin(ca.fmax(w, axis[0]), axis[-1]))])


def _sailing_bounds(polar: Any) -> tuple[Any, Any]:
    """The program's bounds on a piece's TWA (degrees), CasADi Functions of the TWS (knots).

    ``lower(tws)``: the beat angle less :data:`BEAT_SLACK_DEG`, and no closer than
    :data:`EDGE_MARGIN_DEG` to the smallest TWA with speed; ``upper(tws)``: the run angle plus
    :data:`RUN_MARGIN_DEG`, at most :data:`MAX_TWA_DEG`, and no closer than
    :data:`EDGE_MARGIN_DEG` to the largest TWA with speed when that is short of 180°
    (:func:`_range_edges`). Per TWS column, cubic B-splines through the columns' values
    (:func:`_column_spline`; between two columns a bilinear polar sails wherever either column
    does, so the interpolated edges lie inside its range).
    """
    import casadi as ca

    cols = np.asarray(polar.tws_kn, dtype=float)
    positive = cols[cols > 0]
    step = cols[-1] - cols[-2] if cols.size > 1 else cols[-1]
    low, high = _range_edges(polar, positive)
    beat, run = polar.no_go_deg(positive)
    upper_fn = _column_spline("upper", np.minimum(np.minimum(run + RUN_MARGIN_DEG, high), MAX_TWA_DEG), positive,
                              step)
    w = ca.MX.sym("w")
    return (_column_spline("lower", np.maximum(beat - BEAT_SLACK_DEG, low), positive, step),
            ca.Function("sailopt_upper", [w], [ca.fmin(upper_fn(w), MAX_TWA_DEG)]))


def _signed_distance(
    box: tuple[float, float, float, float], land: LandMask | None, obstacles: Obstacles | None, step_deg: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """Signed distance to the nearest land or obstacle cell over a box (m, negative inside), or None if clear.

    Returns the cell-centre latitude and longitude axes (degrees, longitudes in the box's
    convention) and the distances, shape ``(n_lat, n_lon)``. Cells outside the land raster count
    as land, as in :class:`LandMask`.
    """
    lat_min, lat_max, lon_min, lon_max = box
    lat_c = np.arange(lat_min + 0.5 * step_deg, lat_max, step_deg)
    lon_c = np.arange(lon_min + 0.5 * step_deg, lon_max, step_deg)
    if lat_c.size < 2 or lon_c.size < 2:
        return None
    la, lo = np.meshgrid(lat_c, lon_c, indexing="ij")
    blocked = np.zeros(la.shape, dtype=bool)
    if land is not None:
        blocked |= land.distance_to_land_m(la, lo) == 0.0
    if obstacles is not None and len(obstacles):
        blocked |= obstacles.contains(la, lo)
        b_lat, b_lon = obstacles.boundary_points(step_m=0.5 * step_deg * M_PER_DEG_LAT)
        rows = np.floor((b_lat - lat_min) / step_deg).astype(np.int64)
        cols = np.floor(np.mod(b_lon - lon_min, 360.0) / step_deg).astype(np.int64)
        ok = (rows >= 0) & (rows < lat_c.size) & (cols >= 0) & (cols < lon_c.size)
        blocked[rows[ok], cols[ok]] = True
    if not blocked.any():
        return None
    dy = step_deg * M_PER_DEG_LAT
    dx = dy * max(math.cos(math.radians(0.5 * (lat_min + lat_max))), 1e-3)
    if blocked.all():
        return lat_c, lon_c, np.full(blocked.shape, -1e9)
    outside = distance_transform_edt(~blocked, sampling=(dy, dx))
    inside = distance_transform_edt(blocked, sampling=(dy, dx))
    return lat_c, lon_c, np.where(blocked, -inside, outside)


def _land_spline(lat_c: np.ndarray, lon_c: np.ndarray, dist: np.ndarray, cap_m: float, k: int) -> Any:
    """Smooth signed distance: capped, subsampled by ``k``, Gaussian-smoothed, cubic B-spline (km)."""
    coarse = gaussian_filter(np.minimum(dist, cap_m)[::k, ::k] / 1000.0, sigma=1.0, mode="nearest")
    return _bspline("sailopt_land", [lat_c[::k], lon_c[::k]], coarse[:, :, None])


def _box_around(lat: np.ndarray, lon: np.ndarray, radius_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Half-widths (degrees of latitude, of longitude) of a box of ``radius_m`` around each point."""
    half_lat = np.full(lat.shape, radius_m / M_PER_DEG_LAT)
    half_lon = radius_m / (M_PER_DEG_LAT * np.maximum(np.cos(np.radians(np.minimum(np.abs(lat) + half_lat, 89.0))), 1e-3))
    return half_lat, half_lon


def refine_route(
    route: Route,
    wind: WindField,
    polar: Polar,
    *,
    land: LandMask | Literal["globe"] | None = "globe",
    obstacles: Obstacles | None = None,
    land_margin_m: float = 0.0,
    tack_time_s: float,
    gybe_time_s: float,
    max_iter: int = 600,
    max_piece_m: float | None = None,
    trust_radius_m: float | None = None,
    sample_step_m: float = 2000.0,
    max_wall_time_s: float = 120.0,
    drop_excursions: bool = True,
    conditions: SailingConditions | None = None,
) -> RefineResult:
    """Polish a graph route into a locally optimal continuous route, and keep the better of the two.

    Solves the nonlinear program of the module notes with IPOPT, then sails its result with
    :func:`~sailopt.routing.evaluate.evaluate_path` and checks every leg against land and
    obstacles. Then (with ``drop_excursions``) tries dropping the graph route's tack/gybe
    excursions, from the accepted result or else from the graph route (module notes), so the result may have fewer manoeuvres than the graph
    route, never more (``reason`` and ``solver_stats`` say how many were dropped). Never raises
    for a solver problem: the graph route is returned with the reason.

    Parameters
    ----------
    route : Route
        Route from the graph search (its first time is the departure; via points stay fixed).
    wind : sailopt.weather.WindField
        The forecast the route was planned in.
    polar : sailopt.boat.Polar
        Boat polar.
    land : LandMask, "globe" or None
        Land to keep clear of: a prepared mask (its own margin applies, raised to
        ``land_margin_m``), ``"globe"`` for global-land-mask over the reachable box, or None for
        open water.
    obstacles : Obstacles, optional
        Circles, lines and exclusion zones to avoid.
    land_margin_m : float
        Safety margin from land, m.
    tack_time_s, gybe_time_s : float
        Time lost per tack and per gybe, s (those the graph route was searched with).
    max_iter : int
        IPOPT iteration limit (>= 0).
    max_piece_m : float, optional
        Longest refined leg, m (also the evaluator's piece length); default the wind grid
        resolution along a meridian.
    trust_radius_m : float, optional
        How far each waypoint may move from its graph position (box half-width), m; default
        twice ``max_piece_m``.
    sample_step_m : float
        Spacing of the land and obstacle samples along each leg in the program, m.
    max_wall_time_s : float
        Wall-time limit of all the refinement's IPOPT solves together (counted from its start), s.
    drop_excursions : bool
        Try dropping the graph route's tack/gybe excursions after the first solve (from its result
        when accepted, else from the graph route; only when a manoeuvre costs time: with both
        times 0 there is nothing to save); False
        keeps the graph route's tack sides, so its number of manoeuvres (a gybe becomes a tack
        when the refined legs round it sail upwind).
    conditions : SailingConditions, optional
        Currents, hard limits, polar efficiency and motoring, those the graph route was searched
        with (default: still water, none of them). The program models them (module notes,
        "Sailing conditions"); every exact sailing and the fine-step check use them as given.

    Returns
    -------
    RefineResult
        The better of the graph and refined routes, both routes, their durations, the reason
        and the solver statistics.

    Raises
    ------
    sailopt.errors.ArgumentError
        Malformed settings (negative margins or times, non-positive lengths), or a gust or wave
        limit for a forecast without gusts or waves; a ``ValueError``.
    sailopt.errors.ArgumentTypeError
        ``conditions`` not a ``SailingConditions`` or None.
    """
    if conditions is not None and not isinstance(conditions, SailingConditions):
        raise ArgumentTypeError(f"conditions must be a SailingConditions or None, got {type(conditions).__name__}")
    cond = STILL_WATER if conditions is None else conditions
    cond.check_forecast(wind)
    tack_s, gybe_s = check_manoeuvre_times(tack_time_s, gybe_time_s)
    if not (math.isfinite(land_margin_m) and land_margin_m >= 0):
        raise ArgumentError(f"land_margin_m must be a finite number >= 0, got {land_margin_m!r}")
    if int(max_iter) != max_iter or max_iter < 0:
        raise ArgumentError(f"max_iter must be an integer >= 0, got {max_iter!r}")
    if not (math.isfinite(sample_step_m) and sample_step_m > 0):
        raise ArgumentError(f"sample_step_m must be positive, got {sample_step_m!r}")
    if not max_wall_time_s > 0:
        raise ArgumentError(f"max_wall_time_s must be positive, got {max_wall_time_s!r}")
    piece = wind.resolution_deg * M_PER_DEG_LAT if max_piece_m is None else float(max_piece_m)
    if not (math.isfinite(piece) and piece > 0):
        raise ArgumentError(f"max_piece_m must be positive, got {max_piece_m!r}")
    radius = 2.0 * piece if trust_radius_m is None else float(trust_radius_m)
    if not (math.isfinite(radius) and radius > 0):
        raise ArgumentError(f"trust_radius_m must be positive, got {trust_radius_m!r}")
    if isinstance(land, str) and land != "globe":
        raise ArgumentError(f"land must be a LandMask, 'globe' or None, got {land!r}")

    began = _time.perf_counter()
    graph_s = route.duration_s
    graph_check = sail_check(route.lat, route.lon, wind, polar, route.time[0], tack_time_s=tack_s, gybe_time_s=gybe_s,
                             conditions=cond)
    graph_check_s = graph_check.duration_s if graph_check.sailable else math.inf
    settings = _Settings(tack_s, gybe_s, float(land_margin_m), int(max_iter), piece, radius,
                         float(sample_step_m), float(max_wall_time_s), _program_piece_s(wind, cond.currents),
                         piece_limits(wind, piece)[1], graph_check_s, conditions=cond)
    stats: dict[str, Any] = {"check_graph_s": graph_check_s}
    refined: Route | None = None
    try:
        start = _split_long_legs(route, wind, polar, settings)
        stats.update(program_waypoints=start.n_waypoints, piece_m=piece)
        refined, reason, settings = _solve(route, wind, polar, land, obstacles, settings, stats, start)
        remaining = settings.max_wall_time_s - (_time.perf_counter() - began)
        dense_pieces = int(_pieces(route, dataclasses.replace(settings, piece_s=settings.dense_piece_s)).count.sum())
        if (not reason.startswith("accepted") and settings.piece_s > settings.dense_piece_s and remaining > 1.0
                and dense_pieces <= DENSE_MAX_PIECES):
            # the coarse program saw a cheaper physics than the legs have (a front within a piece):
            # solve once more with the physics' own pieces, in the time left
            _LOG.debug("refinement with %.0f s pieces: %s; again with %.0f s pieces", settings.piece_s, reason,
                       settings.dense_piece_s)
            stats["coarse_reason"] = reason
            dense = dataclasses.replace(settings, piece_s=settings.dense_piece_s, max_wall_time_s=remaining)
            refined, reason, settings = _solve(route, wind, polar, land, obstacles, dense, stats, start)
            settings = dataclasses.replace(settings, max_wall_time_s=float(max_wall_time_s))
        if drop_excursions and (tack_s > 0 or gybe_s > 0):
            # from the accepted refined route, else from the graph route itself (its moved polyline,
            # sailed exactly, can be accepted without a solve)
            iterations = min(max(DROP_MIN_ITERATIONS, stats.get("iterations", 0)), settings.max_iter)
            accepted = refined is not None and reason.startswith("accepted")
            dropped, dropped_reason = _drop_manoeuvres(route, refined if accepted else start, reason, accepted, wind,
                                                       polar, land, obstacles, settings, stats, began, iterations)
            if accepted or dropped_reason.startswith("accepted"):
                refined, reason = dropped, dropped_reason
    except _Rejected as exc:
        reason = str(exc)
    except Exception as exc:  # noqa: BLE001 - any CasADi/IPOPT failure must keep the graph route
        _LOG.warning("route refinement failed: %s: %s", type(exc).__name__, exc)
        reason = f"solver failed: {type(exc).__name__}: {exc}"
    stats["wall_s"] = _time.perf_counter() - began
    improved = refined is not None and reason.startswith("accepted")
    best = route
    if improved and refined is not None:
        refined = best = dataclasses.replace(refined, timings={**dict(route.timings), "refine_s": stats["wall_s"]})
    _LOG.info("route refinement: %s (graph %.1f s, refined %s, %.2f s)", reason, graph_s,
              "-" if refined is None else f"{refined.duration_s:.1f} s", stats["wall_s"])
    return RefineResult(
        route=best,
        graph_route=route,
        refined_route=refined,
        improved=improved,
        graph_duration_s=graph_s,
        refined_duration_s=None if refined is None else refined.duration_s,
        reason=reason,
        solver_stats=stats,
    )


@dataclass(frozen=True)
class _Settings:
    """The refinement's settings (:func:`refine_route`'s, checked): manoeuvre times ``tack_s``, ``gybe_s``
    (s), land margin ``margin_m``, IPOPT's ``max_iter`` and ``max_wall_time_s``, the longest leg
    ``piece_m`` and trust radius ``radius_m`` (m), the land sample spacing ``sample_step_m`` (m), the
    program's and the physics' piece durations ``piece_s``, ``dense_piece_s`` (s), the graph route's
    fine-step time ``graph_check_s`` (s), the land buffer's ``buffer_scale`` and raster subsampling
    ``land_coarsen``, the legs cut like the physics, ``dense_legs``, and the sailing ``conditions``."""

    tack_s: float
    gybe_s: float
    margin_m: float
    max_iter: int
    piece_m: float
    radius_m: float
    sample_step_m: float
    max_wall_time_s: float
    piece_s: float
    dense_piece_s: float
    graph_check_s: float = math.inf
    buffer_scale: float = 1.0
    land_coarsen: int = _LAND_COARSEN
    dense_legs: frozenset[int] = frozenset()
    conditions: SailingConditions = STILL_WATER


def _solve(
    route: Route, wind: Any, polar: Any, land: LandMask | Literal["globe"] | None, obstacles: Obstacles | None,
    settings: _Settings, stats: dict[str, Any], start: Route | None = None,
) -> tuple[Route | None, str, _Settings]:
    """:func:`_refine` until it is not rejected for land or for a leg the physics cannot sail.

    A refined leg the physics cannot sail is cut, with its neighbours, into the physics' own
    pieces (up to :data:`PHYSICS_ATTEMPTS` times); a route touching land is solved again with
    denser land samples (up to :data:`LAND_ATTEMPTS` solves). Returns the last result and the
    settings that produced it.
    """
    land_tries = physics_tries = 0
    while True:
        stats["attempts"] = stats.get("attempts", 0) + 1
        try:
            refined, reason = _refine(route, wind, polar, land, obstacles, settings, stats, start)
        except _Unsailable as exc:
            if physics_tries == PHYSICS_ATTEMPTS:
                raise
            physics_tries += 1
            _LOG.debug("refined leg %d cannot be sailed; the program samples it like the physics", exc.leg)
            legs = (route if start is None else start).n_waypoints - 1
            settings = dataclasses.replace(settings, dense_legs=settings.dense_legs | {
                k for k in (exc.leg - 1, exc.leg, exc.leg + 1) if 0 <= k < legs})
            continue
        land_tries += 1
        if not reason.startswith(_LAND_REJECTION) or land_tries == LAND_ATTEMPTS:
            return refined, reason, settings
        _LOG.debug("refined route touches land or an obstacle; denser land samples")
        settings = dataclasses.replace(settings, sample_step_m=settings.sample_step_m / 3.0,
                                       buffer_scale=2.0 * settings.buffer_scale, land_coarsen=1)


def _split_long_legs(route: Route, wind: Any, polar: Any, cfg: _Settings) -> Route:
    """The route with every leg longer than the piece length cut into equal great-circle legs.

    Roadmap edges may be longer than the piece length (the physics sails them in pieces); the
    program's legs may not (its start must be feasible). The cut route is sailed again by the
    physics: the same great circles, so the same time to round-off.
    """
    lat, lon = np.asarray(route.lat, dtype=float), np.asarray(route.lon, dtype=float)
    length = distance_m(lat[:-1], lon[:-1], lat[1:], lon[1:])
    count = np.maximum(1, np.ceil(length / cfg.piece_m - 1e-9)).astype(np.int64)
    if np.all(count == 1):
        return route
    leg = np.repeat(np.arange(count.size), count)
    frac = (np.arange(leg.size) - np.concatenate([[0], np.cumsum(count)[:-1]])[leg]) / count[leg]
    new_lat, new_lon = intermediate_points(lat[leg], lon[leg], lat[leg + 1], lon[leg + 1], frac)
    new_lat, new_lon = np.append(new_lat, lat[-1]), np.append(new_lon, lon[-1])
    first = np.concatenate([[0], np.cumsum(count)])
    via = tuple(int(first[k]) for k in route.via_index)
    return evaluate_path(new_lat, new_lon, wind, polar, route.time[0], cfg.tack_s, cfg.gybe_s, via_index=via,
                         conditions=cfg.conditions)


def _unwrapped(lon: np.ndarray) -> np.ndarray:
    """Longitudes made continuous along a polyline (each step taken the shorter way round), degrees."""
    lon = np.asarray(lon, dtype=float)
    return lon[0] + np.concatenate([[0.0], np.cumsum(np.mod(np.diff(lon) + 180.0, 360.0) - 180.0)])


def _tack_runs(route: Route) -> list[tuple[int, int]]:
    """Maximal runs ``(a, b)`` of consecutive legs ``a..b`` on the same tack side."""
    side = np.where(route.tack[:-1] >= 0, 1, -1)
    cuts = np.flatnonzero(np.diff(side) != 0) + 1
    first = np.concatenate([[0], cuts])
    last = np.concatenate([cuts - 1, [side.size - 1]])
    return [(int(a), int(b)) for a, b in zip(first, last)]


def _without_run(route: Route, runs: list[tuple[int, int]], i: int) -> tuple[np.ndarray, np.ndarray] | None:
    """``route``'s waypoints ``(lat, lon)`` with the excursion ``runs[i]`` moved onto a same-side run.

    The legs keep their own vectors (so their courses, and feasibility in a steady wind): the
    excursion's legs are taken out, which merges the neighbouring runs (an interior excursion
    loses its pair of manoeuvres, one at either end its single manoeuvre), and appended to the
    same-side run ``runs[i ± 2]`` beyond the adjacent opposite run with fewer legs (no new
    manoeuvre); the waypoints in between shift by the excursion's displacement, the start and
    goal stay. None when a via point would move or there is no other run on that side.
    """
    js = [j for j in (i + 2, i - 2) if 0 <= j < len(runs)]
    if not js:
        return None
    j = min(js, key=lambda j: runs[(i + j) // 2][1] - runs[(i + j) // 2][0])
    order = list(range(route.n_waypoints - 1))
    a, b = runs[i]
    moved = order[a : b + 1]
    rest = order[:a] + order[b + 1 :]
    pos = rest.index(runs[j][1]) + 1
    legs = rest[:pos] + moved + rest[pos:]
    lo, hi = (min(a, runs[j][1] + 1), max(b + 1, runs[j][1] + 1))
    if any(lo < v < hi for v in route.via_index):
        return None
    lat, lon = np.asarray(route.lat, dtype=float), _unwrapped(route.lon)
    lat_new = lat[0] + np.concatenate([[0.0], np.cumsum(np.diff(lat)[legs])])
    lon_new = lon[0] + np.concatenate([[0.0], np.cumsum(np.diff(lon)[legs])])
    lat_new[-1], lon_new[-1] = lat[-1], lon[-1]
    return lat_new, lon_new


def _land_mask(land: LandMask | Literal["globe"] | None, box: tuple[float, float, float, float],
               margin_m: float) -> LandMask | None:
    """The land to test against: ``land`` with at least ``margin_m`` (m), or global-land-mask over
    ``box`` (lat_min, lat_max, lon_min, lon_max, degrees) for ``"globe"``; None for open water."""
    if land is None:
        return None
    if isinstance(land, str):
        return LandMask.from_globe(*box, margin_m=margin_m)
    return dataclasses.replace(land, margin_m=margin_m) if margin_m > land.margin_m else land


COLLAPSE_MOVES = 200
"""Most run moves tried (each sailed exactly, no solve) when dropping all excursions at once."""


def _collapsed(
    best: Route, route: Route, wind: Any, polar: Any, land: LandMask | Literal["globe"] | None,
    obstacles: Obstacles | None, cfg: _Settings,
) -> tuple[Route, int, int, LandMask | None]:
    """``best`` with runs moved (:func:`_without_run`) while each move sails faster exactly and stays clear.

    No program is solved. Returns the moved route, sailed exactly, how many interior runs (a pair
    of manoeuvres each) and end runs (one each) were moved, and the land mask it was tested on
    (``land`` itself, or a global-land-mask raster round the route when it is ``"globe"``).
    """
    lat, lon = np.asarray(best.lat, dtype=float), _unwrapped(best.lon)
    pad = 2.0 * cfg.radius_m / M_PER_DEG_LAT
    clear_land = _land_mask(land, (float(lat.min() - pad), float(lat.max() + pad), float(lon.min() - 2 * pad),
                                   float(lon.max() + 2 * pad)), cfg.margin_m)

    def clear(lat: np.ndarray, lon: np.ndarray) -> bool:
        ends = (lat[:-1], lon[:-1], lat[1:], lon[1:])
        if clear_land is not None and np.any(clear_land.segments_on_land(*ends)):
            return False
        return obstacles is None or not len(obstacles) or not np.any(obstacles.segments_blocked(*ends))

    current, pairs, ends, tries = best, 0, 0, 0
    while tries < COLLAPSE_MOVES:
        runs = _tack_runs(current)
        lengths = np.asarray(current.cumulative_m, dtype=float)
        moved_one = False
        for i in sorted(range(len(runs)), key=lambda i: lengths[runs[i][1] + 1] - lengths[runs[i][0]]):
            if tries >= COLLAPSE_MOVES:
                break
            moved = _without_run(current, runs, i)
            if moved is None:
                continue
            tries += 1
            try:
                sailed = evaluate_path(*moved, wind, polar, route.time[0], cfg.tack_s, cfg.gybe_s, cfg.piece_m,
                                       via_index=current.via_index, conditions=cfg.conditions)
            except (NoRouteError, ValueError):
                continue
            if sailed.duration_s < current.duration_s and clear(*moved):
                interior = runs[i][0] > 0 and runs[i][1] < current.n_waypoints - 2
                pairs, ends = pairs + interior, ends + (not interior)
                current, moved_one = sailed, True
                break
        if not moved_one:
            break
    return current, pairs, ends, clear_land


def _drop_manoeuvres(
    route: Route, refined: Route, reason: str, accepted: bool, wind: Any, polar: Any,
    land: LandMask | Literal["globe"] | None, obstacles: Obstacles | None, cfg: _Settings,
    stats: dict[str, Any], began: float, iterations: int,
) -> tuple[Route, str]:
    """Drop tack/gybe excursions of ``refined``, re-solving from the route without them.

    ``refined`` is the accepted refined route, or (``accepted`` false: the first solve failed)
    the graph route with its long legs cut. First all excursions at once (:func:`_collapsed`):
    the moved polyline, sailed exactly, is itself a candidate (accepted as the solver's results
    are), and the program is solved from it; then, from an accepted route only, greedily one run
    at a time, shortest first. A
    candidate is solved only when its moved polyline, sailed exactly, is already faster than the
    current best (in a steady wind it is, by the manoeuvre times saved); its solution replaces the
    best only when it is valid (exactly evaluated, clear of land and obstacles) and faster. After
    each gain the runs are listed again. At most ``MANOEUVRE_SOLVES`` solves sharing
    ``iterations`` IPOPT iterations (so the result does not depend on the machine's speed), within
    ``max_wall_time_s`` of ``began``.
    """
    best, best_reason = refined, reason
    solves = pairs = ends = screened = 0
    budget = iterations

    def solve(start: Route, what: str) -> tuple[Route, str] | None:
        """The program solved from ``start``: its result and reason when accepted and faster than ``best``."""
        nonlocal solves, budget
        solves += 1
        cand_stats: dict[str, Any] = {}
        remaining = cfg.max_wall_time_s - (_time.perf_counter() - began)
        try:
            cand, cand_reason = _refine(route, wind, polar, land, obstacles, dataclasses.replace(
                cfg, max_iter=budget, max_wall_time_s=remaining, dense_legs=frozenset()), cand_stats, start)
        except Exception as exc:  # noqa: BLE001 - a failed candidate keeps the current best
            _LOG.debug("dropping %s failed: %s: %s", what, type(exc).__name__, exc)
            return None
        finally:
            budget -= max(1, cand_stats.get("iterations", budget))
        if cand is None or not cand_reason.startswith("accepted") or not cand.duration_s < best.duration_s - 1e-3:
            _LOG.debug("dropping %s: %s", what, cand_reason)
            return None
        stats.update({k: v for k, v in cand_stats.items() if k != "attempts"})
        return cand, cand_reason

    def affordable() -> bool:
        return (solves < MANOEUVRE_SOLVES and budget > 0
                and _time.perf_counter() - began < cfg.max_wall_time_s)

    collapsed, moved_pairs, moved_ends, clear_land = _collapsed(best, route, wind, polar, land, obstacles, cfg)
    if moved_pairs + moved_ends > (1 if accepted else 0):  # a single move is the greedy loop's first candidate
        what = f"{moved_pairs + moved_ends} runs at once"
        unsolved = {"status": "moved polyline, not solved"}
        try:
            moved, moved_reason = _check(route, wind, polar, np.asarray(collapsed.lat), np.asarray(collapsed.lon),
                                         float(to_epoch_seconds(route.time[0])), clear_land, obstacles, cfg, unsolved,
                                         collapsed.via_index)
        except _Rejected as exc:
            moved, moved_reason = None, str(exc)
        if moved is not None and moved_reason.startswith("accepted") and moved.duration_s < best.duration_s - 1e-3:
            best, best_reason, pairs, ends, accepted = moved, moved_reason, moved_pairs, moved_ends, True
            stats.update(unsolved)
        else:
            _LOG.debug("dropping %s without a solve: %s", what, moved_reason)
        if affordable():
            found = solve(collapsed, what)
            if found is not None:
                (best, best_reason), pairs, ends, accepted = found, moved_pairs, moved_ends, True
    while accepted and affordable():
        runs = _tack_runs(best)
        if len(runs) < 2:
            break
        lengths = np.asarray(best.cumulative_m, dtype=float)
        order = sorted(range(len(runs)), key=lambda i: lengths[runs[i][1] + 1] - lengths[runs[i][0]])
        gained = False
        for i in order:
            a, b = runs[i]
            if not affordable():
                break
            moved = _without_run(best, runs, i)
            if moved is None:
                continue
            try:  # the moved polyline, sailed exactly: its sides, manoeuvres and times start the program
                cand_start = evaluate_path(*moved, wind, polar, route.time[0], cfg.tack_s, cfg.gybe_s, cfg.piece_m,
                                           via_index=best.via_index, conditions=cfg.conditions)
            except (NoRouteError, ValueError) as exc:
                _LOG.debug("dropping legs %d..%d: the moved polyline cannot be sailed: %s", a, b, exc)
                screened += 1
                continue
            if not cand_start.duration_s < best.duration_s:
                _LOG.debug("dropping legs %d..%d: the moved polyline sails %.1f s, not faster", a, b,
                           cand_start.duration_s)
                screened += 1
                continue
            found = solve(cand_start, f"legs {a}..{b}")
            if found is None:
                continue
            interior = a > 0 and b < best.n_waypoints - 2
            pairs, ends = pairs + interior, ends + (not interior)
            best, best_reason = found
            gained = True
            break
        if not gained:
            break
    graph_count = route.tacks + route.gybes
    stats.update(manoeuvre_solves=solves, manoeuvre_candidates_screened=screened, pairs_removed=pairs,
                 end_manoeuvres_removed=ends, manoeuvres_removed=graph_count - (best.tacks + best.gybes))
    if solves:
        best_reason += (f"; removed {pairs} manoeuvre pair(s) and {ends} end manoeuvre(s) "
                        f"in {solves} extra solve(s)")
    return best, best_reason


def _refine(
    route: Route,
    wind: Any,
    polar: Any,
    land: LandMask | Literal["globe"] | None,
    obstacles: Obstacles | None,
    cfg: _Settings,
    stats: dict[str, Any],
    start: Route | None = None,
) -> tuple[Route | None, str]:
    """Build and solve the program, then evaluate and check its result; returns (route or None, reason).

    ``start`` is the sailed polyline whose waypoints, tack sides, manoeuvres and times the program
    starts from (default: ``route``); the result is always compared with ``route``. The steps:
    :func:`_program_area` (where the waypoints may go; the wind and land there), :func:`_program`
    (variables, dynamics, no-go zone, leg lengths), :func:`_clearance` (land and obstacles),
    :func:`_solve_program` (initial guess, bounds, IPOPT), :func:`_solution_waypoints`, and
    :func:`_check` (sailed with the exact physics, accepted or refused).
    """
    start = route if start is None else start
    obstacles = obstacles if obstacles is not None and len(obstacles) else None
    t_depart = float(to_epoch_seconds(route.time[0]))
    area = _program_area(route, start, wind, land, t_depart, cfg)
    program = _program(start, area, polar, cfg)
    clearance = _clearance(program, area, obstacles, cfg)
    x_opt = _solve_program(program, clearance, area, start, cfg, stats)
    lat_r, lon_r = _solution_waypoints(program, area, x_opt, start)
    return _check(route, wind, polar, lat_r, lon_r, t_depart, area.land, obstacles, cfg, stats, start.via_index)


@dataclass(frozen=True, eq=False)
class _Area:
    """Where the program's waypoints may go, and the forecast and land there.

    ``fixed`` marks the waypoints that stay (start, goal, via points); ``lat0``, ``lon0`` are the
    starting waypoints (degrees, longitudes continuous along the route); waypoint ``k`` stays in
    ``lat_lo[k]..lat_hi[k]``, ``lon_lo[k]..lon_hi[k]`` (degrees, a box that holds its start);
    ``wind_fn`` is the wind spline (:func:`wind_interpolant`) and ``t_end_h`` the end of the
    forecast it covers (h after departure); ``land`` the land the result is checked on (None: open
    water); ``model`` what the pieces take from the sailing conditions (None: still water, no
    limit on the wind, waves or gusts, no engine).
    """

    fixed: np.ndarray
    lat0: np.ndarray
    lon0: np.ndarray
    lat_lo: np.ndarray
    lat_hi: np.ndarray
    lon_lo: np.ndarray
    lon_hi: np.ndarray
    wind_fn: Any
    t_end_h: float
    land: LandMask | None
    model: _PieceModel | None = None

    @property
    def free(self) -> np.ndarray:
        """Indices of the movable waypoints."""
        return np.flatnonzero(~self.fixed)


def _fixed_waypoints(start: Route) -> np.ndarray:
    """Which waypoints of ``start`` stay put (start, goal, via points); refuses a route with none free."""
    n = start.n_waypoints
    fixed = np.zeros(n, dtype=bool)
    fixed[[0, n - 1, *start.via_index]] = True
    if fixed.all():
        raise _Rejected("nothing to refine: the route has no free waypoint")
    return fixed


def _program_area(route: Route, start: Route, wind: Any, land: LandMask | Literal["globe"] | None,
                  t_depart: float, cfg: _Settings) -> _Area:
    """The boxes of the waypoints and the wind spline and land over them.

    Each free waypoint of ``start`` may move ``cfg.radius_m`` (m) either way in latitude and
    longitude; the boxes are cut to the wind spline's grid (which covers them, over the time
    the passage can take: 1.5 times the slower of ``route`` and ``start``, plus 6 h, from
    ``t_depart``, s since 1970), to the land raster and to ``max_lat`` and ``min_lat``
    (:func:`_lat_inset` inside them). The splines of the currents, gusts and wave heights the
    conditions need cover the same box and span (:func:`_piece_model`).
    """
    fixed = _fixed_waypoints(start)
    lat0 = np.asarray(start.lat, dtype=float)
    lon0 = _unwrapped(np.asarray(start.lon, dtype=float))
    w_time = to_epoch_seconds(wind.time)
    half_lat, half_lon = _box_around(lat0, lon0, cfg.radius_m)
    half_lat[fixed], half_lon[fixed] = 0.0, 0.0
    box = (float(np.min(lat0 - half_lat)), float(np.max(lat0 + half_lat)),
           float(np.min(lon0 - half_lon)), float(np.max(lon0 + half_lon)))
    horizon_s = 1.5 * max(route.duration_s, start.duration_s) + 6 * 3600.0
    span_h = (min(float(w_time[-1]), t_depart + horizon_s) - t_depart) / 3600.0
    wind_fn, (t_max_h, w_lat0, w_lat1, w_lon0, w_lon1) = wind_interpolant(wind, t_depart, t_depart + span_h * 3600, box)
    inset_lat = 1e-6 + 1e-3 * wind.lat_step_deg
    inset_lon = 1e-6 + 1e-3 * wind.lon_step_deg
    lat_lo = np.maximum(lat0 - half_lat, w_lat0 + inset_lat)
    lat_hi = np.minimum(lat0 + half_lat, w_lat1 - inset_lat)
    lon_lo = np.maximum(lon0 - half_lon, w_lon0 + inset_lon)
    lon_hi = np.minimum(lon0 + half_lon, w_lon1 - inset_lon)
    cond = cfg.conditions
    if cond.max_lat is not None:
        lat_hi = np.minimum(lat_hi, cond.max_lat - _lat_inset(cond.max_lat, cfg.piece_m))
    if cond.min_lat is not None:
        lat_lo = np.maximum(lat_lo, cond.min_lat + _lat_inset(cond.min_lat, cfg.piece_m))
    exact_land = _land_mask(land, box, cfg.margin_m)
    if exact_land is not None:
        lat_lo, lat_hi, lon_lo, lon_hi = _inside_raster(exact_land, lon0, lat_lo, lat_hi, lon_lo, lon_hi)
    lat_lo, lat_hi = np.minimum(lat_lo, lat0), np.maximum(lat_hi, lat0)
    lon_lo, lon_hi = np.minimum(lon_lo, lon0), np.maximum(lon_hi, lon0)
    t_end_h = min(t_max_h, (float(w_time[-1]) - t_depart) / 3600.0)
    model = _piece_model(wind, cond, t_depart, t_depart + span_h * 3600, box)
    return _Area(fixed, lat0, lon0, lat_lo, lat_hi, lon_lo, lon_hi, wind_fn, t_end_h, exact_land, model)


def _lat_inset(lat_deg: float, piece_m: float) -> float:
    """How far inside a latitude limit (degrees) the program keeps its waypoints: a great-circle leg of
    ``piece_m`` (m) between two points at ``lat_deg`` bulges poleward by ``piece_m^2 tan(lat) / (8 R)``
    at its middle (12 m for 28 km at 45°), where the physics samples it; plus 1e-6° for IPOPT's
    bound relaxation."""
    bulge_m = piece_m ** 2 * math.tan(math.radians(min(abs(lat_deg), 89.0))) / (8.0 * EARTH_RADIUS_M)
    return 1e-6 + bulge_m / M_PER_DEG_LAT


def _piece_model(wind: Any, cond: SailingConditions, t0_s: float, t1_s: float,
                 box: tuple[float, float, float, float]) -> _PieceModel | None:
    """The pieces' view of the conditions over ``box`` and ``t0_s..t1_s`` (s since 1970), None when
    the program is the still-water one (no current, no wind, gust or wave limit, no engine; the
    latitude limits are bounds of the boxes). Gusts and wave heights missing (NaN) are 0 there:
    they break no limit, as in the physics."""
    if cond.currents is None and cond.max_tws_kn is None and cond.max_gust_kn is None and cond.max_wave_m is None \
            and not cond.motoring:
        return None
    current_fn = None if cond.currents is None else current_interpolant(cond.currents, t0_s, t1_s, box)[0]
    gust_fn = wave_fn = None
    if cond.max_gust_kn is not None:
        gust_fn = _grid_interpolant(wind, (wind.gust,), "sailopt_gust", t0_s, t1_s, box, nan_as_zero=True)[0]
    if cond.max_wave_m is not None:
        wave_fn = _grid_interpolant(wind, (wind.wave_height,), "sailopt_wave", t0_s, t1_s, box, nan_as_zero=True)[0]
    return _PieceModel(current_fn, gust_fn, wave_fn, cond.max_tws_kn, cond.max_gust_kn, cond.max_wave_m,
                       cond.motor_below_kn, cond.motor_speed_kn)


def _inside_raster(land: LandMask, lon0: np.ndarray, lat_lo: np.ndarray, lat_hi: np.ndarray, lon_lo: np.ndarray,
                   lon_hi: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The boxes ``lat_lo..lat_hi``, ``lon_lo..lon_hi`` (degrees) cut to the land raster's bounds (in the
    longitude convention of the waypoints ``lon0``)."""
    r_lat0, r_lat1, r_lon0, r_lon1 = land.bounds
    shift = 360.0 * np.floor((lon0 - r_lon0) / 360.0)
    return (np.maximum(lat_lo, r_lat0 + 1e-6), np.minimum(lat_hi, r_lat1 - 1e-6),
            np.maximum(lon_lo, r_lon0 + shift + 1e-6), np.minimum(lon_hi, r_lon1 + shift - 1e-6))


@dataclass(eq=False)
class _Program:
    """The nonlinear program of the module notes, without its land and obstacle constraints.

    ``x`` (CasADi MX) holds, each scaled to [0, 1] in its box, the free waypoints' latitudes
    (``s_lat`` degrees per unit), then their longitudes (``s_lon``), then the pieces' inner times
    and the waypoints' times, both over ``duration_h`` (the starting route's duration, h; the last
    one is the cost). ``lat``, ``lon`` are every waypoint as a row of expressions (degrees);
    ``margins`` the pieces' scaled margins to the lower and the upper TWA bound (2 x pieces); ``g``,
    ``lbg``, ``ubg`` the constraint blocks (piece dynamics, beat margins, run margins, leg
    lengths, then the sailing conditions' blocks of :func:`_conditions_piece`, one row per
    piece each) and their bounds; ``pieces`` the cut of the legs; ``spans`` every piece's
    duration over its ``pieces.span_h`` (kept in [0, :data:`PIECE_STRETCH`] by
    :func:`_solve_program`). With currents, ``n_drift``
    drift angles (one per piece, over 90°, in [-1, 1]) follow the longitudes among the
    variables, and the first conditions' block is the current triangle (an equality).
    """

    x: Any
    lat: Any
    lon: Any
    s_lat: np.ndarray
    s_lon: np.ndarray
    duration_h: float
    pieces: _Pieces
    margins: Any
    g: list[Any]
    lbg: list[np.ndarray]
    ubg: list[np.ndarray]
    spans: Any
    n_drift: int = 0

    @property
    def n_times(self) -> int:
        """Time variables: the pieces' inner times and the waypoints' (all but the start's)."""
        return int(np.sum(self.pieces.count - 1)) + self.pieces.count.size


def _program(start: Route, area: _Area, polar: Any, cfg: _Settings) -> _Program:
    """The program's variables, and its piece dynamics, no-go zone and leg length constraints.

    The pieces of the legs follow ``start``'s time under way (:func:`_pieces`), their manoeuvre
    times its manoeuvres (``cfg.tack_s``, ``cfg.gybe_s``, s) and their tack sides its tacks. The polar
    is the boat's (``cfg.conditions.boat_polar``); with a piece model (``area.model``) the pieces'
    further rows (speed over the ground, limits) follow the leg lengths, one block each.
    """
    import casadi as ca

    boat = cfg.conditions.boat_polar(polar)
    speed_fn = polar_interpolant(boat)
    lower_fn, upper_fn = _sailing_bounds(boat)
    pieces = _pieces(start, cfg)
    piece_fn, length_fn = _piece_functions(area.wind_fn, speed_fn, lower_fn, upper_fn, cfg.piece_m, area.model)
    n, free = start.n_waypoints, area.free
    s_lat = np.maximum(area.lat_hi[free] - area.lat_lo[free], 1e-9)
    s_lon = np.maximum(area.lon_hi[free] - area.lon_lo[free], 1e-9)
    duration_h = start.duration_s / 3600.0
    n_inner = int(np.sum(pieces.count - 1))
    n_drift = 0 if area.model is None else area.model.drift_variables * pieces.leg.size
    xv = ca.MX.sym("x", 2 * free.size + n_drift + n_inner + n - 1)
    lat_e = [ca.MX(float(v)) for v in area.lat0]
    lon_e = [ca.MX(float(v)) for v in area.lon0]
    for q, k in enumerate(free):
        lat_e[k] = area.lat_lo[k] + s_lat[q] * xv[q]
        lon_e[k] = area.lon_lo[k] + s_lon[q] * xv[free.size + q]
    lat_m, lon_m = ca.horzcat(*lat_e), ca.horzcat(*lon_e)
    tau_a, tau_b = _piece_times(start, pieces, xv, 2 * free.size + n_drift, duration_h, cfg)
    side = np.where(start.tack[:-1] >= 0, 1.0, -1.0)
    leg_of = pieces.leg.tolist()
    args = ca.vertcat(lat_m[0, leg_of], lon_m[0, leg_of], lat_m[0, [k + 1 for k in leg_of]],
                      lon_m[0, [k + 1 for k in leg_of]], ca.DM(pieces.frac_a).T, ca.DM(pieces.frac_b).T,
                      ca.horzcat(*tau_a), ca.horzcat(*tau_b), ca.DM(side[pieces.leg]).T)
    if n_drift:  # drift angles, scaled to [-1, 1] over +-90 degrees
        args = ca.vertcat(args, 0.5 * math.pi * xv[2 * free.size : 2 * free.size + n_drift].T)
    out = piece_fn.map(pieces.leg.size)(args)
    lengths = length_fn.map(n - 1)(ca.vertcat(lat_m[:-1], lon_m[:-1], lat_m[1:], lon_m[1:]))
    n_p = pieces.leg.size
    g = [ca.vec(out[0, :]), ca.vec(out[1, :]), ca.vec(out[2, :]), ca.vec(lengths)]
    lbg = [np.zeros(n_p), np.zeros(n_p), np.zeros(n_p), np.full(n - 1, _MIN_LEG_M / cfg.piece_m)]
    ubg = [np.zeros(n_p), np.full(n_p, np.inf), np.full(n_p, np.inf), np.full(n - 1, 1.0 - _PIECE_SLACK)]
    margins = ca.vertcat(ca.vec(out[1, :]), ca.vec(out[2, :]))
    for row in range(3, 3 + (0 if area.model is None else area.model.extra_rows)):
        g.append(ca.vec(out[row, :]))
        lbg.append(np.zeros(n_p))
        ubg.append(np.zeros(n_p) if n_drift and row == 3 else np.full(n_p, np.inf))  # the triangle: = 0
    spans = ca.vec((ca.horzcat(*tau_b) - ca.horzcat(*tau_a)) / ca.DM(pieces.span_h).T)
    return _Program(xv, lat_m, lon_m, s_lat, s_lon, duration_h, pieces, margins, g, lbg, ubg, spans, n_drift)


def _piece_times(start: Route, pieces: _Pieces, xv: Any, first: int, duration_h: float,
                 cfg: _Settings) -> tuple[list[Any], list[Any]]:
    """Start and end time of every piece (h after departure), as expressions of the variables ``xv``.

    A leg's first piece starts after the manoeuvre at its first waypoint (``start``'s, timed by
    ``cfg``), its last one ends at its last waypoint's time; the inner times are the variables from
    index ``first`` on, then the waypoints' times (both scaled by ``duration_h``, h).
    """
    import casadi as ca

    n = start.n_waypoints
    first_t = first + int(np.sum(pieces.count - 1))
    t_e = [ca.MX(0.0), *(duration_h * xv[first_t + k] for k in range(n - 1))]
    kinds = start.manoeuvres[:-1]
    f_h = np.select([kinds == "tack", kinds == "gybe"], [cfg.tack_s, cfg.gybe_s], 0.0) / 3600.0
    tau_a, tau_b, inner = [], [], first
    for k in range(n - 1):  # piece times: after the manoeuvre at the leg's start, then the inner ones
        times = [t_e[k] + f_h[k]]
        for _ in range(int(pieces.count[k]) - 1):
            times.append(duration_h * xv[inner])
            inner += 1
        times.append(t_e[k + 1])
        tau_a += times[:-1]
        tau_b += times[1:]
    return tau_a, tau_b


@dataclass(frozen=True, eq=False)
class _Constraints:
    """A block of constraints ``lb <= g <= ub`` (CasADi expression, numpy bounds) of ``count`` rows."""

    g: Any
    lb: np.ndarray
    ub: np.ndarray
    count: int


def _clearance(program: _Program, area: _Area, obstacles: Obstacles | None, cfg: _Settings) -> _Constraints | None:
    """Land and obstacle constraints: the smooth signed distance at samples along the legs that can reach them.

    Samples every ``cfg.sample_step_m`` (m) along each leg; only those whose starting position
    lies within reach of land or an obstacle get a constraint: the distance (km) above
    ``cfg.margin_m`` plus a buffer, or above its starting value when that is smaller. None when
    there is nothing to keep clear of nearby.
    """
    import casadi as ca

    exact_land = area.land
    if exact_land is None and obstacles is None:
        return None
    lat0, lon0 = area.lat0, area.lon0
    n = lat0.size
    step = GLOBE_STEP_DEG if exact_land is None else exact_land.step_deg
    pad = (cfg.sample_step_m + cfg.margin_m) / M_PER_DEG_LAT + 2 * step
    raster_box = (float(area.lat_lo.min() - pad), float(area.lat_hi.max() + pad), float(area.lon_lo.min() - pad),
                  float(area.lon_hi.max() + pad))
    sd = _signed_distance(raster_box, exact_land, obstacles, step)
    if sd is None:
        return None
    buffer = cfg.buffer_scale * (0.5 * cfg.sample_step_m + (2.0 + cfg.land_coarsen) * step * M_PER_DEG_LAT)
    reach = math.sqrt(2.0) * cfg.radius_m + cfg.margin_m + buffer
    dist_fn = _land_spline(*sd, cap_m=reach + cfg.sample_step_m, k=cfg.land_coarsen)
    per_leg = max(1, math.ceil(cfg.piece_m / cfg.sample_step_m))
    frac = (np.arange(per_leg) + 0.5) / per_leg
    k_of = np.repeat(np.arange(n - 1), per_leg)
    f_of = np.tile(frac, n - 1)
    q_lat0 = lat0[k_of] + f_of * (lat0[k_of + 1] - lat0[k_of])
    q_lon0 = lon0[k_of] + f_of * (lon0[k_of + 1] - lon0[k_of])
    d0 = 1000.0 * np.asarray(dist_fn.map(k_of.size)(np.vstack([q_lat0, q_lon0]))).ravel()  # m
    near = np.flatnonzero(d0 < reach)
    if not near.size:
        return None
    k_n, f_n = k_of[near], ca.DM(f_of[near]).T
    a, b = k_n.tolist(), (k_n + 1).tolist()
    lat_m, lon_m = program.lat, program.lon
    q_lat = lat_m[0, a] + f_n * (lat_m[0, b] - lat_m[0, a])
    q_lon = lon_m[0, a] + f_n * (lon_m[0, b] - lon_m[0, a])
    d = dist_fn.map(near.size)(ca.vertcat(q_lat, q_lon))
    return _Constraints(ca.vec(d), np.minimum(cfg.margin_m + buffer, d0[near]) / 1000.0,
                        np.full(near.size, np.inf), int(near.size))


def _initial_guess(program: _Program, area: _Area, start: Route) -> np.ndarray:
    """The variables at ``start`` (its waypoints, the drift angles solving the triangle there, its pieces'
    inner times and its waypoints' times), scaled."""
    free = area.free
    x0 = np.concatenate([
        (area.lat0[free] - area.lat_lo[free]) / program.s_lat,
        (area.lon0[free] - area.lon_lo[free]) / program.s_lon,
        np.zeros(program.n_drift),
        program.pieces.inner_times_h / program.duration_h,
        np.asarray(start.elapsed_s[1:], dtype=float) / 3600.0 / program.duration_h,
    ])
    if program.n_drift:
        x0[2 * free.size : 2 * free.size + program.n_drift] = _start_drift(program, x0, 2 * free.size) / (0.5 * math.pi)
    return x0


DRIFT_SCAN_DEG = 1.0
"""Step of the scan for the starting drift angles, degrees (as the route physics' ``kernels.drift_angle``)."""


def _start_drift(program: _Program, x0: np.ndarray, first: int) -> np.ndarray:
    """Drift angles (rad) solving the program's current triangle at ``x0`` (its drift block from ``first`` ignored).

    For every piece, the root of ``s(c + d) sin d + b`` closest to 0: scanned outward from 0 in
    steps of :data:`DRIFT_SCAN_DEG` on the side opposing the cross current ``b`` up to 90°, then
    bisected; the scan's smallest residual where there is no root (the start cannot hold its
    course there in the program's smooth polar; the solver moves it).
    """
    import casadi as ca

    triangle = ca.Function("sailopt_triangle", [program.x], [program.g[4]])
    n = program.n_drift
    x = x0.copy()

    def residual(d: np.ndarray) -> np.ndarray:
        x[first : first + n] = d / (0.5 * math.pi)
        return np.asarray(triangle(x)).ravel()

    cross = residual(np.zeros(n))  # = b, the current to the right of the course
    sign = np.where(cross > 0, -1.0, 1.0)
    lo, f_lo = np.zeros(n), cross.copy()
    hi = np.full(n, np.nan)
    best, best_f = np.zeros(n), np.abs(cross)
    for k in range(1, math.ceil(90.0 / DRIFT_SCAN_DEG) + 1):
        scanning = np.isnan(hi) & (cross != 0)
        if not scanning.any():
            break
        d = sign * math.radians(min(k * DRIFT_SCAN_DEG, 90.0))
        f = residual(np.where(scanning, d, lo))
        closer = scanning & (np.abs(f) < best_f)
        best[closer], best_f[closer] = d[closer], np.abs(f[closer])
        crossed = scanning & ((f > 0) != (f_lo > 0))
        hi[crossed] = d[crossed]
        keep = scanning & ~crossed
        lo[keep], f_lo[keep] = d[keep], f[keep]
    found = ~np.isnan(hi)
    hi = np.where(found, hi, lo)
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        f = residual(np.where(found, mid, lo))
        same = (f > 0) == (f_lo > 0)
        lo = np.where(found & same, mid, lo)
        f_lo = np.where(found & same, f, f_lo)
        hi = np.where(found & ~same, mid, hi)
    return np.where(cross == 0, 0.0, np.where(found, 0.5 * (lo + hi), best))


def _solve_program(program: _Program, clearance: _Constraints | None, area: _Area, start: Route, cfg: _Settings,
                   stats: dict[str, Any]) -> np.ndarray:
    """Solve the program with IPOPT from ``start``; returns the solver's last iterate (scaled variables).

    The waypoints stay in their boxes, the times within the forecast; ``stats`` gets IPOPT's
    status, success and iterations, the program's arrival time (s) and its size. Refuses a
    non-finite iterate.
    """
    import casadi as ca

    x0 = _initial_guess(program, area, start)
    n_free = area.free.size
    t_cap = area.t_end_h / program.duration_h
    lbx = np.concatenate([np.zeros(2 * n_free), -np.ones(program.n_drift), np.zeros(program.n_times)])
    ubx = np.concatenate([np.ones(2 * n_free), np.ones(program.n_drift), np.full(program.n_times, t_cap)])
    lbg, ubg = list(program.lbg), list(program.ubg)
    # the start is feasible by construction: a graph leg pinched below the beat angle (or run
    # deeper than the run angle) may stay as it is, never go further (else IPOPT can declare the
    # whole program infeasible: a 1000 nm upwind route with 70 such legs)
    n_p = program.pieces.leg.size
    margins = np.asarray(ca.Function("sailopt_start_margins", [program.x], [program.margins])(x0)).ravel()
    lbg[1], lbg[2] = np.minimum(0.0, margins[:n_p]), np.minimum(0.0, margins[n_p:])
    if len(program.g) > 4:  # likewise the sailing conditions' inequalities (speed over the ground, limits)
        rows = np.asarray(ca.Function("sailopt_start_conditions", [program.x], [ca.vertcat(*program.g[4:])])(x0))
        for block, values in enumerate(np.split(rows.ravel(), len(program.g) - 4), start=4):
            if np.all(np.isinf(ubg[block])):
                lbg[block] = np.minimum(lbg[block], values)
    # every piece within PIECE_STRETCH times the duration its leg was cut with: its middle's wind must
    # stand for the wind along it (a one-piece leg stretched over hours misses a front's turn into the no-go zone)
    spans = np.asarray(ca.Function("sailopt_start_spans", [program.x], [program.spans])(x0)).ravel()
    g_parts = [*program.g, program.spans]
    lbg.append(np.zeros(n_p))
    ubg.append(np.maximum(PIECE_STRETCH, spans))
    if clearance is not None:
        g_parts.append(clearance.g)
        lbg.append(clearance.lb)
        ubg.append(clearance.ub)
    g = ca.vertcat(*g_parts)
    xv = program.x
    # adaptive barrier update: on the GFS Biscay passage (fronts, 10 min pieces) the monotone one ran
    # into the 600-iteration limit (41 s); adaptive converges in 62 iterations (6 s), same route
    solver = ca.nlpsol("sailopt_refine", "ipopt", {"x": xv, "f": xv[-1], "g": g}, {
        "ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes",
        "ipopt.max_iter": cfg.max_iter, "ipopt.max_wall_time": cfg.max_wall_time_s,
        "ipopt.tol": 1e-10, "ipopt.acceptable_tol": 1e-7, "ipopt.mu_strategy": "adaptive", "error_on_fail": False,
    })
    sol = solver(x0=x0, lbx=lbx, ubx=ubx, lbg=np.concatenate(lbg), ubg=np.concatenate(ubg))
    solver_stats = solver.stats()
    x_opt = np.asarray(sol["x"]).ravel()
    stats.update(
        status=str(solver_stats.get("return_status", "")),
        success=bool(solver_stats.get("success", False)),
        iterations=int(solver_stats.get("iter_count", -1)),
        nlp_duration_s=float(x_opt[-1] * program.duration_h * 3600.0),
        variables=int(x_opt.size),
        constraints=int(g.shape[0]),
        land_samples=0 if clearance is None else clearance.count,
    )
    if not np.all(np.isfinite(x_opt)):
        raise _Rejected(f"solver failed: {stats['status']} (non-finite iterate)")
    return x_opt


def _solution_waypoints(program: _Program, area: _Area, x_opt: np.ndarray,
                        start: Route) -> tuple[np.ndarray, np.ndarray]:
    """The waypoints (lat, lon, degrees) of the scaled solution ``x_opt``, longitudes in ``start``'s convention."""
    free = area.free
    lat_r, lon_r = area.lat0.copy(), area.lon0.copy()
    lat_r[free] = area.lat_lo[free] + program.s_lat * x_opt[: free.size]
    lon_r[free] = area.lon_lo[free] + program.s_lon * x_opt[free.size : 2 * free.size]
    return lat_r, lon_r + (float(start.lon[0]) - area.lon0[0])


@dataclass(frozen=True)
class _Pieces:
    """How the program cuts the legs into pieces (the route physics' pieces, fixed in number).

    ``count[k]`` pieces for leg ``k``; per piece, its ``leg``, the fractions ``frac_a`` ..
    ``frac_b`` of the leg it covers and the piece duration its leg was cut with, ``span_h`` (h; the
    program lets it take up to :data:`PIECE_STRETCH` times that); ``inner_times_h`` the starting
    values of the piece times inside the legs (h after departure, leg by leg).
    """

    count: np.ndarray
    leg: np.ndarray
    frac_a: np.ndarray
    frac_b: np.ndarray
    inner_times_h: np.ndarray
    span_h: np.ndarray


PROGRAM_PIECES_PER_STEP = 4
"""Pieces of a leg per forecast time step in the program (at least).

Between two valid times the forecast's wind is linear in time, so a piece spanning at most half
a step is timed by the midpoint rule to second order in the wind's change; the program's result
is then sailed with the exact physics (pieces of ``kernels.piece_limits``) and the fine-step
check. Measured on the shipped sample's default route (legs of ~3 h in 3 h steps): one piece per
leg leaves the refined route 0.13% slower than pieces of 10 min, two pieces 0.006%, at 1/30 of
the cost (2.5 s against 78 s: the program's cost grows with its pieces' wind spline calls). On
the 1050 nm GFS passage Ushant -> Madeira (fronts) two pieces per step were not faster in the
physics than the graph route, four gained 0.64% in 9 s."""


PIECE_STRETCH = 1.0
"""How many times the duration its leg was cut with a program piece may last. A trade-off, measured
(one run each): with 1, six upwind and downwind passages through the front of the mission's
forecast (course polar) are all refined, 2-8% faster, but the shipped sample's default route
(93.6 h, robotic polar) is not (IPOPT stops at its 600 iterations, 1.0% slower than the graph
route); with 2 (a quarter-step piece may span half a step) that route gains 1.13%, but the
uniform-wind circle-obstacle case of tests/test_refine.py is not refined (0.3% slower, where 1
gains 2.3%); unbounded, four of the six passages are refined into legs the physics cannot sail."""


def _program_piece_s(wind: Any, currents: Any = None) -> float:
    """Longest piece of the program, s: the forecast's shortest step (and the currents', when they have
    several) over :data:`PROGRAM_PIECES_PER_STEP`."""
    times = to_epoch_seconds(wind.time)
    step = float(np.min(np.diff(times))) if times.size > 1 else math.inf
    if currents is not None and currents.time.size > 1:
        step = min(step, float(np.min(np.diff(to_epoch_seconds(currents.time)))))
    return min(step / PROGRAM_PIECES_PER_STEP, 6 * 3600.0)


def _pieces(start: Route, cfg: _Settings) -> _Pieces:
    """Pieces of equal length per leg, as many as its time under way on ``start`` needs (``cfg.piece_s``; the
    physics' own ``cfg.dense_piece_s`` on ``cfg.dense_legs``)."""
    elapsed = np.asarray(start.elapsed_s, dtype=float)
    kinds = start.manoeuvres[:-1]
    f_s = np.select([kinds == "tack", kinds == "gybe"], [cfg.tack_s, cfg.gybe_s], 0.0)
    under_way = np.maximum(np.diff(elapsed) - f_s, 0.0)
    piece_s = np.full(under_way.size, cfg.piece_s)
    dense = [k for k in cfg.dense_legs if 0 <= k < under_way.size]
    piece_s[dense] = cfg.dense_piece_s
    count = np.maximum(1, np.ceil(under_way / piece_s - 1e-9)).astype(np.int64)
    leg = np.repeat(np.arange(count.size), count)
    first = np.concatenate([[0], np.cumsum(count)[:-1]])
    j = np.arange(leg.size) - first[leg]
    frac_a = j / count[leg]
    frac_b = (j + 1) / count[leg]
    inner = j > 0
    begin = elapsed[:-1] + f_s
    inner_times = (begin[leg] + frac_a * under_way[leg])[inner] / 3600.0
    return _Pieces(count, leg, frac_a, frac_b, inner_times, piece_s[leg] / 3600.0)


SOG_MIN_MS = 0.05
"""Smallest speed over the ground of a program piece with currents, m/s (keeps the piece times finite)."""

MOTOR_BLEND_KN = 0.02
"""Width of the program's smooth switch from sailing to motoring, knots of polar speed."""


@dataclass(frozen=True, eq=False)
class _PieceModel:
    """What the program's pieces take from the sailing conditions: the current spline (None: still
    water), the gust and wave-height splines, the limits (knots, m; None when unset) and the
    motoring rule (knots; None: no engine)."""

    current_fn: Any = None
    gust_fn: Any = None
    wave_fn: Any = None
    max_tws_kn: float | None = None
    max_gust_kn: float | None = None
    max_wave_m: float | None = None
    motor_below_kn: float | None = None
    motor_speed_kn: float | None = None

    @property
    def drift_variables(self) -> int:
        """Drift angles per piece among the program's variables (1 with currents, else 0)."""
        return int(self.current_fn is not None)

    @property
    def limit_rows(self) -> int:
        """Limit rows per piece: one per wind, gust or wave limit at its middle and at its end."""
        return 2 * sum(x is not None for x in (self.max_tws_kn, self.max_gust_kn, self.max_wave_m))

    @property
    def extra_rows(self) -> int:
        """Constraint rows per piece beyond the dynamics and the two no-go margins."""
        return 2 * self.drift_variables + self.limit_rows


def _piece_functions(wind_fn: Any, speed_fn: Any, lower_fn: Any, upper_fn: Any, piece_m: float,
                     model: _PieceModel | None = None) -> tuple[Any, Any]:
    """CasADi Functions of one piece (the route physics' midpoint rule) and of one leg's length.

    ``piece([lat1, lon1, lat2, lon2, fa, fb, ta, tb, side])`` for the piece ``fa..fb`` of the leg
    ``(lat1, lon1) -> (lat2, lon2)`` (degrees) sailed from ``ta`` to ``tb`` (h after departure) on
    the tack ``side`` (+-1) gives the scaled residual ``((tb - ta) v - (fb - fa) L) / piece_m``
    (``v`` the polar speed at the piece's middle, at the middle time) and the scaled margins
    ``twa - lower(tws)``, ``upper(tws) - twa`` (/10°) there (``lower_fn``, ``upper_fn``:
    :func:`_sailing_bounds`). ``length([lat1, lon1, lat2, lon2])`` is ``L / piece_m``. The
    geometry (``L``, the middle point and the course there) is :func:`sailopt.geo.leg_point_casadi`.
    With a ``model`` (currents, limits or motoring: :func:`_conditions_piece`) ``v`` is the speed
    over the ground, ``p`` has a 10th entry with currents (the drift angle) and further rows
    follow the margins; without one, this is the still-water program.
    """
    import casadi as ca

    p = ca.MX.sym("p", 9 + (0 if model is None else model.drift_variables))
    if model is not None:
        piece = ca.Function("sailopt_piece", [p], [_conditions_piece(p, wind_fn, speed_fn, lower_fn, upper_fn, piece_m,
                                                                     model)])
    else:
        length, lat_m, lon_m, sin_c, cos_c = leg_point_casadi(p[0], p[1], p[2], p[3], 0.5 * (p[4] + p[5]))
        uv = wind_fn(ca.vertcat(0.5 * (p[6] + p[7]), lat_m, lon_m))
        tws = ca.sqrt(uv[0] ** 2 + uv[1] ** 2 + 1e-12)
        sin_w, cos_w = -uv[0] / tws, -uv[1] / tws  # direction the wind comes from
        sin_d = sin_w * cos_c - cos_w * sin_c
        cos_d = cos_w * cos_c + sin_w * sin_c
        twa = 180.0 + ca.atan2(-p[8] * sin_d, -cos_d) / _DEG  # degrees on the leg's own side
        tws_kn = tws / KNOT_MS
        bsp = speed_fn(ca.vertcat(twa, tws_kn)) * KNOT_MS
        dyn = (p[7] - p[6]) * 3600.0 * bsp - (p[5] - p[4]) * length
        low = twa - lower_fn(tws_kn)
        high = upper_fn(tws_kn) - twa
        piece = ca.Function("sailopt_piece", [p], [ca.vertcat(dyn / piece_m, low / 10.0, high / 10.0)])
    q = ca.MX.sym("q", 4)
    leg_length = distance_m_casadi(q[0], q[1], q[2], q[3])
    return piece, ca.Function("sailopt_leg_length", [q], [leg_length / piece_m])


LIMIT_INSET = 1e-3
"""Fraction of a wind, gust or wave limit the program keeps below it (the physics samples a leg every
few minutes, the program at its pieces' middles and ends)."""


def _conditions_piece(p: Any, wind_fn: Any, speed_fn: Any, lower_fn: Any, upper_fn: Any, piece_m: float,
                      model: _PieceModel) -> Any:
    """The rows of one piece under sailing conditions (``p`` as in :func:`_piece_functions`, plus
    ``p[9]``, the drift angle in rad, with currents).

    At the piece's middle (on the great circle, at its middle time) the polar is read in the wind
    over the water (the wind spline ``wind_fn`` minus the current's) on the heading ``c + d``
    (``c`` the course there, ``d`` = ``p[9]``); the speed over the ground ``s cos d + a`` (``s``
    the speed through the water, ``a`` the current along the course) times the piece's duration
    must make good its length, and ``s sin d + b = 0`` (``b`` the current to the right of the
    course: the current triangle) holds ``d``. With motoring, ``s`` switches smoothly (a logistic
    of width :data:`MOTOR_BLEND_KN`) to the engine's speed where the polar's is below
    ``motor_below_kn``. Rows: the dynamics, the margins to the bounds ``lower_fn``, ``upper_fn``
    (:func:`_sailing_bounds`) at the heading, then (with currents) the triangle's residual (m/s, an equality) and the speed over
    the ground above :data:`SOG_MIN_MS` (m/s), then the limits' margins at the piece's middle
    and at its end (:data:`LIMIT_INSET` inside): TWS over the water (/10 kn), gust (/10 kn),
    wave height (m).
    """
    import casadi as ca

    def at(f: Any, t: Any) -> tuple[Any, ...]:
        """Length, point ``[t, lat, lon]``, course (sine, cosine), wind over the water (u, v) and current
        (u, v) at fraction ``f`` of the leg, at time ``t``."""
        length, lat, lon, sin_c, cos_c = leg_point_casadi(p[0], p[1], p[2], p[3], f)
        where = ca.vertcat(t, lat, lon)
        uv = wind_fn(where)
        c_u = c_v = 0.0
        if model.current_fn is not None:
            current = model.current_fn(where)
            c_u, c_v = current[0], current[1]
        return length, where, sin_c, cos_c, uv[0] - c_u, uv[1] - c_v, c_u, c_v

    length, middle, sin_c, cos_c, u, v, c_u, c_v = at(0.5 * (p[4] + p[5]), 0.5 * (p[6] + p[7]))
    tws = ca.sqrt(u ** 2 + v ** 2 + 1e-12)
    sin_w, cos_w = -u / tws, -v / tws  # direction the wind over the water comes from
    tws_kn = tws / KNOT_MS

    def through_water(sin_h: Any, cos_h: Any) -> tuple[Any, Any]:
        """Speed through the water (m/s) and TWA (degrees, on the leg's own side) on a heading."""
        sin_d = sin_w * cos_h - cos_w * sin_h
        cos_d = cos_w * cos_h + sin_w * sin_h
        twa = 180.0 + ca.atan2(-p[8] * sin_d, -cos_d) / _DEG
        speed = speed_fn(ca.vertcat(twa, tws_kn))
        if model.motor_below_kn is not None:
            engine = 0.5 * (1.0 + ca.tanh(0.5 * (model.motor_below_kn - speed) / MOTOR_BLEND_KN))
            speed = speed + (model.motor_speed_kn - speed) * engine
        return speed * KNOT_MS, twa

    if model.current_fn is not None:  # the heading is the course plus the drift p[9], held to the triangle
        along = c_u * sin_c + c_v * cos_c
        right = c_u * cos_c - c_v * sin_c
        sin_drift, cos_drift = ca.sin(p[9]), ca.cos(p[9])
        stw, twa = through_water(sin_c * cos_drift + cos_c * sin_drift, cos_c * cos_drift - sin_c * sin_drift)
        sog = stw * cos_drift + along
    else:
        stw, twa = through_water(sin_c, cos_c)
        sog = stw
    dyn = (p[7] - p[6]) * 3600.0 * sog - (p[5] - p[4]) * length
    low = twa - lower_fn(tws_kn)
    high = upper_fn(tws_kn) - twa
    rows = [dyn / piece_m, low / 10.0, high / 10.0]
    if model.current_fn is not None:
        rows += [stw * sin_drift + right, sog - SOG_MIN_MS]
    if model.limit_rows:
        _, end, _, _, u_end, v_end, _, _ = at(p[5], p[7])
        keep = 1.0 - LIMIT_INSET
        for where, wu, wv in ((middle, u, v), (end, u_end, v_end)):
            if model.max_tws_kn is not None:
                rows.append((keep * model.max_tws_kn - ca.sqrt(wu ** 2 + wv ** 2 + 1e-12) / KNOT_MS) / 10.0)
            if model.max_gust_kn is not None:
                rows.append((keep * model.max_gust_kn - model.gust_fn(where) / KNOT_MS) / 10.0)
            if model.max_wave_m is not None:
                rows.append(keep * model.max_wave_m - model.wave_fn(where))
    return ca.vertcat(*rows)


_PIECE_SLACK = 1e-3
"""Refined legs stay this fraction below ``max_piece_m``: IPOPT meets constraints to about 1e-4
(relative), and a leg even a millimetre over the piece length would be split by the evaluator,
which then samples the wind elsewhere than the program did."""

_MIN_LEG_M = 50.0
"""Shortest refined leg, m (keeps waypoints apart and the great-circle formulas smooth)."""


def _check(
    route: Route, wind: Any, polar: Any, lat: np.ndarray, lon: np.ndarray, t_depart: float,
    land: LandMask | None, obstacles: Obstacles | None, cfg: _Settings, stats: Mapping[str, Any],
    via_index: tuple[int, ...],
) -> tuple[Route | None, str]:
    """Sail the refined waypoints exactly (:func:`_sail_refined`) and accept or refuse them (:func:`_verdict`)."""
    refined = _sail_refined(wind, polar, lat, lon, t_depart, cfg, stats, via_index)
    return refined, _verdict(route, refined, lat, lon, wind, polar, t_depart, land, obstacles, cfg, stats)


_UNSAMPLED = (STATUS_NO_CURRENT, STATUS_CURRENT_TIME)
"""Statuses of the physics that sampling a leg more densely cannot cure: the program's current spline
is still water where the currents have no data, however densely it is sampled."""


def _sail_refined(wind: Any, polar: Any, lat: np.ndarray, lon: np.ndarray, t_depart: float, cfg: _Settings,
                  stats: Mapping[str, Any], via_index: tuple[int, ...]) -> Route:
    """The refined waypoints (degrees) sailed by the route physics from ``t_depart`` (s since 1970).

    Raises :class:`_Unsailable` when one of the refined legs (none longer than a piece, and not
    yet cut like the physics) cannot be sailed, so the program can sample it as the physics does,
    and :class:`_Rejected` for any other failure (and for a leg needing currents where they have
    no data: :data:`_UNSAMPLED`).
    """
    try:
        return evaluate_path(lat, lon, wind, polar, t_depart, cfg.tack_s, cfg.gybe_s, cfg.piece_m,
                             via_index=via_index, conditions=cfg.conditions)
    except (NoRouteError, ValueError) as exc:
        text = f"refined route cannot be sailed ({stats.get('status')}): {exc}"
        leg = getattr(exc, "segment_index", None)
        unsplit = bool(np.all(distance_m(lat[:-1], lon[:-1], lat[1:], lon[1:]) <= cfg.piece_m))
        if leg is not None and unsplit and leg not in cfg.dense_legs and getattr(exc, "status", None) not in _UNSAMPLED:
            raise _Unsailable(text, leg) from exc
        raise _Rejected(text) from exc


def _verdict(route: Route, refined: Route, lat: np.ndarray, lon: np.ndarray, wind: Any, polar: Any, t_depart: float,
             land: LandMask | None, obstacles: Obstacles | None, cfg: _Settings, stats: Mapping[str, Any]) -> str:
    """Why ``refined`` (the waypoints ``lat``, ``lon`` sailed) is accepted (the reason starts with "accepted")
    or refused in place of the graph ``route``.

    Its legs must stay clear of land (exactly, on the raster) and of the obstacles, it must sail faster than
    ``route`` in the route physics, be sailable in the fine-step check and faster there than the
    graph route was (``cfg.graph_check_s``, s); ``stats`` gets its check time ``check_refined_s``.
    """
    if land is not None and np.any(land.segments_on_land(lat[:-1], lon[:-1], lat[1:], lon[1:])):
        return f"{_LAND_REJECTION} land or its margin ({stats.get('status')})"
    if obstacles is not None and np.any(obstacles.segments_blocked(lat[:-1], lon[:-1], lat[1:], lon[1:])):
        return f"{_LAND_REJECTION} an obstacle ({stats.get('status')})"
    gain = route.duration_s - refined.duration_s
    if not gain > 0:
        return f"not faster: refined {refined.duration_s:.1f} s >= graph {route.duration_s:.1f} s"
    check = sail_check(refined.lat, refined.lon, wind, polar, t_depart, tack_time_s=cfg.tack_s,
                       gybe_time_s=cfg.gybe_s, conditions=cfg.conditions)
    stats["check_refined_s"] = check.duration_s
    if not check.sailable:
        return f"rejected: the fine-step check cannot sail the refined route: {check.reason}"
    if not check.duration_s < cfg.graph_check_s:
        return (f"not faster in the fine-step check: refined {check.duration_s:.1f} s >= "
                f"graph {cfg.graph_check_s:.1f} s")
    return (f"accepted: {gain:.1f} s ({100 * gain / route.duration_s:.3f} %) faster "
            f"({stats.get('status')})")
