"""The symbolic course controller against an independent NumPy transcription of the paper.

Saoud et al., ECMR 2015: eqs. (7)–(10) and the smooth switching of §III-C; plus the limits,
the guards, and closed-loop runs on the design model (4), ψ̈ = u + c.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from sailopt.control import (
    DIAGNOSTIC_NAMES,
    INPUT_NAMES,
    MEASUREMENT_NAMES,
    STATE_NAMES,
    CompiledController,
    ControllerGains,
    ControlStatus,
    SymbolicController,
    initial_state,
    step_function,
)
from sailopt.control.symbolic import CHI_MAX, COS_PHI_MIN

COMMON = settings(max_examples=60, deadline=None)


# --------------------------------------------------------------------------- helpers


def nwu_velocity(psi: float, v_long: float, v_lat: float) -> tuple[float, float]:
    """Body (forward, port) velocity -> NWU (north, west)."""
    return (
        v_long * math.cos(psi) - v_lat * math.sin(psi),
        v_long * math.sin(psi) + v_lat * math.cos(psi),
    )


def evaluate(x: dict[str, float], gains: ControllerGains):
    """Evaluate the CasADi step on named inputs: (delta_r, state_next dict, status, diag dict)."""
    vec = [x[n] for n in INPUT_NAMES]
    delta_r, state_next, status, diag = step_function()(vec, gains.to_vector())
    return (
        float(delta_r),
        dict(zip(STATE_NAMES, np.array(state_next).ravel())),
        ControlStatus(int(float(status))),
        dict(zip(DIAGNOSTIC_NAMES, np.array(diag).ravel())),
    )


def inputs_at(psi, omega, v_long, v_lat, dv_long, dv_lat, gamma_r, omega_r, c_hat=0.0, phi=0.0,
              blend=None, dt=None):
    """Inputs whose filter state hands the law exactly (dv_long, dv_lat).

    Without ``blend``: no previous sample (the filter keeps dv; the lagged blend starts at sig).
    With ``blend`` (and the control period ``dt``): a previous sample V − dt V̇, so the filter
    returns dv again and the law uses the carried blend weight ``blend``.
    """
    v_north, v_west = nwu_velocity(psi, v_long, v_lat)
    x = {
        "psi": psi,
        "omega": omega,
        "v_north": v_north,
        "v_west": v_west,
        "phi": phi,
        "gamma_r": gamma_r,
        "omega_r": omega_r,
        "c_hat": c_hat,
        "v_long_prev": 0.0,
        "v_lat_prev": 0.0,
        "dv_long": dv_long,
        "dv_lat": dv_lat,
        "blend": 0.0,
        "have_prev": 0.0,
    }
    if blend is not None:
        x.update(v_long_prev=v_long - dt * dv_long, v_lat_prev=v_lat - dt * dv_lat, blend=blend, have_prev=1.0)
    return x


def set_velocity(x: dict[str, float], v_long: float, v_lat: float) -> None:
    """Give ``x`` the body velocity (v_long, v_lat), the previous sample's too (no acceleration)."""
    x["v_north"], x["v_west"] = nwu_velocity(x["psi"], v_long, v_lat)
    x["v_long_prev"], x["v_lat_prev"] = v_long, v_lat


