"""Steady sailing at a fixed true wind: the equilibrium of the 3-DOF model with the best sail.

For a boat on a straight course (``omega = 0``) at a true wind speed and signed angle, find the
body velocity ``(V_long, V_lat)`` and rudder angle ``delta_r`` that make the model's
accelerations vanish, with the sheet ``delta_s`` chosen to maximise the forward speed
``V_long``. This is one small nonlinear programme solved with IPOPT (CasADi):

    maximise V_long  over (V_long, V_lat, delta_r, delta_s)
    subject to  dV_long/dt = dV_lat/dt = domega/dt = 0,
                0 <= delta_s <= sail_max,  |delta_r| <= rudder_max,  V_long >= 0,
                |V_lat| <= tan(MAX_LEEWAY_DEG) V_long,

started from a few sheet angles (warm-started from a neighbouring solution when one is given).
When no start converges to an equilibrium with ``V_long > MIN_SPEED_MS`` the point is in the
no-go zone (or the rudder cannot balance the boat) and the speed is 0.
"""

from __future__ import annotations

import logging
import math
from dataclasses import asdict, dataclass
from functools import lru_cache

import casadi as ca
import numpy as np

from sailopt.dynamics import PARAM_NAMES, BoatParams, _symbols, evaluate_outputs
from sailopt.frames import wind_from_twa

__all__ = ["MAX_LEEWAY_DEG", "MIN_SPEED_MS", "SteadyState", "steady_state"]

logger = logging.getLogger(__name__)

MIN_SPEED_MS = 0.01
"""Equilibria slower than this (m/s) count as "no forward equilibrium"."""

MAX_LEEWAY_DEG = 25.0
"""Equilibria sliding sideways at more than this leeway (degrees) are not sailing."""

_FEAS_TOL = 1e-7
"""Largest acceptable residual acceleration (m/s^2, rad/s^2) of an equilibrium."""


@dataclass(frozen=True)
class SteadyState:
    """Steady sailing at one true wind speed and angle (boat on a straight course).

    Parameters
    ----------
    tws_ms : float
        True wind speed, m/s.
    twa_deg : float
        Signed true wind angle, degrees, positive = wind over starboard (starboard tack).
    feasible : bool
        False when no equilibrium with forward speed exists (no-go zone); then ``speed_ms`` is
        0 and the other results are NaN.
    speed_ms : float
        Speed through the water ``|v|``, m/s.
    v_long_ms, v_lat_ms : float
        Body velocity forward and to port, m/s.
    leeway_deg : float
        Leeway ``atan2(V_lat, V_long)`` = course - heading, degrees (NWU, counter-clockwise
        positive); positive on starboard tack (the boat slides to port).
    heel_deg : float
        Heel, degrees, positive to starboard; negative on starboard tack.
    rudder_deg : float
        Rudder angle, degrees (counter-clockwise positive, as ``delta_r``).
    sail_deg : float
        Best sheet angle ``|delta_s|``, degrees; the boom sits at this angle to leeward.
    awa_deg : float
        Signed apparent wind angle at the mast, degrees.
    aws_ms : float
        Apparent wind speed at the mast, m/s.
    """

    tws_ms: float
    twa_deg: float
    feasible: bool
    speed_ms: float
    v_long_ms: float
    v_lat_ms: float
    leeway_deg: float
    heel_deg: float
    rudder_deg: float
    sail_deg: float
    awa_deg: float
    aws_ms: float

    def to_dict(self) -> dict[str, float | bool]:
        """All fields as a plain dict.

        Returns
        -------
        dict of str to float or bool
            Field name → value, units as the fields.
        """
        return asdict(self)


@lru_cache(maxsize=1)
def _solver() -> ca.Function:
    """The IPOPT problem, parameterised by ``(tws, twa_rad, theta)``; built once per process."""
    x_sym, u_sym, p_sym, model = _symbols()
    z = ca.SX.sym("z", 4)  # V_long, V_lat, delta_r, delta_s
    prm = ca.SX.sym("prm", 2 + len(PARAM_NAMES))  # tws, twa, theta
    wind = ca.vertcat(-prm[0] * ca.cos(prm[1]), prm[0] * ca.sin(prm[1]))  # psi = 0, see frames.wind_from_twa
    xdot = ca.substitute(
        model["xdot"],
        ca.vertcat(x_sym, u_sym, p_sym),
        ca.vertcat(0, 0, 0, z[0], z[1], 0, z[2], z[3], wind, prm[2:]),
    )
    tan_max = math.tan(math.radians(MAX_LEEWAY_DEG))
    g = ca.vertcat(xdot[3:6], z[1] - tan_max * z[0], -z[1] - tan_max * z[0])
    nlp = {"x": z, "p": prm, "f": -z[0], "g": g}
    opts = {
        "ipopt.print_level": 0,
        "print_time": False,
        "ipopt.sb": "yes",
        "ipopt.max_iter": 200,
        "ipopt.tol": 1e-10,
        "ipopt.constr_viol_tol": 1e-10,
        "error_on_fail": False,
    }
    return ca.nlpsol("sailboat_steady", "ipopt", nlp, opts)


