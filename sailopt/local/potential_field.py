"""Potential-field local planner: the paper's §II-B, after its ref. [17] and Pêtrès et al. (2012).

Saoud et al. (2015, §II-B) compute, at the control rate, the direction the boat should follow
from "a local potential built around the vehicle location": an attractive potential attached to
the current waypoint and repulsive potentials for the sailboat's no-go zones, refreshed at
each call so that wind shifts and detected obstacles act at once. This module evaluates such a
potential over candidate directions ``theta`` around the circle (every
:attr:`LocalPlannerParams.heading_resolution_rad`) and returns its minimiser ``gamma_r``:

``U(theta) = U_att + U_nogo + U_obs + U_hyst + U_corr``

* **Attraction** ``U_att = -k_a cos(theta - beta)``, ``beta`` the bearing to the current
  waypoint: the far-field form of the look-ahead distance to the waypoint.
* **No-go zones** (hard, then smooth): directions with ``|TWA| < beat + margin`` or
  ``|TWA| > run - margin`` are excluded outright (``U = +inf``), the beat and run angles being
  the polar's best-VMG angles at the current true wind speed (:meth:`sailopt.boat.Polar.best_vmg`).
  A finite wall could be outweighed by an obstacle; the boat cannot sail there whatever the
  reason. A quadratic shoulder ``k_b (1 - s / b)^2`` over the band ``0 <= s < b`` outside each
  sector keeps the minimiser a little off the exact edge, where a wind measurement error would
  put the boat in irons. When the waypoint lies inside a sector, the minimiser sits on the
  sector's edge on one tack: the boat beats (runs) at the best-VMG angle.
* **Obstacles** ``U_obs = k_o sum_j (1 / c_j - 1 / d_inf)`` for ``c_j < d_inf``: ``c_j(theta)``
  is the clearance to circle ``j`` at the closest point of approach within the horizon, for a
  boat moving along ``theta`` at its polar speed and the circle moving at its own velocity
  (:func:`sailopt.local.obstacles.cpa_clearance_m`), clipped below at
  ``obstacle_min_clearance_m``. Static obstacles are circles of zero velocity.
* **Hysteresis** ``U_hyst = k_h`` on directions of the other tack (the sign of the TWA of the
  last ``gamma_r``, taken in the current wind), raised to ``tack_lock_gain`` during
  ``min_tack_interval_s`` after a tack or gybe: the boat does not chatter between tacks when the
  waypoint is near the wind axis, and tacks when the other tack is better by ``k_h`` (as the
  line-of-sight drifts off the wind axis, by ``asin(k_h / (2 k_a sin(beat)))``). The first call
  of a new leg has no hysteresis: a leg starts on its better tack (a route's tack or gybe at a
  waypoint is made there, also downwind, where the two gybes' directions are close and the
  penalty would hold the old one until the corridor's edge).
* **Tacking corridor** (ArduPilot ``SAIL_XTRACK_MAX``): once the crosstrack error from the line
  previous waypoint -> current waypoint reaches the half-width ``w``, directions moving towards
  that edge get ``k_c``, and keep it until the boat is back on the line (crosstrack of the
  other sign): the boat tacks (gybes) back and holds the new tack over at least ``w``, like
  Jaulin and Le Bars' line following with hysteresis, instead of short-tacking along the edge
  when the waypoint is off the wind axis. The corridor is suspended while an obstacle acts on
  any candidate direction: a detour may leave it (otherwise a circle wider than the corridor
  traps the boat between the two), and the boat comes back once past.

Current: with ``current_nwu`` given, the candidate directions are courses over ground and the
sectors, the hysteresis side and the tack are those of the heading that makes each one good in
the wind over the water (``w - c``): ``s(h) sin(h - theta) = -c_perp`` with ``s`` the polar's
speed and ``c_perp`` the current's component to the left of ``theta``, the root closest to the
course, found by a 1° scan of ``h - theta`` within 90° and linear interpolation (the routing
kernels' current triangle and rule). A course the current does not let the boat make good (no
root, or no way over ground) is excluded like a no-go direction. Without it the directions are
headings and courses alike (still water).

Following a route (:attr:`LocalPlannerParams.follow_sailable_legs`): a router may plan a leg
closer to the wind than the beat angle (to fetch a mark without a tack) or deeper than the run
angle, where the polar still has speed. With the option, a bearing there narrows its sector to
itself for that call, so the boat sails the leg as planned; a bearing where the polar has no
speed still gives the beat (run) at the sector's edge.

Candidates: the grid of directions and the bearing to the waypoint itself, so a leg that is
sailable is followed exactly, not along the nearest grid direction (0.5° off, 9 m per km).
Sub-grid refinement: a grid minimiser is refined by a parabola through it and its two
neighbours (within half a step), only when both neighbours are feasible, so the result cannot
enter a no-go sector and ``gamma_r`` does not move in whole steps.

Reference rate ``omega_r``: the finite difference of ``gamma_r`` between calls through a
first-order low-pass of time constant ``rate_time_constant_s`` (``math.inf`` gives
``omega_r = 0``). A jump larger than ``rate_jump_rad`` (tack, gybe, waypoint switch) is a step,
not a rate: it resets ``omega_r`` to 0 rather than injecting a spike into the course
controller's feed-forward.

Waypoint switching: the current waypoint is done when the boat is within
``acceptance_radius_m`` of it, or has crossed the line through it perpendicular to the leg
(so a missed waypoint is never circled). The first leg starts where the boat is at the first
call. After the last waypoint the planner latches ``reached`` and holds its last direction.

Bad samples: a call whose position, heading, wind or velocity is not finite or not plausible
(:data:`MAX_POSITION_M`, :data:`MAX_SPEED_MS`, :data:`MAX_ANGLE_RAD`) changes nothing: it returns
the last command with ``omega_r = 0`` and mode ``"hold"`` (before any valid call: the measured
heading if it is usable, else 0) and counts it in :attr:`PotentialFieldPlanner.held_samples`.

Frames: positions NWU metres, directions NWU yaw (rad, counter-clockwise from north), winds NWU
velocity of the air (m/s), as in :mod:`sailopt.frames`. Signed TWA is positive over starboard.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, fields, replace

import numpy as np
from numpy.typing import ArrayLike

from sailopt.boat import Polar
from sailopt.frames import apparent_wind_body, true_wind_angle
from sailopt.local.obstacles import LocalPlannerError, MovingCircle, circles_at, cpa_clearance_m
from sailopt.sail_trim import ardupilot_trim
from sailopt.units import kn_to_ms, ms_to_kn, wrap_pi

__all__ = [
    "MAX_ANGLE_RAD",
    "MAX_POSITION_M",
    "MAX_SPEED_MS",
    "LocalCommand",
    "LocalPlannerParams",
    "PotentialFieldPlanner",
    "PotentialTerms",
    "TrimLaw",
]

logger = logging.getLogger(__name__)

TrimLaw = Callable[[float], float]
"""A sail trim law: sheet angle (rad) of the signed apparent wind angle (rad)."""

MAX_POSITION_M = 2.0e7
"""Largest plausible |x|, |y| of the boat, m: half the Earth's circumference from the origin."""

