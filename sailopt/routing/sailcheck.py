"""An independent fine-step sailing of a route's waypoints: the check every reported route time must pass.

:func:`sail_check` sails the waypoints as a boat would, with none of the router's cost code
(no :mod:`sailopt.routing.kernels`): each leg is sailed towards its end point, re-aimed at it
every ``step_s`` seconds (30 s by default), the boat speed from the polar (bilinear in TWS and
|TWA|, the rules of :meth:`sailopt.boat.Polar.speed_kn`) at the wind of the forecast (bilinear in
space, linear in time, the rules of :meth:`sailopt.weather.WindField.sample`) at the boat's own
position and time. Both lookups are written here again on plain floats (a step costs a few
microseconds instead of the array methods' hundreds); the tests hold them to the array methods. A change of the wind's side between two steps costs a tack (both steps
upwind), a gybe (both downwind) or the cheaper of the two. A step at zero boat speed (the
course in the no-go zone, or a calm) makes no way: the boat waits on its course, and the route
is reported unsailable there.

It is first-order in time (explicit Euler at ``step_s``) on purpose: simple enough to trust, fine
enough (30 s against legs of hours) that the router's own physics must agree with it.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from sailopt.errors import ArgumentError
from sailopt.geo import EARTH_RADIUS_M
from sailopt.units import KNOT_MS
from sailopt.weather.windfield import to_epoch_seconds

DEFAULT_STEP_S = 30.0
"""Time step of the fine-step sailing, s."""

MAX_WAIT_S = 6 * 3600.0
"""Longest the boat waits at zero speed before the check gives up on the route, s."""


@dataclass(frozen=True)
class SailCheck:
    """Outcome of :func:`sail_check`.

    Parameters
    ----------
    duration_s : float
        Time from departure to the last waypoint, s (up to where the boat got stuck when not
        ``sailable``).
    leg_durations_s : numpy.ndarray
        Time of each leg, s (NaN for legs not completed).
    sailable : bool
        Whether every step made way (no step at zero boat speed) inside the forecast.
    stalled_s : float
        Time spent at zero boat speed, s.
    first_stall_leg : int or None
        Index of the first leg with a stall, or of the leg that left the forecast.
    reason : str
        ``"sailed"``, or why the route is not sailable.
    tacks, gybes : int
        Manoeuvres made.
    steps : int
        Steps taken.
    track : dict of str to numpy.ndarray
        Per step: ``time_s`` (s since 1970), ``lat``, ``lon`` (degrees), ``twd_deg`` (wind "from",
        degrees), ``tws_ms`` and ``speed_ms`` (m/s).
    """

    duration_s: float
    leg_durations_s: np.ndarray
    sailable: bool
    stalled_s: float
    first_stall_leg: int | None
    reason: str
    tacks: int
    gybes: int
    steps: int
    track: dict[str, np.ndarray]

    def max_wind_shift_deg(self, window_s: float = 3 * 3600.0) -> float:
        """Largest change of the wind's direction the boat meets within ``window_s`` seconds, degrees.

        Parameters
        ----------
        window_s : float
            Length of the sliding window over the track, s.

        Returns
        -------
        float
            Largest spread (max - min, unwrapped) of ``twd_deg`` over the track's steps in any
            window, degrees, >= 0.
        """
        t = self.track["time_s"]
        twd = np.unwrap(np.radians(self.track["twd_deg"]))
        best = 0.0
        j = 0
        for i in range(t.size):
            while t[i] - t[j] > window_s:
                j += 1
            span = twd[j : i + 1]
            best = max(best, float(np.degrees(span.max() - span.min())))
        return best


def sail_check(
    lat: ArrayLike,
    lon: ArrayLike,
    wind: Any,
    polar: Any,
    depart: Any,
    *,
    tack_time_s: float = 0.0,
    gybe_time_s: float = 0.0,
    step_s: float = DEFAULT_STEP_S,
) -> SailCheck:
    """Sail the waypoints ``(lat, lon)`` from ``depart`` in fine steps (see the module notes).

    Parameters
    ----------
    lat, lon : array_like, shape (n,)
        Waypoints, degrees (n >= 2).
    wind : sailopt.weather.WindField
        Forecast.
    polar : sailopt.boat.Polar
        Boat polar.
    depart : numpy.datetime64 or float
        Departure, UTC (datetime64 or seconds since 1970-01-01T00:00Z).
    tack_time_s, gybe_time_s : float
        Time lost per tack and per gybe, s.
    step_s : float
        Time step, s (> 0).

    Returns
    -------
    SailCheck
        Durations, whether the route could be sailed (and why not), manoeuvres and the track.
    """
    lat_a = np.asarray(lat, dtype=float)
    lon_a = np.asarray(lon, dtype=float)
    if lat_a.ndim != 1 or lat_a.shape != lon_a.shape or lat_a.size < 2:
        raise ArgumentError("lat and lon must be 1-D arrays of the same length >= 2")
    if not (math.isfinite(step_s) and step_s > 0):
        raise ArgumentError(f"step_s must be a positive number of seconds, got {step_s!r}")
    t0 = float(to_epoch_seconds(depart))
    field = ScalarWind(wind)
    track: list[tuple[float, ...]] = []
    boat = ScalarPolar(polar)
    t = t0
    legs = np.full(lat_a.size - 1, np.nan)
    side = 0
    down = False
    tacks = gybes = steps = 0
    stalled = 0.0
    first_stall: int | None = None
    reason = "sailed"
    for q in range(lat_a.size - 1):
        leg_start = t
        p_lat, p_lon = float(lat_a[q]), float(lon_a[q])
        e_lat, e_lon = float(lat_a[q + 1]), float(lon_a[q + 1])
        waited = 0.0
        while True:
            remaining, course = _distance_course(p_lat, p_lon, e_lat, e_lon)
            if remaining <= 1e-3:
                break
            uv = field.at(t, p_lat, p_lon)
            if uv is None:
                return _stuck(t - t0, legs, stalled, q, f"leaves the forecast on leg {q} at ({p_lat:.4f}, {p_lon:.4f})",
                              tacks, gybes, steps, track)
            u, v = uv
            twd = math.atan2(-u, -v)
            twa = math.remainder(twd - course, 2.0 * math.pi)
            tws = math.hypot(u, v)
            speed = boat.speed_ms(tws, abs(math.degrees(twa)))
            track.append((t, p_lat, p_lon, math.degrees(twd) % 360.0, tws, speed))
            steps += 1
            new_side = 1 if twa >= 0 else -1
            new_down = abs(twa) >= 0.5 * math.pi
            if side and new_side != side:
                if down == new_down:
                    is_tack = not down
                else:  # from upwind to downwind or back: either way round, the cheaper one
                    is_tack = tack_time_s <= gybe_time_s
                if is_tack:
                    tacks, t = tacks + 1, t + tack_time_s
                else:
                    gybes, t = gybes + 1, t + gybe_time_s
            side, down = new_side, new_down
            if not speed > 0:
                stalled += step_s
                waited += step_s
                first_stall = q if first_stall is None else first_stall
                reason = f"no way made on leg {q} (no-go zone or calm)"
                t += step_s
                if waited > MAX_WAIT_S:
                    return _stuck(t - t0, legs, stalled, q, reason + ", for longer than the check waits",
                                  tacks, gybes, steps, track)
                continue
            waited = 0.0
            run = speed * step_s
            if run >= remaining:
                t += remaining / speed
                break
            p_lat, p_lon = _destination(p_lat, p_lon, course, run)
            t += step_s
        legs[q] = t - leg_start
    return SailCheck(duration_s=t - t0, leg_durations_s=legs, sailable=first_stall is None, stalled_s=stalled,
                     first_stall_leg=first_stall, reason=reason, tacks=tacks, gybes=gybes, steps=steps,
                     track=_track(track))


def _stuck(elapsed: float, legs: np.ndarray, stalled: float, q: int, reason: str, tacks: int, gybes: int,
           steps: int, track: list[tuple[float, ...]]) -> SailCheck:
    return SailCheck(duration_s=elapsed, leg_durations_s=legs, sailable=False, stalled_s=stalled,
                     first_stall_leg=q, reason=reason, tacks=tacks, gybes=gybes, steps=steps, track=_track(track))


def _track(rows: list[tuple[float, ...]]) -> dict[str, np.ndarray]:
    columns = np.array(rows, dtype=float).reshape(-1, 6).T
    return dict(zip(("time_s", "lat", "lon", "twd_deg", "tws_ms", "speed_ms"), columns, strict=True))


def _distance_course(lat1: float, lon1: float, lat2: float, lon2: float) -> tuple[float, float]:
    """Great-circle distance (m, haversine) and initial course (rad, compass) from point 1 to point 2 (degrees)."""
    phi1, phi2 = math.radians(lat1), math.radians(lat2)
    dlmb = math.radians(lon2 - lon1)
    h = math.sin(0.5 * (phi2 - phi1)) ** 2 + math.cos(phi1) * math.cos(phi2) * math.sin(0.5 * dlmb) ** 2
    distance = 2.0 * EARTH_RADIUS_M * math.asin(math.sqrt(min(max(h, 0.0), 1.0)))
    course = math.atan2(math.sin(dlmb) * math.cos(phi2),
                        math.cos(phi1) * math.sin(phi2) - math.sin(phi1) * math.cos(phi2) * math.cos(dlmb))
    return distance, course


def _destination(lat: float, lon: float, course: float, run_m: float) -> tuple[float, float]:
    """The point ``run_m`` metres from ``(lat, lon)`` (degrees) on the initial course ``course`` (rad)."""
    phi, lmb = math.radians(lat), math.radians(lon)
    d = run_m / EARTH_RADIUS_M
    phi2 = math.asin(math.sin(phi) * math.cos(d) + math.cos(phi) * math.sin(d) * math.cos(course))
    lmb2 = lmb + math.atan2(math.sin(course) * math.sin(d) * math.cos(phi),
                            math.cos(d) - math.sin(phi) * math.sin(phi2))
    return math.degrees(phi2), math.degrees(lmb2)


class ScalarWind:
    """A forecast's wind at one point and time on plain floats (the rules of ``WindField.sample``)."""

    def __init__(self, wind: Any) -> None:
        self.time = [float(x) for x in to_epoch_seconds(wind.time)]
        self.lat0, self.dlat, self.n_lat = float(wind.lat[0]), float(wind.lat_step_deg), int(wind.lat.size)
        self.lon0, self.dlon, self.n_lon = float(wind.lon[0]), float(wind.lon_step_deg), int(wind.lon.size)
        self.periodic = bool(wind.is_global)
        self._u, self._v = wind.u, wind.v
        self._planes: dict[int, tuple[list, list]] = {}

    def _plane(self, k: int) -> tuple[list, list]:
        """Time step ``k``'s components as nested lists (made on first use: a route meets few steps)."""
        if k not in self._planes:
            self._planes[k] = (np.asarray(self._u[k], dtype=float).tolist(), np.asarray(self._v[k], dtype=float).tolist())
        return self._planes[k]

    def at(self, t: float, lat: float, lon: float) -> tuple[float, float] | None:
        """``(u, v)`` in m/s at ``t`` (s since 1970) and ``(lat, lon)`` (degrees); None outside the forecast."""
        tol = 1e-6
        times = self.time
        if len(times) == 1:
            if t != times[0]:
                return None
            k, wt = 0, 0.0
        else:
            if not times[0] <= t <= times[-1]:
                return None
            k = min(max(bisect.bisect_right(times, t) - 1, 0), len(times) - 2)
            wt = (t - times[k]) / (times[k + 1] - times[k])
        fy = (lat - self.lat0) / self.dlat
        if not -tol <= fy <= self.n_lat - 1 + tol:
            return None
        j = min(max(math.floor(fy), 0), self.n_lat - 2)
        wy = min(max(fy - j, 0.0), 1.0)
        fx = ((lon - self.lon0) % 360.0) / self.dlon
        if self.periodic:
            i = math.floor(fx)
            wx = min(max(fx - i, 0.0), 1.0)
            i, i1 = i % self.n_lon, (i + 1) % self.n_lon
        else:
            if fx >= 360.0 / self.dlon - tol:
                fx -= 360.0 / self.dlon
            if not -tol <= fx <= self.n_lon - 1 + tol:
                return None
            i = min(max(math.floor(fx), 0), self.n_lon - 2)
            wx = min(max(fx - i, 0.0), 1.0)
            i1 = i + 1
        w00, w01, w10, w11 = (1 - wx) * (1 - wy), wx * (1 - wy), (1 - wx) * wy, wx * wy
        out = [0.0, 0.0]
        for kk, weight in ((k, 1.0 - wt), (k + 1, wt)):
            if weight == 0.0:
                continue
            for c, comp in enumerate(self._plane(kk)):
                lo, hi = comp[j], comp[j + 1]
                out[c] += weight * (w00 * lo[i] + w01 * lo[i1] + w10 * hi[i] + w11 * hi[i1])
        return out[0], out[1]