class Reference:
    """Independent NumPy transcription of §III-B/C (paper's sigmoid form, hand-derived ∂χ).

    ``b`` is the carried blend weight of the lagged blend (``tau_blend > 0``): the law uses
    w = min(b, sig), which rises at (sig − b)/τ and follows sig at once on the way down; with
    ``b=None`` or ``tau_blend = 0`` it is the paper's w = sig.
    """

    def __init__(self, g: ControllerGains) -> None:
        self.g = g

    def speed(self, vl, vt):
        return max(math.hypot(vl, vt), self.g.v_min)

    def sig(self, vl):
        return 1.0 / (1.0 + math.exp(-self.g.lam * (vl - self.g.v_crit)))

    def lagged(self, vl, b):
        """True when the carried weight b (< sig) is what the law uses."""
        return b is not None and self.g.tau_blend > 0 and b <= self.sig(vl)

    def weight(self, vl, b=None):
        return b if self.lagged(vl, b) else self.sig(vl)

    def chi(self, vl, vt, b=None):
        return float(np.clip(vt / self.speed(vl, vt) * self.weight(vl, b), -CHI_MAX, CHI_MAX))

    def chi_dot(self, vl, vt, dvl, dvt, b=None):
        """For |v| > v_min and χ unclipped."""
        g = self.g
        s = math.hypot(vl, vt)
        w = self.weight(vl, b)
        if self.lagged(vl, b):
            dw_dvl, w_dot = 0.0, (self.sig(vl) - b) / g.tau_blend
        else:
            sig = self.sig(vl)
            dw_dvl, w_dot = g.lam * sig * (1.0 - sig), 0.0
        d_vl = -vt * vl / s**3 * w + vt / s * dw_dvl
        d_vt = (1.0 / s - vt**2 / s**3) * w
        return d_vl * dvl + d_vt * dvt + vt / s * w_dot

    def blend_next(self, vl, b=None):
        """Exact step of ḃ = (sig − b)/τ over dt from w, sig held (sig itself for τ = 0)."""
        sig, tau = self.sig(vl), self.g.tau_blend
        return sig if tau == 0 else sig + (self.weight(vl, b) - sig) * math.exp(-self.g.dt / tau)

    def gamma_tilde(self, psi, vl, vt, gamma_r, b=None):
        chi = self.chi(vl, vt, b)
        return psi + math.atan2(chi, math.sqrt(1.0 - chi**2)) - gamma_r

    def omega_gamma(self, vl, vt, dvl, dvt, b=None):
        return self.chi_dot(vl, vt, dvl, dvt, b) / math.sqrt(1.0 - self.chi(vl, vt, b) ** 2)

    def omega_d(self, psi, vl, vt, dvl, dvt, gamma_r, omega_r, b=None):  # eq. (9)
        gt = self.gamma_tilde(psi, vl, vt, gamma_r, b)
        return (
            -self.omega_gamma(vl, vt, dvl, dvt, b)
            + omega_r
            - self.g.k_omega_d * math.sin(gt) / max(1.0 + math.cos(gt), self.g.eps)
        )

    def u(self, omega_d_dot, gt, omega, omega_d, c_hat):  # eq. (7)
        g = self.g
        return omega_d_dot - g.k_p * math.sin(gt) - g.k_d * (omega - omega_d) - c_hat

    def rudder(self, u, speed, phi):  # eq. (10) + delta_max
        g = self.g
        arg = g.j33 * u / (g.sigma_r * speed**2 * max(math.cos(phi), COS_PHI_MIN))
        delta = -0.5 * math.asin(min(max(arg, -1.0), 1.0))
        return min(max(delta, -g.delta_max), g.delta_max), arg


gains_strategy = st.builds(
    ControllerGains,
    k_omega_d=st.floats(0.1, 3.0),
    k_p=st.floats(0.1, 3.0),
    k_d=st.floats(0.1, 3.0),
    k_i_omega=st.floats(0.05, 2.0),
    lam=st.floats(1.0, 20.0),
    v_crit=st.floats(-1.0, 2.0),
    eps=st.floats(0.05, 0.5),
    dt=st.floats(0.01, 0.2),
    delta_max=st.floats(0.2, 1.5),
    v_min=st.floats(0.01, 0.1),
    tau_dv=st.floats(0.05, 2.0),
    tau_blend=st.one_of(st.just(0.0), st.floats(0.2, 10.0)),
    anti_windup=st.booleans(),
    j33=st.floats(1.0, 200.0),
    sigma_r=st.floats(1.0, 200.0),
    max_accel=st.just(1e3),  # the drawn previous velocities are all plausible: the guard has its own tests
)

angle = st.floats(-math.pi, math.pi)


@st.composite
def inputs_strategy(draw):
    psi = draw(angle)
    v_long = draw(st.floats(0.2, 3.0))
    v_lat = draw(st.floats(-0.5, 0.5))
    v_north, v_west = nwu_velocity(psi, v_long, v_lat)
    return {
        "psi": psi,
        "omega": draw(st.floats(-1.0, 1.0)),
        "v_north": v_north,
        "v_west": v_west,
        "phi": draw(st.floats(-0.6, 0.6)),
        "gamma_r": draw(angle),
        "omega_r": draw(st.floats(-0.2, 0.2)),
        "c_hat": draw(st.floats(-0.5, 0.5)),
        "v_long_prev": v_long + draw(st.floats(-0.1, 0.1)),
        "v_lat_prev": v_lat + draw(st.floats(-0.1, 0.1)),
        "dv_long": draw(st.floats(-1.0, 1.0)),
        "dv_lat": draw(st.floats(-1.0, 1.0)),
        "blend": draw(st.floats(0.0, 1.0)),
        "have_prev": draw(st.sampled_from([0.0, 1.0])),
    }


