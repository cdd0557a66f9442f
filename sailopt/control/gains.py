"""Gains and boat constants of the backstepping course controller (Saoud et al. 2015, §III).

The paper publishes no numbers, so the defaults below are chosen for a ~2 m robotic sailboat
(mass ~45 kg) and justified field by field. They are a starting point, not a tuned result:
the closed-loop tests in ``tests/test_control_symbolic.py`` check the paper's conclusions
(γ̃ → 0, ĉ → c, a non-increasing Lyapunov function) for several gain sets.

These defaults are the one gain set of sailopt: ``simulate``, ``mission`` and
``export-controller`` all start from them (the closed loop then sets J33, σ_r, ``dt`` and
V_crit from the boat, the control period and the scenario), so the exported C replays a
default simulation. The paper's law is ``tau_blend = 0``.

Linearising the closed loop of the design model (4), ψ̈ = u + c, about γ̃ = 0 with
e = ω − ω_d and c̃ = c − ĉ gives

    γ̃' = −(K_ωd/2) γ̃ + e,   e' = −K_p γ̃ − K_d e + c̃,   c̃' = −K_iω e,

whose characteristic polynomial is s³ + (a + K_d) s² + (a K_d + K_iω + K_p) s + a K_iω with
a = K_ωd/2. The defaults place its roots at −0.94 ± 0.67j s⁻¹ (heading error settles in
~4 s, a yaw time scale that a 2 m hull with a ~0.02 m² rudder can follow) and −0.11 s⁻¹ (the
disturbance estimate converges in ~30 s, slow enough not to amplify yaw-rate noise).

Files: :meth:`ControllerGains.from_file` reads TOML (``.toml``) or JSON (``.json``) with the
field names below as flat keys; unknown keys raise :class:`ControllerConfigError` naming the
key; absent keys keep their defaults. ``v_crit = inf`` (TOML) or ``Infinity`` (JSON) selects
pure heading control. Change single fields with ``dataclasses.replace`` (validated again), e.g.
to copy J33 and σ_r from the simulated boat.

A bigger boat needs, besides its own J33 and σ_r, a wider measurement guard and a tighter bound
on ĉ (the fields' docs say why); e.g. for a 12 m ocean racer, in a gains file::

    j33 = 2.6e5        # the STDA 4 m boat's 1066 kg m², scaled by length⁵
    sigma_r = 3.3e3    # its rudder constant, scaled by length³
    max_speed = 25.0
    max_yaw_rate = 1.0
    c_hat_max = 1.0
"""

from __future__ import annotations

import json
import math
import os
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

from sailopt.errors import SailoptError, file_value

__all__ = ["GAIN_NAMES", "ControllerConfigError", "ControllerGains"]


class ControllerConfigError(SailoptError, ValueError):
    """A controller gain is invalid, or a gains file is malformed or has an unknown key."""


