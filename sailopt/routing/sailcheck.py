"""An independent fine-step sailing of a route's waypoints: the check every reported route time must pass.

:func:`sail_check` sails the waypoints as a boat would, with none of the router's cost code
(no :mod:`sailopt.routing.kernels`, evaluate, search or refine): each leg is sailed towards its
end point, re-aimed at it every ``step_s`` seconds (30 s by default), the boat speed from the
polar (bilinear in TWS and |TWA|, the rules of :meth:`sailopt.boat.Polar.speed_kn`) at the wind of
the forecast (bilinear in space, linear in time, the rules of
:meth:`sailopt.weather.WindField.sample`) at the boat's own position and time. Both lookups are
written here again on plain floats (a step costs a few microseconds instead of the array
methods' hundreds); the tests hold them to the array methods. A change of the wind's side
between two steps costs a tack (both steps upwind), a gybe (both downwind) or the cheaper of the
two. A step that makes no way (the course in the no-go zone, a calm, a current too strong)
leaves the boat waiting on its course, and the route is reported unsailable there.

With :class:`~sailopt.routing.conditions.SailingConditions` (the conventions are in that
module's notes) every step also

* samples the current at the boat (the rules of :meth:`sailopt.weather.CurrentField.sample`:
  bilinear, linear in time, ``hold`` clamping the time to the field's span; with ``nan_as_zero``
  cells without data count as zero and points off the grid as still water, without it a step
  needing them makes the route unsailable), and reads the polar in the wind over the water
  (the forecast's wind minus the current);
* solves the current triangle with its own solver: the drift angle ``d = h - c`` between the
  heading ``h`` and the course ``c`` is scanned outward from 0 in :data:`DRIFT_SCAN_DEG` steps on
  both sides until ``g(d) = s(c + d) sin d + b`` changes sign, then bisected to
  :data:`DRIFT_TOL_RAD` (a sign change across a jump of ``s``, at the no-go edge or the motoring
  threshold, is not a root and the scan goes on; as ``|s sin d| <= s_max |sin d|``, it starts a
  step below ``asin(|b| / s_max)``, the smallest angle a root can have); no root within ±90° or a
  speed over ground ``s cos d + a`` <= 0 makes no way;
* motors at ``motor_speed_kn`` where the polar's speed at the heading is below
  ``motor_below_kn``, and counts the engine time (of the steps that make way);
* holds the step to the hard limits (TWS over the water, gusts, wave height, latitude; the
  latitude also at each waypoint reached); a step breaking one ends the check, unsailable, with
  the limit named in ``reason`` and ``limit``.

In still water (``conditions`` None, no currents, or a current of exactly zero) the drift angle is
exactly 0 and every step is the still-water step, bit for bit.

It is first-order in time (explicit Euler at ``step_s``) on purpose: simple enough to trust, fine
enough (30 s against legs of hours) that the router's own physics must agree with it.
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from sailopt.errors import ArgumentError, ArgumentTypeError
from sailopt.geo import EARTH_RADIUS_M
from sailopt.units import KNOT_MS
from sailopt.weather.windfield import to_epoch_seconds

DEFAULT_STEP_S = 30.0
"""Time step of the fine-step sailing, s."""

MAX_WAIT_S = 6 * 3600.0
"""Longest the boat waits at zero speed before the check gives up on the route, s."""

DRIFT_SCAN_DEG = 0.5
"""Step of the outward scan of the drift angle for the current triangle's root, degrees."""

DRIFT_TOL_RAD = 1e-10
"""Width the bracket of the drift angle is bisected down to, rad."""

ROOT_TOL_MS = 1e-6
"""Largest cross-course speed left at a bisected drift angle for it to be a root (not a jump of the speed), m/s."""

