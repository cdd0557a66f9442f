"""What a sailed mission measures: tacks and gybes, time per leg, crosstrack, no-go time, stalls, rudder.

Everything here reads the simulator's dataset (true state on ``time``, the control log on
``control_time``, :func:`sailopt.closed_loop.guided.attach_control_log`), never the controller's
own estimates:

* **Manoeuvres** (:func:`sailed_manoeuvres`): the side of the wind is the sign of the true wind
  angle of the true heading (in the wind over the water when the run has a current), with a hysteresis of :data:`SIDE_HYSTERESIS_DEG` (the side changes
  only once the angle is that far on the other side), so a boat hesitating head to wind counts
  one tack, not ten. A side change through the bow is a tack, through the stern a gybe; its
  time is the last crossing of the wind axis.
* **Legs** (:func:`leg_stats`): a control instant belongs to the leg of the planner's current
  waypoint; the crosstrack is the true position's distance from the leg's line, split into the
  instants within :data:`MANOEUVRE_WINDOW_S` of a sailed manoeuvre and the others.
* **No-go time**: the time, with way on (speed >= :data:`STALL_SPEED_MS`), the course through the
  water is more than :data:`NO_GO_TOLERANCE_DEG` inside a zone where the polar has no speed
  (:meth:`sailopt.boat.Polar.sailing_range_deg`, in the wind over the water): closer to the wind
  than its first sailing angle, or deeper than its last.
* **Stall**: the longest stretch with the speed through the water below :data:`STALL_SPEED_MS`
  (the start from rest included).
* **Rudder activity**: RMS rudder angle and mean absolute rudder rate over the control log.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import xarray as xr

from sailopt.boat import Polar
from sailopt.closed_loop.guided import crosstrack_m
from sailopt.frames import true_wind_angle
from sailopt.units import ms_to_kn

__all__ = [
    "MANOEUVRE_WINDOW_S",
    "NO_GO_TOLERANCE_DEG",
    "SIDE_HYSTERESIS_DEG",
    "STALL_SPEED_MS",
    "LegStats",
    "Manoeuvre",
    "SailingStats",
    "leg_stats",
    "sailed_manoeuvres",
    "sailing_stats",
]

SIDE_HYSTERESIS_DEG = 10.0
"""The wind's side changes once the true wind angle is this far (degrees) on the other side."""

MANOEUVRE_WINDOW_S = 30.0
"""Instants within this time (s) of a sailed tack or gybe count as manoeuvring (a tack of the
robotic boat takes 5-9 s, and the course settles on the new leg within 20 s)."""

STALL_SPEED_MS = 0.2
"""Speed through the water (m/s) below which the boat is stalled (a tenth of its close-hauled speed)."""

NO_GO_TOLERANCE_DEG = 2.0
"""How far (degrees) inside a polar's no-speed zone a course counts as in it: a boat sailing a leg
the router pinched to the zone's edge is not in it."""


@dataclass(frozen=True)
class Manoeuvre:
    """A sailed tack or gybe.

    Parameters
    ----------
    time_s : float
        Time since departure of the crossing of the wind axis, s.
    kind : str
        ``"tack"`` (through the bow) or ``"gybe"`` (through the stern).
    x_m, y_m : float
        True position then, NWU m.
    leg : int
        Leg being sailed (:class:`LegStats` ``index``).
    """

    time_s: float
    kind: str
    x_m: float
    y_m: float
    leg: int


