"""Compiled (numba) kernels shared by the route search and the route evaluator.

Everything the least-time search computes per segment lives here, once, so that
:func:`sailopt.routing.search.fastest_route` and :func:`sailopt.routing.evaluate.evaluate_path`
run literally the same code and agree to the last bit:

* wind sampling on a regular grid, bilinear in space and linear in time, with the rules of
  :meth:`sailopt.weather.WindField.sample` (border tolerance, periodic global longitudes, a
  single-step field valid only at its time);
* the polar lookup with the rules of :meth:`sailopt.boat.Polar.speed_kn`;
* the route physics (:func:`sail_leg`): a leg is sailed on its great circle in pieces of at most
  ``piece_m`` metres and ``piece_s`` seconds (:func:`piece_limits`), each timed by the boat
  speed at its middle, at the time the boat gets there; a sample in the no-go zone, in a calm,
  outside the grid or outside the forecast span makes the leg unsailable;
* the manoeuvre rule between two consecutive segments (see :func:`manoeuvre_time`).

Labels
------
Every sailed piece gets one of four labels, ``label = side + 2 * downwind``: ``side`` is 0 with
the wind on starboard (TWA >= 0, TWA in [-180°, 180°)) and 1 with the wind on port; ``downwind``
is 1 when ``|TWA| >= 90°``. The manoeuvre between two legs depends only on the label of the first
one's last piece and that of the second one's start.

Wind-grid arguments
-------------------
Kernels taking the wind receive ``(w_lat, w_lon, w_time, w_u, w_v, w_global)``: the field's
latitude and longitude axes (degrees, ascending, regular), its valid times (float seconds since
1970-01-01T00:00Z), the components (m/s, shape ``(ntime, nlat, nlon)``, float32 or float64) and
whether the longitudes wrap periodically; see :func:`wind_arrays`.

Polar arguments
---------------
``(p_twa, p_tws, p_bsp)``: the table's TWA rows (degrees), its TWS columns (knots) extended with
a 0 kn column when the table starts above 0 kn, and the boat speeds (knots, shape
``(ntwa, ntws)``) extended with zeros accordingly; see :func:`polar_arrays`.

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
"""Segment status: zero boat speed because the course is in the no-go zone (zero at any TWS)."""
STATUS_CALM = 4
"""Segment status: zero (or undefined) boat speed at an angle the polar can sail: not enough wind."""

STATUS_TEXT = {
    STATUS_OK: "sailable",
    STATUS_OUT_OF_TIME: "would be sailed outside the forecast's time span",
    STATUS_OUT_OF_AREA: "leaves the forecast's area",
    STATUS_NO_GO: "lies in the no-go zone (zero boat speed)",
    STATUS_CALM: "has too little wind (zero boat speed)",
}
"""Human-readable meaning of the segment statuses."""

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


PIECE_MAX_S = 600.0
"""Longest piece of a leg in time, s (see :func:`piece_limits`)."""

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


def speed_bound_ms(wind: Any, polar: Any) -> float:
    """A boat speed (m/s) the polar never exceeds in this forecast's wind: the search's A* bound.

    The table's largest speed over the columns up to the forecast's strongest wind, and at that
    wind (the polar is bilinear, so no interpolated speed lies above the table values around it;
    above its last column the table is held).
    """
    p_twa, p_tws, p_bsp = polar_arrays(polar)
    tws_max = wind.max_speed_ms() / KNOT_MS
    at_max = max(polar_kn(tws_max, float(a), p_twa, p_tws, p_bsp) for a in p_twa)
    below = p_bsp[:, p_tws <= tws_max]
    return max(at_max, float(below.max()) if below.size else 0.0) * KNOT_MS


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
def sail(k, wt, lat, lon, course, w_lat, w_lon, w_u, w_v, w_global, p_twa, p_tws, p_bsp):
    """Boat speed on a course at one point: the wind there and the polar at its TWS and TWA.

    Parameters
    ----------
    k, wt : int, float
        Time interpolation from :func:`time_weight`.
    lat, lon : float
        The point, degrees.
    course : float
        Course there, rad (compass).

    Returns
    -------
    speed_ms, tws_ms, twd_rad, twa_rad : float
        Boat speed (m/s), true wind speed (m/s), direction "from" (rad, compass, in (-pi, pi])
        and signed true wind angle (rad in [-pi, pi), positive with the wind on starboard).
    status : int
        ``STATUS_OK``, ``STATUS_OUT_OF_AREA``, ``STATUS_NO_GO`` or ``STATUS_CALM``.
    """
    u, v, inside = wind_at(k, wt, lat, lon, w_lat, w_lon, w_u, w_v, w_global)
    if not inside:
        return 0.0, np.nan, np.nan, np.nan, STATUS_OUT_OF_AREA
    tws = math.sqrt(u * u + v * v)
    twd = math.atan2(-u, -v)
    twa = (twd - course + math.pi) % (2.0 * math.pi)
    if twa >= 2.0 * math.pi:
        twa = 0.0
    twa -= math.pi
    abs_deg = abs(twa) * _RAD2DEG
    speed = polar_kn(tws / KNOT_MS, abs_deg, p_twa, p_tws, p_bsp) * KNOT_MS
    if speed > 0.0:
        return speed, tws, twd, twa, STATUS_OK
    if not (polar_kn(p_tws[p_tws.shape[0] - 1], abs_deg, p_twa, p_tws, p_bsp) > 0.0):
        return 0.0, tws, twd, twa, STATUS_NO_GO  # no speed at this angle even in the strongest wind
    return 0.0, tws, twd, twa, STATUS_CALM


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
def sail_point(t, f, delta, x1, y1, z1, x2, y2, z2, w_lat, w_lon, w_time, w_u, w_v, w_global, p_twa, p_tws, p_bsp):
    """Sail at fraction ``f`` of a great circle at time ``t``: :func:`sail` at that point and its course.

    ``delta`` is the great circle's angle (rad) between the unit vectors ``(x1, y1, z1)`` and
    ``(x2, y2, z2)``; the course is the circle's own (compass, rad) at the point. Returns
    ``(speed_ms, tws_ms, twd_rad, twa_rad, status)`` as :func:`sail`, with ``STATUS_OUT_OF_TIME``
    when ``t`` lies outside the forecast span.
    """
    k, wt, ok = time_weight(t, w_time)
    if not ok:
        return 0.0, np.nan, np.nan, np.nan, STATUS_OUT_OF_TIME
    lat, lon, course = point_and_course(f, delta, x1, y1, z1, x2, y2, z2)
    return sail(k, wt, lat, lon, course, w_lat, w_lon, w_u, w_v, w_global, p_twa, p_tws, p_bsp)


@numba.njit(cache=_CACHE)
def sail_leg(t, label_in, x1, y1, z1, x2, y2, z2, length, piece_m, piece_s, tack_s, gybe_s,
             w_lat, w_lon, w_time, w_u, w_v, w_global, p_twa, p_tws, p_bsp, cutoff=np.inf):
    """Sail one great-circle leg from time ``t``: the route physics shared by search, evaluator and exports.

    The boat leaves the leg's first point at ``t`` after the manoeuvre from ``label_in`` (-1: none)
    to the label of the wind there, then sails the leg at its course in pieces of at most
    ``piece_m`` metres and ``piece_s`` seconds. Each piece is timed by the midpoint rule: the boat
    speed at the piece's middle, at the time the boat gets there (predicted with the previous
    speed), gives the piece's time; a piece longer than ``1.5 piece_s`` at that speed is cut to
    ``piece_s`` and timed again. A change of wind side between pieces (the wind crossing dead
    downwind) adds its manoeuvre time there. Any sample with zero boat speed (no-go zone, calm),
    outside the grid or outside the forecast span makes the leg unsailable.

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
        Wind at the leg's first point when the boat leaves it, as :func:`sail`.
    """
    delta = length / EARTH_RADIUS_M
    sp, tws, twd, twa, st = sail_point(t, 0.0, delta, x1, y1, z1, x2, y2, z2,
                                       w_lat, w_lon, w_time, w_u, w_v, w_global, p_twa, p_tws, p_bsp)
    if st != STATUS_OK:
        return t, st, -1, -1, 0, 0, 0.0, tws, twd, twa
    first = label_of(twa)
    kind = manoeuvre_kind(label_in, first, tack_s, gybe_s)
    t += manoeuvre_time(label_in, first, tack_s, gybe_s)
    prev = first
    inner = 0
    v = sp
    s = 0.0
    sail_s = 0.0
    while True:
        remaining = length - s
        dl = min(remaining, piece_m, v * piece_s)
        for attempt in range(2):
            tm = t + 0.5 * dl / v
            vm, _, _, wam, st = sail_point(tm, (s + 0.5 * dl) / length, delta, x1, y1, z1, x2, y2, z2,
                                           w_lat, w_lon, w_time, w_u, w_v, w_global, p_twa, p_tws, p_bsp)
            if st != STATUS_OK:
                return tm, st, first, prev, kind, inner, sail_s, tws, twd, twa
            if attempt == 0 and dl > 1.5 * vm * piece_s:
                dl = vm * piece_s
                v = vm
                continue
            break
        lab = label_of(wam)
        if (lab & 1) != (prev & 1):
            inner = manoeuvre_kind(prev, lab, tack_s, gybe_s)
            t += manoeuvre_time(prev, lab, tack_s, gybe_s)
        t += dl / vm
        sail_s += dl / vm
        prev = lab
        v = vm
        if dl >= remaining or t > cutoff:
            break
        s += dl
    return t, STATUS_OK, first, prev, kind, inner, sail_s, tws, twd, twa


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
def segment_time(t, lat1, lon1, lat2, lon2, piece_m, piece_s,
                 w_lat, w_lon, w_time, w_u, w_v, w_global, p_twa, p_tws, p_bsp):
    """Seconds to sail one leg started at ``t`` (s since 1970) with :func:`sail_leg`, no manoeuvre; inf if unsailable."""
    x1, y1, z1 = unit_vector(lat1, lon1)
    x2, y2, z2 = unit_vector(lat2, lon2)
    length = chord_length(x1, y1, z1, x2, y2, z2)
    if length == 0.0:
        return 0.0
    out = sail_leg(t, -1, x1, y1, z1, x2, y2, z2, length, piece_m, piece_s, 0.0, 0.0,
                   w_lat, w_lon, w_time, w_u, w_v, w_global, p_twa, p_tws, p_bsp)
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
def sail_path(t0, xyz, length, piece_m, piece_s, tack_s, gybe_s,
              w_lat, w_lon, w_time, w_u, w_v, w_global, p_twa, p_tws, p_bsp):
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

    Returns
    -------
    start : ndarray, shape (s + 1,)
        Time the boat reaches each point, s since epoch (NaN after an unusable leg).
    speed, tws, twd, twa : ndarray, shape (s,)
        Per leg: mean boat speed under way (m/s), and the wind at the leg's first point when the
        boat leaves it, as :func:`sail`.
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
    speed = np.full(s, np.nan)
    tws = np.full(s, np.nan)
    twd = np.full(s, np.nan)
    twa = np.full(s, np.nan)
    kind = np.zeros(s, dtype=np.int8)
    status = np.zeros(s, dtype=np.int8)
    t = t0
    start[0] = t0
    prev = -1
    for q in range(s):
        t_end, st, _, last, k0, k1, sail_s, ws, wd, wa = sail_leg(
            t, prev, xyz[q, 0], xyz[q, 1], xyz[q, 2], xyz[q + 1, 0], xyz[q + 1, 1], xyz[q + 1, 2], length[q],
            piece_m, piece_s, tack_s, gybe_s, w_lat, w_lon, w_time, w_u, w_v, w_global, p_twa, p_tws, p_bsp)
        tws[q] = ws
        twd[q] = wd
        twa[q] = wa
        status[q] = st
        if st != STATUS_OK:
            return start, speed, tws, twd, twa, kind, status, t_end
        speed[q] = length[q] / sail_s
        kind[q] = k0 if k0 != 0 else k1
        t = t_end
        start[q + 1] = t
        prev = last
    return start, speed, tws, twd, twa, kind, status, np.nan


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
def relax_edges(u, label, t, pred_value, indptr, dst, xyz, length, piece_m, piece_s,
                w_lat, w_lon, w_time, w_u, w_v, w_global, p_twa, p_tws, p_bsp, tack_s, gybe_s,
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
        a, status, _, last, _, _, _, _, _, _ = sail_leg(
            t, label, x1, y1, z1, xyz[d, 0], xyz[d, 1], xyz[d, 2], length[e], piece_m, piece_s, tack_s, gybe_s,
            w_lat, w_lon, w_time, w_u, w_v, w_global, p_twa, p_tws, p_bsp, cutoff)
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
def dijkstra_leg(indptr, dst, xyz, length, piece_m, piece_s,
                 w_lat, w_lon, w_time, w_u, w_v, w_global, p_twa, p_tws, p_bsp, tack_s, gybe_s,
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
    counts = np.zeros(5, dtype=np.int64)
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
                               w_lat, w_lon, w_time, w_u, w_v, w_global, p_twa, p_tws, p_bsp, tack_s, gybe_s,
                               dist, pred, hkey, hstate, pos, size, counts, h)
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
                           w_lat, w_lon, w_time, w_u, w_v, w_global, p_twa, p_tws, p_bsp, tack_s, gybe_s,
                           dist, pred, hkey, hstate, pos, size, counts, h)
    return dist, pred, counts