# --------------------------------------------------------------------------- equations


@COMMON
@given(x=inputs_strategy(), g=gains_strategy)
def test_equations_match_numpy_reference(x, g):
    ref = Reference(g)
    delta_r, state_next, status, diag = evaluate(x, g)
    psi = x["psi"]
    vl = x["v_north"] * math.cos(psi) + x["v_west"] * math.sin(psi)
    vt = -x["v_north"] * math.sin(psi) + x["v_west"] * math.cos(psi)

    # Velocity-derivative filter: dv+ = a dv + (1 - a)(V - V_prev)/dt once a sample exists.
    a = math.exp(-g.dt / g.tau_dv)
    if x["have_prev"]:
        dvl = a * x["dv_long"] + (1 - a) * (vl - x["v_long_prev"]) / g.dt
        dvt = a * x["dv_lat"] + (1 - a) * (vt - x["v_lat_prev"]) / g.dt
    else:
        dvl, dvt = x["dv_long"], x["dv_lat"]
    assert diag["dv_long"] == pytest.approx(dvl, rel=1e-10, abs=1e-10)
    assert diag["dv_lat"] == pytest.approx(dvt, rel=1e-10, abs=1e-10)

    # The carried blend weight is used once a previous sample exists; the first one starts at sig.
    b = x["blend"] if x["have_prev"] else ref.sig(vl)
    assert diag["blend"] == pytest.approx(ref.weight(vl, b), rel=1e-12, abs=1e-15)
    assert state_next["blend"] == pytest.approx(ref.blend_next(vl, b), rel=1e-10, abs=1e-15)
    assert diag["chi"] == pytest.approx(ref.chi(vl, vt, b), rel=1e-10, abs=1e-12)
    assert diag["chi_dot"] == pytest.approx(ref.chi_dot(vl, vt, dvl, dvt, b), rel=1e-8, abs=1e-10)
    gt = ref.gamma_tilde(psi, vl, vt, x["gamma_r"], b)
    assert math.cos(diag["gamma_tilde"]) == pytest.approx(math.cos(gt), abs=1e-10)
    assert math.sin(diag["gamma_tilde"]) == pytest.approx(math.sin(gt), abs=1e-10)

    omega_d = ref.omega_d(psi, vl, vt, dvl, dvt, x["gamma_r"], x["omega_r"], b)
    assert diag["omega_d"] == pytest.approx(omega_d, rel=1e-8, abs=1e-10)  # (9)

    u = ref.u(diag["omega_d_dot"], gt, x["omega"], omega_d, x["c_hat"])
    assert diag["u"] == pytest.approx(u, rel=1e-8, abs=1e-10)  # (7)

    delta, arg = ref.rudder(u, ref.speed(vl, vt), x["phi"])
    assert delta_r == pytest.approx(delta, rel=1e-8, abs=1e-10)  # (10)

    dc = g.dt * g.k_i_omega * (x["omega"] - omega_d)  # (8), forward Euler
    lim = math.sin(2 * min(g.delta_max, math.pi / 4))
    frozen = g.anti_windup and ((arg > lim and dc < 0) or (arg < -lim and dc > 0))
    expected_c = x["c_hat"] if frozen else x["c_hat"] + dc
    assert state_next["c_hat"] == pytest.approx(expected_c, rel=1e-8, abs=1e-10)
    assert bool(status & ControlStatus.INTEGRATOR_FROZEN) == frozen
    assert bool(status & ControlStatus.RUDDER_SATURATED) == (abs(arg) > lim)
    assert diag["c_hat"] == x["c_hat"]
    v2 = 1 - math.cos(gt) + (x["omega"] - omega_d) ** 2 / (2 * g.k_p)
    assert diag["lyapunov_v2"] == pytest.approx(v2, rel=1e-8, abs=1e-12)
    assert state_next["have_prev"] == 1.0
    assert (state_next["v_long_prev"], state_next["v_lat_prev"]) == pytest.approx((vl, vt))