_TRACK_COLUMNS = ("time_s", "lat", "lon", "twd_deg", "tws_ms", "speed_ms", "heading_deg", "stw_ms", "sog_ms",
                  "current_ms")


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
        Whether every step made way inside the forecast (and the currents' data) within the limits.
    stalled_s : float
        Time spent making no way, s.
    first_stall_leg : int or None
        Index of the first leg with a stall, or of the leg that left the forecast or broke a limit.
    reason : str
        ``"sailed"``, or why the route is not sailable.
    tacks, gybes : int
        Manoeuvres made.
    steps : int
        Steps taken.
    track : dict of str to numpy.ndarray
        Per step: ``time_s`` (s since 1970), ``lat``, ``lon`` (degrees), ``twd_deg`` (direction the
        wind over the water comes from, degrees), ``tws_ms`` (its speed, m/s), ``speed_ms`` (speed
        over the ground, m/s; negative where a current sets the boat back, and the boat waits),
        ``heading_deg`` (heading through the water, degrees in [0, 360)), ``stw_ms`` (speed through
        the water, m/s), ``sog_ms`` (speed over the ground, m/s, the same as ``speed_ms``) and
        ``current_ms`` (current speed, m/s). In still water the wind over the water is the
        forecast's and the heading the course. A step that breaks a limit is not on the track.
    motor_s : float
        Time under engine while making way, s.
    limit : str or None
        The field of :class:`~sailopt.routing.conditions.SailingConditions` whose limit ended the
        check (``"max_tws_kn"``, ...), or None.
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
    motor_s: float = 0.0
    limit: str | None = None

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
    conditions: Any = None,
) -> SailCheck:
    """Sail the waypoints ``(lat, lon)`` from ``depart`` in fine steps (see the module notes).

    Parameters
    ----------
    lat, lon : array_like, shape (n,)
        Waypoints, degrees (n >= 2).
    wind : sailopt.weather.WindField
        Forecast (its ``gust``, m/s, and ``wave_height``, m, when a limit reads them).
    polar : sailopt.boat.Polar
        Boat polar as measured (``conditions.boat_polar`` applies the efficiency).
    depart : numpy.datetime64 or float
        Departure, UTC (datetime64 or seconds since 1970-01-01T00:00Z).
    tack_time_s, gybe_time_s : float
        Time lost per tack and per gybe, s.
    step_s : float
        Time step, s (> 0).
    conditions : sailopt.routing.conditions.SailingConditions or None
        Currents, hard limits, efficiency and motoring; None for still water without limits.

    Returns
    -------
    SailCheck
        Durations, whether the route could be sailed (and why not), manoeuvres, engine time and
        the track.

    Raises
    ------
    sailopt.errors.ArgumentError
        Waypoints not two 1-D arrays of the same length >= 2, a step that is not a positive number,
        or a gust or wave limit for a forecast without gusts or waves.
    sailopt.errors.ArgumentTypeError
        ``conditions`` not a ``SailingConditions`` or None.
    """
    lat_a = np.asarray(lat, dtype=float)
    lon_a = np.asarray(lon, dtype=float)
    if lat_a.ndim != 1 or lat_a.shape != lon_a.shape or lat_a.size < 2:
        raise ArgumentError("lat and lon must be 1-D arrays of the same length >= 2")
    if not (math.isfinite(step_s) and step_s > 0):
        raise ArgumentError(f"step_s must be a positive number of seconds, got {step_s!r}")
    rules = _Rules(wind, conditions)
    t0 = float(to_epoch_seconds(depart))
    field = ScalarWind(wind, extra=rules.extra)
    currents = None if rules.currents is None else ScalarCurrent(rules.currents)
    boat = ScalarPolar(polar if conditions is None else conditions.boat_polar(polar))
    motor_below, motor_speed = rules.motor_below_ms, rules.motor_speed_ms
    fastest = max(boat.fastest_ms, motor_speed)
    track: list[tuple[float, ...]] = []
    t = t0
    legs = np.full(lat_a.size - 1, np.nan)
    side = 0
    down = False
    tacks = gybes = steps = 0
    stalled = motor = 0.0
    first_stall: int | None = None
    reason = "sailed"

    def stuck(q: int, why: str, limit: str | None = None) -> SailCheck:
        return SailCheck(duration_s=t - t0, leg_durations_s=legs, sailable=False, stalled_s=stalled,
                         first_stall_leg=q, reason=why, tacks=tacks, gybes=gybes, steps=steps, track=_track(track),
                         motor_s=motor, limit=limit)

    for q in range(lat_a.size - 1):
        leg_start = t
        p_lat, p_lon = float(lat_a[q]), float(lon_a[q])
        e_lat, e_lon = float(lat_a[q + 1]), float(lon_a[q + 1])
        waited = 0.0
        while True:
            remaining, course = _distance_course(p_lat, p_lon, e_lat, e_lon)
            if remaining <= 1e-3:
                break
            at = field.locate(t, p_lat, p_lon)
            if at is None:
                return stuck(q, f"leaves the forecast on leg {q} at ({p_lat:.4f}, {p_lon:.4f})")
            u, v = field.value(at, 0), field.value(at, 1)
            cu = cv = 0.0
            if currents is not None:
                cu, cv, problem = currents.at(t, p_lat, p_lon)
                if problem:
                    return stuck(q, f"{problem} on leg {q} at ({p_lat:.4f}, {p_lon:.4f}), {_when(t)}")
            uw, vw = u - cu, v - cv  # the wind over the water
            twd = math.atan2(-uw, -vw)
            tws = math.hypot(uw, vw)
            if rules.any_limit:
                broken = rules.broken(tws, field, at, p_lat)
                if broken is not None:
                    return stuck(q, f"{broken[1]} at ({p_lat:.4f}, {p_lon:.4f}) on leg {q}, {_when(t)}", broken[0])
            along = cu * math.sin(course) + cv * math.cos(course)
            right = cu * math.cos(course) - cv * math.sin(course)
            if right == 0.0:  # the current triangle's root closest to the course is 0
                drift: float | None = 0.0
            else:
                def stw_at(d: float, c: float = course, twd: float = twd, tws: float = tws) -> float:
                    """Speed through the water (m/s) at the heading ``c + d`` (rad)."""
                    speed = boat.speed_ms(tws, abs(math.degrees(math.remainder(twd - (c + d), 2.0 * math.pi))))
                    return motor_speed if speed < motor_below else speed

                drift = _drift_angle(stw_at, right, fastest)
            heading = course + (0.0 if drift is None else drift)
            twa = math.remainder(twd - heading, 2.0 * math.pi)
            stw = boat.speed_ms(tws, abs(math.degrees(twa)))
            motoring = stw < motor_below
            if motoring:
                stw = motor_speed
            # no speed through the water is no way made, even where a current would carry the boat
            sog = stw * math.cos(drift) + along if drift is not None and stw > 0.0 else 0.0
            track.append((t, p_lat, p_lon, math.degrees(twd) % 360.0, tws, sog, math.degrees(heading) % 360.0, stw,
                          sog, math.hypot(cu, cv)))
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
            if not sog > 0:
                stalled += step_s
                waited += step_s
                first_stall = q if first_stall is None else first_stall
                if cu == 0.0 and cv == 0.0:
                    reason = f"no way made on leg {q} (no-go zone or calm)"
                else:
                    why = (f"no heading within 90 deg makes good the course {math.degrees(course) % 360.0:.0f} deg"
                           if drift is None else f"speed over ground {sog:.2f} m/s")
                    if stw == 0.0:
                        why += "; the course itself is in the no-go zone or a calm"
                    reason = (f"no way made on leg {q} at ({p_lat:.4f}, {p_lon:.4f}): the current "
                              f"({math.hypot(cu, cv):.2f} m/s towards {math.degrees(math.atan2(cu, cv)) % 360.0:.0f} deg)"
                              f" is too strong ({why})")
                t += step_s
                if waited > MAX_WAIT_S:
                    return stuck(q, reason + ", for longer than the check waits")
                continue
            waited = 0.0
            run = sog * step_s
            if run >= remaining:
                t += remaining / sog
                if motoring:
                    motor += remaining / sog
                break
            p_lat, p_lon = _destination(p_lat, p_lon, course, run)
            t += step_s
            if motoring:
                motor += step_s
        legs[q] = t - leg_start
        broken = rules.broken_lat(e_lat) if rules.any_limit else None
        if broken is not None:
            return stuck(q, f"{broken[1]} at waypoint {q + 1} ({e_lat:.4f}, {e_lon:.4f}), {_when(t)}", broken[0])
    return SailCheck(duration_s=t - t0, leg_durations_s=legs, sailable=first_stall is None, stalled_s=stalled,
                     first_stall_leg=first_stall, reason=reason, tacks=tacks, gybes=gybes, steps=steps,
                     track=_track(track), motor_s=motor)


