"""Simulator: rest, RK4 order, energy, the Fig. 6 leeway check, sensors, forecast winds, plots."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sailopt.dynamics import BoatParams
from sailopt.sail_trim import OptimalSailTrim, ardupilot_trim, jaulin_trim, piecewise_linear_trim
from sailopt.sim import (
    ForecastWind,
    HeadingHoldController,
    Measurement,
    SensorNoise,
    Sensors,
    Simulator,
    UniformWind,
    steady_state,
)
from sailopt.weather.windfield import WindField

P = BoatParams()


class Constant:
    """Holds the inputs fixed."""

    def __init__(self, rudder: float, sheet: float | None) -> None:
        self.rudder, self.sheet = rudder, sheet

    def step(self, t_s: float, measurement: Measurement) -> tuple[float, float | None]:
        return self.rudder, self.sheet


def test_rest_without_wind_stays_put():
    sim = Simulator(P, UniformWind(0.0, 0.0), Constant(0.2, 0.5))
    ds = sim.run([5.0, -2.0, 0.3, 0, 0, 0], 60.0)
    assert ds.sizes["time"] == 1201
    for key in ("x", "y", "psi", "v_long", "v_lat", "omega"):
        assert np.all(ds[key].values == ds[key].values[0])


def _end_state(dt):
    # Bearing away slowly from a close reach: smooth (sail drawing on one side, no kink).
    sim = Simulator(P, UniformWind(4.0, 60.0), Constant(math.radians(-3.0), math.radians(30.0)), dt_s=dt,
                    control_period_s=0.05)
    ds = sim.run([0, 0, 0, 0.3, 0.0, 0.0], 15.0)
    awa = np.degrees(ds["awa"].values)
    assert np.all((awa > 40) & (awa < 170))
    return np.array([ds[k].values[-1] for k in ("x", "y", "psi", "v_long", "v_lat", "omega")])


def test_rk4_fourth_order():
    ref = _end_state(0.05 / 16)
    e1 = np.linalg.norm(_end_state(0.05) - ref)
    e2 = np.linalg.norm(_end_state(0.025) - ref)
    assert e1 < 1e-3
    assert 10.0 < e1 / e2 < 24.0  # 2^4 = 16


def test_compiled_step_equals_casadi():
    ctl = HeadingHoldController(0.3, ki=0.1)
    a = Simulator(P, UniformWind(5.0, 250.0), ctl, compiled=True).run([0, 0, 0, 0.5, 0, 0], 30.0)
    ctl = HeadingHoldController(0.3, ki=0.1)
    b = Simulator(P, UniformWind(5.0, 250.0), ctl, compiled=False).run([0, 0, 0, 0.5, 0, 0], 30.0)
    for key in ("x", "y", "psi", "v_long", "heel", "awa"):
        np.testing.assert_allclose(a[key].values, b[key].values, rtol=1e-9, atol=1e-9)


def test_falls_back_to_casadi_without_a_compiler(tmp_path, monkeypatch, caplog):
    from sailopt.sim import simulator

    monkeypatch.setenv("SAILOPT_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setenv("CC", str(tmp_path / "no-such-compiler"))
    simulator._stepper.cache_clear()
    try:
        with caplog.at_level("WARNING", logger="sailopt.sim.simulator"):
            ds = Simulator(P, UniformWind(4.0, 270.0), HeadingHoldController(0.0)).run([0, 0, 0, 0.5, 0, 0], 2.0)
    finally:
        simulator._stepper.cache_clear()
    assert "using CasADi's evaluator" in caplog.text and "no-such-compiler" in caplog.text
    ref = Simulator(P, UniformWind(4.0, 270.0), HeadingHoldController(0.0), compiled=False).run([0, 0, 0, 0.5, 0, 0],
                                                                                             2.0)
    np.testing.assert_array_equal(ds["x"].values, ref["x"].values)
    assert not any((tmp_path / "cache").iterdir())


def test_compiled_step_uses_the_shared_build_cache(tmp_path, monkeypatch):
    from sailopt.sim import simulator

    monkeypatch.setenv("SAILOPT_CACHE_DIR", str(tmp_path / "cache"))
    simulator._stepper.cache_clear()
    try:
        step = simulator._stepper(0.05, 2, True)
    finally:
        simulator._stepper.cache_clear()
    assert isinstance(step, simulator._CompiledStep)
    (built,) = (tmp_path / "cache").iterdir()
    assert built.name.startswith("sailopt_rk4-") and (built / "libsailopt_rk4.so").is_file()


def test_calm_water_only_dissipates_energy():
    ds = Simulator(P, UniformWind(0.0, 0.0), Constant(math.radians(20), 0.0)).run([0, 0, 0, 1.5, 0.2, 0.1], 40.0)
    ke = 0.5 * ((P.mass_kg + P.added_mass_surge_kg) * ds["v_long"] ** 2
                + (P.mass_kg + P.added_mass_sway_kg) * ds["v_lat"] ** 2 + P.j33 * ds["omega"] ** 2).values
    assert np.all(np.diff(ke) <= 1e-12)
    assert ke[-1] < 0.2 * ke[0]
    # The rudder turns the boat clockwise (delta_r > 0 -> omega < 0), eq. (3).
    assert ds["omega"].values[100] < 0


@pytest.mark.parametrize("twa", [60.0, 90.0])
def test_fig6_heading_hold_shows_steady_leeway(twa):
    """Heading hold on a straight leg: course differs from heading by the steady leeway."""
    steady = steady_state(P, 4.0, twa)
    wind = UniformWind.at_twa(4.0, twa, heading_deg=0.0)  # heading north
    ctl = HeadingHoldController(0.0, ki=0.3, sail=math.radians(steady.sail_deg))
    ds = Simulator(P, wind, ctl).run([0, 0, 0, 0.2, 0, 0], 240.0)
    tail = ds.isel(time=slice(-400, None))
    heading = np.degrees(tail["psi"].values)
    course = np.degrees(tail["course"].values)
    assert np.max(np.abs(heading)) < 0.05
    assert np.ptp(course) < 0.05  # steady
    assert np.mean(course - heading) == pytest.approx(steady.leeway_deg, abs=0.05)
    assert float(tail["speed"].mean()) == pytest.approx(steady.speed_ms, rel=2e-3)
    # the track drifts off the heading line by tan(leeway) per metre run
    assert tail["y"].values[-1] / tail["x"].values[-1] == pytest.approx(math.tan(math.radians(steady.leeway_deg)),
                                                                        rel=0.2)


def test_sensor_noise_seeded_and_calibrated():
    state = np.array([0.0, 0.0, 0.4, 1.0, 0.1, 0.0])
    def series(seed):
        s = Sensors(SensorNoise(velocity_ms=0.02), seed=seed)
        return np.array([[m.vx_ms, m.vy_ms, m.psi_rad] for m in (s.measure(0.0, state, 0.0, 0.0, 0.0)
                                                                 for _ in range(20000))])
    a, b = series(7), series(7)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, series(8))
    c, s = math.cos(0.4), math.sin(0.4)
    true_v = np.array([c * 1.0 - s * 0.1, s * 1.0 + c * 0.1])
    err = a[:, :2] - true_v
    assert np.std(err, axis=0) == pytest.approx([0.02, 0.02], rel=0.03)
    assert np.all(np.abs(np.mean(err, axis=0)) < 0.001)
    assert np.all(a[:, 2] == 0.4)  # heading noise-free by default, as in the paper


def test_measurement_properties():
    m = Measurement(0.0, 0.0, 0.0, 0.0, -1.0, -math.pi / 2, 0.0, 0.0, 0.0, 0.0)  # heading east, moving east
    assert m.speed_ms == pytest.approx(1.0)
    assert m.v_long_ms == pytest.approx(1.0) and m.v_lat_ms == pytest.approx(0.0, abs=1e-12)
    assert m.course_rad == pytest.approx(-math.pi / 2)


def test_forecast_wind_matches_uniform():
    field = WindField.uniform(4.0, 270.0, lat_range=(40, 45), lon_range=(0, 5))
    fw = ForecastWind(field, 42.0, 2.0, np.datetime64("2015-04-20T15:00"))
    assert np.allclose(fw.true_wind_nwu(100.0, 1000.0, -2000.0), UniformWind(4.0, 270.0).true_wind_nwu(0, 0, 0))
    ctl = HeadingHoldController(0.0)
    a = Simulator(P, fw, ctl).run([0, 0, 0, 0.5, 0, 0], 20.0)
    ctl = HeadingHoldController(0.0)
    b = Simulator(P, UniformWind(4.0, 270.0), ctl).run([0, 0, 0, 0.5, 0, 0], 20.0)
    np.testing.assert_allclose(a["x"].values, b["x"].values, atol=1e-9)


def test_trim_laws():
    awa = np.radians([0.0, 20.0, 45.0, 90.0, 135.0, 180.0])
    assert np.allclose(np.degrees(ardupilot_trim(awa)), [0, 0, 20, 65, 90, 90])
    assert np.degrees(ardupilot_trim(math.radians(-60.0))) == pytest.approx(35.0)
    assert np.allclose(np.degrees(piecewise_linear_trim(awa)), [0, 0, 0, 45, 90, 90])
    assert np.allclose(np.degrees(jaulin_trim(np.radians([0.0, 90.0, 180.0]))), [0, 45, 90])
    best = OptimalSailTrim.from_model(P)
    sheets = np.degrees(best(np.radians([40.0, 70.0, 120.0, 170.0])))
    assert np.all(np.diff(sheets) > 0)  # eased as the wind goes aft
    assert 10 < sheets[0] < 40 and sheets[-1] > 75
    assert best(-0.7) == best(0.7)


def test_dataset_and_plot(tmp_path):
    ds = Simulator(P, UniformWind(4.0, 270.0), HeadingHoldController(0.0),
                   sensors=Sensors(seed=1)).run([0, 0, 0, 0.5, 0, 0], 10.0)
    for key in ("x", "heel", "leeway", "awa", "aws", "course", "boom", "delta_r", "meas_vx", "wind_y"):
        assert key in ds
    assert ds.sizes["control_time"] == 100
    assert float(ds["wind_y"][0]) == pytest.approx(-4.0)
    from sailopt.plotting import plot_simulation, save_figure

    out = save_figure(plot_simulation(ds, title="test"), tmp_path / "run.png")
    assert out.read_bytes()[:4] == b"\x89PNG"


def test_invalid_rates():
    with pytest.raises(ValueError, match="multiple"):
        Simulator(P, UniformWind(4.0, 0.0), HeadingHoldController(0.0), dt_s=0.05, control_period_s=0.07)
    with pytest.raises(ValueError, match="20 Hz"):
        Simulator(P, UniformWind(4.0, 0.0), HeadingHoldController(0.0), dt_s=0.1)


# ---------------------------------------------------------------- tacking, starting, irons


def _heading_hold_run(tws, twa0, twa1, x0_speed, duration, rudder_deg=20.0):
    """Heading hold from TWA ``twa0`` (boat heading north) to ``twa1``, ArduPilot sail trim."""
    wind = UniformWind.at_twa(tws, twa0, heading_deg=0.0)
    if x0_speed:
        s = steady_state(P, tws, twa0)
        x0 = [0, 0, 0, s.v_long_ms, s.v_lat_ms, 0]
    else:
        x0 = [0, 0, 0, 0, 0, 0]
    target = math.radians(twa1 - twa0)  # yaw: turning clockwise brings the wind from twa0 to twa1
    ctl = HeadingHoldController(target, rudder_max_rad=math.radians(rudder_deg))
    ds = Simulator(P, wind, ctl).run(x0, duration)
    err = np.degrees(np.abs((ds["psi"].values - target + math.pi) % (2 * math.pi) - math.pi))
    return ds, err


@pytest.mark.parametrize("tws", [3.0, 4.0, 6.0])
@pytest.mark.parametrize("rudder_deg", [20.0, 35.0])
def test_heading_hold_tacks_through_the_wind(tws, rudder_deg):
    """From steady close hauled (TWA +50°) to the other tack (-50°): done in <= 20 s, never astern."""
    ds, err = _heading_hold_run(tws, 50.0, -50.0, True, 60.0, rudder_deg)
    t = ds["time"].values
    done = np.flatnonzero(err < 10.0)
    assert done.size and t[done[0]] <= 20.0
    assert ds["v_long"].values.min() > 0.0
    assert np.all(err[t > 30.0] < 5.0)  # settled on the new tack
    assert ds["v_long"].values[-1] > 0.8 * steady_state(P, tws, 50.0).v_long_ms


@pytest.mark.parametrize("tws", [3.0, 4.0, 6.0])
def test_starts_from_rest_close_hauled(tws):
    ds, err = _heading_hold_run(tws, 50.0, 50.0, False, 60.0)
    t = ds["time"].values
    assert np.all(err < 15.0)  # does not round up into irons
    assert ds["v_long"].values[t > 40.0].min() > 0.8 * steady_state(P, tws, 50.0).v_long_ms


@pytest.mark.parametrize("tws", [3.0, 4.0, 6.0])
def test_bears_away_from_irons(tws):
    """At rest head to wind: drifts astern, steers with the rudder reversed and bears away to TWA 60°."""
    ds, err = _heading_hold_run(tws, 0.0, 60.0, False, 60.0)
    t = ds["time"].values
    done = np.flatnonzero(err < 10.0)
    assert done.size and t[done[0]] <= 40.0
    assert ds["v_long"].values[-1] > 0.5 * steady_state(P, tws, 60.0).v_long_ms


def test_coasts_several_boat_lengths():
    """Drive off at close-hauled speed (0.68 m/s in calm water): > 2 boat lengths before 0.2 m/s
    (1.7 with the former linear surge damping of 4.12 N s/m)."""
    ds = Simulator(P, UniformWind(0.0, 0.0), Constant(0.0, 0.0)).run([0, 0, 0, 0.68, 0, 0], 60.0)
    slow = int(np.argmax(ds["v_long"].values < 0.2))
    assert slow > 0 and ds["x"].values[slow] > 2.0 * P.hull_lwl_m