def blend_path(ref: Reference, v_long: float, b: float):
    """(b(t), kink distance) of the carried blend weight along V_long(t): b + t (sig − b)/τ
    while it lags (b < sig), constant once w follows sig (b > sig); b is unused for τ = 0."""
    sig = ref.sig(v_long)
    rate = (sig - b) / ref.g.tau_blend if ref.g.tau_blend > 0 and b <= sig else 0.0
    return (lambda t: b + t * rate), abs(sig - b)


@COMMON
@given(
    psi=angle,
    v_long=st.floats(0.2, 3.0),
    v_lat=st.floats(-0.8, 0.8),
    dv_long=st.floats(-1.0, 1.0),
    dv_lat=st.floats(-1.0, 1.0),
    b=st.floats(0.0, 1.0),
    g=gains_strategy,
)
def test_chi_dot_and_omega_gamma_match_finite_differences(psi, v_long, v_lat, dv_long, dv_lat, b, g):
    """χ̇ and ω_γ = d∠γ̄^B/dt (sign!) against central differences along V(t) = V + t V̇ (and the
    lagged blend weight along its own rate)."""
    h = 1e-6
    b_at, kink = blend_path(Reference(g), v_long, b)
    assume(kink > 1e-3)  # the branch (lagging or following sig) is the same over ±h

    def at(t):
        x = inputs_at(psi, 0.0, v_long + t * dv_long, v_lat + t * dv_lat, dv_long, dv_lat, 0.0, 0.0,
                      blend=b_at(t), dt=g.dt)
        return evaluate(x, g)[3]

    d0, dp, dm = at(0.0), at(h), at(-h)
    fd_chi = (dp["chi"] - dm["chi"]) / (2 * h)
    assert d0["chi_dot"] == pytest.approx(fd_chi, rel=1e-5, abs=1e-7)
    # gamma - psi is the angle of gamma_bar^B; gamma_r = 0 keeps it unwrapped.
    fd_angle = (
        math.remainder(dp["gamma"] - psi, 2 * math.pi)
        - math.remainder(dm["gamma"] - psi, 2 * math.pi)
    ) / (2 * h)
    assert d0["omega_gamma"] == pytest.approx(fd_angle, rel=1e-5, abs=1e-7)


@COMMON
@given(
    psi=angle,
    omega=st.floats(-1.0, 1.0),
    v_long=st.floats(0.2, 3.0),
    v_lat=st.floats(-0.5, 0.5),
    dv_long=st.floats(-1.0, 1.0),
    dv_lat=st.floats(-1.0, 1.0),
    gamma_r=angle,
    omega_r=st.floats(-0.3, 0.3),
    b=st.floats(0.0, 1.0),
    g=gains_strategy,
)
def test_omega_d_dot_matches_finite_difference(
    psi, omega, v_long, v_lat, dv_long, dv_lat, gamma_r, omega_r, b, g
):
    """ω̇_d along ψ̇ = ω, γ̇_r = ω_r, V̇ = dv, ḃ = (sig − b)/τ (ω̇_r = V̈ = 0), by central
    differences of ω_d."""
    ref = Reference(g)
    b_at, kink = blend_path(ref, v_long, b)
    assume(kink > 1e-3)
    gt = ref.gamma_tilde(psi, v_long, v_lat, gamma_r, b)
    assume(abs(1 + math.cos(gt) - g.eps) > 1e-3)  # away from the kink of max(., eps)
    h = 1e-5

    def inputs(t):
        return inputs_at(
            psi + t * omega,
            omega,
            v_long + t * dv_long,
            v_lat + t * dv_lat,
            dv_long,
            dv_lat,
            gamma_r + t * omega_r,
            omega_r,
            blend=b_at(t),
            dt=g.dt,
        )

    fd = (evaluate(inputs(h), g)[3]["omega_d"] - evaluate(inputs(-h), g)[3]["omega_d"]) / (2 * h)
    assert evaluate(inputs(0.0), g)[3]["omega_d_dot"] == pytest.approx(fd, rel=1e-5, abs=1e-6)


