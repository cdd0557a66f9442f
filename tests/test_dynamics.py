"""The 3-DOF model: rest, symmetry, derivatives, eq. (3), heel, parameter files."""

from __future__ import annotations

import json
import math

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sailopt.dynamics import (
    DATA_PARAMS_PATH,
    PARAM_NAMES,
    BoatParams,
    BoatParamsError,
    derivative,
    dynamics_function,
    evaluate_outputs,
    model_parameters,
)
from sailopt.errors import SailoptError

P = BoatParams()


def test_rest_without_wind_is_exactly_still():
    xdot = derivative(P, [10.0, -3.0, 0.7, 0.0, 0.0, 0.0], [0.2, 0.5], [0.0, 0.0])
    assert np.all(xdot == 0.0)


def test_function_signature():
    f = dynamics_function()
    assert f.name() == "sailboat_dynamics"
    assert f.name_in() == ["x", "u", "p"]
    assert f.size1_in(2) == 2 + len(PARAM_NAMES)


def _mirror(x):
    X, Y, psi, u, v, r = x
    return np.array([X, -Y, -psi, u, -v, -r])


@settings(max_examples=60, deadline=None)
@given(
    st.floats(0.5, 12.0), st.floats(-179.0, 179.0), st.floats(-0.5, 2.5), st.floats(-0.3, 0.3),
    st.floats(-0.3, 0.3), st.floats(-0.5, 0.5), st.floats(0.0, 1.6),
)
def test_mirror_symmetry(tws, twa_deg, v_long, v_lat, omega, rudder, sheet):
    """Wind mirrored across the boat's axis, with rudder and lateral motion negated, mirrors the response."""
    from sailopt.frames import wind_from_twa

    x = np.array([0.0, 0.0, 0.0, v_long, v_lat, omega])
    w = np.array(wind_from_twa(tws, math.radians(twa_deg)))
    w_m = np.array([w[0], -w[1]])
    a = derivative(P, x, [rudder, sheet], w)
    b = derivative(P, _mirror(x), [-rudder, sheet], w_m)
    np.testing.assert_allclose(b, _mirror(a), rtol=1e-9, atol=1e-9)
    oa = evaluate_outputs(P, x, [rudder, sheet], w)
    ob = evaluate_outputs(P, _mirror(x), [-rudder, sheet], w_m)
    assert math.isclose(oa["heel"], -ob["heel"], abs_tol=1e-12)
    assert math.isclose(oa["boom"], -ob["boom"], abs_tol=1e-12)


def test_jacobian_against_central_differences():
    rng = np.random.default_rng(12)
    f = dynamics_function()
    x, u, p = ca.SX.sym("x", 6), ca.SX.sym("u", 2), ca.SX.sym("p", f.size1_in(2))
    jac = ca.Function("jac_xu", [x, u, p], [ca.jacobian(f(x, u, p), ca.vertcat(x, u))])
    for _ in range(20):
        x0 = np.array([rng.uniform(-50, 50), rng.uniform(-50, 50), rng.uniform(-3, 3), rng.uniform(0.2, 2.0),
                       rng.uniform(-0.2, 0.2), rng.uniform(-0.3, 0.3)])
        u0 = np.array([rng.uniform(-0.5, 0.5), rng.uniform(0.05, 1.5)])
        p0 = model_parameters(P, rng.uniform(-6, 6, size=2))
        z0 = np.concatenate([x0, u0])
        J = np.asarray(jac(x0, u0, p0))
        h = 1e-6
        fd = np.empty_like(J)
        for k in range(8):
            zp, zm = z0.copy(), z0.copy()
            zp[k] += h
            zm[k] -= h
            fp = np.asarray(f(zp[:6], zp[6:], p0)).ravel()
            fm = np.asarray(f(zm[:6], zm[6:], p0)).ravel()
            fd[:, k] = (fp - fm) / (2 * h)
        scale = np.maximum(np.abs(J), 1.0)
        assert np.max(np.abs(J - fd) / scale) < 1e-6


def test_jacobian_wrt_boat_parameters_exists():
    f = dynamics_function()
    x, u, p = ca.SX.sym("x", 6), ca.SX.sym("u", 2), ca.SX.sym("p", f.size1_in(2))
    jac = ca.Function("jac_p", [x, u, p], [ca.jacobian(f(x, u, p), p)])
    J = np.asarray(jac([0, 0, 0, 1.0, 0.05, 0.0], [0.05, 0.6], model_parameters(P, [0.0, -4.0])))
    i = 2 + PARAM_NAMES.index("sail_area_m2")
    assert np.all(np.isfinite(J)) and abs(J[3, i]) > 0


@pytest.mark.parametrize("delta_deg", [-10.0, -4.0, 2.0, 6.0, 10.0])
@pytest.mark.parametrize("speed", [0.5, 1.5])
def test_rudder_moment_matches_eq3(delta_deg, speed):
    """No wind (no heel), straight motion: the rudder's yaw moment is -sigma_r |v|^2 sin 2 delta_r."""
    d = math.radians(delta_deg)
    out = evaluate_outputs(P, [0, 0, 0, speed, 1e-4 * speed, 1e-5], [d, 0.0], [0.0, 0.0])
    expected = -P.sigma_r * speed**2 * math.sin(2 * d)
    assert math.isclose(out["rudder_moment"], expected, rel_tol=0.03)
    assert P.sigma_r == pytest.approx(0.5 * 1000.0 * 0.0325 * 0.62 * 1.69)


