"""Compiled (numba) kernels shared by the route search and the route evaluator.

Everything the least-time search computes per segment lives here, once, so that
:func:`sailopt.routing.search.fastest_route` and :func:`sailopt.routing.evaluate.evaluate_path`
run literally the same code and agree to the last bit:

* wind sampling on a regular grid, bilinear in space and linear in time, with the rules of
  :meth:`sailopt.weather.WindField.sample` (border tolerance, periodic global longitudes, a
  single-step field valid only at its time);
* the polar lookup with the rules of :meth:`sailopt.boat.Polar.speed_kn`;
* the route physics (:func:`sail_leg`): a leg is sailed on its great circle in pieces of at most
  ``piece_m`` metres and ``piece_s`` seconds (:func:`piece_limits`), each timed by the speed over
  the ground at its middle, at the time the boat gets there; the speed over the ground comes from
  the current triangle (:func:`drift_angle`, :func:`sail`) with the polar read in the wind over the
  water (the conventions are :mod:`sailopt.routing.conditions`'s); a sample in the no-go zone, in a
  calm, against a current too strong, breaking a hard limit, outside the grid, the forecast span
  or the currents' data makes the leg unsailable;
* the manoeuvre rule between two consecutive segments (see :func:`manoeuvre_time`).

Labels
------
Every sailed piece gets one of four labels, ``label = side + 2 * downwind``: ``side`` is 0 with
the wind on starboard (TWA >= 0, TWA in [-180°, 180°)) and 1 with the wind on port; ``downwind``
is 1 when ``|TWA| >= 90°``. The manoeuvre between two legs depends only on the label of the first
one's last piece and that of the second one's start.

The environment ``env``
-----------------------
The physics kernels take one argument ``env = (wind, polar, current, limits)`` built by
:func:`sailing_env`:

* ``wind = (w_lat, w_lon, w_time, w_u, w_v, w_global)``: the field's latitude and longitude axes
  (degrees, ascending, regular), its valid times (float seconds since 1970-01-01T00:00Z), the
  components (m/s, shape ``(ntime, nlat, nlon)``, float32 or float64) and whether the longitudes
  wrap periodically (:func:`wind_arrays`);
* ``polar = (p_twa, p_tws, p_bsp)``: the table's TWA rows (degrees), its TWS columns (knots)
  extended with a 0 kn column when the table starts above 0 kn, and the boat speeds (knots, shape
  ``(ntwa, ntws)``) extended with zeros accordingly (:func:`polar_arrays`), of the polar with the
  efficiency applied;
* ``current``: the current's grid like the wind's, and flags (:func:`current_arrays`), or None;
* ``limits``: the hard limits and the motoring rule in SI units, with the gust and wave-height
  grids they read (:func:`limit_array`), or None.

None is a type of its own to numba: the kernels compiled for still water without limits prune
the current and the checks at compile time and cost what they did before currents existed.

Compilation
-----------
All kernels are cached ``numba.njit`` functions: the first call compiles (a few seconds), later
processes load the cache from ``__pycache__``. Every compiled function of the router lives in
this one module because numba's cache only notices edits to the file a function is defined in.
The one exception is the great-circle geometry (:func:`unit_vector`, :func:`chord_length`,
:func:`point_and_course`): it is compiled here from the scalar forms of :mod:`sailopt.geo`,
which holds it next to its numpy and CasADi forms. :data:`GEOMETRY_DIGEST` records those forms
(and the constants the kernels read from other modules); while it does not match them, the
kernels compile without their cache, so an edit there is never hidden by a stale cache.
"""

from __future__ import annotations

import ast
import hashlib
import inspect
import logging
import math
import textwrap
from typing import Any

import numba
import numpy as np

from sailopt import geo
from sailopt.geo import EARTH_RADIUS_M
from sailopt.routing.land import M_PER_DEG_LAT
from sailopt.units import KNOT_MS
from sailopt.weather.windfield import to_epoch_seconds

_LOG = logging.getLogger(__name__)

GEOMETRY_DIGEST = "17f69c4ad1633b7d"
""":func:`geometry_digest` of the code the kernels compile from other modules, as last cached. Set
it anew with any edit to the scalar forms of :mod:`sailopt.geo` or to the constants it covers
(editing this line also invalidates numba's cache of this file)."""


def geometry_digest() -> str:
    """SHA-256 (16 hex digits) of the code of :mod:`sailopt.geo`'s scalar forms (their source without
    docstrings) and of the constants the kernels read from other modules (``EARTH_RADIUS_M``,
    ``KNOT_MS``, ``geo``'s degree factors)."""
    parts = [_code_text(f) for f in (geo.unit_vector, geo.chord_length_m, geo.point_and_course)]
    parts.append(repr((EARTH_RADIUS_M, KNOT_MS, geo._DEG, geo._RAD2DEG)))
    return hashlib.sha256("\n".join(parts).encode()).hexdigest()[:16]


def _code_text(func: Any) -> str:
    """A function's source without its docstring (editing the docstring does not change the compiled code)."""
    lines = inspect.getsource(func).splitlines()
    body = ast.parse(textwrap.dedent("\n".join(lines))).body[0].body
    first = body[0]
    if isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant) and isinstance(first.value.value, str):
        del lines[first.lineno - 1 : first.end_lineno]
    return "\n".join(lines)


try:
    _DIGEST: str | None = geometry_digest()
except (OSError, TypeError):  # no source to read (a frozen install): compile, never trust a cache
    _DIGEST = None
_CACHE = _DIGEST == GEOMETRY_DIGEST
if _DIGEST is not None and not _CACHE:
    _LOG.warning("sailopt.geo's compiled great-circle forms differ from kernels.GEOMETRY_DIGEST (%s): the "
                 "kernels are compiled without numba's cache; set GEOMETRY_DIGEST = %r", GEOMETRY_DIGEST, _DIGEST)

BORDER_TOL_CELLS = 1e-6
"""Tolerance, in grid cells, for a query on the border of the wind grid (as in ``WindField``)."""

N_LABELS = 4
"""Labels per node: wind side (starboard/port) x upwind/downwind."""