@given(
    tau=st.floats(0.5, 10.0),
    dt=st.floats(0.02, 0.2),
    v_crit=st.floats(0.3, 1.5),
    lam=st.floats(5.0, 20.0),
)
@settings(max_examples=20, deadline=None)
def test_lagged_blend_rises_with_its_time_constant_and_falls_at_once(tau, dt, v_crit, lam):
    """From rest: b = sig at the first sample, then 1 − e^(−t/τ) towards sig(V) at a speed well
    above V_crit (exact discretisation); a drop below V_crit returns heading control at once."""
    # Speed steps of 2 m/s within one period: far beyond the guard's 1 g, which is not tested here.
    g = ControllerGains(dt=dt, tau_blend=tau, v_crit=v_crit, lam=lam, max_accel=1e3)
    ref = Reference(g)
    fast, slow = v_crit + 1.5, max(v_crit - 0.5, 0.1)

    def step(v_long, state):
        x = {"psi": 0.0, "omega": 0.0, "v_north": v_long, "v_west": 0.2, "phi": 0.0, "gamma_r": 0.0, "omega_r": 0.0}
        _, state_next, _, diag = evaluate(x | dict(zip(STATE_NAMES, state)), g)
        return [state_next[n] for n in STATE_NAMES], diag

    state, diag = step(0.0, initial_state())
    assert diag["blend"] == pytest.approx(ref.sig(0.0), rel=1e-12)
    b0 = diag["blend"]
    n = math.ceil(2 * tau / dt)
    for k in range(1, n + 1):
        state, diag = step(fast, state)
        expected = ref.sig(fast) + (b0 - ref.sig(fast)) * math.exp(-(k - 1) * dt / tau)
        assert diag["blend"] == pytest.approx(expected, rel=1e-9)
    state, diag = step(slow, state)
    assert diag["blend"] == pytest.approx(ref.sig(slow), rel=1e-12)
    assert diag["chi"] == pytest.approx(0.2 / math.hypot(slow, 0.2) * ref.sig(slow), rel=1e-9)


# --------------------------------------------------------------------------- limits


@COMMON
@given(x=inputs_strategy(), v_long=st.floats(-3.0, 3.0), v_lat=st.floats(-3.0, 3.0))
def test_heading_limit_gamma_is_psi(x, v_long, v_lat):
    g = ControllerGains(v_crit=math.inf)
    set_velocity(x, v_long, v_lat)
    _, state_next, status, diag = evaluate(x, g)
    assert diag["chi"] == 0.0 and diag["chi_dot"] == 0.0 and diag["omega_gamma"] == 0.0
    assert math.remainder(diag["gamma"] - x["psi"], 2 * math.pi) == pytest.approx(0, abs=1e-12)
    assert not status & ControlStatus.INVALID_INPUT
    assert all(math.isfinite(v) for v in [*diag.values(), *state_next.values()])


@COMMON
@given(x=inputs_strategy(), v_long=st.floats(0.05, 3.0), v_lat=st.floats(-3.0, 3.0))
def test_course_limit_gamma_is_nwu_course(x, v_long, v_lat):
    assume(math.hypot(v_long, v_lat) > 0.1 and abs(v_lat) / math.hypot(v_long, v_lat) < 0.999)
    g = ControllerGains(v_crit=-1e3, tau_blend=0.0)  # the paper's instantaneous blend
    set_velocity(x, v_long, v_lat)
    diag = evaluate(x, g)[3]
    course = math.atan2(x["v_west"], x["v_north"])
    assert math.remainder(diag["gamma"] - course, 2 * math.pi) == pytest.approx(0, abs=1e-9)


@COMMON
@given(
    x=inputs_strategy(),
    g=gains_strategy,
    v_north=st.floats(-5, 5),
    v_west=st.floats(-5, 5),
)
def test_chi_stays_in_unit_interval(x, g, v_north, v_west):
    psi = x["psi"]
    set_velocity(x, v_north * math.cos(psi) + v_west * math.sin(psi), -v_north * math.sin(psi) + v_west * math.cos(psi))
    delta_r, _, status, diag = evaluate(x, g)
    assert not status & ControlStatus.INVALID_INPUT
    assert -1.0 <= diag["chi"] <= 1.0
    assert abs(delta_r) <= g.delta_max
    assert all(math.isfinite(v) for v in diag.values())


