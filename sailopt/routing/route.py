"""The result of routing: a timed sequence of waypoints with the weather and boat state on each leg."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np

from sailopt.errors import SailoptError
from sailopt.timeutil import format_utc

_PER_WAYPOINT = (
    "lat", "lon", "elapsed_s", "tws_ms", "twd_deg", "twa_deg", "speed_ms", "course_deg", "cumulative_m",
)
_MANOEUVRES = ("", "tack", "gybe")


class RouteError(SailoptError, ValueError):
    """A :class:`Route` was built from inconsistent values."""


@dataclass(frozen=True, eq=False)
class Route:
    """A route: waypoints with times, and the wind and boat state on the segment leaving each one.

    Per-waypoint arrays all have shape ``(n,)``, ``n >= 2``. The values at waypoint ``i < n - 1``
    describe the segment that *starts* there (to waypoint ``i + 1``); the last waypoint is the
    arrival, where ``tws_ms``, ``twd_deg``, ``twa_deg``, ``speed_ms`` and ``course_deg`` are NaN,
    ``tack`` is 0 and ``manoeuvres`` is ``""``.

    Parameters
    ----------
    time : ndarray of datetime64[s]
        Time the boat reaches each waypoint (UTC, rounded to the second; ``elapsed_s`` is exact).
    elapsed_s : ndarray of float
        Time since departure at each waypoint, s.
    lat, lon : ndarray of float
        Waypoints, degrees (longitudes continuous, the forecast's convention).
    tws_ms : ndarray of float
        True wind speed at the segment's first point when the boat leaves it, m/s.
    twd_deg : ndarray of float
        True wind direction "from" there, degrees in [0, 360).
    twa_deg : ndarray of float
        Signed true wind angle, degrees in [-180, 180): positive with the wind on starboard.
    speed_ms : ndarray of float
        Mean speed over the ground under way on the segment (its length over its sailing time,
        the manoeuvre before it excluded), m/s; in still water the boat speed.
    course_deg : ndarray of float
        Initial great-circle course of the segment, degrees (compass) in [0, 360).
    tack : ndarray of int8
        +1 for starboard tack (wind on starboard), -1 for port, 0 at the arrival.
    manoeuvres : ndarray of str
        Manoeuvre made *at* the waypoint before the segment leaving it: ``""``, ``"tack"`` or
        ``"gybe"``.
    cumulative_m : ndarray of float
        Distance sailed from the start to the waypoint, m.
    great_circle_m : float
        Great-circle distance start -> via points -> goal, m.
    tack_time_s, gybe_time_s : float
        Manoeuvre times the route was computed with, s.
    via_index : tuple of int
        Indices of the waypoints that are via points (start and goal are the first and last).
    node_index : ndarray of int or None
        Roadmap node of each waypoint when the route comes from a graph search.
    search_duration_s : float or None
        Duration found by the search itself, s (equals ``duration_s``; kept as a check).
    timings : mapping of str to float
        Wall-clock seconds of the steps that produced the route (e.g. ``"search_s"``).
    heading_deg : ndarray of float or None
        Heading through the water at the segment's first point, degrees in [0, 360) (the current
        triangle's; the course in still water). None: the course.
    stw_ms : ndarray of float or None
        Speed through the water there, m/s. None: ``speed_ms``.
    current_ms : ndarray of float or None
        Current speed there, m/s. None: 0.
    current_deg : ndarray of float or None
        Direction the current flows towards there, degrees in [0, 360) (NaN in still water). None: NaN.
    motor_s : ndarray of float or None
        Time under engine on the segment, s (0 at the arrival). None: 0.

    Attributes
    ----------
    duration_s, distance_m : float
        Total time (s) and distance sailed (m).
    motor_total_s : float
        Time under engine, s.
    tacks, gybes : int
        Numbers of manoeuvres.
    depart, arrive : numpy.datetime64
        First and last waypoint times (second resolution).
    """

    time: np.ndarray
    elapsed_s: np.ndarray
    lat: np.ndarray
    lon: np.ndarray
    tws_ms: np.ndarray
    twd_deg: np.ndarray
    twa_deg: np.ndarray
    speed_ms: np.ndarray
    course_deg: np.ndarray
    tack: np.ndarray
    manoeuvres: np.ndarray
    cumulative_m: np.ndarray
    great_circle_m: float
    tack_time_s: float
    gybe_time_s: float
    via_index: tuple[int, ...] = ()
    node_index: np.ndarray | None = None
    search_duration_s: float | None = None
    timings: Mapping[str, float] = field(default_factory=dict)
    heading_deg: np.ndarray | None = None
    stw_ms: np.ndarray | None = None
    current_ms: np.ndarray | None = None
    current_deg: np.ndarray | None = None
    motor_s: np.ndarray | None = None

    def __post_init__(self) -> None:
        arrays: dict[str, np.ndarray] = {name: np.array(getattr(self, name), dtype=float) for name in _PER_WAYPOINT}
        n = arrays["lat"].shape[0] if arrays["lat"].ndim == 1 else -1
        if n < 2:
            raise RouteError(f"a route needs a 1-D array of at least 2 waypoints, got lat of shape {np.shape(self.lat)}")
        defaults = {"heading_deg": arrays["course_deg"], "stw_ms": arrays["speed_ms"], "current_ms": np.zeros(n),
                    "current_deg": np.full(n, np.nan), "motor_s": np.zeros(n)}
        for name, default in defaults.items():
            value = getattr(self, name)
            arrays[name] = default.copy() if value is None else np.array(value, dtype=float)
        try:
            arrays_time = np.array(self.time).astype("datetime64[s]")
        except (TypeError, ValueError) as exc:
            raise RouteError(f"route times must be datetime64 values: {exc}") from exc
        tack = np.array(self.tack, dtype=np.int8)
        manoeuvres = np.array(self.manoeuvres, dtype=str)
        for name, value in (*arrays.items(), ("time", arrays_time), ("tack", tack), ("manoeuvres", manoeuvres)):
            if value.shape != (n,):
                raise RouteError(f"route array {name} has shape {value.shape}, expected ({n},)")
        if not (np.all(np.isfinite(arrays["lat"])) and np.all(np.isfinite(arrays["lon"]))):
            raise RouteError("route positions must be finite")
        if np.any(np.abs(arrays["lat"]) > 90.0):
            raise RouteError("route latitudes must lie within -90..90 degrees")
        if np.any(np.isnat(arrays_time)) or np.any(np.diff(arrays["elapsed_s"]) < 0) or not np.all(
            np.isfinite(arrays["elapsed_s"])
        ):
            raise RouteError("route times must be valid and non-decreasing")
        if np.any(np.diff(arrays["cumulative_m"]) < 0) or arrays["cumulative_m"][0] != 0.0:
            raise RouteError("cumulative_m must start at 0 and never decrease")
        if not (np.all(arrays["motor_s"] >= 0) and arrays["motor_s"][-1] == 0):
            raise RouteError("motor_s must be >= 0 on every segment and 0 at the arrival")
        if not set(np.unique(tack)) <= {-1, 0, 1} or tack[-1] != 0:
            raise RouteError("tack must be +1 (starboard), -1 (port), and 0 at the arrival")
        if not set(np.unique(manoeuvres)) <= set(_MANOEUVRES):
            raise RouteError(f"manoeuvres must be one of {_MANOEUVRES}")
        via = tuple(int(i) for i in self.via_index)
        if any(not 0 < i < n - 1 for i in via) or list(via) != sorted(via):
            raise RouteError(f"via_index must be increasing indices of inner waypoints, got {via}")
        for name in ("great_circle_m", "tack_time_s", "gybe_time_s"):
            value = getattr(self, name)
            if not (isinstance(value, int | float | np.floating) and math.isfinite(value) and value >= 0):
                raise RouteError(f"{name} must be a finite number >= 0, got {value!r}")
            object.__setattr__(self, name, float(value))
        node_index = None
        if self.node_index is not None:
            node_index = np.array(self.node_index, dtype=np.int64)
            if node_index.shape != (n,):
                raise RouteError(f"node_index has shape {node_index.shape}, expected ({n},)")
            node_index.flags.writeable = False
        if self.search_duration_s is not None:
            object.__setattr__(self, "search_duration_s", float(self.search_duration_s))
        for name, value in (*arrays.items(), ("time", arrays_time), ("tack", tack), ("manoeuvres", manoeuvres)):
            value.flags.writeable = False
            object.__setattr__(self, name, value)
        object.__setattr__(self, "via_index", via)
        object.__setattr__(self, "node_index", node_index)
        object.__setattr__(self, "timings", MappingProxyType({str(k): float(v) for k, v in dict(self.timings).items()}))

    # ------------------------------------------------------------------ totals

    @property
    def n_waypoints(self) -> int:
        """Number of waypoints."""
        return int(self.lat.shape[0])

    @property
    def duration_s(self) -> float:
        """Total time from departure to arrival, s."""
        return float(self.elapsed_s[-1])

    @property
    def distance_m(self) -> float:
        """Total distance sailed, m."""
        return float(self.cumulative_m[-1])

    @property
    def tacks(self) -> int:
        """Number of tacks."""
        return int(np.count_nonzero(self.manoeuvres == "tack"))

    @property
    def gybes(self) -> int:
        """Number of gybes."""
        return int(np.count_nonzero(self.manoeuvres == "gybe"))

    @property
    def motor_total_s(self) -> float:
        """Time under engine over the whole route (engine hours x 3600), s."""
        return float(np.sum(self.motor_s))

    @property
    def depart(self) -> np.datetime64:
        """Departure time (UTC, to the second)."""
        return self.time[0]

    @property
    def arrive(self) -> np.datetime64:
        """Arrival time (UTC, to the second)."""
        return self.time[-1]

    def names(self) -> list[str]:
        """Waypoint names: ``"start"``, ``"via1"``, ... , ``"goal"``, and ``"WP007"`` for the others.

        Returns
        -------
        list of str
            One name per waypoint, in route order.
        """
        names = [f"WP{i:03d}" for i in range(self.n_waypoints)]
        names[0], names[-1] = "start", "goal"
        for k, i in enumerate(self.via_index, start=1):
            names[i] = f"via{k}"
        return names

    def tack_names(self) -> list[str]:
        """Per waypoint ``"starboard"``, ``"port"`` or ``""`` (arrival).

        Returns
        -------
        list of str
            The tack of the segment leaving each waypoint, in route order.
        """
        return [{1: "starboard", -1: "port"}.get(int(t), "") for t in self.tack]

    # ------------------------------------------------------------------ conversion

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready description: totals, then one dict per waypoint (times ISO 8601 UTC, NaN as None).

        Longitudes are given in [-180, 180), as in the GPX and GeoJSON exports.

        Returns
        -------
        dict of str to Any
            ``depart``, ``arrive``, the totals (durations s, distances m, tack and gybe counts,
            ``timings``), and ``waypoints``: a list of per-waypoint dicts (name, time, elapsed s,
            lat/lon degrees, wind, TWA, speed, course, tack, manoeuvre, cumulative m).
        """
        names = self.names()
        tacks = self.tack_names()
        waypoints = []
        for i in range(self.n_waypoints):
            point: dict[str, Any] = {
                "name": names[i],
                "time": format_utc(self.time[i]),
                "elapsed_s": float(self.elapsed_s[i]),
                "lat": float(self.lat[i]),
                "lon": float((self.lon[i] + 180.0) % 360.0 - 180.0),
            }
            for name in ("tws_ms", "twd_deg", "twa_deg", "speed_ms", "course_deg", "heading_deg", "stw_ms",
                         "current_ms", "current_deg", "motor_s"):
                point[name] = _json_float(getattr(self, name)[i])
            point["tack"] = tacks[i] or None
            point["manoeuvre"] = str(self.manoeuvres[i]) or None
            point["cumulative_m"] = float(self.cumulative_m[i])
            if self.node_index is not None:
                point["node"] = int(self.node_index[i])
            waypoints.append(point)
        return {
            "depart": format_utc(self.depart),
            "arrive": format_utc(self.arrive),
            "duration_s": self.duration_s,
            "distance_m": self.distance_m,
            "great_circle_m": self.great_circle_m,
            "tacks": self.tacks,
            "gybes": self.gybes,
            "motor_s": self.motor_total_s,
            "tack_time_s": self.tack_time_s,
            "gybe_time_s": self.gybe_time_s,
            "search_duration_s": self.search_duration_s,
            "timings": dict(self.timings),
            "waypoints": waypoints,
        }

    def to_dataframe(self) -> Any:
        """The per-waypoint values as a :class:`pandas.DataFrame` indexed by waypoint name.

        Returns
        -------
        pandas.DataFrame
            One row per waypoint (index ``name``, as :meth:`names`); columns as the route's
            per-waypoint arrays (units as theirs), ``tack`` as :meth:`tack_names`, and ``node``
            when the route has graph node indices.
        """
        import pandas as pd

        frame = pd.DataFrame(
            {
                "time": self.time,
                "elapsed_s": self.elapsed_s,
                "lat": self.lat,
                "lon": self.lon,
                "tws_ms": self.tws_ms,
                "twd_deg": self.twd_deg,
                "twa_deg": self.twa_deg,
                "speed_ms": self.speed_ms,
                "course_deg": self.course_deg,
                "heading_deg": self.heading_deg,
                "stw_ms": self.stw_ms,
                "current_ms": self.current_ms,
                "current_deg": self.current_deg,
                "motor_s": self.motor_s,
                "tack": self.tack_names(),
                "manoeuvre": self.manoeuvres,
                "cumulative_m": self.cumulative_m,
            },
            index=pd.Index(self.names(), name="name"),
        )
        if self.node_index is not None:
            frame["node"] = self.node_index
        return frame


def _json_float(value: float) -> float | None:
    value = float(value)
    return value if math.isfinite(value) else None