@pytest.mark.parametrize("speed", [0.5, 1.0, 1.772, 2.2])
def test_surge_resistance_includes_wave_making(speed):
    """Calm water, straight ahead: X = -(lin u + quad u^2 + rho_w/2 S_wet C_wh (Fn/Fn_h)^6 u^2)."""
    out = evaluate_outputs(P, [0, 0, 0, speed, 0, 0], [0.0, 0.0], [0.0, 0.0])
    fn_ratio = speed / (P.hull_speed_froude * math.sqrt(P.gravity_ms2 * P.hull_lwl_m))
    wave = 0.5 * P.rho_water_kgm3 * P.hull_wetted_area_m2 * P.wave_cw_hull_speed * fn_ratio**6 * speed**2
    assert out["hull_force"][0] == pytest.approx(-(P.hull_surge_lin * speed + P.hull_surge_quad * speed**2 + wave))
    flat = evaluate_outputs(P.replace(wave_cw_hull_speed=0.0), [0, 0, 0, speed, 0, 0], [0.0, 0.0], [0.0, 0.0])
    assert flat["hull_force"][0] - out["hull_force"][0] == pytest.approx(wave)
    if speed == 1.772:  # at hull speed: 15 N, 3.5 % of the weight (see the parameter file)
        assert wave == pytest.approx(15.0, rel=0.01)
    assert out["hull_force"][0] == pytest.approx(-evaluate_outputs(P, [0, 0, 0, -speed, 0, 0], [0.0, 0.0],
                                                                   [0.0, 0.0])["hull_force"][0])


def test_rudder_moment_scales_with_cos_heel():
    d = math.radians(5.0)
    x = [0, 0, 0, 1.0, 0.0, 0.0]
    calm = evaluate_outputs(P, x, [d, 0.4], [0.0, 0.0])
    windy = evaluate_outputs(P, x, [d, 0.4], [0.0, -8.0])  # strong westerly on the beam
    assert abs(windy["heel"]) > math.radians(5)
    ratio = windy["rudder_moment"] / calm["rudder_moment"]
    assert ratio == pytest.approx(math.cos(windy["heel"]), rel=1e-9)


def test_boom_goes_to_leeward_and_heel_grows_with_wind():
    x = [0, 0, 0, 0.0, 0.0, 0.0]
    port = evaluate_outputs(P, x, [0.0, 0.8], [0.0, -4.0])  # westerly, heading north: wind over port
    assert port["boom"] == pytest.approx(0.8)  # boom out to starboard (positive)
    assert port["heel"] > 0  # heeled to starboard
    starboard = evaluate_outputs(P, x, [0.0, -0.8], [0.0, 4.0])  # sign of the sheet is ignored
    assert starboard["boom"] == pytest.approx(-0.8)
    heels = [abs(evaluate_outputs(P, x, [0.0, 0.8], [0.0, -s])["heel"]) for s in (2.0, 4.0, 8.0, 16.0)]
    assert np.all(np.diff(heels) > 0)
    assert heels[-1] <= math.radians(P.heel_max_deg) + 1e-12


def test_sail_luffs_when_eased_past_the_wind():
    # Apparent wind 30 deg off the bow, sheet let out to 80 deg: the boom weathervanes at 30 deg.
    w = [-4.0 * math.cos(math.radians(30)), -4.0 * math.sin(math.radians(30))]  # from 30 deg to port
    out = evaluate_outputs(P, [0, 0, 0, 0, 0, 0], [0.0, math.radians(80)], w)
    assert out["boom"] == pytest.approx(math.radians(30), abs=1e-9)


def test_shipped_parameters_equal_defaults():
    assert BoatParams.from_file(DATA_PARAMS_PATH) == BoatParams()
    assert BoatParams.robotic_sailboat() == P


@pytest.mark.parametrize("suffix", [".toml", ".json"])
def test_file_round_trip(tmp_path, suffix):
    p = P.replace(mass_kg=51.5, name="test boat")
    assert BoatParams.from_file(p.to_file(tmp_path / f"b{suffix}")) == p


def test_writing_an_unreadable_suffix_is_refused(tmp_path):
    with pytest.raises(BoatParamsError, match="unknown suffix '.yaml'"):
        P.to_file(tmp_path / "b.yaml")
    assert not any(tmp_path.iterdir())


def test_unknown_key_is_named(tmp_path):
    path = tmp_path / "b.json"
    path.write_text(json.dumps({"mass_kg": 40.0, "sail_aera_m2": 2.0}))
    with pytest.raises(BoatParamsError, match="sail_aera_m2") as info:
        BoatParams.from_file(path)
    assert isinstance(info.value, SailoptError) and isinstance(info.value, ValueError)


def test_malformed_file(tmp_path):
    path = tmp_path / "b.toml"
    path.write_text("mass_kg = = 3\n")
    with pytest.raises(BoatParamsError, match="malformed"):
        BoatParams.from_file(path)
    path.write_text('mass_kg = "heavy"\n')
    with pytest.raises(BoatParamsError, match="mass_kg"):
        BoatParams.from_file(path)


def test_invalid_values_raise():
    with pytest.raises(BoatParamsError, match="mass_kg"):
        BoatParams(mass_kg=-1.0)
    with pytest.raises(BoatParamsError, match="rudder_x_m"):
        BoatParams(rudder_x_m=0.5)
    with pytest.raises(BoatParamsError, match="keel_stall_deg"):
        BoatParams(keel_stall_deg=95.0)