MAX_SPEED_MS = 100.0
"""Largest plausible wind speed and boat speed, m/s (the strongest gust measured is 113 m/s;
a forecast's mean wind never comes near it)."""

MAX_ANGLE_RAD = 1.0e6
"""Largest plausible |heading| before wrapping, rad (as the course controller's guard)."""

_DRIFT_STEP_RAD = math.radians(1.0)
"""Step of the scan of the drift angle (heading - course) in a current, rad."""

_DRIFT_SCAN_RAD = np.arange(-90, 91) * _DRIFT_STEP_RAD
"""Drift angles scanned for the heading that makes a course good, rad: within 90° of the course."""

_TWS_TABLE_STEP_MS = 0.25
"""Spacing of the true-wind-speed table of beat and run angles built at construction, m/s."""


@dataclass(frozen=True)
class LocalPlannerParams:
    """Gains and limits of :class:`PotentialFieldPlanner`. All angles rad, distances m, times s.

    Parameters
    ----------
    attraction_gain : float
        ``k_a`` of ``U_att = -k_a cos(theta - beta)``, > 0. The other gains are relative to it.
    no_go_margin_rad : float
        Widening of both no-go sectors beyond the polar's beat and run angles, >= 0. Default 2°,
        a typical wind-vane error.
    no_go_band_rad : float
        Width of the smooth shoulder outside each sector, > 0. Default 4°.
    no_go_band_gain : float
        Height ``k_b`` of the shoulder at the sector edge, >= 0. Default 0.03: with ``k_a = 1``
        the minimiser sits about 1° outside the hard edge, a VMG loss under 1%.
    min_tws_ms : float
        The sectors use the polar at ``max(TWS, min_tws_ms)``, m/s, > 0: at very low TWS a polar's
        best-VMG angles degenerate (ties resolve to the wind axis). Default 1 m/s.
    obstacle_gain_m : float
        ``k_o`` of the obstacle repulsion, m, >= 0. Default 20 m: at 10 m clearance the repulsion
        (1.6) outweighs any attraction difference (at most ``2 k_a``).
    obstacle_influence_m : float
        ``d_inf``: clearance beyond which an obstacle does not act, m, > 0. Default 50 m.
    obstacle_min_clearance_m : float
        Clearance at which the repulsion is clipped (a predicted collision), m, in
        ``(0, obstacle_influence_m)``. Default 1 m.
    obstacle_horizon_s : float
        Horizon of the closest-point-of-approach prediction, s, > 0. Default 60 s: about 70 m at
        the robotic boat's speed, enough to turn away from a circle before reaching it.
    hysteresis_gain : float
        ``k_h``: penalty on directions of the other tack, >= 0. Default 0.3: the boat tacks on
        its own when the line of sight is about 12° off the wind axis (beat 45°).
    min_tack_interval_s : float
        Time after a tack or gybe during which the other-tack penalty is ``tack_lock_gain``, s,
        >= 0. Default 10 s (ArduPilot's tack timeout is 5 s): no two tacks within a few seconds.
    tack_lock_gain : float
        Other-tack penalty during ``min_tack_interval_s``, >= ``hysteresis_gain``. Default 3,
        above the whole attraction range ``2 k_a`` but below the corridor and a close obstacle.
    acceptance_radius_m : float
        Distance at which a waypoint is reached, m, > 0. Default 10 m.
    corridor_half_width_m : float or None
        Tacking corridor half-width, m, > 0, or ``None`` for no corridor. Default 50 m.
    corridor_gain : float
        ``k_c``: penalty on directions moving further out of the corridor, >= 0. Default 5,
        above ``tack_lock_gain`` so the corridor always wins over the tack lock.
    heading_resolution_rad : float
        Spacing of the candidate directions, in ``(0, 10°]``. Default 1°.
    rate_time_constant_s : float
        Time constant of the low-pass on ``omega_r``, s, >= 0; ``math.inf`` gives
        ``omega_r = 0``. Default 5 s.
    rate_jump_rad : float
        A change of ``gamma_r`` larger than this between two calls resets ``omega_r`` to 0,
        in ``(0, pi]``. Default 15°.
    follow_sailable_legs : bool
        When the bearing to the waypoint lies inside a no-go sector but where the polar still
        has speed (pinching between its first sailing angle and the beat angle, or running
        deeper than the run angle), narrow that sector to the bearing: the boat sails the leg
        as a router planned it instead of beating (running) along it. Default False.
    """

    attraction_gain: float = 1.0
    no_go_margin_rad: float = math.radians(2.0)
    no_go_band_rad: float = math.radians(4.0)
    no_go_band_gain: float = 0.03
    min_tws_ms: float = 1.0
    obstacle_gain_m: float = 20.0
    obstacle_influence_m: float = 50.0
    obstacle_min_clearance_m: float = 1.0
    obstacle_horizon_s: float = 60.0
    hysteresis_gain: float = 0.3
    min_tack_interval_s: float = 10.0
    tack_lock_gain: float = 3.0
    acceptance_radius_m: float = 10.0
    corridor_half_width_m: float | None = 50.0
    corridor_gain: float = 5.0
    heading_resolution_rad: float = math.radians(1.0)
    rate_time_constant_s: float = 5.0
    rate_jump_rad: float = math.radians(15.0)
    follow_sailable_legs: bool = False

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if (f.name == "corridor_half_width_m" and value is None) or f.name == "follow_sailable_legs":
                continue
            if isinstance(value, bool) or not isinstance(value, int | float) or math.isnan(value):
                raise LocalPlannerError(f"{f.name} must be a number, got {value!r}")
            if f.name != "rate_time_constant_s" and not math.isfinite(value):
                raise LocalPlannerError(f"{f.name} must be finite, got {value!r}")
        positive = (
            "attraction_gain",
            "no_go_band_rad",
            "min_tws_ms",
            "obstacle_influence_m",
            "obstacle_horizon_s",
            "acceptance_radius_m",
        )
        non_negative = (
            "no_go_margin_rad",
            "no_go_band_gain",
            "obstacle_gain_m",
            "hysteresis_gain",
            "min_tack_interval_s",
            "corridor_gain",
            "rate_time_constant_s",
        )
        for name in positive:
            if getattr(self, name) <= 0:
                raise LocalPlannerError(f"{name} must be > 0, got {getattr(self, name)}")
        for name in non_negative:
            if getattr(self, name) < 0:
                raise LocalPlannerError(f"{name} must be >= 0, got {getattr(self, name)}")
        if not 0 < self.obstacle_min_clearance_m < self.obstacle_influence_m:
            raise LocalPlannerError(
                "need 0 < obstacle_min_clearance_m < obstacle_influence_m, got "
                f"{self.obstacle_min_clearance_m}, {self.obstacle_influence_m}"
            )
        if self.tack_lock_gain < self.hysteresis_gain:
            raise LocalPlannerError(
                f"tack_lock_gain ({self.tack_lock_gain}) must be >= hysteresis_gain ({self.hysteresis_gain})"
            )
        if self.corridor_half_width_m is not None and self.corridor_half_width_m <= 0:
            raise LocalPlannerError(f"corridor_half_width_m must be > 0 or None, got {self.corridor_half_width_m}")
        if not 0 < self.heading_resolution_rad <= math.radians(10.0):
            raise LocalPlannerError(f"heading_resolution_rad must be in (0, 10°], got {self.heading_resolution_rad}")
        if not 0 < self.rate_jump_rad <= math.pi:
            raise LocalPlannerError(f"rate_jump_rad must be in (0, pi], got {self.rate_jump_rad}")
        if not isinstance(self.follow_sailable_legs, bool):
            raise LocalPlannerError(f"follow_sailable_legs must be a bool, got {self.follow_sailable_legs!r}")