STATUS_OK = 0
"""Segment status: sailable."""
STATUS_OUT_OF_TIME = 1
"""Segment status: the boat would sail it outside the forecast's time span."""
STATUS_OUT_OF_AREA = 2
"""Segment status: it leaves the forecast's grid."""
STATUS_NO_GO = 3
"""Segment status: zero boat speed because the heading is in the no-go zone (zero at any TWS)."""
STATUS_CALM = 4
"""Segment status: zero (or undefined) boat speed at an angle the polar can sail: not enough wind."""
STATUS_NO_HEADWAY = 5
"""Segment status: the current is too strong: no heading makes good the course with way on."""
STATUS_NO_CURRENT = 6
"""Segment status: it needs the current where the currents have no data (off their grid, land, a gap)."""
STATUS_CURRENT_TIME = 7
"""Segment status: it would be sailed outside the currents' time span (and they are not held)."""
STATUS_MAX_TWS = 8
"""Segment status: the true wind over the water exceeds ``max_tws_kn``."""
STATUS_MAX_GUST = 9
"""Segment status: the forecast gust exceeds ``max_gust_kn``."""
STATUS_MAX_WAVE = 10
"""Segment status: the significant wave height exceeds ``max_wave_m``."""
STATUS_MAX_LAT = 11
"""Segment status: it goes north of ``max_lat``."""
STATUS_MIN_LAT = 12
"""Segment status: it goes south of ``min_lat``."""
N_STATUS = 13
"""Number of status codes (the search's ``counts`` has one slot per code; slot 0 counts settled states)."""

STATUS_TEXT = {
    STATUS_OK: "sailable",
    STATUS_OUT_OF_TIME: "would be sailed outside the forecast's time span",
    STATUS_OUT_OF_AREA: "leaves the forecast's area",
    STATUS_NO_GO: "lies in the no-go zone (zero boat speed)",
    STATUS_CALM: "has too little wind (zero boat speed)",
    STATUS_NO_HEADWAY: "meets a current too strong to make way against",
    STATUS_NO_CURRENT: "needs currents where the currents file has no data (off its grid, land or a gap)",
    STATUS_CURRENT_TIME: "would be sailed outside the currents' time span (hold them to use the nearest step)",
    STATUS_MAX_TWS: "breaks max_tws_kn (true wind over the water above the limit)",
    STATUS_MAX_GUST: "breaks max_gust_kn (forecast gusts above the limit)",
    STATUS_MAX_WAVE: "breaks max_wave_m (significant wave height above the limit)",
    STATUS_MAX_LAT: "breaks max_lat (north of the limit)",
    STATUS_MIN_LAT: "breaks min_lat (south of the limit)",
}
"""Human-readable meaning of the segment statuses."""

LIMIT_STATUS = {
    "max_tws_kn": STATUS_MAX_TWS, "max_gust_kn": STATUS_MAX_GUST, "max_wave_m": STATUS_MAX_WAVE,
    "max_lat": STATUS_MAX_LAT, "min_lat": STATUS_MIN_LAT,
}
"""The status each hard limit of :class:`~sailopt.routing.conditions.SailingConditions` gives."""

LIM_MAX_TWS, LIM_MAX_GUST, LIM_MAX_WAVE, LIM_MAX_LAT, LIM_MIN_LAT, LIM_MOTOR_BELOW, LIM_MOTOR_SPEED = range(7)
"""Slots of the limits array (:func:`limit_array`)."""

DRIFT_SCAN_RAD = math.radians(1.0)
"""Step of :func:`drift_angle`'s outward scan for the first root, rad."""
DRIFT_SCAN_STEPS = 90
"""Scan steps of :func:`drift_angle` (90 steps of 1°: headings up to 90° off the course)."""
DRIFT_TOL_RAD = 1e-12
"""Bracket width at which :func:`drift_angle` stops, rad."""
DRIFT_MAX_ITER = 100
"""Most Illinois iterations of :func:`drift_angle` (it converges superlinearly: ~10)."""

_RAD2DEG = 180.0 / math.pi  # multiplied, as numpy.degrees does


def wind_arrays(wind: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, bool]:
    """The kernel arguments ``(w_lat, w_lon, w_time, w_u, w_v, w_global)`` of a ``WindField``."""
    return (
        np.ascontiguousarray(wind.lat, dtype=np.float64),
        np.ascontiguousarray(wind.lon, dtype=np.float64),
        np.ascontiguousarray(to_epoch_seconds(wind.time), dtype=np.float64),
        np.ascontiguousarray(wind.u),
        np.ascontiguousarray(wind.v),
        bool(wind.is_global),
    )


