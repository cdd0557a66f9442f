"""The course controller's measurement guard: plausibility limits, wrapped angles, bounded ĉ.

Checked against an independent transcription of the limits, on fuzzed measurement streams
that mix sane values with extreme finite ones and NaN/inf (the generated C against the CasADi
Function on the same streams), and in the closed loop: after one bad sample the rudder is back
on a clean run's within seconds.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from sailopt.closed_loop import run_scenario
from sailopt.control import (
    DIAGNOSTIC_NAMES,
    MEASUREMENT_NAMES,
    CompiledController,
    ControllerGains,
    ControlStatus,
    SymbolicController,
)
from sailopt.control.symbolic import ANGLE_LIMIT, HEEL_LIMIT
from sailopt.sim.sensors import BAD_SAMPLES

GAINS = ControllerGains()
EXTREMES = [math.nan, math.inf, -math.inf, 1e300, -1e300, 1e17, -1e15, 1e6 * (1 + 1e-6), 100.0, -100.0]


def component(sane: st.SearchStrategy[float]) -> st.SearchStrategy[float]:
    """Mostly sane values, sometimes extreme finite ones, NaN or inf."""
    return st.one_of(sane, sane, sane, st.sampled_from(EXTREMES), st.floats(allow_nan=True, allow_infinity=True))


SANE = {
    "psi": st.floats(-4.0, 4.0),
    "omega": st.floats(-1.0, 1.0),
    "v_north": st.floats(-2.0, 2.0),
    "v_west": st.floats(-2.0, 2.0),
    "phi": st.floats(-0.8, 0.8),
    "gamma_r": st.floats(-4.0, 4.0),
    "omega_r": st.floats(-0.2, 0.2),
}
fuzzed = st.fixed_dictionaries({name: component(SANE[name]) for name in MEASUREMENT_NAMES})
sane = st.fixed_dictionaries(SANE)
previous_state = st.tuples(
    st.floats(-1.0, 1.0), st.floats(-2.0, 2.0), st.floats(-2.0, 2.0), st.floats(-1.0, 1.0), st.floats(-1.0, 1.0),
    st.floats(0.0, 1.0), st.sampled_from([0.0, 1.0]),
).map(list)


def wrap(angle: float) -> float:
    return math.atan2(math.sin(angle), math.cos(angle))


def plausible(m: dict[str, float], state: list[float], g: ControllerGains) -> bool:
    """Independent transcription of the guard (module docstring of sailopt.control.symbolic)."""
    if not all(math.isfinite(m[n]) for n in MEASUREMENT_NAMES):
        return False
    psi = wrap(m["psi"])
    v_long = m["v_north"] * math.cos(psi) + m["v_west"] * math.sin(psi)
    v_lat = -m["v_north"] * math.sin(psi) + m["v_west"] * math.cos(psi)
    accel_ok = state[-1] < 0.5 or math.hypot(v_long - state[1], v_lat - state[2]) <= g.max_accel * g.dt
    return (
        abs(m["psi"]) <= ANGLE_LIMIT
        and abs(m["gamma_r"]) <= ANGLE_LIMIT
        and abs(wrap(m["phi"])) <= HEEL_LIMIT
        and math.hypot(m["v_north"], m["v_west"]) <= g.max_speed
        and abs(m["omega"]) <= g.max_yaw_rate
        and abs(m["omega_r"]) <= g.max_yaw_rate
        and accel_ok
    )


def near_a_limit(m: dict[str, float], state: list[float], g: ControllerGains) -> bool:
    """Within 1e-9 (relative) of a limit, where the two transcriptions may round differently."""
    def close(value: float, limit: float) -> bool:
        return math.isfinite(value) and abs(abs(value) - limit) <= 1e-9 * limit

    if not all(math.isfinite(m[n]) for n in MEASUREMENT_NAMES):
        return False
    psi = wrap(m["psi"])
    v_long = m["v_north"] * math.cos(psi) + m["v_west"] * math.sin(psi)
    v_lat = -m["v_north"] * math.sin(psi) + m["v_west"] * math.cos(psi)
    return (
        close(math.hypot(m["v_north"], m["v_west"]), g.max_speed)
        or close(wrap(m["phi"]), HEEL_LIMIT)
        or (state[-1] > 0.5 and close(math.hypot(v_long - state[1], v_lat - state[2]), g.max_accel * g.dt))
    )


@settings(max_examples=400, deadline=None)
@given(m=fuzzed, state=previous_state)
def test_guard_rejects_exactly_the_implausible_samples(m, state):
    ctrl = SymbolicController()
    ctrl.state = state
    delta_r, status, diag = ctrl.step(m)
    if near_a_limit(m, state, GAINS):
        return
    if plausible(m, state, GAINS):
        assert not status & (ControlStatus.INVALID_INPUT | ControlStatus.OUTPUT_INVALID)
        assert abs(delta_r) <= GAINS.delta_max
        assert all(math.isfinite(v) for v in diag.values())
        assert ctrl.state[-1] == 1.0
    else:
        assert status == ControlStatus.INVALID_INPUT
        assert delta_r == 0.0 and all(v == 0.0 for v in diag.values())
        held = ctrl.state
        np.testing.assert_array_equal(held[:-1], state[:-1])  # ĉ, filter memory and blend kept
        assert held[-1] == 0.0  # the next valid sample restarts the finite difference


@pytest.mark.parametrize(
    ("name", "outside", "inside"),
    [("v_north", 1e15, 9.99), ("v_north", 10.01, -9.99), ("omega", 3.01, 2.99), ("omega_r", -3.01, -2.99),
     ("psi", 1e17, 9e5), ("gamma_r", -2e6, -9e5), ("phi", 1.58, 1.56), ("phi", math.pi, -1.5)],
)
def test_each_limit_of_the_default_gains(name, outside, inside):
    """Just beyond each documented default limit: rejected; just inside it: accepted."""
    m = {"psi": 0.0, "omega": 0.0, "v_north": 1.0, "v_west": 0.0, "phi": 0.0, "gamma_r": 0.0, "omega_r": 0.0}
    assert SymbolicController().step(m | {name: outside})[1] == ControlStatus.INVALID_INPUT
    assert not SymbolicController().step(m | {name: inside})[1] & ControlStatus.INVALID_INPUT


def test_a_velocity_jump_is_rejected_once_then_accepted():
    """One GPS jump of 3 m/s in a period (30 m/s² > 1 g): rejected; the next sample restarts the filter."""
    ctrl = SymbolicController()
    m = {"psi": 0.0, "omega": 0.0, "v_north": 1.0, "v_west": 0.0, "phi": 0.0, "gamma_r": 0.1, "omega_r": 0.0}
    ctrl.step(m)
    assert ctrl.step(m | {"v_north": 4.0})[1] == ControlStatus.INVALID_INPUT
    _, status, diag = ctrl.step(m | {"v_north": 4.0})  # it persists: a real change, taken
    assert not status & ControlStatus.INVALID_INPUT and diag["dv_long"] == 0.0


@settings(max_examples=100, deadline=None)
@given(m=sane, name=st.sampled_from(["psi", "gamma_r", "phi"]), turns=st.integers(-10_000, 10_000))
@example(m={"psi": 2.0, "omega": 0.0, "v_north": 0.0, "v_west": 0.05, "phi": 0.0, "gamma_r": 0.0, "omega_r": 0.0},
         name="psi", turns=1)  # |v| = v_min exactly: LOW_SPEED flipped on the body-frame rounding (CI)
def test_angles_are_wrapped_before_use(m, name, turns):
    a, b = SymbolicController(), SymbolicController()
    da, sa, diag_a = a.step(m)
    db, sb, diag_b = b.step(m | {name: m[name] + turns * 2 * math.pi})
    assert sa == sb
    assert db == pytest.approx(da, abs=1e-8)
    for key in DIAGNOSTIC_NAMES:
        assert diag_b[key] == pytest.approx(diag_a[key], abs=1e-7), key


@pytest.mark.parametrize("c_hat", [4.99, 5.0, 7.0, -1e9])
def test_c_hat_stays_within_its_bound(c_hat):
    """A large yaw-rate error pushes ĉ against its bound (the rudder's anti-windup off: it would
    freeze ĉ first, the rudder being saturated); an estimate beyond it is used clipped."""
    ctrl = SymbolicController(ControllerGains(anti_windup=False))
    ctrl.state = [c_hat, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0]
    m = {"psi": 0.0, "omega": 2.9 * math.copysign(1.0, c_hat), "v_north": 1.0, "v_west": 0.0, "phi": 0.0,
         "gamma_r": 0.0, "omega_r": 0.0}
    for _ in range(50):
        _, status, diag = ctrl.step(m)
        assert abs(diag["c_hat"]) <= GAINS.c_hat_max and abs(ctrl.state[0]) <= GAINS.c_hat_max
    assert ctrl.state[0] == math.copysign(GAINS.c_hat_max, c_hat)
    assert status & ControlStatus.C_HAT_LIMITED


@settings(max_examples=25, deadline=None)
@given(stream=st.lists(fuzzed, min_size=1, max_size=300), c_hat_max=st.sampled_from([5.0, 0.05]))
def test_fuzzed_streams_stay_safe_and_c_matches_python(library, stream, c_hat_max):
    """Invariants over streams (finite, within ±δ_max and ±c_hat_max, flagged as the reference
    says), and the generated C equal to the CasADi Function at every step."""
    g = ControllerGains(c_hat_max=c_hat_max)
    c, s = CompiledController(g, library=library), SymbolicController(g)
    for m in stream:
        before = s.state.tolist()
        expected_valid = plausible(m, before, g)
        out_c, out_s = c.step(m), s.step(m)
        assert out_c[1] == out_s[1]
        assert out_c[0] == pytest.approx(out_s[0], rel=1e-12, abs=1e-12)
        assert out_c[2] == pytest.approx(out_s[2], rel=1e-12, abs=1e-12)
        np.testing.assert_allclose(c.state, s.state, rtol=1e-12, atol=1e-12)
        delta_r, status, diag = out_s
        assert math.isfinite(delta_r) and abs(delta_r) <= g.delta_max
        assert all(math.isfinite(v) for v in [*diag.values(), *s.state])
        assert abs(s.state[0]) <= g.c_hat_max
        assert not status & ControlStatus.OUTPUT_INVALID
        if not near_a_limit(m, before, g):
            assert bool(status & ControlStatus.INVALID_INPUT) == (not expected_valid)


# --------------------------------------------------------------------------- closed loop

def rudder_recovery_s(clean, faulty, fault_at_s: float, tol_rad: float = math.radians(1.0)) -> float:
    """Seconds from the fault to the last control period the two rudders differ by more than ``tol_rad``."""
    t = clean.dataset["control_time"].values
    a, b = clean.dataset["log_delta_r"].values, faulty.dataset["log_delta_r"].values
    n = min(a.size, b.size)
    off = np.flatnonzero(np.abs(a[:n] - b[:n]) > tol_rad)
    return 0.0 if off.size == 0 else float(t[off[-1]] - fault_at_s)


@pytest.fixture(scope="module")
def clean_fig7():
    return run_scenario("fig7", "switching", distance_m=300.0).runs["switching"]


FAULT_AT_S = 20.0


@pytest.mark.parametrize("kind", list(BAD_SAMPLES))
def test_one_bad_sample_is_forgotten_within_seconds(clean_fig7, kind):
    """Fig. 7's switching controller (velocity noise), one bad sample at t = 20 s: the rudder is
    back within 1° of the clean run's within 3 s, and the boat reaches the waypoint as cleanly."""
    faulty = run_scenario("fig7", "switching", distance_m=300.0,
                          sensor_faults={FAULT_AT_S: BAD_SAMPLES[kind]}).runs["switching"]
    assert rudder_recovery_s(clean_fig7, faulty, FAULT_AT_S) <= 3.0
    assert faulty.reached and clean_fig7.reached
    assert faulty.max_crosstrack_m <= clean_fig7.max_crosstrack_m + 1.0
    assert faulty.duration_s == pytest.approx(clean_fig7.duration_s, abs=1.0)
    if kind not in ("heading 3 rad", "gyro 2.9 rad/s (plausible)"):  # those two may pass as plausible
        assert faulty.invalid_samples == 1
    assert clean_fig7.invalid_samples == clean_fig7.planner_holds == 0