@dataclass(frozen=True)
class LocalCommand:
    """Output of :meth:`PotentialFieldPlanner.step`.

    Parameters
    ----------
    gamma_r_rad : float
        Direction to follow, NWU yaw convention (rad, counter-clockwise from north), in
        ``[-pi, pi)``.
    omega_r_rad_s : float
        Its rate, rad/s (filtered finite difference; 0 across tacks and waypoint switches).
    sail_angle_rad : float
        Sheet angle from the trim law at the current heading, rad, >= 0.
    waypoint_index : int
        Index of the waypoint being sailed to (the last one once reached).
    reached : bool
        Whether the last waypoint has been reached (latched).
    tack : int
        +1 when ``gamma_r`` has the wind over starboard, -1 over port.
    crosstrack_m : float
        Signed distance from the line previous waypoint -> current waypoint, m, positive to
        the left of the line (port side when sailing along it).
    mode : str
        ``"reached"``, ``"tack"`` or ``"gybe"`` (the tack changed at this call), ``"avoid"`` (an
        obstacle acts on ``gamma_r``), ``"corridor"`` (sailing back from an edge), ``"beat"`` or
        ``"run"`` (the waypoint lies in the upwind or downwind no-go sector), ``"hold"`` (a bad
        sample: the last command held), else ``"direct"``.
    """

    gamma_r_rad: float
    omega_r_rad_s: float
    sail_angle_rad: float
    waypoint_index: int
    reached: bool
    tack: int
    crosstrack_m: float
    mode: str