class ScalarPolar:
    """A polar's boat speed on plain floats (the rules of ``Polar.speed_kn``)."""

    def __init__(self, polar: Any) -> None:
        self.rows = [float(x) for x in polar.twa_deg]
        cols = [float(x) for x in polar.tws_kn]
        table = np.asarray(polar.bsp_kn, dtype=float)
        if cols[0] > 0:
            cols = [0.0, *cols]
            table = np.hstack([np.zeros((table.shape[0], 1)), table])
        self.cols = cols
        self.table = table.tolist()

    def speed_ms(self, tws_ms: float, abs_twa_deg: float) -> float:
        """Boat speed, m/s, at ``tws_ms`` (m/s) and ``|TWA|`` in [0, 180] degrees."""
        rows, cols = self.rows, self.cols
        if abs_twa_deg < rows[0]:
            return 0.0
        tws = tws_ms / KNOT_MS
        i = min(max(bisect.bisect_right(rows, abs_twa_deg) - 1, 0), len(rows) - 2)
        a = min(max((abs_twa_deg - rows[i]) / (rows[i + 1] - rows[i]), 0.0), 1.0)
        j = min(max(bisect.bisect_right(cols, tws) - 1, 0), len(cols) - 2)
        b = min(max((tws - cols[j]) / (cols[j + 1] - cols[j]), 0.0), 1.0)
        lo, hi = self.table[i], self.table[i + 1]
        lower = lo[j] + b * (lo[j + 1] - lo[j])
        upper = hi[j] + b * (hi[j + 1] - hi[j])
        return (lower + a * (upper - lower)) * KNOT_MS