# --------------------------------------------------------------------------- guards


def _nominal_inputs() -> dict[str, float]:
    return inputs_at(0.3, 0.1, 1.2, 0.1, 0.0, 0.0, 0.5, 0.0, c_hat=0.05, phi=0.1)


@pytest.mark.parametrize("v_crit", [0.5, -1e3, math.inf])
def test_zero_speed_is_finite_and_flagged(v_crit):
    x = _nominal_inputs()
    x["v_north"] = x["v_west"] = 0.0
    x.update(have_prev=1.0, v_long_prev=0.0, v_lat_prev=0.0)
    g = ControllerGains(v_crit=v_crit)
    delta_r, state_next, status, diag = evaluate(x, g)
    assert status & ControlStatus.LOW_SPEED
    assert not status & ControlStatus.INVALID_INPUT
    assert diag["chi"] == 0.0  # heading fallback
    assert math.remainder(diag["gamma"] - x["psi"], 2 * math.pi) == pytest.approx(0, abs=1e-12)
    assert all(math.isfinite(v) for v in [delta_r, *diag.values(), *state_next.values()])
    assert abs(delta_r) <= g.delta_max


@pytest.mark.parametrize("name", INPUT_NAMES)
@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_input_gives_safe_output(name, bad):
    x = _nominal_inputs()
    x[name] = bad
    delta_r, state_next, status, diag = evaluate(x, ControllerGains())
    assert status == ControlStatus.INVALID_INPUT
    assert delta_r == 0.0
    assert all(v == 0.0 for v in diag.values())
    assert all(math.isfinite(v) for v in state_next.values())
    assert state_next["have_prev"] == 0.0
    if name != "c_hat":
        assert state_next["c_hat"] == x["c_hat"]  # integral state unchanged
    else:
        assert state_next["c_hat"] == 0.0  # a corrupted estimate restarts from eq. (8)'s 0


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_chi_at_plus_minus_one_is_clipped(sign):
    """Pure course control, moving exactly sideways: χ = ±1 before the clip."""
    x = inputs_at(0.2, 0.0, 0.0, sign * 1.5, 0.3, -0.2, 0.0, 0.0)
    delta_r, state_next, status, diag = evaluate(x, ControllerGains(v_crit=-1e3))
    assert status & ControlStatus.CHI_CLIPPED
    assert abs(diag["chi"]) == pytest.approx(CHI_MAX)
    assert all(math.isfinite(v) for v in [delta_r, *diag.values(), *state_next.values()])


def test_heel_guard_and_eps_flag():
    x = _nominal_inputs()
    x["phi"] = math.pi / 2
    delta_r, _, status, _ = evaluate(x, ControllerGains())
    assert status & ControlStatus.HEEL_LIMITED and math.isfinite(delta_r)
    x = _nominal_inputs()
    x["gamma_r"] = x["psi"] + math.pi - 0.05  # |γ̃| near π: 1 + cos γ̃ < ε
    _, _, status, diag = evaluate(x, ControllerGains())
    assert status & ControlStatus.EPS_SATURATED and math.isfinite(diag["omega_d"])


def test_symbolic_controller_recovers_after_invalid_sample():
    ctrl = SymbolicController()
    m = {n: 0.0 for n in MEASUREMENT_NAMES} | {"v_north": 1.0}
    ctrl.step(m)
    before = ctrl.state
    _, status, _ = ctrl.step(m | {"omega": math.nan})
    assert status == ControlStatus.INVALID_INPUT
    assert ctrl.state[0] == before[0] and ctrl.state[-1] == 0.0
    _, status, diag = ctrl.step(m)
    assert status == ControlStatus.OK and diag["dv_long"] == 0.0
    ctrl.reset()
    np.testing.assert_array_equal(ctrl.state, initial_state())


# --------------------------------------------------------------------------- closed loop


