"""Exact evaluation of a given route: the time a boat takes along a polyline, with the search's rules.

:func:`evaluate_path` sails any polyline (graph nodes or free positions, e.g. a continuously
optimised route) through a forecast with a polar, using the very kernels of the least-time
search (:mod:`sailopt.routing.kernels`):

* each segment is a great circle sailed with :func:`sailopt.routing.kernels.sail_leg`, the one
  route physics: in pieces of at most the wind grid's resolution and a few minutes
  (:func:`~sailopt.routing.kernels.piece_limits`), each timed by the speed over the ground at
  its middle (the current triangle, in the wind over the water: :mod:`sailopt.routing.conditions`),
  at the time the boat gets there;
* between consecutive segments a manoeuvre time is added when the wind changes side (a tack
  when the bow crosses the wind, a gybe when the stern does; see
  :func:`sailopt.routing.kernels.manoeuvre_kind`); there is none before the first segment; the
  wind crossing dead downwind during a segment costs a gybe there;
* a segment with a piece at zero boat speed (no-go zone, calm), against a current too strong,
  breaking a hard limit, or sailed outside the forecast's span or grid or the currents' data,
  cannot be sailed.

The duration of a path returned by :func:`sailopt.routing.search.fastest_route` equals the
search's own cost exactly.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from sailopt.errors import ArgumentError, NoRouteError
from sailopt.geo import distance_m, initial_bearing_rad, intermediate_points
from sailopt.routing import kernels
from sailopt.routing.route import Route
from sailopt.timeutil import format_utc, parse_utc
from sailopt.units import wrap_360
from sailopt.weather.windfield import to_epoch_seconds

if TYPE_CHECKING:
    from sailopt.boat import Polar
    from sailopt.routing.conditions import SailingConditions
    from sailopt.weather import WindField

_MANOEUVRE_NAMES = np.array(["", "tack", "gybe"])

_LATEST_S = 1e11
"""Failing times beyond this (s since 1970, the year 5138) are not written as dates."""


def evaluate_path(
    lat: ArrayLike,
    lon: ArrayLike,
    wind: WindField,
    polar: Polar,
    depart: Any,
    tack_time_s: float,
    gybe_time_s: float,
    max_piece_m: float | None = None,
    *,
    via_index: Sequence[int] = (),
    conditions: SailingConditions | None = None,
) -> Route:
    """Sail a polyline through the forecast and return the timed route.

    Parameters
    ----------
    lat, lon : array_like, shape (n,)
        Waypoints, degrees (n >= 2; consecutive points must differ). Longitudes in the forecast's
        continuous convention or any other (they are wrapped onto the grid for sampling).
    wind : sailopt.weather.WindField
        Forecast.
    polar : sailopt.boat.Polar
        Boat polar.
    depart : numpy.datetime64, str or float
        Departure time (UTC; ISO 8601 text or seconds since 1970-01-01T00:00Z).
    tack_time_s, gybe_time_s : float
        Time lost per tack and per gybe, s (>= 0).
    max_piece_m : float, optional
        Split every leg longer than this (m) into equal great-circle pieces; their end points
        become waypoints of the route (the paper's bound on a segment). The sailing itself
        always samples the wind at least every ``piece_limits(wind)``.
    via_index : sequence of int
        Indices (into ``lat``/``lon``) of inner waypoints that are via points; they name the
        waypoints and define ``great_circle_m`` (start -> via points -> goal).
    conditions : SailingConditions, optional
        Currents, hard limits, efficiency and motoring (default: still water, none of them).

    Returns
    -------
    Route

    Raises
    ------
    NoRouteError
        A segment cannot be sailed; attributes ``segment_index`` (into the returned waypoints,
        after splitting), ``status`` (a ``kernels.STATUS_*`` code), ``reason`` and
        ``closest_lat``/``closest_lon``/``closest_time`` (where the boat got stuck) and ``limit``
        (the :class:`~sailopt.routing.conditions.SailingConditions` field of the hard limit it
        breaks, or None).
    sailopt.errors.ArgumentError
        Malformed input (a ``ValueError``).
    """
    lat_a, lon_a = _polyline(lat, lon)
    tack_s, gybe_s = check_manoeuvre_times(tack_time_s, gybe_time_s)
    t0 = epoch_seconds(depart)
    via = _check_via(via_index, lat_a.size)
    if max_piece_m is not None:
        if not (np.isfinite(max_piece_m) and max_piece_m > 0):
            raise ArgumentError(f"max_piece_m must be a positive number of metres, got {max_piece_m!r}")
        lat_a, lon_a, vertex = _split(lat_a, lon_a, float(max_piece_m))
        via = tuple(int(vertex[i]) for i in via)
    indptr = np.concatenate([np.arange(lat_a.size, dtype=np.int64), [lat_a.size - 1]])
    dst = np.arange(1, lat_a.size, dtype=np.int32)
    xyz = kernels.node_vectors(lat_a, lon_a)
    length = kernels.edge_lengths(xyz, indptr, dst)
    env = kernels.sailing_env(wind, polar, conditions)
    start, legs, kind, status, fail_s = kernels.sail_path(t0, xyz, length, *kernels.piece_limits(wind), tack_s,
                                                          gybe_s, env)
    bad = np.flatnonzero(status != kernels.STATUS_OK)
    if bad.size:
        raise _unsailable(int(bad[0]), int(status[bad[0]]), float(start[bad[0]]), float(fail_s), lat_a, lon_a)
    speed, tws, twd, twa, heading, stw, c_u, c_v, motor_s = legs.T
    course = initial_bearing_rad(lat_a[:-1], lon_a[:-1], lat_a[1:], lon_a[1:])
    gc = float(np.sum(distance_m(*_stops(lat_a, lon_a, via))))
    nan = np.array([np.nan])
    c_speed = np.hypot(c_u, c_v)
    c_dir = np.where(c_speed > 0, wrap_360(np.degrees(np.arctan2(c_u, c_v))), np.nan)
    return Route(
        time=np.round(start).astype(np.int64).astype("datetime64[s]"),
        elapsed_s=start - t0,
        lat=lat_a,
        lon=lon_a,
        tws_ms=np.concatenate([tws, nan]),
        twd_deg=np.concatenate([wrap_360(np.degrees(twd)), nan]),
        twa_deg=np.concatenate([np.degrees(twa), nan]),
        speed_ms=np.concatenate([speed, nan]),
        course_deg=np.concatenate([np.degrees(course), nan]),
        tack=np.concatenate([np.where(twa >= 0, 1, -1), [0]]).astype(np.int8),
        manoeuvres=np.concatenate([_MANOEUVRE_NAMES[kind], [""]]),
        cumulative_m=np.concatenate([[0.0], np.cumsum(length)]),
        great_circle_m=gc,
        tack_time_s=tack_s,
        gybe_time_s=gybe_s,
        via_index=via,
        heading_deg=np.concatenate([wrap_360(np.degrees(heading)), nan]),
        stw_ms=np.concatenate([stw, nan]),
        current_ms=np.concatenate([c_speed, nan]),
        current_deg=np.concatenate([c_dir, nan]),
        motor_s=np.concatenate([motor_s, [0.0]]),
    )


def epoch_seconds(moment: Any) -> float:
    """A UTC time (datetime64, ISO 8601 text or float seconds) as float seconds since 1970-01-01T00:00Z."""
    if isinstance(moment, str):
        moment = parse_utc(moment)
    value = to_epoch_seconds(moment)
    if value.ndim != 0 or not np.isfinite(value):
        raise ArgumentError(f"departure must be one finite time, got {moment!r}")
    return float(value)


def check_manoeuvre_times(tack_time_s: float, gybe_time_s: float) -> tuple[float, float]:
    """Validate tack and gybe times (finite, >= 0, s) and return them as floats."""
    out = []
    for name, value in (("tack_time_s", tack_time_s), ("gybe_time_s", gybe_time_s)):
        value = float(value)
        if not (np.isfinite(value) and value >= 0):
            raise ArgumentError(f"{name} must be a finite number of seconds >= 0, got {value!r}")
        out.append(value)
    return out[0], out[1]


def _polyline(lat: ArrayLike, lon: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    lat_a = np.ascontiguousarray(lat, dtype=np.float64)
    lon_a = np.ascontiguousarray(lon, dtype=np.float64)
    if lat_a.ndim != 1 or lat_a.shape != lon_a.shape or lat_a.size < 2:
        raise ArgumentError(f"lat and lon must be 1-D arrays of the same length >= 2, got {lat_a.shape} and {lon_a.shape}")
    if not (np.all(np.isfinite(lat_a)) and np.all(np.isfinite(lon_a))) or np.any(np.abs(lat_a) > 90):
        raise ArgumentError("waypoints must be finite, with latitudes within -90..90 degrees")
    same = np.flatnonzero(distance_m(lat_a[:-1], lon_a[:-1], lat_a[1:], lon_a[1:]) == 0.0)
    if same.size:
        raise ArgumentError(f"waypoints {same[0]} and {same[0] + 1} coincide")
    return lat_a, lon_a


def _check_via(via_index: Sequence[int], n: int) -> tuple[int, ...]:
    via = tuple(int(i) for i in via_index)
    if any(not 0 < i < n - 1 for i in via) or list(via) != sorted(set(via)):
        raise ArgumentError(f"via_index must be increasing indices of inner waypoints (1..{n - 2}), got {via}")
    return via


def _split(lat: np.ndarray, lon: np.ndarray, max_piece_m: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Split legs into equal pieces; returns positions and the new index of each vertex."""
    legs = distance_m(lat[:-1], lon[:-1], lat[1:], lon[1:])
    pieces = np.maximum(1, np.ceil(legs / max_piece_m)).astype(np.int64)
    leg = np.repeat(np.arange(legs.size), pieces)
    first = np.concatenate([[0], np.cumsum(pieces)[:-1]])
    step = np.arange(leg.size) - first[leg]
    frac = step / pieces[leg]
    plat, plon = intermediate_points(lat[leg], lon[leg], lat[leg + 1], lon[leg + 1], frac)
    plat = np.where(step == 0, lat[leg], plat)
    plon = np.where(step == 0, lon[leg], plon)
    vertex = np.concatenate([first, [leg.size]])
    return (
        np.ascontiguousarray(np.concatenate([plat, lat[-1:]])),
        np.ascontiguousarray(np.concatenate([plon, lon[-1:]])),
        vertex,
    )


def _stops(lat: np.ndarray, lon: np.ndarray, via: tuple[int, ...]) -> tuple[np.ndarray, ...]:
    idx = np.array([0, *via, lat.size - 1])
    return lat[idx[:-1]], lon[idx[:-1]], lat[idx[1:]], lon[idx[1:]]


def _unsailable(q: int, status: int, t_s: float, fail_s: float, lat: np.ndarray, lon: np.ndarray) -> NoRouteError:
    when = np.datetime64(round(t_s), "s")
    reason = kernels.STATUS_TEXT[status]
    if not abs(fail_s) < _LATEST_S:  # a near-calm: the boat would reach the failing sample in ages
        where = " (the boat would get there long after the forecast's end)"
    elif round(fail_s) == round(t_s):
        where = ""
    else:
        where = f" (at {format_utc(np.datetime64(round(fail_s), 's'))})"
    err = NoRouteError(
        f"segment {q} ({lat[q]:.5f}, {lon[q]:.5f} -> {lat[q + 1]:.5f}, {lon[q + 1]:.5f}), "
        f"started at {format_utc(when)}, cannot be sailed: it {reason}{where}"
    )
    err.segment_index = q
    err.status = status
    err.reason = reason
    err.limit = next((name for name, code in kernels.LIMIT_STATUS.items() if code == status), None)
    err.closest_lat = float(lat[q])
    err.closest_lon = float(lon[q])
    err.closest_time = when
    return err