@dataclass(frozen=True, eq=False)
class PotentialTerms:
    """The potential over the candidate directions, term by term (dimensionless).

    Parameters
    ----------
    headings_rad : np.ndarray, shape (n,)
        Candidate directions, NWU yaw, rad, in ``[-pi, pi)``: the grid, then the bearing to the
        waypoint (last).
    attraction, no_go, obstacle, hysteresis, corridor : np.ndarray, shape (n,)
        The terms of the module docstring; ``no_go`` is ``+inf`` inside the sectors.
    """

    headings_rad: np.ndarray
    attraction: np.ndarray
    no_go: np.ndarray
    obstacle: np.ndarray
    hysteresis: np.ndarray
    corridor: np.ndarray

    @property
    def total(self) -> np.ndarray:
        """Sum of the terms, shape (n,)."""
        return self.attraction + self.no_go + self.obstacle + self.hysteresis + self.corridor


@dataclass
class _State:
    """Mutable state of a planner between calls (current leg, last command, tack bookkeeping)."""

    index: int = 0
    leg_start: np.ndarray | None = None
    gamma: float | None = None
    t_prev: float | None = None
    omega: float = 0.0
    t_last_tack: float = -math.inf
    tack: int = 1
    reached: bool = False
    corridor_edge: int = 0
    new_leg: bool = False
    last: LocalCommand | None = None
    held: int = 0