def polar_arrays(polar: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The kernel arguments ``(p_twa, p_tws, p_bsp)`` of a ``Polar`` (0 kn column added if missing)."""
    twa = np.ascontiguousarray(polar.twa_deg, dtype=np.float64)
    tws = np.asarray(polar.tws_kn, dtype=np.float64)
    bsp = np.asarray(polar.bsp_kn, dtype=np.float64)
    if tws[0] > 0:
        tws = np.concatenate([[0.0], tws])
        bsp = np.hstack([np.zeros((twa.size, 1)), bsp])
    return twa, np.ascontiguousarray(tws), np.ascontiguousarray(bsp)


def current_arrays(currents: Any) -> tuple | None:
    """The kernels' current ``(c_lat, c_lon, c_time, c_u, c_v, c_global, c_hold, c_fill)`` of a ``CurrentField``.

    The grid as :func:`wind_arrays` (NaN on land and gaps, or zero there with ``nan_as_zero``, as
    ``CurrentField.sample`` reads it); ``c_hold`` and ``c_fill`` are the field's ``hold`` and
    ``nan_as_zero`` (:func:`current_at`). None (still water) stays None: the
    kernels compiled for it skip the current altogether.
    """
    if currents is None:
        return None
    return (*wind_arrays(currents.sampling_grid), bool(currents.hold), bool(currents.nan_as_zero))


def limit_array(conditions: Any, wind: Any) -> tuple | None:
    """The kernels' limits ``(values, gust, wave)`` of a ``SailingConditions``, or None when it sets none.

    ``values`` holds the limits and the motoring rule in SI units at the slots ``LIM_*`` (inf, -inf
    or 0 when unset); ``gust`` and ``wave`` are the forecast's gust (m/s) and wave-height (m) grids
    when their limit is set, else empty. None (no limit, no engine) makes the kernels compiled for
    it skip the checks altogether.
    """
    if not conditions.limits() and not conditions.motoring:
        return None

    def given(value: float | None, scale: float, unset: float) -> float:
        return unset if value is None else float(value) * scale

    values = np.empty(7)
    values[LIM_MAX_TWS] = given(conditions.max_tws_kn, KNOT_MS, np.inf)
    values[LIM_MAX_GUST] = given(conditions.max_gust_kn, KNOT_MS, np.inf)
    values[LIM_MAX_WAVE] = given(conditions.max_wave_m, 1.0, np.inf)
    values[LIM_MAX_LAT] = given(conditions.max_lat, 1.0, np.inf)
    values[LIM_MIN_LAT] = given(conditions.min_lat, 1.0, -np.inf)
    values[LIM_MOTOR_BELOW] = given(conditions.motor_below_kn, KNOT_MS, 0.0)
    values[LIM_MOTOR_SPEED] = given(conditions.motor_speed_kn, KNOT_MS, 0.0)
    empty = np.zeros((0, 0, 0), dtype=np.asarray(wind.u).dtype)
    gust = np.ascontiguousarray(wind.gust, dtype=empty.dtype) if conditions.max_gust_kn is not None else empty
    wave = np.ascontiguousarray(wind.wave_height, dtype=empty.dtype) if conditions.max_wave_m is not None else empty
    return values, gust, wave


def sailing_env(wind: Any, polar: Any, conditions: Any = None) -> tuple:
    """The kernels' ``env``: ``(wind, polar, current, limits)`` for a forecast, a polar and conditions.

    ``wind`` is :func:`wind_arrays`; ``polar`` is :func:`polar_arrays` of the boat's polar
    (``conditions.boat_polar``: the efficiency applied); ``current`` is :func:`current_arrays`;
    ``limits`` is :func:`limit_array`. ``conditions`` None is still water without limits.

    Raises
    ------
    sailopt.errors.ArgumentError
        A gust or wave limit for a forecast without gusts or waves.
    """
    from sailopt.routing.conditions import STILL_WATER

    cond = STILL_WATER if conditions is None else conditions
    cond.check_forecast(wind)
    return (wind_arrays(wind), polar_arrays(cond.boat_polar(polar)), current_arrays(cond.currents),
            limit_array(cond, wind))


PIECE_MAX_S = 600.0
"""Longest piece of a leg in time, s (see :func:`piece_limits`)."""

MIN_PIECE_M = 1.0
"""Shortest piece of a leg (but its last), m: where the speed over the ground falls to nearly
nothing just ahead (a current the boat can barely stem), pieces cut to ``piece_s`` at that speed
would shrink without end; 1 m is far below any piece a sailing speed gives (0.0017 m/s x 600 s)."""

PIECES_PER_FORECAST_STEP = 18
"""Pieces of a leg per forecast time step at least (see :func:`piece_limits`)."""


def piece_limits(wind: Any, max_piece_m: float | None = None) -> tuple[float, float]:
    """The piece bounds ``(piece_m, piece_s)`` of :func:`sail_leg` for a forecast.

    ``piece_m`` is the wind grid's resolution along a meridian (the paper's bound on a segment),
    or ``max_piece_m`` when that is shorter. ``piece_s`` is the forecast's shortest time step over
    :data:`PIECES_PER_FORECAST_STEP`, at most :data:`PIECE_MAX_S` (10 min for the 3 h steps of
    GFS, 200 s for hourly AROME; docs/route-physics.md gives the measured error behind it).
    """
    piece_m = float(wind.resolution_deg) * M_PER_DEG_LAT
    if max_piece_m is not None:
        piece_m = min(piece_m, float(max_piece_m))
    times = to_epoch_seconds(wind.time)
    step = float(np.min(np.diff(times))) if times.size > 1 else math.inf
    return piece_m, min(PIECE_MAX_S, step / PIECES_PER_FORECAST_STEP)


def speed_bound_ms(wind: Any, polar: Any, conditions: Any = None) -> float:
    """A speed over the ground (m/s) no boat sailing this forecast can exceed: the search's A* bound.

    The boat's polar (``conditions.boat_polar``) at its largest over the columns up to the
    strongest wind over the water (the forecast's strongest wind plus the strongest current), and
    at that wind (the polar is bilinear, so no interpolated speed lies above the table values
    around it; above its last column the table is held); at least the engine's speed when the
    boat may motor; plus the strongest current.
    """
    from sailopt.routing.conditions import STILL_WATER

    cond = STILL_WATER if conditions is None else conditions
    current_max = 0.0 if cond.currents is None else float(np.nan_to_num(cond.currents.max_speed_ms()))
    p_twa, p_tws, p_bsp = polar_arrays(cond.boat_polar(polar))
    tws_max = (wind.max_speed_ms() + current_max) / KNOT_MS
    at_max = max(polar_kn(tws_max, float(a), p_twa, p_tws, p_bsp) for a in p_twa)
    below = p_bsp[:, p_tws <= tws_max]
    sailing = max(at_max, float(below.max()) if below.size else 0.0) * KNOT_MS
    motor = 0.0 if cond.motor_speed_kn is None else cond.motor_speed_kn * KNOT_MS
    return max(sailing, motor) + current_max


# --------------------------------------------------------------------------- scalar kernels


@numba.njit(cache=_CACHE)
def time_weight(t, w_time):
    """Time interpolation of the forecast at ``t`` (s since epoch).

    Returns
    -------
    k : int
        Index of the earlier valid time.
    wt : float
        Weight of the later valid time (0 for a single-step field).
    inside : bool
        Whether ``t`` lies within the forecast span (a single-step field: exactly at its time).
    """
    nt = w_time.shape[0]
    if nt == 1:
        return 0, 0.0, t == w_time[0]
    k = np.searchsorted(w_time, t, side="right") - 1
    if k < 0:
        k = 0
    elif k > nt - 2:
        k = nt - 2
    wt = (t - w_time[k]) / (w_time[k + 1] - w_time[k])
    return k, wt, (t >= w_time[0]) and (t <= w_time[nt - 1])


@numba.njit(cache=_CACHE)
def wind_at(k, wt, lat, lon, w_lat, w_lon, w_u, w_v, w_global):
    """Wind (u, v) in m/s at a point, bilinear in space between the time steps ``k`` and ``k + 1``.

    ``k`` and ``wt`` come from :func:`time_weight`. Returns ``(u, v, inside)``; ``inside`` is
    False (and u, v NaN) when the point is outside the grid.
    """
    n_lat = w_lat.shape[0]
    n_lon = w_lon.shape[0]
    dlat = w_lat[1] - w_lat[0]
    dlon = w_lon[1] - w_lon[0]
    fy = (lat - w_lat[0]) / dlat
    if not (fy >= -BORDER_TOL_CELLS and fy <= n_lat - 1 + BORDER_TOL_CELLS):
        return np.nan, np.nan, False
    j = math.floor(fy)
    j = min(max(j, 0), n_lat - 2)
    wy = min(max(fy - j, 0.0), 1.0)
    fx = ((lon - w_lon[0]) % 360.0) / dlon
    if not math.isfinite(fx):
        return np.nan, np.nan, False
    if w_global:
        i = math.floor(fx)
        wx = min(max(fx - i, 0.0), 1.0)
        i = i % n_lon
        i1 = (i + 1) % n_lon
    else:
        period = 360.0 / dlon
        if fx >= period - BORDER_TOL_CELLS:
            fx -= period
        if not (fx >= -BORDER_TOL_CELLS and fx <= n_lon - 1 + BORDER_TOL_CELLS):
            return np.nan, np.nan, False
        i = math.floor(fx)
        i = min(max(i, 0), n_lon - 2)
        wx = min(max(fx - i, 0.0), 1.0)
        i1 = i + 1
    w00 = (1.0 - wx) * (1.0 - wy)
    w01 = wx * (1.0 - wy)
    w10 = (1.0 - wx) * wy
    w11 = wx * wy
    u = w00 * w_u[k, j, i] + w01 * w_u[k, j, i1] + w10 * w_u[k, j + 1, i] + w11 * w_u[k, j + 1, i1]
    v = w00 * w_v[k, j, i] + w01 * w_v[k, j, i1] + w10 * w_v[k, j + 1, i] + w11 * w_v[k, j + 1, i1]
    if w_u.shape[0] > 1:
        k1 = k + 1
        u1 = w00 * w_u[k1, j, i] + w01 * w_u[k1, j, i1] + w10 * w_u[k1, j + 1, i] + w11 * w_u[k1, j + 1, i1]
        v1 = w00 * w_v[k1, j, i] + w01 * w_v[k1, j, i1] + w10 * w_v[k1, j + 1, i] + w11 * w_v[k1, j + 1, i1]
        u = u + wt * (u1 - u)
        v = v + wt * (v1 - v)
    return u, v, True


@numba.njit(cache=_CACHE)
def polar_kn(tws_kn, abs_twa_deg, p_twa, p_tws, p_bsp):
    """Boat speed (kn) at ``tws_kn`` and ``|TWA|`` in [0, 180] degrees, with ``Polar.speed_kn``'s rules."""
    if math.isnan(abs_twa_deg) or not (tws_kn >= 0.0):
        return np.nan
    if abs_twa_deg < p_twa[0]:
        return 0.0
    nr = p_twa.shape[0]
    nc = p_tws.shape[0]
    i = np.searchsorted(p_twa, abs_twa_deg, side="right") - 1
    i = min(max(i, 0), nr - 2)
    t = min(max((abs_twa_deg - p_twa[i]) / (p_twa[i + 1] - p_twa[i]), 0.0), 1.0)
    j = np.searchsorted(p_tws, tws_kn, side="right") - 1
    j = min(max(j, 0), nc - 2)
    u = min(max((tws_kn - p_tws[j]) / (p_tws[j + 1] - p_tws[j]), 0.0), 1.0)
    lower = p_bsp[i, j] + u * (p_bsp[i, j + 1] - p_bsp[i, j])
    upper = p_bsp[i + 1, j] + u * (p_bsp[i + 1, j + 1] - p_bsp[i + 1, j])
    return lower + t * (upper - lower)


@numba.njit(cache=_CACHE)
def boat_speed(tws, twd, heading, p_twa, p_tws, p_bsp, lim):
    """Speed through the water (m/s) on ``heading`` (rad) in the wind over the water ``tws`` (m/s) from ``twd`` (rad).

    Returns ``(stw_ms, twa_rad, motoring)``: the polar's speed at the heading's TWA (signed, rad in
    [-pi, pi)), or the engine's speed ``lim[LIM_MOTOR_SPEED]`` where the polar's is below
    ``lim[LIM_MOTOR_BELOW]`` (0: never).
    """
    twa = (twd - heading + math.pi) % (2.0 * math.pi)
    if twa >= 2.0 * math.pi:
        twa = 0.0
    twa -= math.pi
    speed = polar_kn(tws / KNOT_MS, abs(twa) * _RAD2DEG, p_twa, p_tws, p_bsp) * KNOT_MS
    if lim is None:  # pruned at compile time: no limits, no engine
        return speed, twa, False
    values = lim[0]
    if speed < values[LIM_MOTOR_BELOW]:
        return values[LIM_MOTOR_SPEED], twa, True
    return speed, twa, False


@numba.njit(cache=_CACHE)
def drift_angle(tws, twd, course, along, right, p_twa, p_tws, p_bsp, lim):
    """The current triangle: the heading's angle off the course (rad) that makes good ``course``.

    ``along`` and ``right`` are the current's components along the course and to its right (m/s).
    Solves ``g(d) = s(course + d) sin d + right = 0`` (``s`` from :func:`boat_speed`) for the root
    closest to 0: scans ``d`` outward from 0 in steps of :data:`DRIFT_SCAN_RAD` on the side that
    opposes the cross current up to 90°, then closes the bracket with the Illinois method to
    :data:`DRIFT_TOL_RAD`. Returns ``(d, found)``; ``found`` is False when no heading within 90° of
    the course cancels the cross current.
    """
    if right == 0.0:
        return 0.0, True
    sign = -1.0 if right > 0.0 else 1.0
    d0, g0 = 0.0, right
    d1, g1 = 0.0, right
    found = False
    for k in range(1, DRIFT_SCAN_STEPS + 1):
        d1 = sign * min(k * DRIFT_SCAN_RAD, 0.5 * math.pi)
        s1, _, _ = boat_speed(tws, twd, course + d1, p_twa, p_tws, p_bsp, lim)
        g1 = s1 * math.sin(d1) + right
        if g1 == 0.0:
            return d1, True
        if (g1 > 0.0) != (g0 > 0.0):
            found = True
            break
        d0, g0 = d1, g1
    if not found:
        return 0.0, False
    side = 0
    for _ in range(DRIFT_MAX_ITER):
        if abs(d1 - d0) <= DRIFT_TOL_RAD:
            break
        d = d1 - g1 * (d1 - d0) / (g1 - g0)
        s, _, _ = boat_speed(tws, twd, course + d, p_twa, p_tws, p_bsp, lim)
        g = s * math.sin(d) + right
        if g == 0.0:
            return d, True
        if (g > 0.0) == (g1 > 0.0):  # d replaces d1; the kept end d0 is halved if it stays twice
            d1, g1 = d, g
            if side == -1:
                g0 *= 0.5
            side = -1
        else:
            d0, g0 = d1, g1
            d1, g1 = d, g
            side = 1
    return d1 if abs(g1) <= abs(g0) else d0, True


@numba.njit(cache=_CACHE)
def sail(t, k, wt, lat, lon, course, wind, polar, current, lim):
    """The boat on a course over the ground at one point and time: wind, current, heading and speed.

    Parameters
    ----------
    t : float
        Time, s since 1970 (for the current, which has its own time axis).
    k, wt : int, float
        The wind's time interpolation at ``t`` from :func:`time_weight`.
    lat, lon : float
        The point, degrees.
    course : float
        Course over the ground there, rad (compass).
    wind, polar, current, lim : tuple, tuple, tuple or None, tuple or None
        The parts of the kernels' environment (:func:`sailing_env`).

    Returns
    -------
    sog_ms : float
        Speed over the ground along the course, m/s (0 when ``status`` is not OK).
    tws_ms, twd_rad, twa_rad : float
        True wind over the water: speed (m/s), direction "from" (rad, compass, in (-pi, pi]) and
        signed angle to the heading (rad in [-pi, pi), positive with the wind on starboard).
    status : int
        ``STATUS_OK`` or why the point cannot be sailed.
    heading, stw_ms : float
        Heading through the water (rad) and speed through the water (m/s).
    motoring : bool
        Whether the boat is under engine.
    c_u, c_v : float
        The current there, m/s (0 in still water).
    """
    p_twa, p_tws, p_bsp = polar
    u, v, inside = wind_at(k, wt, lat, lon, wind[0], wind[1], wind[3], wind[4], wind[5])
    if not inside:
        return 0.0, np.nan, np.nan, np.nan, STATUS_OUT_OF_AREA, np.nan, 0.0, False, 0.0, 0.0
    cu = cv = along = d = 0.0
    found = True
    if current is not None:  # pruned at compile time in still water
        cu, cv, c_status = current_at(t, lat, lon, current)
        if c_status != STATUS_OK:
            return 0.0, np.nan, np.nan, np.nan, c_status, np.nan, 0.0, False, 0.0, 0.0
        u -= cu
        v -= cv
    tws = math.sqrt(u * u + v * v)
    twd = math.atan2(-u, -v)
    if lim is not None:  # pruned at compile time without limits
        status = limit_status(k, wt, lat, lon, tws, wind, lim)
        if status != STATUS_OK:
            return 0.0, tws, twd, np.nan, status, np.nan, 0.0, False, cu, cv
    if current is not None:
        along = cu * math.sin(course) + cv * math.cos(course)
        right = cu * math.cos(course) - cv * math.sin(course)
        d, found = drift_angle(tws, twd, course, along, right, p_twa, p_tws, p_bsp, lim)
    heading = course + d
    stw, twa, motoring = boat_speed(tws, twd, heading, p_twa, p_tws, p_bsp, lim)
    if not found:
        stw, twa, motoring = boat_speed(tws, twd, course, p_twa, p_tws, p_bsp, lim)
        if stw > 0.0:  # the boat has way on the course, but no heading cancels the cross current
            return 0.0, tws, twd, twa, STATUS_NO_HEADWAY, course, stw, motoring, cu, cv
        heading = course  # no way on the course itself: say why (no-go zone or calm) below
    if stw > 0.0:
        sog = stw * math.cos(d) + along
        if sog > 0.0:
            return sog, tws, twd, twa, STATUS_OK, heading, stw, motoring, cu, cv
        return 0.0, tws, twd, twa, STATUS_NO_HEADWAY, heading, stw, motoring, cu, cv
    if not (polar_kn(p_tws[p_tws.shape[0] - 1], abs(twa) * _RAD2DEG, p_twa, p_tws, p_bsp) > 0.0):
        return 0.0, tws, twd, twa, STATUS_NO_GO, heading, stw, motoring, cu, cv  # no speed here even in the strongest wind
    return 0.0, tws, twd, twa, STATUS_CALM, heading, stw, motoring, cu, cv


@numba.njit(cache=_CACHE)
def current_at(t, lat, lon, current):
    """Current ``(u, v, status)`` in m/s at a point and time (``current`` from :func:`current_arrays`).

    Still water when the environment has no current. A time outside the current's span is held
    at its nearest step with ``hold``, else ``STATUS_CURRENT_TIME``; a point off its grid or whose
    interpolation needs a cell without data is still water with ``fill``, else ``STATUS_NO_CURRENT``.
    """
    if current is None:  # pruned at compile time: still water
        return 0.0, 0.0, STATUS_OK
    c_lat, c_lon, c_time, c_u, c_v, c_global, c_hold, c_fill = current
    nt = c_time.shape[0]
    if c_hold:
        t = min(max(t, c_time[0]), c_time[nt - 1])
    k, wt, ok = time_weight(t, c_time)
    if not ok:
        return 0.0, 0.0, STATUS_CURRENT_TIME
    cu, cv, inside = wind_at(k, wt, lat, lon, c_lat, c_lon, c_u, c_v, c_global)
    if inside and math.isfinite(cu) and math.isfinite(cv):
        return cu, cv, STATUS_OK
    if c_fill:
        return 0.0, 0.0, STATUS_OK
    return 0.0, 0.0, STATUS_NO_CURRENT


@numba.njit(cache=_CACHE)
def limit_status(k, wt, lat, lon, tws, wind, lim):
    """``STATUS_OK``, or the status of the first hard limit the point breaks (``lim`` from :func:`limit_array`).

    ``tws`` is the true wind over the water (m/s). Gusts and wave heights are read only when their
    limit is set, bilinearly like the wind; a NaN there breaks no limit.
    """
    if lim is None:  # pruned at compile time: no limits
        return STATUS_OK
    values, gust_grid, wave_grid = lim
    if lat > values[LIM_MAX_LAT]:
        return STATUS_MAX_LAT
    if lat < values[LIM_MIN_LAT]:
        return STATUS_MIN_LAT
    if tws > values[LIM_MAX_TWS]:
        return STATUS_MAX_TWS
    if values[LIM_MAX_GUST] < np.inf:
        gust, _, _ = wind_at(k, wt, lat, lon, wind[0], wind[1], gust_grid, gust_grid, wind[5])
        if gust > values[LIM_MAX_GUST]:
            return STATUS_MAX_GUST
    if values[LIM_MAX_WAVE] < np.inf:
        wave, _, _ = wind_at(k, wt, lat, lon, wind[0], wind[1], wave_grid, wave_grid, wind[5])
        if wave > values[LIM_MAX_WAVE]:
            return STATUS_MAX_WAVE
    return STATUS_OK


@numba.njit(cache=_CACHE)
def label_of(twa):
    """Label of a segment with signed TWA ``twa`` (rad): ``side + 2 * downwind`` (see module notes)."""
    side = 0 if twa >= 0.0 else 1
    down = 1 if abs(twa) >= 0.5 * math.pi else 0
    return side + 2 * down


@numba.njit(cache=_CACHE)
def manoeuvre_kind(prev_label, label, tack_s, gybe_s):
    """Manoeuvre between a segment labelled ``prev_label`` and the next one labelled ``label``.

    Returns 0 (none: same wind side, or no previous segment when ``prev_label < 0``), 1 (tack:
    the bow crosses the wind) or 2 (gybe: the stern crosses the wind). Side change with both
    segments upwind is a tack, with both downwind a gybe; from upwind to downwind (or back) the
    boat may turn either way, and does the cheaper one (a tack on a tie).
    """
    if prev_label < 0 or (prev_label & 1) == (label & 1):
        return 0
    up_prev = (prev_label & 2) == 0
    up_next = (label & 2) == 0
    if up_prev and up_next:
        return 1
    if not up_prev and not up_next:
        return 2
    return 1 if tack_s <= gybe_s else 2


@numba.njit(cache=_CACHE)
def manoeuvre_time(prev_label, label, tack_s, gybe_s):
    """Time (s) lost by the manoeuvre between two labelled segments (see :func:`manoeuvre_kind`)."""
    kind = manoeuvre_kind(prev_label, label, tack_s, gybe_s)
    if kind == 1:
        return tack_s
    if kind == 2:
        return gybe_s
    return 0.0


unit_vector = numba.njit(cache=_CACHE)(geo.unit_vector)
"""Compiled :func:`sailopt.geo.unit_vector`: unit vector (x, y, z) of a point in degrees."""

chord_length = numba.njit(cache=_CACHE)(geo.chord_length_m)
"""Compiled :func:`sailopt.geo.chord_length_m`: great-circle length (m) between two unit vectors."""

point_and_course = numba.njit(cache=_CACHE)(geo.point_and_course)
"""Compiled :func:`sailopt.geo.point_and_course`: ``(lat, lon, course)`` at a fraction of a great circle."""


@numba.njit(cache=_CACHE)
def node_vectors(lat, lon):
    """:func:`unit_vector` of many points: an array of shape (n, 3)."""
    out = np.empty((lat.shape[0], 3))
    for q in range(lat.shape[0]):
        out[q, 0], out[q, 1], out[q, 2] = unit_vector(lat[q], lon[q])
    return out


@numba.njit(cache=_CACHE)
def sail_point(t, f, delta, x1, y1, z1, x2, y2, z2, env):
    """Sail at fraction ``f`` of a great circle at time ``t``: :func:`sail` at that point and its course.

    ``delta`` is the great circle's angle (rad) between the unit vectors ``(x1, y1, z1)`` and
    ``(x2, y2, z2)``; the course is the circle's own (compass, rad) at the point. Returns what
    :func:`sail` returns, with ``STATUS_OUT_OF_TIME`` when ``t`` lies outside the forecast span.
    """
    k, wt, ok = time_weight(t, env[0][2])
    if not ok:
        return 0.0, np.nan, np.nan, np.nan, STATUS_OUT_OF_TIME, np.nan, 0.0, False, 0.0, 0.0
    lat, lon, course = point_and_course(f, delta, x1, y1, z1, x2, y2, z2)
    return sail(t, k, wt, lat, lon, course, env[0], env[1], env[2], env[3])


@numba.njit(cache=_CACHE)
def sail_leg(t, label_in, x1, y1, z1, x2, y2, z2, length, piece_m, piece_s, tack_s, gybe_s, env, cutoff=np.inf):
    """Sail one great-circle leg from time ``t``: the route physics shared by search, evaluator and exports.

    The boat leaves the leg's first point at ``t`` after the manoeuvre from ``label_in`` (-1: none)
    to the label of the wind there, then sails the leg at its course over the ground in pieces of
    at most ``piece_m`` metres and ``piece_s`` seconds. Each piece is timed by the midpoint rule:
    the speed over the ground at the piece's middle (:func:`sail`: the current triangle in the wind
    over the water), at the time the boat gets there (predicted with the previous speed), gives the
    piece's time; a piece longer than ``1.5 piece_s`` at that speed is cut to ``piece_s`` and timed
    again (never below :data:`MIN_PIECE_M`). A change of wind side between pieces (the wind
    crossing dead downwind) adds its manoeuvre time there. Any sample that cannot be sailed (no-go zone, calm, a current too strong,
    a hard limit, outside the grid, the forecast span or the currents' data) makes the leg
    unsailable.

    Parameters
    ----------
    t : float
        Time the boat reaches the leg's first point, s since 1970.
    label_in : int
        Label of the previous leg's last piece, -1 at the start of a route.
    x1, y1, z1, x2, y2, z2 : float
        Unit vectors of the leg's ends (:func:`unit_vector`).
    length : float
        Great-circle length, m (> 0).
    piece_m, piece_s : float
        Longest piece, m and s.
    tack_s, gybe_s : float
        Manoeuvre times, s.
    env : tuple
        Wind, polar, current and limits (:func:`sailing_env`).
    cutoff : float
        Stop sailing once the boat is later than this (s since 1970): the search needs no
        arrival it already has an earlier one for. The returned ``t_end`` is then past
        ``cutoff`` and the rest of the leg is not sailed.

    Returns
    -------
    t_end : float
        Arrival time, s since 1970 (at an unsailable leg: the time of the failing sample).
    status : int
        ``STATUS_OK`` or the status of the failing sample.
    first, last : int
        Labels at the leg's start and on its last piece.
    kind, inner_kind : int
        Manoeuvre before the leg, and the last one made inside it (0 none, 1 tack, 2 gybe).
    sail_s : float
        Time under way on the leg (without manoeuvres), s.
    tws, twd, twa : float
        Wind over the water at the leg's first point when the boat leaves it, as :func:`sail`.
    motor_s : float
        Time under engine on the leg, s.
    heading, stw, c_u, c_v : float
        Heading (rad), speed through the water (m/s) and current (m/s) at the leg's first point.
    """
    delta = length / EARTH_RADIUS_M
    sp, tws, twd, twa, st, heading, stw, _, cu, cv = sail_point(t, 0.0, delta, x1, y1, z1, x2, y2, z2, env)
    if st != STATUS_OK:
        return t, st, -1, -1, 0, 0, 0.0, tws, twd, twa, 0.0, heading, stw, cu, cv
    first = label_of(twa)
    kind = manoeuvre_kind(label_in, first, tack_s, gybe_s)
    t += manoeuvre_time(label_in, first, tack_s, gybe_s)
    prev = first
    inner = 0
    v = sp
    s = 0.0
    sail_s = 0.0
    motor_s = 0.0
    while True:
        remaining = length - s
        shortest = min(remaining, MIN_PIECE_M)
        dl = max(min(remaining, piece_m, v * piece_s), shortest)
        for attempt in range(2):
            tm = t + 0.5 * dl / v
            vm, _, _, wam, st, _, _, motoring, _, _ = sail_point(tm, (s + 0.5 * dl) / length, delta,
                                                                 x1, y1, z1, x2, y2, z2, env)
            if st != STATUS_OK:
                return tm, st, first, prev, kind, inner, sail_s, tws, twd, twa, motor_s, heading, stw, cu, cv
            if attempt == 0 and dl > 1.5 * vm * piece_s and dl > shortest:
                dl = max(vm * piece_s, shortest)
                v = vm
                continue
            break
        lab = label_of(wam)
        if (lab & 1) != (prev & 1):
            inner = manoeuvre_kind(prev, lab, tack_s, gybe_s)
            t += manoeuvre_time(prev, lab, tack_s, gybe_s)
        t += dl / vm
        sail_s += dl / vm
        if motoring:
            motor_s += dl / vm
        prev = lab
        v = vm
        if dl >= remaining or t > cutoff:
            break
        s += dl
    return t, STATUS_OK, first, prev, kind, inner, sail_s, tws, twd, twa, motor_s, heading, stw, cu, cv


@numba.njit(cache=_CACHE)
def edge_lengths(xyz, indptr, dst):
    """Great-circle length (m) of every CSR edge from the node unit vectors ``xyz`` (shape (n, 3))."""
    m = dst.shape[0]
    length = np.empty(m)
    for u in range(indptr.shape[0] - 1):
        for e in range(indptr[u], indptr[u + 1]):
            d = dst[e]
            length[e] = chord_length(xyz[u, 0], xyz[u, 1], xyz[u, 2], xyz[d, 0], xyz[d, 1], xyz[d, 2])
    return length


@numba.njit(cache=_CACHE)
def segment_time(t, lat1, lon1, lat2, lon2, piece_m, piece_s, env):
    """Seconds to sail one leg started at ``t`` (s since 1970) with :func:`sail_leg`, no manoeuvre; inf if unsailable."""
    x1, y1, z1 = unit_vector(lat1, lon1)
    x2, y2, z2 = unit_vector(lat2, lon2)
    length = chord_length(x1, y1, z1, x2, y2, z2)
    if length == 0.0:
        return 0.0
    out = sail_leg(t, -1, x1, y1, z1, x2, y2, z2, length, piece_m, piece_s, 0.0, 0.0, env)
    if out[1] != STATUS_OK:
        return np.inf
    return out[0] - t


# --------------------------------------------------------------------------- array kernels


@numba.njit(cache=_CACHE)
def sample_many(t, lat, lon, w_lat, w_lon, w_time, w_u, w_v, w_global):
    """Wind at many points (for tests and plots): arrays ``u``, ``v`` (m/s, NaN outside) and ``inside``."""
    n = t.shape[0]
    u = np.empty(n)
    v = np.empty(n)
    inside = np.zeros(n, dtype=np.bool_)
    for q in range(n):
        k, wt, ok = time_weight(t[q], w_time)
        uu, vv, in_space = wind_at(k, wt, lat[q], lon[q], w_lat, w_lon, w_u, w_v, w_global)
        if ok and in_space:
            u[q] = uu
            v[q] = vv
            inside[q] = True
        else:
            u[q] = np.nan
            v[q] = np.nan
    return u, v, inside


@numba.njit(cache=_CACHE)
def polar_many(tws_ms, twa_rad, p_twa, p_tws, p_bsp):
    """Boat speed (m/s) at many (TWS m/s, TWA rad of any sign and range) pairs, as ``Polar.speed``."""
    n = tws_ms.shape[0]
    out = np.empty(n)
    for q in range(n):
        deg = abs(twa_rad[q] * _RAD2DEG) % 360.0  # |wrap_180(twa)| as Polar, exact for twa and -twa
        if deg > 180.0:
            deg = 360.0 - deg
        out[q] = polar_kn(tws_ms[q] / KNOT_MS, deg, p_twa, p_tws, p_bsp) * KNOT_MS
    return out


@numba.njit(cache=_CACHE)
def sail_path(t0, xyz, length, piece_m, piece_s, tack_s, gybe_s, env):
    """Sail a polyline leg by leg with :func:`sail_leg` (the search's physics).

    Parameters
    ----------
    t0 : float
        Departure, s since epoch.
    xyz : ndarray, shape (s + 1, 3)
        Unit vectors of the waypoints.
    length : ndarray, shape (s,)
        Leg lengths, m.
    piece_m, piece_s : float
        Longest piece, m and s.
    tack_s, gybe_s : float
        Manoeuvre times, s.
    env : tuple
        Wind, polar, current and limits (:func:`sailing_env`).

    Returns
    -------
    start : ndarray, shape (s + 1,)
        Time the boat reaches each point, s since epoch (NaN after an unusable leg).
    legs : ndarray, shape (s, 9)
        Per leg: mean speed over the ground under way (m/s); the wind over the water at the leg's
        first point when the boat leaves it (TWS m/s, TWD rad, TWA rad, as :func:`sail`); the
        heading (rad), speed through the water (m/s) and current (u, v, m/s) there; the time under
        engine (s).
    kind : ndarray of int8, shape (s,)
        Manoeuvre of each leg (0 none, 1 tack, 2 gybe): the one before it, else the last one
        inside it (the wind crossing dead downwind).
    status : ndarray of int8, shape (s,)
        Leg status; evaluation stops at the first unusable leg.
    fail_time : float
        Time of the failing sample, s since epoch (NaN when every leg is sailable).
    """
    s = length.shape[0]
    start = np.full(s + 1, np.nan)
    legs = np.full((s, 9), np.nan)
    kind = np.zeros(s, dtype=np.int8)
    status = np.zeros(s, dtype=np.int8)
    t = t0
    start[0] = t0
    prev = -1
    for q in range(s):
        t_end, st, _, last, k0, k1, sail_s, ws, wd, wa, motor_s, heading, stw, cu, cv = sail_leg(
            t, prev, xyz[q, 0], xyz[q, 1], xyz[q, 2], xyz[q + 1, 0], xyz[q + 1, 1], xyz[q + 1, 2], length[q],
            piece_m, piece_s, tack_s, gybe_s, env)
        legs[q, 1] = ws
        legs[q, 2] = wd
        legs[q, 3] = wa
        status[q] = st
        if st != STATUS_OK:
            return start, legs, kind, status, t_end
        legs[q, 0] = length[q] / sail_s
        legs[q, 4] = heading
        legs[q, 5] = stw
        legs[q, 6] = cu
        legs[q, 7] = cv
        legs[q, 8] = motor_s
        kind[q] = k0 if k0 != 0 else k1
        t = t_end
        start[q + 1] = t
        prev = last
    return start, legs, kind, status, np.nan


# --------------------------------------------------------------------------- the search (one leg of the label-setting Dijkstra)


@numba.njit(cache=_CACHE)
def heap_update(hkey, hstate, pos, size, state, key):
    """Insert ``state`` with ``key`` into the indexed binary heap, or lower its key; returns the new size."""
    i = pos[state]
    if i < 0:
        i = size
        size += 1
    while i > 0:
        parent = (i - 1) >> 1
        if hkey[parent] <= key:
            break
        hkey[i] = hkey[parent]
        hstate[i] = hstate[parent]
        pos[hstate[i]] = i
        i = parent
    hkey[i] = key
    hstate[i] = state
    pos[state] = i
    return size


@numba.njit(cache=_CACHE)
def heap_pop(hkey, hstate, pos, size):
    """Remove the smallest key; returns ``(state, key, new size)`` (the state's position becomes -2)."""
    top = hstate[0]
    top_key = hkey[0]
    pos[top] = -2
    size -= 1
    if size > 0:
        key = hkey[size]
        state = hstate[size]
        i = 0
        while True:
            c = 2 * i + 1
            if c >= size:
                break
            if c + 1 < size and hkey[c + 1] < hkey[c]:
                c += 1
            if hkey[c] >= key:
                break
            hkey[i] = hkey[c]
            hstate[i] = hstate[c]
            pos[hstate[i]] = i
            i = c
        hkey[i] = key
        hstate[i] = state
        pos[state] = i
    return top, top_key, size


@numba.njit(cache=_CACHE)
def relax_edges(u, label, t, pred_value, indptr, dst, xyz, length, piece_m, piece_s, env, tack_s, gybe_s,
                dist, pred, hkey, hstate, pos, size, counts, h):
    """Relax the out-edges of node ``u`` entered with ``label`` (-1: no previous leg) at time ``t``.

    Each edge is sailed with :func:`sail_leg`; it reaches the state (its end node, the label of
    its last piece), keyed in the heap by its arrival plus the heuristic ``h`` of its node.
    """
    x1, y1, z1 = xyz[u, 0], xyz[u, 1], xyz[u, 2]
    for e in range(indptr[u], indptr[u + 1]):
        d = dst[e]
        b = 4 * d  # no arrival later than the latest one of d's labels can improve any of them
        cutoff = max(max(dist[b], dist[b + 1]), max(dist[b + 2], dist[b + 3]))
        out = sail_leg(t, label, x1, y1, z1, xyz[d, 0], xyz[d, 1], xyz[d, 2], length[e], piece_m, piece_s,
                       tack_s, gybe_s, env, cutoff)
        a, status, last = out[0], out[1], out[3]
        if status != STATUS_OK:
            counts[status] += 1
            continue
        s = d * 4 + last
        if a < dist[s] and pos[s] != -2:
            dist[s] = a
            pred[s] = pred_value
            size = heap_update(hkey, hstate, pos, size, s, a + h[d])
    return size


@numba.njit(cache=_CACHE)
def dijkstra_leg(indptr, dst, xyz, length, piece_m, piece_s, env, tack_s, gybe_s,
                 src_node, src_label, src_time, target, settle_all, speed_bound):
    """One leg: earliest arrival over (node, label) states from the given sources (A*).

    A source with label -1 is a node with no incoming leg (the start); its out-edges are
    relaxed without manoeuvre. States are settled in the order of arrival time plus the
    great-circle distance to ``target`` over ``speed_bound`` (m/s, no boat speed in the forecast
    is higher; 0 or inf: plain Dijkstra): a consistent lower bound, so every settled state is
    final and the result is Dijkstra's. Returns ``dist`` (s since epoch, inf if unreached; state
    ``4 * node + label``), ``pred`` (previous state, or ``-1 - q`` for a state leaving source
    ``q`` or being source ``q``) and ``counts`` (settled, then rejections by status code).
    """
    n_nodes = indptr.shape[0] - 1
    h = np.zeros(n_nodes)
    if speed_bound > 0.0 and speed_bound < np.inf:
        tx, ty, tz = xyz[target, 0], xyz[target, 1], xyz[target, 2]
        for u in range(n_nodes):
            h[u] = chord_length(xyz[u, 0], xyz[u, 1], xyz[u, 2], tx, ty, tz) / speed_bound
    n_states = n_nodes * 4
    dist = np.full(n_states, np.inf)
    pred = np.full(n_states, -1, dtype=np.int64)
    pos = np.full(n_states, -1, dtype=np.int64)
    hkey = np.empty(n_states)
    hstate = np.empty(n_states, dtype=np.int64)
    counts = np.zeros(N_STATUS, dtype=np.int64)
    size = 0
    for q in range(src_node.shape[0]):
        if src_label[q] >= 0:
            s = src_node[q] * 4 + src_label[q]
            if src_time[q] < dist[s]:
                dist[s] = src_time[q]
                pred[s] = -1 - q
                size = heap_update(hkey, hstate, pos, size, s, src_time[q] + h[src_node[q]])
        else:
            size = relax_edges(src_node[q], -1, src_time[q], -1 - q, indptr, dst, xyz, length, piece_m, piece_s,
                               env, tack_s, gybe_s, dist, pred, hkey, hstate, pos, size, counts, h)
    target_settled = 0
    while size > 0:
        s, _, size = heap_pop(hkey, hstate, pos, size)
        t = dist[s]
        counts[0] += 1
        u = s // 4
        if u == target:
            target_settled += 1
            if not settle_all or target_settled == 4:
                break
            continue
        size = relax_edges(u, s % 4, t, s, indptr, dst, xyz, length, piece_m, piece_s,
                           env, tack_s, gybe_s, dist, pred, hkey, hstate, pos, size, counts, h)
    return dist, pred, counts
