"""The 3-DOF sailboat model of Saoud et al. (2015, §III-A, eqs. (1)–(3)), written once in CasADi.

State, inputs and parameters
----------------------------
``x = (X, Y, psi, V_long, V_lat, omega)``: position in the paper's inertial North-West-Up frame
(m), yaw counter-clockwise from north (rad), body velocity forward and to port (m/s), yaw rate
(rad/s). ``u = (delta_r, delta_s)``: rudder angle (rad, counter-clockwise positive, i.e. the
trailing edge to starboard for ``delta_r > 0``, which turns the boat clockwise, eq. (3)) and
sheet limit of the boom (rad; only ``|delta_s|`` matters, see *sheet model*).
``p = (w_x, w_y, theta)``: true wind velocity in NWU (m/s, where the air goes) followed by the
numeric boat parameters ``theta = BoatParams.to_vector()`` in :data:`PARAM_NAMES` order, so the
model can be differentiated with respect to them. :func:`model_parameters` builds ``p``.

Physics
-------
* Rigid body plus added mass in Fossen form with ``M = diag(m + m11, m + m22, J33)``::

      (m+m11) dV_long/dt - (m+m22) V_lat omega = sum X
      (m+m22) dV_lat/dt  + (m+m11) V_long omega = sum Y
      J33 domega/dt + (m22 - m11) V_long V_lat  = sum N     (Munk moment; m11, m22 added masses)

  which is the paper's eqs. (1)–(2) with its ``m11, m22`` the total masses.
* Each foil (sail in air; rudder and keel in water) with ``lambda = rho S / 2`` sees the flow at
  its centre of effort, including ``omega x r``. Lift is perpendicular and drag parallel to
  that flow, ``C_L = c1 sin 2 alpha * s(alpha)``, ``C_D = c0 + 2 c1 sin^2 alpha * s(alpha)``,
  with the stall factor ``s = k + (1 - k) / (1 + (sin^2 alpha / sin^2 alpha_stall)^4)``: 1 below
  the stall angle, falling beyond it to the post-stall factor ``k`` (``*_post_stall``). The
  ``c1`` terms together are a force normal to the chord, ``2 c1 s sin(alpha)``, so ``s``
  scales the separated normal force (a sail square to the wind has ``C_D ~ 1.1-1.4``, not the
  ``2 c1`` of the unmodified fit). With ``c0 = 0``, ``c1 = 1`` and ``k = 1`` this is the flat
  plate.
* The rudder's centre of effort is on its stock at ``x = rudder_x_m < 0``; at small yaw rate
  and sway its yaw moment is ``-sigma_r |v|^2 cos(phi) sin(2 delta_r)`` with
  ``sigma_r = rho_w S_r |x_r| c1_r / 2`` (:attr:`BoatParams.sigma_r`), the paper's eq. (3) and
  the moment its eq. (10) inverts.
* Hull resistance: linear plus quadratic in surge, sway and yaw, opposing the motion, plus in
  surge the **wave-making resistance** that limits a displacement hull to about its hull speed::

      R_w = 1/2 rho_w S_wet C_w(Fn) V_long |V_long|,   C_w = C_wh (Fn / Fn_h)^6,   Fn = V_long / sqrt(g L)

  with ``L`` the waterline length, ``S_wet`` the wetted area, ``Fn_h`` the Froude number of
  the hull speed (0.40, i.e. ``1.34 sqrt(L / ft)`` kn) and ``C_wh`` the coefficient there.
  The residuary resistance per unit displacement of the Delft Systematic Yacht Hull Series
  (Gerritsma, Keuning & Onnink 1981; Keuning & Sonnenberg 1998) rises about tenfold from
  ``Fn = 0.3`` to ``0.45``, roughly as ``Fn^6``-``Fn^8``; ``R_w ~ Fn^8`` follows that shape and
  is a polynomial (infinitely differentiable for ``V_long != 0``, seven times at rest, where it
  vanishes with those derivatives), so the boat saturates near ``1.2 x`` hull speed in strong
  wind instead of speeding up with it.
* **Heel** is quasi-static: the sail's side force ``F`` (body ``y``), acting ``h`` above the
  centre of lateral resistance, balances the righting moment ``k_phi sin(phi)``. Both the sail
  force (projected area) and its lever arm shrink with ``cos(phi)``, so
  ``k_phi sin(phi) = -F_0 h cos^2(phi)`` with ``F_0`` the upright side force; with
  ``a = -F_0 h / k_phi`` this has the closed form ``sin(phi) = 2 a / (1 + sqrt(1 + 4 a^2))``,
  clipped to ``heel_max_deg``. ``phi > 0`` is heel to starboard (right-handed about the bow).
  All three foil forces are scaled by ``cos(phi)`` (projected area), which is what the paper's
  ``cos(phi)`` correction of eq. (10) acts on.
* **Sheet model**: the boom can only be pushed by the wind, to leeward. The sheet lets it out at
  most ``min(|delta_s|, sail_max_deg)``; the wind pushes it out until the sheet is taut, unless
  the apparent wind is further forward than that, in which case the boom weathervanes along
  the flow (the sail luffs). Hence the actual boom angle is
  ``delta_b = side * min(|delta_s|, sail_max, |AWA|)`` with ``side = +1`` (boom to starboard)
  when the apparent wind at the mast comes over port and ``-1`` over starboard (ties to
  starboard). It is an output (``boom``), positive to starboard like ``delta_r``.

Everything else (the simulator, steady states, polars, the controller's ``sigma_r``) derives
from the one symbolic expression built in :func:`_model`.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import math
import os
import tomllib
from dataclasses import dataclass, fields
from functools import lru_cache
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike

from sailopt.errors import SailoptError, file_value
from sailopt.fileio import atomic_path

__all__ = [
    "DATA_PARAMS_PATH",
    "INPUT_NAMES",
    "OUTPUT_NAMES",
    "PARAM_NAMES",
    "STATE_NAMES",
    "BoatParams",
    "BoatParamsError",
    "derivative",
    "dynamics_function",
    "evaluate_outputs",
    "model_parameters",
    "outputs_function",
]

logger = logging.getLogger(__name__)

STATE_NAMES = ("x_m", "y_m", "psi_rad", "v_long_ms", "v_lat_ms", "omega_rads")
"""Names of the state components, in order."""

INPUT_NAMES = ("delta_r_rad", "delta_s_rad")
"""Names of the input components, in order."""

DATA_PARAMS_PATH = Path(__file__).resolve().parent / "data" / "robotic_sailboat_params.toml"
"""The shipped, documented parameter set (equal to the :class:`BoatParams` defaults)."""

_EPS_FLOW = 1e-9
"""Regularisation (m/s) of flow speeds, so that derivatives exist and vanish at rest."""

_STALL_POWER = 4
"""Exponent of the stall factor ``1 / (1 + (sin^2 a / sin^2 a_stall)^p)``."""

_WAVE_POWER = 3
"""Half the exponent of the wave-making coefficient, ``C_w = C_wh ((Fn / Fn_h)^2)^p``."""

class BoatParamsError(SailoptError, ValueError):
    """A boat parameter set is invalid or its file is malformed (the message names the key)."""


@dataclass(frozen=True)
class BoatParams:
    """Numeric parameters of the 3-DOF model (SI; angles in degrees where the name says so).

    Defaults describe a 2 m robotic sailboat. "STDA scaled" means the value of the 4 m STDA
    boat (Buehler, Heinz, Kohaut, "Dynamic Simulation Model for an Autonomous Sailboat",
    IRSC 2018; ``simonkohaut/stda-sailboat-simulator``, ``sim_params_config.yaml``) Froude
    scaled by lambda = 1/2: lengths x lambda, areas x lambda^2, masses x lambda^3, inertias
    x lambda^5, times x lambda^0.5. "Lifting line" means ``c1 = pi A / (A + 2)``, half the
    lift slope ``2 pi A / (A + 2)`` of a wing of aspect ratio ``A`` (so ``C_L ~ 2 c1 alpha``).
    "Chosen" values are ours; ``data/robotic_sailboat_params.toml`` gives the reasoning.

    Attributes
    ----------
    name : str
        Label of the parameter set.
    rho_air_kgm3 : float
        Air density, kg/m^3 (STDA: 1.3).
    rho_water_kgm3 : float
        Water density, kg/m^3 (STDA: 1000).
    gravity_ms2 : float
        Gravity, m/s^2 (STDA: 9.81).
    mass_kg : float
        Hull mass m, kg (STDA scaled: 350 kg -> 43.75 kg).
    added_mass_surge_kg : float
        Surge added mass m11, kg (chosen: 0.05 m, slender hull).
    added_mass_sway_kg : float
        Sway added mass m22, kg (chosen: 0.5 m).
    yaw_inertia_kgm2 : float
        Yaw inertia I_z, kg m^2 (STDA scaled: 1066 -> 33.3).
    added_yaw_inertia_kgm2 : float
        Yaw added inertia, kg m^2 (chosen: 0.2 I_z); ``J33 = I_z + this``.
    sail_area_m2 : float
        Sail area S_s, m^2 (STDA scaled: 6.4 -> 1.6).
    sail_c0 : float
        Sail parasitic drag coefficient c0 (chosen: 0.15, the sail's own 0.05 plus the windage
        of mast and hull topsides, which are not modelled otherwise and limit pointing; see the
        TOML file).
    sail_c1 : float
        Sail lift/drag coefficient c1 (chosen: C_L max ~ 1.1 near alpha = 40 deg).
    sail_post_stall : float
        Factor (0, 1] to which the stall reduces the ``c1`` terms (normal force) of the sail
        (chosen: 0.45, so C_D at 90 deg is 1.13, a square-on sail).
    sail_stall_deg : float
        Sail stall angle, deg (chosen).
    sail_max_deg : float
        Largest boom angle the sheet allows, deg (chosen: 90).
    mast_x_m : float
        Mast position ahead of the centre of mass, m (chosen for a balanced helm, 2-3 deg of
        lee helm close hauled and weather helm off the wind at 4 m/s, so that a boat started
        slowly close hauled does not round up into irons; STDA scaled would be 0.555).
    sail_ce_boom_m : float
        Distance from the mast aft along the boom to the sail's centre of effort, m
        (STDA scaled: 0.68 -> 0.34).
    heeling_arm_m : float
        Height of the sail's centre of effort above the centre of lateral resistance, m
        (STDA scaled: CoE 2.48 m -> 1.24 m above the hull, plus 0.14 m to mid-keel).
    rudder_area_m2 : float
        Rudder area S_r, m^2 (STDA scaled: 0.13 -> 0.0325).
    rudder_c0 : float
        Rudder parasitic drag coefficient (chosen).
    rudder_c1 : float
        Rudder c1 (lifting line on STDA's rudder aspect ratio 2.33: 1.69).
    rudder_post_stall : float
        Post-stall factor of the rudder (chosen: 0.5).
    rudder_stall_deg : float
        Rudder stall angle, deg (chosen).
    rudder_x_m : float
        Position of the rudder stock (and centre of effort) relative to the centre of mass, m,
        negative aft (STDA scaled: -1.24 -> -0.62); ``r_r = |rudder_x_m|`` in eq. (3).
    rudder_max_deg : float
        Rudder travel, deg, enforced by the simulator (chosen: 35).
    keel_area_m2 : float
        Keel lateral area S_k, m^2 (STDA scaled: 2 m x 0.55 m -> 0.275).
    keel_c0 : float
        Keel parasitic drag coefficient (chosen).
    keel_c1 : float
        Keel c1 (chosen: 0.3, a very low aspect ratio keel, tuned for 3-10 deg of leeway close
        hauled and reaching in 4 m/s of wind; see the TOML file).
    keel_post_stall : float
        Post-stall factor of the keel (chosen: 0.5).
    keel_stall_deg : float
        Keel stall angle, deg (chosen).
    keel_x_m : float
        Keel centre of effort relative to the centre of mass, m, positive forward (chosen
        for a small weather helm).
    hull_surge_lin : float
        Linear surge resistance, N s/m (0: STDA's m / 15 s is that model's whole hull
        resistance, while ``hull_surge_quad`` here is calibrated to the full viscous drag;
        keeping both made the low-speed drag 6x ITTC-57 friction and the boat lose all way in a
        tack; see the TOML file).
    hull_surge_quad : float
        Quadratic surge resistance, N s^2/m^2 (chosen).
    hull_sway_lin : float
        Linear sway resistance, N s/m (STDA scaled: m / 5 s -> 43.75 / 3.54).
    hull_sway_quad : float
        Quadratic sway resistance, N s^2/m^2 (chosen: cross-flow drag rho/2 C_D A with STDA's
        lateral area 2.5 m^2 scaled to 0.625 m^2 and C_D = 1.1).
    hull_yaw_lin : float
        Linear yaw resistance, N m s (0: the yaw damping comes from the keel and rudder, whose
        forces use the flow at their centres of effort including omega x r; STDA's I_z / 5 s,
        scaled 9.42, double-counted it and, not vanishing at low speed, stopped every tack head
        to wind).
    hull_yaw_quad : float
        Quadratic yaw resistance, N m s^2 (chosen).
    hull_lwl_m : float
        Waterline length L of the Froude number, m (STDA scaled: 4 m -> 2 m; hull speed
        ``1.34 sqrt(6.56 ft) = 3.4 kn = 1.77 m/s``).
    hull_wetted_area_m2 : float
        Wetted area S_wet of the canoe body, m^2 (Denny-Mumford ``1.7 L T + V / T`` with
        draft T = 0.1 m and V = m / rho_w: 0.78).
    hull_speed_froude : float
        Froude number ``Fn_h`` of the hull speed, where ``C_w = C_wh`` (0.40, the
        ``1.34 sqrt(L / ft)`` kn rule).
    wave_cw_hull_speed : float
        Wave-making coefficient ``C_wh`` at the hull speed (chosen: 0.012, i.e. 15 N or 3.5 %
        of the weight at 1.77 m/s, the boat saturating near 2 m/s in 20 kn of wind; 0 turns
        the term off).
    righting_moment_nm : float
        Righting moment coefficient k_phi = m g GM, N m (STDA scaled: GM 0.15 + rho I_x / m
        = 0.88 m -> 0.44 m; 43.75 x 9.81 x 0.44).
    heel_max_deg : float
        Clip of the quasi-static heel, deg (chosen).
    """

    name: str = "robotic-sailboat-2m"
    rho_air_kgm3: float = 1.3
    rho_water_kgm3: float = 1000.0
    gravity_ms2: float = 9.81
    mass_kg: float = 43.75
    added_mass_surge_kg: float = 2.2
    added_mass_sway_kg: float = 22.0
    yaw_inertia_kgm2: float = 33.3
    added_yaw_inertia_kgm2: float = 6.7
    sail_area_m2: float = 1.6
    sail_c0: float = 0.15
    sail_c1: float = 1.2
    sail_post_stall: float = 0.45
    sail_stall_deg: float = 55.0
    sail_max_deg: float = 90.0
    mast_x_m: float = 0.4
    sail_ce_boom_m: float = 0.34
    heeling_arm_m: float = 1.38
    rudder_area_m2: float = 0.0325
    rudder_c0: float = 0.01
    rudder_c1: float = 1.69
    rudder_post_stall: float = 0.5
    rudder_stall_deg: float = 40.0
    rudder_x_m: float = -0.62
    rudder_max_deg: float = 35.0
    keel_area_m2: float = 0.275
    keel_c0: float = 0.01
    keel_c1: float = 0.3
    keel_post_stall: float = 0.5
    keel_stall_deg: float = 30.0
    keel_x_m: float = 0.12
    hull_surge_lin: float = 0.0
    hull_surge_quad: float = 4.0
    hull_sway_lin: float = 12.4
    hull_sway_quad: float = 344.0
    hull_yaw_lin: float = 0.0
    hull_yaw_quad: float = 5.0
    hull_lwl_m: float = 2.0
    hull_wetted_area_m2: float = 0.8
    hull_speed_froude: float = 0.4
    wave_cw_hull_speed: float = 0.012
    righting_moment_nm: float = 189.0
    heel_max_deg: float = 60.0

    def __post_init__(self) -> None:
        if not isinstance(self.name, str):
            raise BoatParamsError(f"name must be a string, got {file_value(self.name)}")
        for key in PARAM_NAMES:
            value = getattr(self, key)
            if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
                raise BoatParamsError(f"{key} must be a number, got {file_value(value)}")
            value = float(value)
            if not math.isfinite(value):
                raise BoatParamsError(f"{key} must be finite, got {value}")
            object.__setattr__(self, key, value)
            if key in _NONNEGATIVE and value < 0:
                raise BoatParamsError(f"{key} must be >= 0, got {value}")
            if key in _POSITIVE and value <= 0:
                raise BoatParamsError(f"{key} must be > 0, got {value}")
        for key in ("sail_stall_deg", "rudder_stall_deg", "keel_stall_deg", "heel_max_deg", "rudder_max_deg"):
            if not 0 < getattr(self, key) < 90:
                raise BoatParamsError(f"{key} must be within (0, 90) degrees, got {getattr(self, key)}")
        for key in ("sail_post_stall", "rudder_post_stall", "keel_post_stall"):
            if not 0 < getattr(self, key) <= 1:
                raise BoatParamsError(f"{key} must be within (0, 1], got {getattr(self, key)}")
        if not 0 < self.sail_max_deg <= 180:
            raise BoatParamsError(f"sail_max_deg must be within (0, 180], got {self.sail_max_deg}")
        if self.rudder_x_m >= 0:
            raise BoatParamsError(f"rudder_x_m must be negative (aft of the centre of mass), got {self.rudder_x_m}")

    # ------------------------------------------------------------------ derived quantities

    @property
    def sigma_r(self) -> float:
        """Rudder constant of eq. (3), ``sigma_r = rho_w S_r r_r c1_r / 2``, in N s^2 (= N m per (m/s)^2)."""
        return 0.5 * self.rho_water_kgm3 * self.rudder_area_m2 * abs(self.rudder_x_m) * self.rudder_c1

    @property
    def j33(self) -> float:
        """Total yaw inertia ``J33`` (rigid body plus added), kg m^2."""
        return self.yaw_inertia_kgm2 + self.added_yaw_inertia_kgm2

    def to_vector(self) -> np.ndarray:
        """The numeric parameters as a float vector in :data:`PARAM_NAMES` order."""
        return np.array([getattr(self, key) for key in PARAM_NAMES], dtype=float)

    def replace(self, **changes: Any) -> BoatParams:
        """A copy with some fields changed (validated)."""
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        """All fields as a plain dict (``name`` first)."""
        return {f.name: getattr(self, f.name) for f in fields(self)}

    # ------------------------------------------------------------------ files

    @classmethod
    def from_file(cls, path: str | os.PathLike) -> BoatParams:
        """Read a parameter set from TOML (``.toml``) or JSON (``.json``).

        Keys are the field names; missing keys keep their defaults. A TOML file may put them
        at the top level or in a ``[boat]`` table.

        Raises
        ------
        BoatParamsError
            Unreadable or malformed file, unknown key (named in the message), or invalid value.
        """
        path = Path(path)
        suffix = path.suffix.lower()
        if suffix not in (".toml", ".json"):
            raise BoatParamsError(f"{path}: unknown suffix {path.suffix!r} for boat parameters (use .toml or .json)")
        try:
            raw = path.read_bytes()
        except OSError as exc:
            raise BoatParamsError(f"{path}: cannot read boat parameters: {exc.strerror or exc}") from exc
        try:
            text = raw.decode("utf-8")
        except UnicodeDecodeError as exc:
            raise BoatParamsError(f"{path}: malformed boat parameter file: not UTF-8 text") from exc
        try:
            if suffix == ".toml":
                data = tomllib.loads(text)
                if set(data) == {"boat"} and isinstance(data["boat"], dict):
                    data = data["boat"]
            else:
                data = json.loads(text)
        except (tomllib.TOMLDecodeError, json.JSONDecodeError) as exc:
            raise BoatParamsError(f"{path}: malformed boat parameter file: {exc}") from exc
        if not isinstance(data, dict):
            raise BoatParamsError(f"{path}: expected a table of name = value parameters")
        known = {f.name for f in fields(cls)}
        for key in data:
            if key not in known:
                raise BoatParamsError(f"{path}: unknown boat parameter {key!r}")
        try:
            return cls(**data)
        except BoatParamsError as exc:
            raise BoatParamsError(f"{path}: {exc}") from exc

    def to_file(self, path: str | os.PathLike) -> Path:
        """Write the parameter set as TOML (``.toml``) or JSON (``.json``), atomically.

        ``BoatParams.from_file(p.to_file(path)) == p`` exactly.

        Raises
        ------
        BoatParamsError
            On another suffix (:meth:`from_file` reads only these two).
        """
        path = Path(path)
        if path.suffix.lower() not in (".toml", ".json"):
            raise BoatParamsError(f"{path}: unknown suffix {path.suffix!r} for boat parameters (use .toml or .json)")
        if path.suffix.lower() == ".toml":
            lines = [f"name = {json.dumps(self.name)}"]
            lines += [f"{key} = {getattr(self, key)!r}" for key in PARAM_NAMES]
            text = "\n".join(lines) + "\n"
        else:
            text = json.dumps(self.to_dict(), indent=2) + "\n"
        with atomic_path(path) as tmp:
            tmp.write_text(text, encoding="utf-8")
        return path

    @classmethod
    def robotic_sailboat(cls) -> BoatParams:
        """The shipped parameter set, read from :data:`DATA_PARAMS_PATH`."""
        return cls.from_file(DATA_PARAMS_PATH)


PARAM_NAMES: tuple[str, ...] = tuple(f.name for f in fields(BoatParams) if f.name != "name")
"""Names of the numeric parameters, in the order of ``BoatParams.to_vector()`` and of ``p[2:]``."""

_NONNEGATIVE = {
    "added_mass_surge_kg", "added_mass_sway_kg", "added_yaw_inertia_kgm2", "sail_c0", "rudder_c0",
    "keel_c0", "hull_surge_lin", "hull_surge_quad", "hull_sway_lin", "hull_sway_quad", "hull_yaw_lin",
    "hull_yaw_quad", "mast_x_m", "sail_ce_boom_m", "heeling_arm_m", "wave_cw_hull_speed",
}
_POSITIVE = {
    "rho_air_kgm3", "rho_water_kgm3", "gravity_ms2", "mass_kg", "yaw_inertia_kgm2", "sail_area_m2",
    "sail_c1", "rudder_area_m2", "rudder_c1", "keel_area_m2", "keel_c1", "righting_moment_nm",
    "hull_lwl_m", "hull_wetted_area_m2", "hull_speed_froude",
}

OUTPUT_NAMES = (
    "heel", "boom", "aws", "awa", "leeway", "course", "speed",
    "sail_force", "rudder_force", "keel_force", "hull_force",
    "sail_moment", "rudder_moment", "keel_moment", "hull_moment",
)
"""Outputs of :func:`outputs_function`: heel (rad, + to starboard), actual boom angle (rad, +
to starboard), apparent wind speed (m/s) and signed angle (rad, + over starboard) at the mast,
leeway ``atan2(V_lat, V_long)`` (rad), course over ground (rad, NWU), speed (m/s), body-frame
forces (2-vectors, N) and yaw moments (N m) of sail, rudder, keel and hull."""


# ---------------------------------------------------------------------- the model, once


def _foil_force(flow_x: Any, flow_y: Any, chord_x: Any, chord_y: Any, lam: Any, c0: Any, c1: Any,
                sin2_stall: Any, post_stall: Any) -> tuple[Any, Any]:
    """Lift + drag (body axes, N) on a foil with unit chord (leading to trailing edge) in a flow.

    ``flow`` is the fluid velocity relative to the foil (m/s); ``lam = rho S / 2``. Written
    without angles so it is smooth and exactly zero in still fluid.
    """
    speed = ca.sqrt(flow_x**2 + flow_y**2 + _EPS_FLOW**2)
    dot = chord_x * flow_x + chord_y * flow_y  # |w| cos(alpha)
    cross = chord_x * flow_y - chord_y * flow_x  # |w| sin(alpha)
    sin2_alpha = cross**2 / speed**2
    stall = post_stall + (1.0 - post_stall) / (1.0 + (sin2_alpha / sin2_stall) ** _STALL_POWER)
    lift = lam * c1 * stall * 2.0 * dot * cross / speed  # times rot90(flow) = (-w_y, w_x)
    drag = lam * (c0 * speed + 2.0 * c1 * stall * cross**2 / speed)  # times flow
    return lift * -flow_y + drag * flow_x, lift * flow_x + drag * flow_y


def _model(x: ca.SX, u: ca.SX, p: ca.SX) -> dict[str, Any]:
    """Symbolic state derivative and outputs of the model (the single definition)."""
    _, _, psi, v_long, v_lat, omega = (x[i] for i in range(6))
    delta_r, delta_s = u[0], u[1]
    w_x, w_y = p[0], p[1]
    th = {key: p[2 + i] for i, key in enumerate(PARAM_NAMES)}
    deg = math.pi / 180.0

    cpsi, spsi = ca.cos(psi), ca.sin(psi)
    wind_bx = cpsi * w_x + spsi * w_y
    wind_by = -spsi * w_x + cpsi * w_y

    def point_velocity(rx: Any, ry: Any) -> tuple[Any, Any]:
        return v_long - omega * ry, v_lat + omega * rx

    # Sheet model: side and free angle from the apparent wind at the mast.
    mast_vx, mast_vy = point_velocity(th["mast_x_m"], 0.0)
    aw_mx, aw_my = wind_bx - mast_vx, wind_by - mast_vy
    abs_awa = ca.atan2(ca.fabs(aw_my), -aw_mx)  # 0 head to wind, pi dead astern
    side = ca.if_else(aw_my <= 0, 1.0, -1.0)  # wind over port (air going to starboard): boom to starboard
    boom_mag = ca.fmin(ca.fmin(ca.fabs(delta_s), th["sail_max_deg"] * deg), abs_awa)
    boom = side * boom_mag

    # Sail at its centre of effort.
    s_rx = th["mast_x_m"] - th["sail_ce_boom_m"] * ca.cos(boom)
    s_ry = -th["sail_ce_boom_m"] * ca.sin(boom)
    s_vx, s_vy = point_velocity(s_rx, s_ry)
    sail_fx0, sail_fy0 = _foil_force(
        wind_bx - s_vx, wind_by - s_vy, -ca.cos(boom), -ca.sin(boom),
        0.5 * th["rho_air_kgm3"] * th["sail_area_m2"], th["sail_c0"], th["sail_c1"],
        ca.sin(th["sail_stall_deg"] * deg) ** 2, th["sail_post_stall"],
    )

    # Quasi-static heel: k sin(phi) = -F_y0 h cos^2(phi).
    a = -sail_fy0 * th["heeling_arm_m"] / th["righting_moment_nm"]
    sin_max = ca.sin(th["heel_max_deg"] * deg)
    sin_phi = ca.fmax(-sin_max, ca.fmin(sin_max, 2.0 * a / (1.0 + ca.sqrt(1.0 + 4.0 * a**2))))
    cos_phi = ca.sqrt(1.0 - sin_phi**2)
    heel = ca.asin(sin_phi)

    sail_fx, sail_fy = cos_phi * sail_fx0, cos_phi * sail_fy0

    # Rudder (centre of effort on the stock) and keel, in still water.
    r_vx, r_vy = point_velocity(th["rudder_x_m"], 0.0)
    rud_fx, rud_fy = _foil_force(
        -r_vx, -r_vy, -ca.cos(delta_r), -ca.sin(delta_r),
        0.5 * th["rho_water_kgm3"] * th["rudder_area_m2"], th["rudder_c0"], th["rudder_c1"],
        ca.sin(th["rudder_stall_deg"] * deg) ** 2, th["rudder_post_stall"],
    )
    rud_fx, rud_fy = cos_phi * rud_fx, cos_phi * rud_fy
    k_vx, k_vy = point_velocity(th["keel_x_m"], 0.0)
    keel_fx, keel_fy = _foil_force(
        -k_vx, -k_vy, -1.0, 0.0,
        0.5 * th["rho_water_kgm3"] * th["keel_area_m2"], th["keel_c0"], th["keel_c1"],
        ca.sin(th["keel_stall_deg"] * deg) ** 2, th["keel_post_stall"],
    )
    keel_fx, keel_fy = cos_phi * keel_fx, cos_phi * keel_fy

    # Hull resistance, with the wave-making term R_w = rho_w/2 S_wet C_w(Fn) u|u| in surge.
    hull_speed2 = th["hull_speed_froude"] ** 2 * th["gravity_ms2"] * th["hull_lwl_m"]
    c_wave = th["wave_cw_hull_speed"] * (v_long**2 / hull_speed2) ** _WAVE_POWER
    wave_quad = 0.5 * th["rho_water_kgm3"] * th["hull_wetted_area_m2"] * c_wave
    hull_fx = -(th["hull_surge_lin"] * v_long + (th["hull_surge_quad"] + wave_quad) * v_long * ca.fabs(v_long))
    hull_fy = -(th["hull_sway_lin"] * v_lat + th["hull_sway_quad"] * v_lat * ca.fabs(v_lat))
    hull_n = -(th["hull_yaw_lin"] * omega + th["hull_yaw_quad"] * omega * ca.fabs(omega))

    sail_n = s_rx * sail_fy - s_ry * sail_fx
    rud_n = th["rudder_x_m"] * rud_fy
    keel_n = th["keel_x_m"] * keel_fy

    m = th["mass_kg"]
    m11, m22 = th["added_mass_surge_kg"], th["added_mass_sway_kg"]
    j33 = th["yaw_inertia_kgm2"] + th["added_yaw_inertia_kgm2"]
    sum_x = sail_fx + rud_fx + keel_fx + hull_fx
    sum_y = sail_fy + rud_fy + keel_fy + hull_fy
    sum_n = sail_n + rud_n + keel_n + hull_n

    xdot = ca.vertcat(
        v_long * cpsi - v_lat * spsi,
        v_long * spsi + v_lat * cpsi,
        omega,
        (sum_x + (m + m22) * v_lat * omega) / (m + m11),
        (sum_y - (m + m11) * v_long * omega) / (m + m22),
        (sum_n - (m22 - m11) * v_long * v_lat) / j33,
    )
    outputs = {
        "heel": heel,
        "boom": boom,
        "aws": ca.sqrt(aw_mx**2 + aw_my**2),
        "awa": -ca.atan2(-aw_my, -aw_mx),
        "leeway": ca.atan2(v_lat, v_long),
        "course": psi + ca.atan2(v_lat, v_long),
        "speed": ca.sqrt(v_long**2 + v_lat**2),
        "sail_force": ca.vertcat(sail_fx, sail_fy),
        "rudder_force": ca.vertcat(rud_fx, rud_fy),
        "keel_force": ca.vertcat(keel_fx, keel_fy),
        "hull_force": ca.vertcat(hull_fx, hull_fy),
        "sail_moment": sail_n,
        "rudder_moment": rud_n,
        "keel_moment": keel_n,
        "hull_moment": hull_n,
    }
    return {"xdot": xdot, "outputs": outputs}


@lru_cache(maxsize=1)
def _symbols() -> tuple[ca.SX, ca.SX, ca.SX, dict[str, Any]]:
    x = ca.SX.sym("x", 6)
    u = ca.SX.sym("u", 2)
    p = ca.SX.sym("p", 2 + len(PARAM_NAMES))
    return x, u, p, _model(x, u, p)


@lru_cache(maxsize=1)
def dynamics_function() -> ca.Function:
    """The model ``xdot = f(x, u, p)`` as the CasADi function ``"sailboat_dynamics"``.

    Inputs ``x`` (6), ``u`` (2), ``p`` (2 + len(PARAM_NAMES)); output ``xdot`` (6). See the
    module docstring for the meaning and units of each component.
    """
    x, u, p, model = _symbols()
    return ca.Function("sailboat_dynamics", [x, u, p], [model["xdot"]], ["x", "u", "p"], ["xdot"])


@lru_cache(maxsize=1)
def outputs_function() -> ca.Function:
    """The model's outputs as the CasADi function ``"sailboat_outputs"`` of ``(x, u, p)``.

    Output names and units: :data:`OUTPUT_NAMES`.
    """
    x, u, p, model = _symbols()
    outs = model["outputs"]
    return ca.Function("sailboat_outputs", [x, u, p], [outs[k] for k in OUTPUT_NAMES], ["x", "u", "p"],
                       list(OUTPUT_NAMES))


def model_parameters(params: BoatParams, wind_nwu: ArrayLike) -> np.ndarray:
    """The parameter vector ``p = (w_x, w_y, theta)`` of the model.

    Parameters
    ----------
    params : BoatParams
        Boat parameters.
    wind_nwu : array_like, shape (2,) or (n, 2)
        True wind velocity in NWU, m/s. With ``n`` winds the result has shape (n, 2 + N).
    """
    wind = np.asarray(wind_nwu, dtype=float)
    theta = params.to_vector()
    if wind.ndim == 1:
        return np.concatenate([wind, theta])
    return np.hstack([wind, np.broadcast_to(theta, (wind.shape[0], theta.size))])


def derivative(params: BoatParams, x: ArrayLike, u: ArrayLike, wind_nwu: ArrayLike) -> np.ndarray:
    """Numeric state derivative ``f(x, u, p)`` at one state.

    Parameters
    ----------
    params : BoatParams
        Boat parameters.
    x : array_like, shape (6,)
        State (m, m, rad, m/s, m/s, rad/s).
    u : array_like, shape (2,)
        Rudder angle and sheet limit, rad.
    wind_nwu : array_like, shape (2,)
        True wind velocity in NWU, m/s.
    """
    out = dynamics_function()(np.asarray(x, float), np.asarray(u, float), model_parameters(params, wind_nwu))
    return np.asarray(out, dtype=float).reshape(6)


def evaluate_outputs(params: BoatParams, x: ArrayLike, u: ArrayLike, wind_nwu: ArrayLike) -> dict[str, np.ndarray]:
    """Model outputs at one or many states, vectorised.

    Parameters
    ----------
    params : BoatParams
        Boat parameters.
    x : array_like, shape (6,) or (n, 6)
        States.
    u : array_like, shape (2,) or (n, 2)
        Inputs, rad.
    wind_nwu : array_like, shape (2,) or (n, 2)
        True wind velocity in NWU, m/s.

    Returns
    -------
    dict of str to np.ndarray
        One entry per :data:`OUTPUT_NAMES`; scalars have shape (n,) (or () for a single state),
        forces shape (n, 2) (or (2,)).
    """
    x = np.asarray(x, dtype=float)
    single = x.ndim == 1
    x2 = np.atleast_2d(x)
    n = x2.shape[0]
    u2 = np.broadcast_to(np.atleast_2d(np.asarray(u, dtype=float)), (n, 2))
    w2 = np.broadcast_to(np.atleast_2d(np.asarray(wind_nwu, dtype=float)), (n, 2))
    p2 = model_parameters(params, w2)
    fun = outputs_function() if n == 1 else outputs_function().map(n)
    res = fun(x2.T, u2.T, p2.T)
    out: dict[str, np.ndarray] = {}
    for key, value in zip(OUTPUT_NAMES, res, strict=True):
        arr = np.asarray(value, dtype=float).T  # (n, rows)
        arr = arr[:, 0] if arr.shape[1] == 1 else arr
        out[key] = arr[0] if single else arr
    return out