def simulate_design_model(
    ctrl: CompiledController,
    c: float,
    velocity,
    t_end: float,
    psi0: float,
    gamma_r: float = 0.0,
    substeps: int = 4,
):
    """ψ̈ = u + c, δ_r -> u by eq. (3)/(10) inverted, zero-order hold, RK4 sub-steps.

    ``velocity(t) -> (V_long, V_lat)`` is prescribed in the body frame.
    Returns per-step arrays of (t, gamma_tilde, c_hat, V, status).
    """
    g = ctrl.gains
    psi, omega = psi0, 0.0
    out = []
    n = round(t_end / g.dt)
    for k in range(n):
        t = k * g.dt
        vl, vt = velocity(t)
        vn, vw = nwu_velocity(psi, vl, vt)
        delta_r, status, diag = ctrl.step(
            {"psi": psi, "omega": omega, "v_north": vn, "v_west": vw, "phi": 0.0, "gamma_r": gamma_r, "omega_r": 0.0}
        )
        v_true = diag["lyapunov_v2"] + (c - diag["c_hat"]) ** 2 / (2 * g.k_p * g.k_i_omega)
        out.append((t, diag["gamma_tilde"], diag["c_hat"], v_true, int(status)))

        def f(tau, y, delta_r=delta_r):
            vl_, vt_ = velocity(tau)
            u = -g.sigma_r * (vl_**2 + vt_**2) * math.sin(2 * delta_r) / g.j33
            return np.array([y[1], u + c])

        y, h = np.array([psi, omega]), g.dt / substeps
        for i in range(substeps):
            tau = t + i * h
            k1 = f(tau, y)
            k2 = f(tau + h / 2, y + h / 2 * k1)
            k3 = f(tau + h / 2, y + h / 2 * k2)
            k4 = f(tau + h, y + h * k3)
            y = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        psi, omega = float(y[0]), float(y[1])
    return np.array(out)


# (gain overrides, initial heading error small enough for the rudder not to saturate)
CLOSED_LOOP_GAINS = [
    ({}, 0.8),
    ({"k_omega_d": 0.6, "k_p": 0.3, "k_d": 1.2, "k_i_omega": 0.2}, 1.2),
    ({"k_omega_d": 2.0, "k_p": 1.5, "k_d": 3.0, "k_i_omega": 1.0, "sigma_r": 30.0}, 0.5),
]


@pytest.mark.parametrize("c_hat_max", [5.0, 0.16])
@pytest.mark.parametrize("mode", ["course", "heading", "switching"])
@pytest.mark.parametrize(("overrides", "psi0"), CLOSED_LOOP_GAINS)
def test_closed_loop_design_model_converges_with_decreasing_lyapunov(
    library, mode, overrides, psi0, c_hat_max
):
    """Also with the ĉ bound just above the true c = 0.15: the projection keeps V̇ <= 0."""
    v_crit = {"course": -1e3, "heading": math.inf, "switching": 0.5}[mode]
    # A 35° rudder: psi0 was chosen to stay below saturation with it, as the paper's argument needs.
    g = ControllerGains(dt=0.02, v_crit=v_crit, c_hat_max=c_hat_max, delta_max=math.radians(35.0), **overrides)
    ctrl = CompiledController(g, library=library)
    c = 0.15
    # Constant body velocity with 6 deg of leeway: ω_γ = 0, so the paper's V̇ <= 0 applies.
    trace = simulate_design_model(ctrl, c, lambda t: (2.0, 0.21), t_end=80.0, psi0=psi0)
    _, gt, c_hat, v, status = trace.T
    assert not np.any(status.astype(int) & int(ControlStatus.RUDDER_SATURATED))
    assert abs(gt[-1]) < 1e-3
    assert abs(c_hat[-1] - c) < 2e-3
    # Non-increasing (the sampled law keeps the continuous-time property at these dt).
    assert np.all(np.diff(v) <= 1e-12 * v[0])
    assert v[-1] < 1e-4 * v[0]


def test_disturbance_beyond_the_bound_pins_c_hat_there(library):
    """c = 0.3 rad/s² with |ĉ| <= 0.16: ĉ rests on its bound, flagged, and the heading error
    settles where the proportional terms make up the rest of the disturbance."""
    g = ControllerGains(dt=0.02, v_crit=math.inf, c_hat_max=0.16)
    trace = simulate_design_model(CompiledController(g, library=library), 0.3, lambda t: (2.0, 0.0), t_end=120.0,
                                  psi0=0.3)
    _, gt, c_hat, _, status = trace.T
    assert np.all(np.abs(c_hat) <= 0.16)
    assert c_hat[-1] == 0.16 and int(status[-1]) & int(ControlStatus.C_HAT_LIMITED)
    # At rest (ω = 0, ω̇_d = 0): u = −c, ω_d = −K_ωd sin γ̃/(1 + cos γ̃), and (7) gives
    # c − ĉ = K_p sin γ̃ − K_d ω_d.
    s_, c_ = math.sin(gt[-1]), math.cos(gt[-1])
    assert g.k_p * s_ + g.k_d * g.k_omega_d * s_ / (1 + c_) == pytest.approx(0.3 - 0.16, rel=1e-3)