class _Rules:
    """The conditions' currents, limits and motoring in the check's units (m/s; inf/0 when unset)."""

    def __init__(self, wind: Any, conditions: Any) -> None:
        from sailopt.routing.conditions import SailingConditions

        if conditions is None:
            conditions = SailingConditions()
        elif not isinstance(conditions, SailingConditions):
            raise ArgumentTypeError(f"conditions must be a SailingConditions or None, got {type(conditions).__name__}")
        conditions.check_forecast(wind)
        self.currents = conditions.currents
        self.max_tws_kn = conditions.max_tws_kn
        self.max_gust_kn = conditions.max_gust_kn
        self.max_wave_m = conditions.max_wave_m
        self.max_lat = conditions.max_lat
        self.min_lat = conditions.min_lat
        self.any_limit = bool(conditions.limits())
        self.motor_below_ms = -math.inf if conditions.motor_below_kn is None else conditions.motor_below_kn * KNOT_MS
        self.motor_speed_ms = 0.0 if conditions.motor_speed_kn is None else conditions.motor_speed_kn * KNOT_MS
        # the extra grids read with the wind: index 2 the gusts, then the wave heights, when their limit is set
        self.extra: list[Any] = []
        self.gust_index = self.wave_index = -1
        if self.max_gust_kn is not None:
            self.gust_index = 2 + len(self.extra)
            self.extra.append(wind.gust)
        if self.max_wave_m is not None:
            self.wave_index = 2 + len(self.extra)
            self.extra.append(wind.wave_height)

    def broken(self, tws_ms: float, field: ScalarWind, at: tuple, lat: float) -> tuple[str, str] | None:
        """``(field name, description)`` of the first limit the step breaks, or None."""
        if self.max_tws_kn is not None and tws_ms / KNOT_MS > self.max_tws_kn:
            return "max_tws_kn", f"max_tws_kn: true wind over the water {tws_ms / KNOT_MS:.1f} kn > {self.max_tws_kn:g} kn"
        if self.gust_index >= 0:
            gust = field.value(at, self.gust_index)
            if gust / KNOT_MS > self.max_gust_kn:  # NaN: no violation
                return "max_gust_kn", f"max_gust_kn: gusts {gust / KNOT_MS:.1f} kn > {self.max_gust_kn:g} kn"
        if self.wave_index >= 0:
            wave = field.value(at, self.wave_index)
            if wave > self.max_wave_m:
                return "max_wave_m", f"max_wave_m: significant wave height {wave:.2f} m > {self.max_wave_m:g} m"
        return self.broken_lat(lat)

    def broken_lat(self, lat: float) -> tuple[str, str] | None:
        """``(field name, description)`` of the latitude limit ``lat`` (degrees) breaks, or None."""
        if self.max_lat is not None and lat > self.max_lat:
            return "max_lat", f"max_lat: latitude {lat:.4f} deg > {self.max_lat:g} deg"
        if self.min_lat is not None and lat < self.min_lat:
            return "min_lat", f"min_lat: latitude {lat:.4f} deg < {self.min_lat:g} deg"
        return None