class PotentialFieldPlanner:
    """Reactive local planner over a list of waypoints (see the module docstring for the terms).

    Parameters
    ----------
    polar : sailopt.boat.Polar
        Boat polar: no-go sectors (best-VMG angles) and predicted speeds.
    params : LocalPlannerParams
        Gains and limits.
    waypoints_nwu : array_like, shape (k, 2) or (2,)
        Waypoints, NWU metres, in order; at least one.
    obstacles : iterable of MovingCircle
        Known obstacles, positions at ``t_s = 0`` of the clock passed to :meth:`step`.
    trim : callable
        Sail trim law ``trim(awa_rad) -> sheet angle (rad)``, e.g. one of
        :mod:`sailopt.sail_trim`; default ArduPilot's ``clamp(|AWA| - 25°, 0, 90°)``.

    Raises
    ------
    LocalPlannerError
        On malformed waypoints, or when the margins leave no sailable direction at some TWS.
    """

    def __init__(
        self,
        polar: Polar,
        params: LocalPlannerParams,
        waypoints_nwu: ArrayLike,
        obstacles: Iterable[MovingCircle] = (),
        trim: TrimLaw = ardupilot_trim,
    ) -> None:
        try:
            waypoints = np.array(waypoints_nwu, dtype=float)
        except (TypeError, ValueError) as exc:
            raise LocalPlannerError(f"waypoints_nwu must be numeric: {exc}") from exc
        if waypoints.ndim == 1:
            waypoints = waypoints.reshape(1, -1)
        if waypoints.ndim != 2 or waypoints.shape[1] != 2 or waypoints.shape[0] < 1:
            raise LocalPlannerError(f"waypoints_nwu must have shape (k, 2) with k >= 1, got {waypoints.shape}")
        if not np.all(np.isfinite(waypoints)):
            raise LocalPlannerError("waypoints_nwu must be finite")
        waypoints.flags.writeable = False
        obstacles = tuple(obstacles)
        if not all(isinstance(o, MovingCircle) for o in obstacles):
            raise LocalPlannerError("obstacles must be MovingCircle instances")
        self._polar = polar
        self._params = params
        self._waypoints = waypoints
        self._obstacles = obstacles
        self._trim = trim
        n = round(2.0 * math.pi / params.heading_resolution_rad)
        self._step_rad = 2.0 * math.pi / n
        self._headings = np.arange(n) * self._step_rad - math.pi
        tws_max = max(float(kn_to_ms(polar.tws_kn[-1])), params.min_tws_ms)
        self._tws_table = np.arange(0.0, tws_max + _TWS_TABLE_STEP_MS, _TWS_TABLE_STEP_MS)
        self._tws_table = self._tws_table[self._tws_table >= params.min_tws_ms]
        if self._tws_table.size == 0 or self._tws_table[0] > params.min_tws_ms:
            self._tws_table = np.concatenate([[params.min_tws_ms], self._tws_table])
        self._beat_table = polar.best_vmg(self._tws_table, upwind=True)[0] + params.no_go_margin_rad
        self._run_table = polar.best_vmg(self._tws_table, upwind=False)[0] - params.no_go_margin_rad
        if np.any(self._run_table - self._beat_table < 2.0 * self._step_rad):
            raise LocalPlannerError("the no-go margins leave no sailable direction between beat and run angles")
        self._sailable_table = np.radians(polar.sailing_range_deg(ms_to_kn(self._tws_table)))
        self._state = _State()

    @property
    def params(self) -> LocalPlannerParams:
        """The planner's parameters."""
        return self._params

    @property
    def waypoints_nwu(self) -> np.ndarray:
        """Waypoints, NWU metres, shape (k, 2), read-only."""
        return self._waypoints

    @property
    def waypoint_index(self) -> int:
        """Index of the current waypoint."""
        return self._state.index

    @property
    def reached(self) -> bool:
        """Whether the last waypoint has been reached."""
        return self._state.reached

    @property
    def held_samples(self) -> int:
        """Calls so far whose inputs were not finite or not plausible (the last command was held)."""
        return self._state.held

    def no_go_limits_rad(self, tws_ms: float) -> tuple[float, float]:
        """Hard no-go limits ``(beat + margin, run - margin)`` on ``|TWA|`` at ``tws_ms`` (m/s), rad.

        Parameters
        ----------
        tws_ms : float
            True wind speed, m/s; raised to the parameters' ``min_tws_ms`` when below it.

        Returns
        -------
        beat_rad : float
            Smallest ``|TWA|`` the planner will sail at, rad.
        run_rad : float
            Largest ``|TWA|`` the planner will sail at, rad.
        """
        tws = max(float(tws_ms), self._params.min_tws_ms)
        return float(np.interp(tws, self._tws_table, self._beat_table)), float(
            np.interp(tws, self._tws_table, self._run_table)
        )

    def _wind_angles(self, courses: np.ndarray, wind_x: float, wind_y: float,
                     current: tuple[float, float] | None) -> tuple[np.ndarray, float, np.ndarray]:
        """Signed TWA (rad) of the heading that makes each course (rad) good, the wind it is sailed in
        (m/s), and which courses the current lets the boat make good (module docstring, *Current*)."""
        if current is None:
            return true_wind_angle(courses, wind_x, wind_y), math.hypot(wind_x, wind_y), np.ones(courses.shape, bool)
        c_x, c_y = current
        w_x, w_y = wind_x - c_x, wind_y - c_y
        tws = math.hypot(w_x, w_y)
        across = np.cos(courses) * c_y - np.sin(courses) * c_x  # the current's part to the left of the course
        along = np.cos(courses) * c_x + np.sin(courses) * c_y
        heading = courses[:, None] + _DRIFT_SCAN_RAD[None, :]
        speed = self._polar.speed(tws, true_wind_angle(heading, w_x, w_y))
        f = speed * np.sin(_DRIFT_SCAN_RAD)[None, :] + across[:, None]  # 0: the ground track is the course
        moving = (speed[:, :-1] > 0.0) & (speed[:, 1:] > 0.0)  # a bracket across a no-go edge is no root
        brackets = ((np.sign(f[:, :-1]) != np.sign(f[:, 1:])) | (f[:, :-1] == 0.0)) & moving
        offset = np.abs(_DRIFT_SCAN_RAD[:-1] + 0.5 * _DRIFT_STEP_RAD)  # the root closest to the course wins
        j = np.argmin(np.where(brackets, offset[None, :], np.inf), axis=1)
        rows = np.arange(courses.size)
        found = brackets[rows, j]
        f0, f1 = f[rows, j], f[rows, j + 1]
        t = np.divide(f0, f0 - f1, out=np.zeros_like(f0), where=f0 != f1)
        drift = _DRIFT_SCAN_RAD[j] + t * _DRIFT_STEP_RAD
        made_good = (speed[rows, j] + t * (speed[rows, j + 1] - speed[rows, j])) * np.cos(drift) + along
        return true_wind_angle(courses + drift, w_x, w_y), tws, found & (made_good > 0.0)

    def _twa_of(self, course: float, wind_x: float, wind_y: float, current: tuple[float, float] | None) -> float:
        """Signed TWA (rad) of the heading that makes ``course`` (rad) good (:meth:`_wind_angles`)."""
        return float(self._wind_angles(np.array([course]), wind_x, wind_y, current)[0][0])

    def _sector_limits(self, tws_ms: float, abs_bearing_twa: float) -> tuple[float, float]:
        """The no-go limits (rad) of this call: :meth:`no_go_limits_rad`, narrowed to a sailable bearing
        (``abs_bearing_twa``, rad) with :attr:`LocalPlannerParams.follow_sailable_legs`."""
        beat, run = self.no_go_limits_rad(tws_ms)
        if not self._params.follow_sailable_legs:
            return beat, run
        tws = max(float(tws_ms), self._params.min_tws_ms)
        lowest = float(np.interp(tws, self._tws_table, self._sailable_table[0]))
        highest = float(np.interp(tws, self._tws_table, self._sailable_table[1]))
        if lowest <= abs_bearing_twa < beat:
            beat = abs_bearing_twa
        elif run < abs_bearing_twa <= highest:
            run = abs_bearing_twa
        return beat, run

    def potential(
        self,
        t_s: float,
        x_m: float,
        y_m: float,
        wind_x: float,
        wind_y: float,
        moving_obstacles: Sequence[MovingCircle] = (),
        current_nwu: tuple[float, float] | None = None,
    ) -> PotentialTerms:
        """The potential over the candidate directions in the planner's current state (unchanged).

        Parameters
        ----------
        t_s : float
            Time, s (clock of the known obstacles and of the tack lock).
        x_m, y_m : float
            Boat position, NWU metres.
        wind_x, wind_y : float
            True wind velocity over ground, NWU, m/s.
        moving_obstacles : sequence of MovingCircle
            Obstacles observed now (positions at ``t_s``).
        current_nwu : tuple of float, optional
            Current over ground, NWU, m/s (where the water goes); the no-go sectors are then those
            of the heading that makes each direction good (module docstring, *Current*).

        Returns
        -------
        PotentialTerms
            Each term of the potential at every candidate direction.
        """
        state = self._state
        position = np.array([x_m, y_m], dtype=float)
        leg_start = position if state.leg_start is None else state.leg_start
        target = self._waypoints[state.index]
        p = self._params
        bearing = math.atan2(target[1] - position[1], target[0] - position[0])
        headings = np.append(self._headings, wrap_pi(bearing))  # the bearing itself is a candidate too
        unit = np.stack([np.cos(headings), np.sin(headings)], axis=1)
        attraction = -p.attraction_gain * np.cos(headings - bearing)

        twa, tws, sailable = self._wind_angles(headings, wind_x, wind_y, current_nwu)
        zeros = np.zeros_like(headings)
        if tws > 0.0:
            abs_twa = np.abs(twa)
            beat, run = self._sector_limits(tws, float(abs_twa[-1]))
            depth = np.minimum(abs_twa - beat, run - abs_twa)  # distance outside the nearer sector
            shoulder = p.no_go_band_gain * np.square(np.clip(1.0 - depth / p.no_go_band_rad, 0.0, 1.0))
            no_go = np.where((depth < 0.0) | ~sailable, np.inf, shoulder)
            side = np.where(twa >= 0.0, 1, -1)
        else:
            twa, no_go, side = zeros, zeros, np.ones_like(headings, dtype=int)

        obstacle = self._obstacle_term(t_s, position, unit, tws, twa, moving_obstacles)

        hysteresis = zeros
        if state.gamma is not None and tws > 0.0 and not state.new_leg:
            last_side = 1 if self._twa_of(state.gamma, wind_x, wind_y, current_nwu) >= 0.0 else -1
            locked = t_s - state.t_last_tack < p.min_tack_interval_s
            gain = p.tack_lock_gain if locked else p.hysteresis_gain
            hysteresis = np.where(side != last_side, gain, 0.0)

        corridor = zeros
        xte, normal = _crosstrack(leg_start, target, position)
        edge = self._corridor_edge(xte)
        if edge != 0 and normal is not None and not np.any(obstacle > 0.0):
            corridor = np.where(edge * (unit @ normal) > 1e-9, p.corridor_gain, 0.0)
        return PotentialTerms(headings, attraction, no_go, obstacle, hysteresis, corridor)

    def _corridor_edge(self, xte: float) -> int:
        """Edge being sailed back from (+1 left, -1 right, 0 none) at crosstrack ``xte`` (m)."""
        width = self._params.corridor_half_width_m
        if width is None:
            return 0
        if abs(xte) >= width:
            return 1 if xte > 0 else -1
        edge = self._state.corridor_edge
        return edge if edge * xte > 0 else 0

    def step(
        self,
        t_s: float,
        x_m: float,
        y_m: float,
        psi_rad: float,
        wind_x: float,
        wind_y: float,
        moving_obstacles: Sequence[MovingCircle] = (),
        velocity_nwu: tuple[float, float] | None = None,
        current_nwu: tuple[float, float] | None = None,
    ) -> LocalCommand:
        """Advance the planner to time ``t_s`` and return the direction to follow and the sail angle.

        Parameters
        ----------
        t_s : float
            Time, s, non-decreasing between calls.
        x_m, y_m : float
            Boat position, NWU metres.
        psi_rad : float
            Boat heading (yaw), rad, NWU: the sail is trimmed for it.
        wind_x, wind_y : float
            True wind velocity (where the air goes), NWU, m/s.
        moving_obstacles : sequence of MovingCircle
            Obstacles observed now (positions at ``t_s``, velocities used for the prediction).
        velocity_nwu : tuple of float, optional
            Measured boat velocity over ground, NWU, m/s, for the apparent wind of the trim law.
            Without it the boat is taken to sail along ``psi_rad`` at its polar speed.
        current_nwu : tuple of float, optional
            Current over ground at the boat, NWU, m/s (e.g. from a forecast); ``gamma_r`` is then
            a course over ground whose heading is outside the no-go sectors of the wind over the
            water (module docstring, *Current*).

        Returns
        -------
        LocalCommand
            The direction to follow and its rate, the sail angle, the waypoint, tack and mode.
        """
        values = (t_s, x_m, y_m, psi_rad, wind_x, wind_y, *(velocity_nwu or ()))
        try:
            t_s, x_m, y_m, psi_rad, wind_x, wind_y, *velocity = (float(v) for v in values)
        except (TypeError, ValueError) as exc:
            raise LocalPlannerError(f"the planner's time, position, heading, wind and velocity must be numbers, "
                                    f"got {values}") from exc
        if len(velocity) not in (0, 2):
            raise LocalPlannerError(f"velocity_nwu must be (north, west), got {velocity_nwu}")
        if current_nwu is not None:
            try:
                current_nwu = (float(current_nwu[0]), float(current_nwu[1]))
            except (TypeError, ValueError, IndexError) as exc:
                raise LocalPlannerError(f"current_nwu must be (north, west) in m/s, got {current_nwu!r}") from exc
            if not (math.isfinite(math.hypot(*current_nwu)) and math.hypot(*current_nwu) <= MAX_SPEED_MS):
                raise LocalPlannerError(f"current_nwu must be finite and plausible, got {current_nwu}")
        state = self._state
        if not math.isfinite(t_s):
            raise LocalPlannerError(f"the planner's time must be finite, got {t_s}")
        if state.t_prev is not None and t_s < state.t_prev:
            raise LocalPlannerError(f"time went backwards: {t_s} < {state.t_prev}")
        if not _plausible(x_m, y_m, psi_rad, (wind_x, wind_y), velocity):
            return self._hold(psi_rad)
        velocity_nwu = (velocity[0], velocity[1]) if velocity else None
        moving_obstacles = tuple(moving_obstacles)
        if not all(isinstance(o, MovingCircle) for o in moving_obstacles):
            raise LocalPlannerError("moving_obstacles must be MovingCircle instances")
        position = np.array([x_m, y_m], dtype=float)
        if state.leg_start is None:
            state.leg_start = position
        self._advance_waypoints(position)
        sail = float(self._trim(self._awa(psi_rad, wind_x, wind_y, velocity_nwu)))
        target = self._waypoints[state.index]
        xte = _crosstrack(state.leg_start, target, position)[0]
        if state.reached:
            gamma = float(wrap_pi(psi_rad)) if state.gamma is None else state.gamma
            state.gamma, state.t_prev, state.omega = gamma, t_s, 0.0
            state.last = LocalCommand(gamma, 0.0, sail, state.index, True, state.tack, xte, "reached")
            return state.last

        terms = self.potential(t_s, x_m, y_m, wind_x, wind_y, moving_obstacles, current_nwu)
        total = terms.total
        k = int(np.argmin(total))
        gamma = float(terms.headings_rad[k]) if k == self._headings.size else float(
            wrap_pi(self._headings[k] + self._refine(total[:-1], k)))
        c = current_nwu
        tws = math.hypot(wind_x - c[0], wind_y - c[1]) if c is not None else math.hypot(wind_x, wind_y)
        twa = self._twa_of(gamma, wind_x, wind_y, c)
        tack = state.tack if tws == 0.0 else (1 if twa >= 0.0 else -1)

        mode = "direct"
        bearing = math.atan2(target[1] - y_m, target[0] - x_m)
        if tws > 0.0:
            abs_bearing_twa = abs(self._twa_of(bearing, wind_x, wind_y, c))
            beat, run = self._sector_limits(tws, abs_bearing_twa)
            if abs_bearing_twa < beat:
                mode = "beat"
            elif abs_bearing_twa > run:
                mode = "run"
        state.corridor_edge = self._corridor_edge(xte)
        if state.corridor_edge != 0:
            mode = "corridor"
        if terms.obstacle[k] > 0.0:
            mode = "avoid"
        if state.gamma is not None and tws > 0.0:
            last_twa = self._twa_of(state.gamma, wind_x, wind_y, c)
            if (last_twa >= 0.0) != (twa >= 0.0):
                mode = "tack" if abs(last_twa) + abs(twa) < math.pi else "gybe"
                state.t_last_tack = t_s
                logger.debug(
                    "%s at t=%.1f s: gamma_r %.1f° -> %.1f°", mode, t_s, math.degrees(state.gamma), math.degrees(gamma)
                )

        omega = self._rate(t_s, gamma)
        state.gamma, state.t_prev, state.omega, state.tack = gamma, t_s, omega, tack
        state.new_leg = False
        state.last = LocalCommand(gamma, omega, sail, state.index, False, tack, xte, mode)
        return state.last

    def _hold(self, psi_rad: float) -> LocalCommand:
        """The last command, still, for a bad sample (the measured heading before any command)."""
        state = self._state
        state.held += 1
        if state.last is not None:
            return replace(state.last, omega_r_rad_s=0.0, mode="hold")
        gamma = float(wrap_pi(psi_rad)) if abs(psi_rad) <= MAX_ANGLE_RAD else 0.0
        return LocalCommand(gamma, 0.0, 0.0, state.index, state.reached, state.tack, 0.0, "hold")

    def _advance_waypoints(self, position: np.ndarray) -> None:
        """Switch to the next waypoint(s) when reached or passed; latch ``reached`` after the last."""
        state = self._state
        radius = self._params.acceptance_radius_m
        while not state.reached:
            target = self._waypoints[state.index]
            offset = position - target
            leg = target - state.leg_start
            passed = bool(np.dot(offset, leg) > 0.0) and bool(np.any(leg != 0.0))
            if math.hypot(*offset) > radius and not passed:
                return
            logger.info(
                "waypoint %d %s at (%.1f, %.1f) m",
                state.index,
                "passed" if passed else "reached",
                position[0],
                position[1],
            )
            if state.index == self._waypoints.shape[0] - 1:
                state.reached = True
                return
            state.leg_start = target
            state.index += 1
            state.corridor_edge = 0
            state.new_leg = True

    def _obstacle_term(
        self, t_s: float, position: np.ndarray, unit: np.ndarray, tws: float, twa: np.ndarray,
        moving: Sequence[MovingCircle]
    ) -> np.ndarray:
        """Repulsion of the known circles (propagated to ``t_s``) and the observed ones, per direction.

        The boat is predicted to sail each direction (unit vectors ``unit``) at its polar speed
        (``tws`` m/s, ``twa`` rad).
        """
        circles = np.concatenate([circles_at(self._obstacles, t_s), circles_at(moving, 0.0)])
        if circles.shape[0] == 0:
            return np.zeros(unit.shape[0])
        p = self._params
        boat_velocity = unit * self._polar.speed(tws, twa)[:, None]
        rel_vel = circles[None, :, 3:5] - boat_velocity[:, None, :]
        clearance = cpa_clearance_m(circles[:, 0:2] - position, rel_vel, circles[:, 2], p.obstacle_horizon_s)
        clipped = np.maximum(clearance, p.obstacle_min_clearance_m)
        repulsion = np.where(clearance < p.obstacle_influence_m, 1.0 / clipped - 1.0 / p.obstacle_influence_m, 0.0)
        return p.obstacle_gain_m * repulsion.sum(axis=1)

    def _refine(self, total: np.ndarray, k: int) -> float:
        """Sub-grid offset (rad) of the minimum from a parabola through ``k`` and its neighbours."""
        n = total.size
        left, mid, right = total[(k - 1) % n], total[k], total[(k + 1) % n]
        curvature = left - 2.0 * mid + right
        if not (math.isfinite(left) and math.isfinite(right)) or curvature <= 0.0:
            return 0.0
        return float(np.clip(0.5 * (left - right) / curvature, -0.5, 0.5)) * self._step_rad

    def _rate(self, t_s: float, gamma: float) -> float:
        """Low-passed finite difference of ``gamma_r`` (rad/s), reset to 0 across jumps."""
        state = self._state
        p = self._params
        if state.gamma is None or state.t_prev is None or t_s <= state.t_prev:
            return state.omega
        dt = t_s - state.t_prev
        change = float(wrap_pi(gamma - state.gamma))
        if abs(change) > p.rate_jump_rad:
            return 0.0
        alpha = dt / (p.rate_time_constant_s + dt)
        return state.omega + alpha * (change / dt - state.omega)

    def _awa(self, psi: float, wind_x: float, wind_y: float, velocity: tuple[float, float] | None) -> float:
        """Signed apparent wind angle (rad) at heading ``psi`` for the trim law."""
        if velocity is None:
            tws = math.hypot(wind_x, wind_y)
            v_long = float(self._polar.speed(tws, true_wind_angle(psi, wind_x, wind_y))) if tws > 0 else 0.0
            v_lat = 0.0
        else:
            c, s = math.cos(psi), math.sin(psi)
            v_long = c * velocity[0] + s * velocity[1]
            v_lat = -s * velocity[0] + c * velocity[1]
        return float(apparent_wind_body(psi, v_long, v_lat, wind_x, wind_y)[1])


def _plausible(x_m: float, y_m: float, psi_rad: float, wind: tuple[float, float], velocity: list[float]) -> bool:
    """Whether a sample is finite and within :data:`MAX_POSITION_M`, :data:`MAX_ANGLE_RAD`, :data:`MAX_SPEED_MS`."""
    return (
        abs(x_m) <= MAX_POSITION_M
        and abs(y_m) <= MAX_POSITION_M
        and abs(psi_rad) <= MAX_ANGLE_RAD
        and math.hypot(*wind) <= MAX_SPEED_MS
        and (not velocity or math.hypot(*velocity) <= MAX_SPEED_MS)
    )


def _crosstrack(start: np.ndarray, end: np.ndarray, position: np.ndarray) -> tuple[float, np.ndarray | None]:
    """Signed crosstrack error (m, positive left of start -> end) and the line's left unit normal.

    A zero-length leg has no line: ``(0.0, None)``.
    """
    leg = end - start
    length = math.hypot(*leg)
    if length == 0.0:
        return 0.0, None
    normal = np.array([-leg[1], leg[0]]) / length
    return float(np.dot(position - start, normal)), normal