@pytest.mark.parametrize("tau_blend", [0.0, 5.0])
def test_closed_loop_through_the_switch_while_accelerating(library, tau_blend):
    """The boat accelerates through V_crit: heading first, then course; γ̃ -> 0, ĉ -> c."""
    g = ControllerGains(dt=0.05, tau_blend=tau_blend)
    ctrl = CompiledController(g, library=library)

    def velocity(t):
        speed = 0.2 + 1.8 * (1 - math.exp(-t / 8.0))
        return speed * math.cos(0.12), speed * math.sin(0.12)

    trace = simulate_design_model(ctrl, 0.05, velocity, t_end=120.0, psi0=0.6)
    _, gt, c_hat, _, _ = trace.T
    assert abs(gt[-1]) < 2e-3
    assert abs(c_hat[-1] - 0.05) < 5e-3


@pytest.mark.parametrize("tau_blend", [0.0, 5.0])
def test_switching_transient_is_compensated_by_omega_gamma(library, tau_blend):
    """With exact V̇ (fed through the state) and V̈ = 0, the feed-forward −ω_γ of eq. (9)
    cancels the rotation of γ̄^B while the blend sweeps 0.3 rad from heading to course: γ̃
    stays ~0, with the paper's blend and with the lagged one (whose weight is carried).
    (With the paper's printed sign of ω_γ the excursion is ~0.1 rad.)"""
    g = ControllerGains(dt=0.02, sigma_r=2000.0, tau_blend=tau_blend)  # ample rudder: no saturation
    ctrl = CompiledController(g, library=library)
    leeway, c, accel = 0.3, 0.05, 0.05
    speed0 = 0.2
    blend = 1 / (1 + math.exp(-g.lam * (speed0 * math.cos(leeway) - g.v_crit)))  # sig at the start
    psi, omega, c_hat = -math.asin(math.sin(leeway) * blend), 0.0, c  # on the reference, ĉ converged
    a_long, a_lat = accel * math.cos(leeway), accel * math.sin(leeway)
    worst = 0.0
    for k in range(int((40.0 + 8.0 * tau_blend) / g.dt)):
        t = k * g.dt
        speed = speed0 + accel * t
        v_long, v_lat = speed * math.cos(leeway), speed * math.sin(leeway)
        vn, vw = nwu_velocity(psi, v_long, v_lat)
        # A previous sample dt V̇ behind: the filter hands the law V̇ exactly.
        ctrl.state = [c_hat, v_long - g.dt * a_long, v_lat - g.dt * a_lat, a_long, a_lat, blend, 1.0]
        delta_r, status, diag = ctrl.step(
            {"psi": psi, "omega": omega, "v_north": vn, "v_west": vw, "phi": 0.0, "gamma_r": 0.0, "omega_r": 0.0}
        )
        assert not status & ControlStatus.RUDDER_SATURATED
        c_hat, blend = ctrl.state[0], ctrl.state[STATE_NAMES.index("blend")]
        worst = max(worst, abs(diag["gamma_tilde"]))

        def f(tau, y, delta_r=delta_r):
            s = speed0 + accel * tau
            return np.array([y[1], -g.sigma_r * s**2 * math.sin(2 * delta_r) / g.j33 + c])

        y, h = np.array([psi, omega]), g.dt / 4
        for i in range(4):
            tau = t + i * h
            k1 = f(tau, y)
            k2 = f(tau + h / 2, y + h / 2 * k1)
            k3 = f(tau + h / 2, y + h / 2 * k2)
            k4 = f(tau + h, y + h * k3)
            y = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        psi, omega = float(y[0]), float(y[1])
    assert diag["chi"] == pytest.approx(math.sin(leeway), rel=1e-3)  # ended in course mode
    assert worst < 5e-3
    assert abs(diag["gamma_tilde"]) < 1e-5