def _drift_angle(speed_at: Callable[[float], float], right: float, fastest: float) -> float | None:
    """Drift angle ``d`` (rad) closest to 0 in [-pi/2, pi/2] with ``speed_at(d) sin d + right = 0``, or None.

    ``speed_at(d)`` is the speed through the water (m/s) at the heading ``course + d``, never above
    ``fastest`` (m/s); ``right`` is the current's component to the right of the course (m/s). The
    scan goes outward from 0 in :data:`DRIFT_SCAN_DEG` steps on both sides; a bracket of a sign
    change is bisected to :data:`DRIFT_TOL_RAD` and kept when the residual at both its ends is
    within :data:`ROOT_TOL_MS` (else it was a jump of the speed, and the scan goes on). As no root
    has ``|sin d| < |right| / fastest``, the scan starts a step below that angle.
    """
    if right == 0.0:  # g(0) = speed sin 0 + right
        return 0.0
    if abs(right) > fastest * (1.0 + 1e-9):
        return None

    def g(d: float) -> float:
        return speed_at(d) * math.sin(d) + right

    step = math.radians(DRIFT_SCAN_DEG)
    n = math.ceil(90.0 / DRIFT_SCAN_DEG)
    first = max(math.floor(math.asin(min(abs(right) / fastest, 1.0)) / step) - 1, 0)
    inner_g = [right, right] if first == 0 else [g(first * step), g(-first * step)]
    for k in range(first + 1, n + 1):
        inner, outer = (k - 1) * step, min(k * step, 0.5 * math.pi)
        best = None
        for s, sign in enumerate((1.0, -1.0)):
            g_in, g_out = inner_g[s], g(sign * outer)
            inner_g[s] = g_out
            if g_out == 0.0:
                root = sign * outer
            elif (g_out > 0.0) != (g_in > 0.0):
                root = _bisect(g, sign * inner, g_in, sign * outer, g_out)
            else:
                continue
            if root is not None and (best is None or abs(root) < abs(best)):
                best = root
        if best is not None:
            return best
    return None