@dataclass(frozen=True)
class LegStats:
    """Planned and sailed figures of one leg of a mission.

    Parameters
    ----------
    index : int
        Leg number (0 = start -> first waypoint).
    planned_duration_s, sailed_duration_s : float
        Time on the leg, s: the route's, and the time the planner spent on it.
    length_m : float
        Leg length in the local frame, m.
    max_crosstrack_m, rms_crosstrack_m : float
        Largest and RMS distance of the true track from the leg's line, m, outside manoeuvres.
    max_crosstrack_manoeuvring_m : float
        Largest distance from the line within :data:`MANOEUVRE_WINDOW_S` of a tack or gybe, m
        (0 without one).
    planned_tacks, planned_gybes : int
        The route's manoeuvres at the leg's start and along it (merged points included).
    sailed_tacks, sailed_gybes : int
        Those the boat made while on the leg.
    """

    index: int
    planned_duration_s: float
    sailed_duration_s: float
    length_m: float
    max_crosstrack_m: float
    rms_crosstrack_m: float
    max_crosstrack_manoeuvring_m: float
    planned_tacks: int
    planned_gybes: int
    sailed_tacks: int
    sailed_gybes: int

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict of the fields.

        Returns
        -------
        dict
            Field name -> value.
        """
        return dataclasses.asdict(self)


@dataclass(frozen=True)
class SailingStats:
    """Whole-mission figures of how the boat sailed.

    Parameters
    ----------
    no_go_s : float
        Time with way on and the course inside the polar's no-go zone, s.
    longest_stall_s : float
        Longest stretch below :data:`STALL_SPEED_MS`, s.
    rudder_rms_deg : float
        RMS rudder angle, degrees.
    rudder_rate_deg_s : float
        Mean absolute rudder rate between control periods, degrees/s.
    """

    no_go_s: float
    longest_stall_s: float
    rudder_rms_deg: float
    rudder_rate_deg_s: float

    def to_dict(self) -> dict[str, float]:
        """JSON-ready dict of the fields.

        Returns
        -------
        dict
            Field name -> value.
        """
        return dataclasses.asdict(self)


def sailed_manoeuvres(ds: xr.Dataset) -> list[Manoeuvre]:
    """Tacks and gybes of a simulated run, from the true heading and the true wind.

    Parameters
    ----------
    ds : xarray.Dataset
        :meth:`sailopt.sim.simulator.Simulator.run` output with the control log attached
        (``log_waypoint_index`` gives the leg).

    Returns
    -------
    list of Manoeuvre
        In time order.
    """
    t = ds["time"].values
    twa = np.degrees(true_wind_angle(ds["psi"].values, *_wind_over_water(ds)))
    inner, outer = SIDE_HYSTERESIS_DEG, 180.0 - SIDE_HYSTERESIS_DEG
    side = np.where((twa > inner) & (twa < outer), 1, np.where((twa < -inner) & (twa > -outer), -1, 0))
    sided = np.flatnonzero(side)
    events = sided[1:][np.diff(side[sided]) != 0]
    crossings = np.flatnonzero(np.diff(np.signbit(twa))) + 1
    legs = _leg_of_time(ds)
    x, y = ds["x"].values, ds["y"].values
    found = []
    for i in events:
        c = int(crossings[np.searchsorted(crossings, i, side="right") - 1])
        kind = "tack" if abs(twa[c]) + abs(twa[c - 1]) < 180.0 else "gybe"
        found.append(Manoeuvre(float(t[c]), kind, float(x[c]), float(y[c]), int(legs[c])))
    return found


def leg_stats(waypoints_m: np.ndarray, planned_elapsed_s: np.ndarray, planned_manoeuvres: np.ndarray,
              ds: xr.Dataset, manoeuvres: list[Manoeuvre]) -> tuple[LegStats, ...]:
    """Per-leg planned and sailed time, crosstrack and manoeuvres.

    Parameters
    ----------
    waypoints_m : np.ndarray, shape (k, 2)
        The legs' ends in the simulation's NWU frame, m (start first).
    planned_elapsed_s : np.ndarray, shape (k,)
        The route's time since departure at those points, s.
    planned_manoeuvres : np.ndarray of str, shape (k - 1,)
        Per leg, the route's manoeuvres at its start and along it, joined (e.g. ``"tack"``,
        ``"tack,tack"``, ``""``).
    ds : xarray.Dataset
        Simulator output with the control log.
    manoeuvres : list of Manoeuvre
        :func:`sailed_manoeuvres` of ``ds``.

    Returns
    -------
    tuple of LegStats
        One per leg.
    """
    period = float(ds.attrs["control_period_s"])
    sub = round(period / ds.attrs["dt_s"])
    leg_of_step = ds["log_waypoint_index"].values.astype(int)
    idx = np.arange(leg_of_step.size) * sub
    x, y = ds["x"].values[idx], ds["y"].values[idx]
    t = ds["time"].values[idx]
    times = np.array([m.time_s for m in manoeuvres])
    near = (np.abs(t[:, None] - times[None, :]) <= MANOEUVRE_WINDOW_S).any(axis=1) if times.size else np.zeros(t.size, bool)
    planned = np.diff(np.asarray(planned_elapsed_s, dtype=float))
    legs = []
    for i in range(waypoints_m.shape[0] - 1):
        on = leg_of_step == i
        start, end = waypoints_m[i], waypoints_m[i + 1]
        length = float(math.dist(start, end))
        xte = np.abs(crosstrack_m(x[on], y[on], start, end)) if length > 0 else np.zeros(int(on.sum()))
        calm, turning = xte[~near[on]], xte[near[on]]
        words = [w for w in str(planned_manoeuvres[i]).split(",") if w]
        legs.append(LegStats(
            index=i,
            planned_duration_s=float(planned[i]),
            sailed_duration_s=float(np.count_nonzero(on) * period),
            length_m=length,
            max_crosstrack_m=float(calm.max()) if calm.size else 0.0,
            rms_crosstrack_m=float(math.sqrt(np.mean(calm**2))) if calm.size else 0.0,
            max_crosstrack_manoeuvring_m=float(turning.max()) if turning.size else 0.0,
            planned_tacks=words.count("tack"),
            planned_gybes=words.count("gybe"),
            sailed_tacks=sum(1 for m in manoeuvres if m.leg == i and m.kind == "tack"),
            sailed_gybes=sum(1 for m in manoeuvres if m.leg == i and m.kind == "gybe"),
        ))
    return tuple(legs)


def sailing_stats(ds: xr.Dataset, polar: Polar) -> SailingStats:
    """No-go time, longest stall and rudder activity of a simulated run.

    Parameters
    ----------
    ds : xarray.Dataset
        Simulator output with the control log.
    polar : Polar
        The polar the route was planned with (its speed-less zones are the no-go zones).

    Returns
    -------
    SailingStats
        The whole run's figures.
    """
    dt = float(ds.attrs["dt_s"])
    speed = ds["speed"].values
    wx, wy = _wind_over_water(ds)
    twa = np.degrees(np.abs(true_wind_angle(ds["course"].values, wx, wy)))
    lowest, highest = polar.sailing_range_deg(np.round(ms_to_kn(np.hypot(wx, wy)), 2))  # 0.01 kn is plenty
    no_go = (speed >= STALL_SPEED_MS) & ((twa < lowest - NO_GO_TOLERANCE_DEG) | (twa > highest + NO_GO_TOLERANCE_DEG))
    rudder = np.degrees(ds["log_delta_r"].values)
    period = float(ds.attrs["control_period_s"])
    rate = np.abs(np.diff(rudder)) / period
    return SailingStats(
        no_go_s=float(np.count_nonzero(no_go[:-1]) * dt),
        longest_stall_s=_longest_run(speed[:-1] < STALL_SPEED_MS) * dt,
        rudder_rms_deg=float(math.sqrt(np.mean(rudder**2))) if rudder.size else 0.0,
        rudder_rate_deg_s=float(rate.mean()) if rate.size else 0.0,
    )


def _wind_over_water(ds: xr.Dataset) -> tuple[np.ndarray, np.ndarray]:
    """The wind the boat sails in (m/s NWU): the true wind less the current, where the dataset has one."""
    wx, wy = ds["wind_x"].values, ds["wind_y"].values
    if "current_x" in ds:
        return wx - ds["current_x"].values, wy - ds["current_y"].values
    return wx, wy


def _longest_run(flags: np.ndarray) -> int:
    """Length of the longest run of True in ``flags``."""
    if not flags.any():
        return 0
    edges = np.diff(np.concatenate([[0], flags.astype(np.int8), [0]]))
    return int((np.flatnonzero(edges == -1) - np.flatnonzero(edges == 1)).max())


def _leg_of_time(ds: xr.Dataset) -> np.ndarray:
    """Leg index at every simulation step (the control period's)."""
    sub = round(float(ds.attrs["control_period_s"]) / ds.attrs["dt_s"])
    legs = ds["log_waypoint_index"].values.astype(int)
    n = ds.sizes["time"]
    return np.append(np.repeat(legs, sub), legs[-1:])[:n] if legs.size else np.zeros(n, int)