@dataclass(frozen=True)
class ControllerGains:
    """Gains of the course controller and the boat constants its rudder law (10) needs.

    Parameters
    ----------
    k_omega_d : float
        K_ωd of eq. (9), s⁻¹. Outer-loop gain: ω_d ≈ −(K_ωd/2) γ̃ for small errors, and
        |ω_d| ≤ K_ωd at γ̃ = 90°. Default 1.0 keeps the commanded turn rate at 90° error
        below ~1 rad/s, within what the rudder of a 2 m boat delivers at 1 m/s.
    k_p : float
        K_p of eq. (7), s⁻². Couples the heading error into the yaw-rate loop. Default 0.5.
    k_d : float
        K_d of eq. (7), s⁻¹. Yaw-rate tracking gain; must exceed K_ωd/2 for the inner loop
        to be faster than the outer one. Default 1.5.
    k_i_omega : float
        K_iω of eq. (8), s⁻¹. Integral gain of the disturbance estimate ĉ. Default 0.3
        (estimate time constant ~9 s; see the module docstring).
    lam : float
        λ of the sigmoid sig(x) = 1/(1 + e^(−λx)) of §III-C, s/m. Default 10: the blend goes
        from 12 % to 88 % course over V_crit ± 0.2 m/s, wider than a GPS velocity noise of
        ~0.02 m/s so noise does not toggle the mode.
    v_crit : float
        V_crit of §III-C, m/s. ``math.inf`` gives pure heading control; a very negative value
        (e.g. −1e3) pure course control. Default 0.5 m/s, the paper's Fig. 6 value: well
        above the velocity noise and below the 1–2 m/s a 2 m boat sails at.
    eps : float
        ε of the saturation max(1 + cos γ̃, ε) in eq. (9), dimensionless, in (0, 2). The
        saturation caps |sin γ̃ / max(1 + cos γ̃, ε)| at about sqrt(2/ε); default 0.2
        (active beyond γ̃ ≈ 143°, cap ≈ 3).
    dt : float
        Control period, s. Default 0.1 (10 Hz, a usual GPS/IMU fusion rate).
    delta_max : float
        Rudder limit, rad, in (0, π/2]. Default 0.35 rad (20°): eq. (3)'s ``sin 2 δ_r`` holds
        to 3 % up to 20° on the simulated rudder, whose flow stalls at 40° angle of attack. A
        boat gathering way from rest drifts at 20–25° (course vs heading at 0.3 m/s), which
        adds to the rudder angle: with 35° the rudder stalls, the boat rounds up into irons and
        never leaves them (measured at TWA 60° and 75° in 4 m/s of wind); with 20° it bears
        away and accelerates. Eq. (10) alone never exceeds π/4.
    v_min : float
        Speed below which |v| is replaced by v_min in χ and in eq. (10), m/s (the guard of
        the |v| → 0 singularity; χ then fades to 0, i.e. heading control). Default 0.05.
    tau_dv : float
        Time constant of the first-order filter on the finite-difference derivative of the
        body-frame velocity (V̇_long, V̇_lat), s. Default 1 s = 10 control periods: with
        Fig. 7's 0.02 m/s velocity noise a 0.5 s filter leaves a 9–12° standard deviation of
        rudder noise on the course controllers at cruise (their drag costs 10–20 % of speed);
        1 s halves it (4.6–5.1°) for 1 s of lag on V̇.
    tau_blend : float
        Time constant of a first-order lag on the blend weight, s (not in the paper; 0 = the
        paper's χ = (V_lat/|v|) sig(V_long − V_crit) exactly). With τ > 0 the weight b in
        χ = (V_lat/|v|) b follows ḃ = (sig − b)/τ, a controller state whose rate is known
        exactly, so ω_γ stays the exact rotation rate of γ̄^B and the Lyapunov argument is
        unchanged; the switch from heading to course then takes ≳ τ however hard the boat
        accelerates. Default 5 s: with the paper's instantaneous blend a boat gathering way
        passes V_crit within a second, and the blend's feed-forward ω_γ turns the reference by
        the drift angle (12–16°) in that second, a full rudder swing; 5 s is just above the yaw
        loop's settling time (~4.3 s), so the reference moves no faster than the loop follows
        (docs/paper.md, the lagged-blend study).
    anti_windup : bool
        Freeze the ĉ integration of eq. (8) while the rudder is saturated and the update
        would push it further into saturation (not in the paper; without it ĉ winds up while
        the boat is too slow for the rudder to act). Default True.
    j33 : float
        Yaw inertia J33 including added mass, kg m². Default 40, the shipped robotic
        sailboat's (:class:`sailopt.dynamics.BoatParams`; the STDA 4 m boat's 1066 kg m²
        scaled by length⁵ to 2 m gives 33, Buehler et al., IRSC 2018).
    sigma_r : float
        Rudder constant σ_r = ½ ρ_w S_r r_r C_1 of eq. (3), N m s²/m² (= kg). Default
        17.02675, the shipped robotic sailboat's ``BoatParams().sigma_r``.
    max_speed : float
        Measurement guard: the largest plausible speed over ground |v|, m/s; a faster sample is
        rejected (``INVALID_INPUT``). Default 10 m/s: three times a 2 m boat's top speed plus a
        strong tidal stream. A 12 m ocean racer that surfs at 25 kn wants ~25.
    max_yaw_rate : float
        Measurement guard: the largest plausible |ω| and |ω_r|, rad/s. Default 3 rad/s
        (170°/s, several times the fastest spin of a 2 m hull); ~1 for a 12 m boat.
    max_accel : float
        Measurement guard: the largest plausible change of the body-frame velocity between two
        consecutive samples, |ΔV|/dt, m/s². Default 10 m/s² (1 g): a GPS jump, or a heading
        sample wrong by tens of degrees at speed, exceeds it; a hard turn at 2 m/s and 1 rad/s
        gives 2 m/s². Only checked when a previous valid sample exists.
    c_hat_max : float
        Bound of the disturbance estimate, |ĉ| ≤ c_hat_max, rad/s² (anti-windup by projection:
        see :mod:`sailopt.control.symbolic`). Default 5 rad/s², four times the largest |ĉ|
        (1.35) of the Fig. 6/7 scenarios at 12 m/s of wind on the beam; the yaw disturbance of
        a bigger boat is smaller (rudder authority σ_r v²/J33 scales as 1/length²): ~1 for 12 m.
    """

    k_omega_d: float = 1.0
    k_p: float = 0.5
    k_d: float = 1.5
    k_i_omega: float = 0.3
    lam: float = 10.0
    v_crit: float = 0.5
    eps: float = 0.2
    dt: float = 0.1
    delta_max: float = math.radians(20.0)
    v_min: float = 0.05
    tau_dv: float = 1.0
    tau_blend: float = 5.0
    anti_windup: bool = True
    j33: float = 40.0
    sigma_r: float = 17.02675
    max_speed: float = 10.0
    max_yaw_rate: float = 3.0
    max_accel: float = 10.0
    c_hat_max: float = 5.0

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name == "anti_windup":
                if not isinstance(value, bool):
                    raise ControllerConfigError(f"anti_windup must be true or false, got {file_value(value)}")
                continue
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ControllerConfigError(f"{f.name} must be a number, got {file_value(value)}")
            if math.isnan(value):
                raise ControllerConfigError(f"{f.name} must not be NaN")
            if f.name == "v_crit":
                if value == -math.inf:
                    raise ControllerConfigError(
                        "v_crit = -inf is not allowed; use a large negative value such as -1e3"
                    )
                continue
            if f.name == "tau_blend":
                if not math.isfinite(value) or value < 0.0:
                    raise ControllerConfigError(f"tau_blend must be finite and >= 0, got {value!r}")
                continue
            if not math.isfinite(value) or value <= 0.0:
                raise ControllerConfigError(f"{f.name} must be finite and > 0, got {value!r}")
        if self.eps >= 2.0:
            raise ControllerConfigError(f"eps must lie in (0, 2), got {self.eps!r}")
        if self.delta_max > math.pi / 2:
            raise ControllerConfigError(
                f"delta_max must lie in (0, pi/2] rad, got {self.delta_max!r}"
            )
        if self.v_min >= 1.0:
            raise ControllerConfigError(f"v_min must be < 1 m/s, got {self.v_min!r}")
        if self.max_speed <= self.v_min:
            raise ControllerConfigError(
                f"max_speed ({self.max_speed!r} m/s) must exceed v_min ({self.v_min!r} m/s)"
            )

    def to_vector(self) -> list[float]:
        """Parameter vector of the symbolic/compiled controller, in :data:`GAIN_NAMES` order.

        Returns
        -------
        list of float
            Every gain as a float (``anti_windup`` as 0.0 or 1.0), SI units as the fields.
        """
        return [float(getattr(self, name)) for name in GAIN_NAMES]

    def as_dict(self) -> dict[str, Any]:
        """Field name → value, in :data:`GAIN_NAMES` order.

        Returns
        -------
        dict of str to float or bool
            Every field's value as stored (SI units; ``anti_windup`` a bool).
        """
        return {name: getattr(self, name) for name in GAIN_NAMES}

    @classmethod
    def from_mapping(
        cls, data: Mapping[str, Any], source: str = "gains", base: ControllerGains | None = None
    ) -> ControllerGains:
        """Build gains from a flat mapping; absent keys keep the defaults (or ``base``'s values).

        Parameters
        ----------
        data : mapping of str to value
            Gain name → value (SI units, as the fields); integers are taken as floats, except
            for ``anti_windup``.
        source : str
            Where the mapping came from, prefixed to error messages.
        base : ControllerGains, optional
            Gains whose values fill the absent keys; the dataclass defaults when omitted.

        Returns
        -------
        ControllerGains
            The validated gains.

        Raises
        ------
        ControllerConfigError
            On an unknown key (named in the message) or an invalid value.
        """
        for key in data:
            if key not in GAIN_NAMES:
                raise ControllerConfigError(
                    f"{source}: unknown controller gain {key!r} (known: {', '.join(GAIN_NAMES)})"
                )
        values = dict(data)
        for key, value in values.items():
            if key != "anti_windup" and isinstance(value, int) and not isinstance(value, bool):
                values[key] = float(value)
        try:
            return cls(**(base.as_dict() if base is not None else {}) | values)
        except ControllerConfigError as exc:
            raise ControllerConfigError(f"{source}: {exc}") from None

    @classmethod
    def from_file(
        cls, path: str | os.PathLike[str], base: ControllerGains | None = None
    ) -> ControllerGains:
        """Read gains from a ``.toml`` or ``.json`` file of flat ``name = value`` pairs; absent keys
        keep the defaults (or ``base``'s values).

        Parameters
        ----------
        path : str or os.PathLike
            The gains file; its suffix (``.toml`` or ``.json``) selects the format.
        base : ControllerGains, optional
            Gains whose values fill the absent keys; the dataclass defaults when omitted.

        Returns
        -------
        ControllerGains
            The validated gains.

        Raises
        ------
        ControllerConfigError
            If the file cannot be read or parsed, has an unknown suffix or key, or a value
            is invalid.
        """
        p = Path(path)
        suffix = p.suffix.lower()
        if suffix not in (".toml", ".json"):
            raise ControllerConfigError(
                f"gains file {p}: unknown suffix {p.suffix!r} (use .toml or .json)"
            )
        try:
            text = p.read_text(encoding="utf-8")
        except OSError as exc:
            raise ControllerConfigError(f"cannot read gains file {p}: {exc}") from None
        try:
            data = tomllib.loads(text) if suffix == ".toml" else json.loads(text)
        except (tomllib.TOMLDecodeError, json.JSONDecodeError) as exc:
            raise ControllerConfigError(f"gains file {p}: {exc}") from None
        if not isinstance(data, dict):
            raise ControllerConfigError(f"gains file {p}: expected a table of name = value")
        return cls.from_mapping(data, source=str(p), base=base)

    def to_file(self, path: str | os.PathLike[str]) -> Path:
        """Write all gains to ``path`` (``.toml`` or ``.json``, by suffix); returns the path.

        Parameters
        ----------
        path : str or os.PathLike
            The file to write (overwritten); ``.toml`` or ``.json``.

        Returns
        -------
        pathlib.Path
            ``path`` as a :class:`~pathlib.Path`.

        Raises
        ------
        ControllerConfigError
            On an unknown suffix.
        """
        p = Path(path)
        suffix = p.suffix.lower()
        if suffix == ".json":
            text = json.dumps(self.as_dict(), indent=2) + "\n"
        elif suffix == ".toml":
            lines = ["# sailopt course-controller gains (SI units, see ControllerGains)"]
            for name, value in self.as_dict().items():
                lines.append(f"{name} = {_toml_value(value)}")
            text = "\n".join(lines) + "\n"
        else:
            raise ControllerConfigError(
                f"gains file {p}: unknown suffix {p.suffix!r} (use .toml or .json)"
            )
        p.write_text(text, encoding="utf-8")
        return p


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if math.isinf(value):
        return "inf" if value > 0 else "-inf"
    return repr(float(value))


GAIN_NAMES: tuple[str, ...] = tuple(f.name for f in fields(ControllerGains))
"""Names (and order) of the controller parameter vector ``p``."""