def _bisect(g: Callable[[float], float], lo: float, g_lo: float, hi: float, g_hi: float) -> float | None:
    """The root of ``g`` bracketed by ``lo`` and ``hi`` (signs of ``g_lo``, ``g_hi`` differ), None at a jump."""
    while abs(hi - lo) > DRIFT_TOL_RAD:
        mid = 0.5 * (lo + hi)
        g_mid = g(mid)
        if g_mid == 0.0:
            return mid
        if (g_mid > 0.0) == (g_lo > 0.0):
            lo, g_lo = mid, g_mid
        else:
            hi, g_hi = mid, g_mid
    if max(abs(g_lo), abs(g_hi)) > ROOT_TOL_MS:
        return None
    return 0.5 * (lo + hi)


def _when(t: float) -> str:
    """``t`` (s since 1970) as an ISO time to the second."""
    return f"{np.datetime64(round(t), 's')}Z" if math.isfinite(t) else "NaN"


def _track(rows: list[tuple[float, ...]]) -> dict[str, np.ndarray]:
    columns = np.array(rows, dtype=float).reshape(-1, len(_TRACK_COLUMNS)).T
    return dict(zip(_TRACK_COLUMNS, columns, strict=True))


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
    """A forecast's wind at one point and time on plain floats (the rules of ``WindField.sample``).

    ``extra`` are further arrays on the forecast's grid, of the shape of ``wind.u`` (gusts, wave
    heights): components 2, 3, ... of :meth:`value`.
    """

    def __init__(self, wind: Any, extra: Any = ()) -> None:
        self.time = [float(x) for x in to_epoch_seconds(wind.time)]
        self.lat0, self.dlat, self.n_lat = float(wind.lat[0]), float(wind.lat_step_deg), int(wind.lat.size)
        self.lon0, self.dlon, self.n_lon = float(wind.lon[0]), float(wind.lon_step_deg), int(wind.lon.size)
        self.periodic = bool(wind.is_global)
        self._u, self._v = wind.u, wind.v
        self._components = [wind.u, wind.v, *extra]
        self._planes: dict[tuple[int, int], list] = {}

    def _plane(self, c: int, k: int) -> list:
        """Time step ``k`` of component ``c`` as nested lists (made on first use: a route meets few steps)."""
        key = (c, k)
        if key not in self._planes:
            self._planes[key] = np.asarray(self._components[c][k], dtype=float).tolist()
        return self._planes[key]

    def locate(self, t: float, lat: float, lon: float) -> tuple | None:
        """Time step, time weight, corner indices and weights of ``(t, lat, lon)``; None outside the forecast."""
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
        return k, wt, j, i, i1, (1 - wx) * (1 - wy), wx * (1 - wy), (1 - wx) * wy, wx * wy

    def value(self, at: tuple, c: int) -> float:
        """Component ``c`` (0 ``u``, 1 ``v``, then the ``extra`` ones) at a point of :meth:`locate`."""
        k, wt, j, i, i1, w00, w01, w10, w11 = at
        out = 0.0
        for kk, weight in ((k, 1.0 - wt), (k + 1, wt)):
            if weight == 0.0:
                continue
            comp = self._plane(c, kk)
            lo, hi = comp[j], comp[j + 1]
            out += weight * (w00 * lo[i] + w01 * lo[i1] + w10 * hi[i] + w11 * hi[i1])
        return out

    def at(self, t: float, lat: float, lon: float) -> tuple[float, float] | None:
        """``(u, v)`` in m/s at ``t`` (s since 1970) and ``(lat, lon)`` (degrees); None outside the forecast."""
        at = self.locate(t, lat, lon)
        if at is None:
            return None
        return self.value(at, 0), self.value(at, 1)