def _solve_once(params: BoatParams, tws_ms: float, twa_rad: float, z0: np.ndarray) -> np.ndarray | None:
    solver = _solver()
    deg = math.pi / 180.0
    lbx = [0.0, -tws_ms - 1.0, -params.rudder_max_deg * deg, 0.0]
    ubx = [2.0 * tws_ms + 1.0, tws_ms + 1.0, params.rudder_max_deg * deg, params.sail_max_deg * deg]
    res = solver(x0=z0, p=np.concatenate([[tws_ms, twa_rad], params.to_vector()]), lbx=lbx, ubx=ubx,
                 lbg=[0, 0, 0, -np.inf, -np.inf], ubg=[0, 0, 0, 0, 0])
    z = np.asarray(res["x"], dtype=float).reshape(4)
    g = np.asarray(res["g"], dtype=float).ravel()
    resid = float(max(np.max(np.abs(g[:3])), np.max(g[3:])))
    if not np.all(np.isfinite(z)) or resid > _FEAS_TOL or z[0] < MIN_SPEED_MS:
        return None
    return z


def steady_state(
    params: BoatParams,
    tws_ms: float,
    twa_deg: float,
    *,
    initial_guess: SteadyState | None = None,
) -> SteadyState:
    """Steady state at a fixed true wind with the best sail angle.

    Parameters
    ----------
    params : BoatParams
        Boat parameters.
    tws_ms : float
        True wind speed, m/s (> 0).
    twa_deg : float
        Signed true wind angle, degrees (positive = wind over starboard).
    initial_guess : SteadyState, optional
        A feasible neighbouring solution to warm-start from (tried first).

    Returns
    -------
    SteadyState
        ``feasible=False`` and ``speed_ms=0`` in the no-go zone.
    """
    tws_ms = float(tws_ms)
    if not tws_ms > 0 or not math.isfinite(tws_ms):
        raise ValueError(f"tws_ms must be positive and finite, got {tws_ms}")
    twa_deg = float((twa_deg + 180.0) % 360.0 - 180.0)
    if twa_deg == -180.0:
        twa_deg = 180.0
    sign = 1.0 if twa_deg >= 0 else -1.0
    twa_rad = math.radians(abs(twa_deg))  # solve on starboard tack; mirror afterwards
    deg = math.pi / 180.0
    starts = []
    if initial_guess is not None and initial_guess.feasible:
        starts.append(np.array([initial_guess.v_long_ms, sign * initial_guess.v_lat_ms,
                                sign * math.radians(initial_guess.rudder_deg), math.radians(initial_guess.sail_deg)]))
    base_sail = min(max(abs(twa_deg) - 25.0, 5.0), params.sail_max_deg) * deg
    for sail in (base_sail, 0.5 * base_sail, min(1.5 * base_sail, params.sail_max_deg * deg)):
        starts.append(np.array([0.25 * tws_ms, 0.02 * tws_ms, 0.0, sail]))
    best = None
    for z0 in starts:
        z = _solve_once(params, tws_ms, twa_rad, z0)
        if z is not None and (best is None or z[0] > best[0] + 1e-9):
            best = z
            if initial_guess is not None:
                break
    if best is None:
        nan = float("nan")
        return SteadyState(tws_ms, twa_deg, False, 0.0, 0.0, 0.0, nan, nan, nan, nan, nan, nan)
    v_long, v_lat, rudder, sail = best
    wind = np.array(wind_from_twa(tws_ms, twa_rad, 0.0))
    out = evaluate_outputs(params, [0, 0, 0, v_long, v_lat, 0], [rudder, sail], wind)
    return SteadyState(
        tws_ms=tws_ms,
        twa_deg=twa_deg,
        feasible=True,
        speed_ms=float(math.hypot(v_long, v_lat)),
        v_long_ms=float(v_long),
        v_lat_ms=float(sign * v_lat),
        leeway_deg=float(sign * math.degrees(math.atan2(v_lat, v_long))),
        heel_deg=float(sign * math.degrees(out["heel"])),
        rudder_deg=float(sign * math.degrees(rudder)),
        sail_deg=float(math.degrees(sail)),
        awa_deg=float(sign * math.degrees(out["awa"])),
        aws_ms=float(out["aws"]),
    )