class ScalarCurrent:
    """A ``CurrentField``'s current at one point and time on plain floats (the rules of ``CurrentField.sample``).

    The time is clamped to the field's span with ``hold``; with ``nan_as_zero`` the cells without
    data count as zero in the interpolation (the field's ``sampling_grid``) and points off the grid
    are still water.
    """

    def __init__(self, currents: Any) -> None:
        self.hold = bool(currents.hold)
        self.fill = bool(currents.nan_as_zero)
        self._grid = ScalarWind(currents.sampling_grid)
        self.first, self.last = self._grid.time[0], self._grid.time[-1]

    def at(self, t: float, lat: float, lon: float) -> tuple[float, float, str]:
        """``(u, v, problem)``: the current in m/s at ``t`` (s since 1970) and ``(lat, lon)`` (degrees).

        ``problem`` is ``""``, or why there is no current to use there (then ``u = v = 0``).
        """
        if self.hold:
            t = min(max(t, self.first), self.last)
        elif not self.first <= t <= self.last:
            return 0.0, 0.0, ("outside the currents' time span "
                              f"({_when(self.first)}..{_when(self.last)}; hold them to use the nearest step)")
        uv = self._grid.at(t, lat, lon)
        if uv is not None and math.isfinite(uv[0]) and math.isfinite(uv[1]):
            return uv[0], uv[1], ""
        if self.fill:  # off the grid (the filled grid has no NaN)
            return 0.0, 0.0, ""
        where = "off the currents' grid" if uv is None else "at a currents cell without data (land or no coverage)"
        return 0.0, 0.0, f"needs the current {where}; nan_as_zero takes such places as still water"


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
        self.fastest_ms = float(table.max()) * KNOT_MS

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
