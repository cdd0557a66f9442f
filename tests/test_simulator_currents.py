"""Simulator in an ocean current: drift, frame invariance, GPS over ground, forecast currents, wind estimate."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sailopt.closed_loop import true_wind_estimate
from sailopt.dynamics import BoatParams
from sailopt.errors import OutOfDomainError
from sailopt.frames import wind_from_twa
from sailopt.sim import (
    FaultySensors,
    ForecastCurrent,
    HeadingHoldController,
    Measurement,
    SensorNoise,
    Sensors,
    Simulator,
    UniformCurrent,
    UniformWind,
)
from sailopt.weather.currents import CurrentField

P = BoatParams()
STATE = ("x", "y", "psi", "v_long", "v_lat", "omega")
START = np.datetime64("2024-06-01T00:00")


class Constant:
    """Holds the inputs fixed."""

    def __init__(self, rudder: float, sheet: float | None) -> None:
        self.rudder, self.sheet = rudder, sheet

    def step(self, t_s: float, measurement: Measurement) -> tuple[float, float | None]:
        return self.rudder, self.sheet


class Wind:
    """A uniform true wind given by its NWU components (m/s)."""

    def __init__(self, w_x: float, w_y: float) -> None:
        self.w = (w_x, w_y)

    def true_wind_nwu(self, t_s: float, x_m: float, y_m: float) -> tuple[float, float]:
        return self.w


def _heading_hold(heading_rad: float) -> HeadingHoldController:
    # reverse_astern reads the GPS velocity (over ground, so different in a current): off.
    return HeadingHoldController(heading_rad, ki=0.2, reverse_astern=False)


def test_uniform_current_flows_towards_its_direction():
    assert UniformCurrent(2.0, 0.0).current_nwu(0, 0, 0) == pytest.approx((2.0, 0.0), abs=1e-15)  # north: +x
    assert UniformCurrent(1.0, 90.0).current_nwu(5, 1, 2) == pytest.approx((0.0, -1.0), abs=1e-15)  # east: -y
    assert UniformCurrent(1.0, 225.0).current_nwu(0, 0, 0) == pytest.approx((-math.sqrt(0.5), math.sqrt(0.5)))
    for bad in ((-0.1, 0.0), (math.nan, 0.0), (1.0, math.inf)):
        with pytest.raises(ValueError, match="must be finite"):
            UniformCurrent(*bad)


def test_boat_at_rest_in_the_water_drifts_with_the_current():
    # No wind over the water (the air moves with it): the boat stays at rest in the water.
    c = UniformCurrent(0.7, 40.0).current_nwu(0, 0, 0)
    x0 = [5.0, -2.0, 0.3, 0.0, 0.0, 0.0]
    ds = Simulator(P, Wind(*c), Constant(0.2, 0.5), current=UniformCurrent(0.7, 40.0)).run(x0, 60.0)
    t = ds["time"].values
    np.testing.assert_allclose(ds["x"].values, x0[0] + c[0] * t, rtol=0, atol=1e-9)
    np.testing.assert_allclose(ds["y"].values, x0[1] + c[1] * t, rtol=0, atol=1e-9)
    for key in ("psi", "v_long", "v_lat", "omega"):
        assert np.all(ds[key].values == ds[key].values[0])
    assert np.all(ds["aws"].values == 0.0) and np.all(ds["speed"].values == 0.0)
    assert np.all(ds["current_x"].values == c[0]) and np.all(ds["current_y"].values == c[1])
    np.testing.assert_allclose(ds["sog"].values, 0.7, rtol=1e-15)
    np.testing.assert_allclose(ds["cog"].values, math.atan2(c[1], c[0]), rtol=1e-15)
    np.testing.assert_allclose(ds["meas_vx"].values, c[0], rtol=1e-15)
    np.testing.assert_allclose(ds["meas_x"].values, x0[0] + c[0] * ds["control_time"].values, rtol=0, atol=1e-9)


def test_still_water_is_unchanged_by_a_zero_current():
    def run(**current):
        sim = Simulator(P, UniformWind(4.0, 250.0), HeadingHoldController(0.5, ki=0.2),
                        sensors=Sensors(SensorNoise(), seed=3), **current)
        return sim.run([0, 0, 0.5, 0.3, 0, 0], 30.0)

    plain, none, zero = run(), run(current=None), run(current=UniformCurrent(0.0, 123.0))
    for key in plain.data_vars:
        assert np.array_equal(plain[key].values, none[key].values), key
        assert np.array_equal(plain[key].values, zero[key].values), key
    assert np.all(plain["current_x"].values == 0.0) and np.all(plain["current_y"].values == 0.0)
    np.testing.assert_allclose(plain["sog"].values, plain["speed"].values, rtol=1e-14)
    np.testing.assert_allclose(np.angle(np.exp(1j * (plain["cog"].values - plain["course"].values))), 0.0,
                               atol=1e-12)


@settings(max_examples=5, deadline=None)
@given(
    tws=st.floats(3.0, 7.0),
    twa_deg=st.floats(50.0, 150.0),
    port=st.booleans(),
    heading_deg=st.floats(-180.0, 180.0),
    current_ms=st.floats(0.05, 1.5),
    toward_deg=st.floats(0.0, 360.0),
)
def test_current_is_a_moving_frame(tws, twa_deg, port, heading_deg, current_ms, toward_deg):
    psi = math.radians(heading_deg)
    w = [float(a) for a in wind_from_twa(tws, math.radians(-twa_deg if port else twa_deg), psi)]
    current = UniformCurrent(current_ms, toward_deg)
    c = current.current_nwu(0, 0, 0)
    x0 = [10.0, -20.0, psi, 0.5, 0.0, 0.0]
    still = Simulator(P, Wind(*w), _heading_hold(psi)).run(x0, 20.0)
    moving = Simulator(P, Wind(w[0] + c[0], w[1] + c[1]), _heading_hold(psi), current=current).run(x0, 20.0)
    t, tc = still["time"].values, still["control_time"].values
    shifted = {"x": c[0] * t, "y": c[1] * t, "meas_x": c[0] * tc, "meas_y": c[1] * tc, "meas_vx": c[0],
               "meas_vy": c[1], "wind_x": c[0], "wind_y": c[1], "current_x": c[0], "current_y": c[1]}
    for key in still.data_vars:
        if key in ("sog", "cog"):
            continue
        expected = still[key].values + shifted.get(key, 0.0)
        if key in ("course", "awa"):  # wrapped angles
            expected = moving[key].values + np.angle(np.exp(1j * (expected - moving[key].values)))
        np.testing.assert_allclose(moving[key].values, expected, rtol=0, atol=1e-9, err_msg=key)
    # Over ground: the still run's water velocity plus the current.
    cos, sin = np.cos(still["psi"].values), np.sin(still["psi"].values)
    v_x = cos * still["v_long"].values - sin * still["v_lat"].values + c[0]
    v_y = sin * still["v_long"].values + cos * still["v_lat"].values + c[1]
    np.testing.assert_allclose(moving["sog"].values, np.hypot(v_x, v_y), rtol=0, atol=1e-9)
    np.testing.assert_allclose(np.angle(np.exp(1j * (moving["cog"].values - np.arctan2(v_y, v_x)))), 0.0, atol=1e-8)


def test_gps_measures_the_velocity_over_ground():
    psi, v_long, v_lat, c = 0.7, 1.3, -0.2, (0.4, -0.9)
    state = np.array([1.0, 2.0, psi, v_long, v_lat, 0.1])
    for sensors in (Sensors(SensorNoise(velocity_ms=0.0)), FaultySensors({}, SensorNoise(velocity_ms=0.0))):
        m = sensors.measure(0.0, state, 0.3, 4.0, 0.1, c)
        assert m.vx_ms == pytest.approx(math.cos(psi) * v_long - math.sin(psi) * v_lat + c[0], abs=1e-15)
        assert m.vy_ms == pytest.approx(math.sin(psi) * v_long + math.cos(psi) * v_lat + c[1], abs=1e-15)
        assert (m.x_m, m.y_m, m.psi_rad, m.awa_rad, m.aws_ms) == (1.0, 2.0, psi, 0.3, 4.0)


def test_simulated_gps_is_water_velocity_plus_current():
    current = UniformCurrent(1.1, 300.0)
    c = current.current_nwu(0, 0, 0)
    sim = Simulator(P, UniformWind(5.0, 200.0), _heading_hold(1.0), current=current)
    ds = sim.run([0, 0, 1.0, 0.5, 0, 0], 15.0)
    at = ds.isel(time=np.arange(ds.sizes["control_time"]) * sim.substeps)  # the control instants
    psi, v_long, v_lat = (at[k].values for k in ("psi", "v_long", "v_lat"))
    np.testing.assert_allclose(ds["meas_vx"].values, np.cos(psi) * v_long - np.sin(psi) * v_lat + c[0], atol=1e-12)
    np.testing.assert_allclose(ds["meas_vy"].values, np.sin(psi) * v_long + np.cos(psi) * v_lat + c[1], atol=1e-12)
    assert np.all(ds["speed"].values[100:] > 0.5)  # sailing, so through the water != over ground
    assert np.max(np.abs(ds["sog"].values - ds["speed"].values)) > 0.3


def test_true_wind_estimate_in_a_current_is_over_ground():
    wind, current = UniformWind(5.0, 70.0), UniformCurrent(1.2, 160.0)
    sim = Simulator(P, wind, _heading_hold(-1.2), current=current, sensors=Sensors(SensorNoise(velocity_ms=0.0)))
    ds = sim.run([0, 0, -1.2, 0.5, 0, 0], 15.0)
    meas = [Measurement(*row) for row in zip(
        ds["control_time"].values, *(ds[f"meas_{k}"].values for k in ("x", "y", "vx", "vy", "psi", "omega", "awa",
                                                                       "aws", "heel")), strict=True)]
    estimates = np.array([true_wind_estimate(m, P.mast_x_m) for m in meas])
    np.testing.assert_allclose(estimates, np.broadcast_to(wind.true_wind_nwu(0, 0, 0), estimates.shape), atol=1e-9)


def _field(land: bool = False, **meta) -> CurrentField:
    # u, v on lat (40, 41) x lon (2, 3) at two times one hour apart; not linear, so bilinear is tested.
    u = np.array([[[0.0, 1.0], [2.0, 5.0 if not land else np.nan]], [[1.0, 1.0], [1.0, 1.0]]])
    v = np.array([[[-1.0, 0.0], [0.5, 3.0]], [[0.0, 0.0], [0.0, 2.0]]])
    times = [START, START + np.timedelta64(1, "h")]
    return CurrentField.from_arrays([40.0, 41.0], [2.0, 3.0], times, u, v, **meta)


def test_forecast_current_is_bilinear_and_linear_in_time():
    fc = ForecastCurrent(_field(), 40.0, 2.0, START)
    east, north = fc.projection.forward(40.25, 2.6)
    x_m, y_m = float(north), -float(east)  # NWU
    a, b = 0.25, 0.6  # fractions along lat, lon

    def bilinear(g):
        return (1 - a) * ((1 - b) * g[0, 0] + b * g[0, 1]) + a * ((1 - b) * g[1, 0] + b * g[1, 1])

    field = _field()
    for t_s, weight in ((0.0, 0.0), (900.0, 0.25), (3600.0, 1.0)):
        u = (1 - weight) * bilinear(field.u[0]) + weight * bilinear(field.u[1])
        v = (1 - weight) * bilinear(field.v[0]) + weight * bilinear(field.v[1])
        assert fc.current_nwu(t_s, x_m, y_m) == pytest.approx((v, -u), abs=1e-12)
    assert fc.current_nwu(0.0, x_m, y_m) == pytest.approx((0.2, -1.4), abs=1e-12)  # by hand


def test_forecast_current_errors_outside_its_data():
    fc = ForecastCurrent(_field(), 40.0, 2.0, START)
    with pytest.raises(OutOfDomainError, match="outside the currents domain"):
        fc.current_nwu(0.0, -1000.0, 0.0)  # south of lat 40
    with pytest.raises(OutOfDomainError, match="hold=True"):
        fc.current_nwu(7200.0, 100.0, -100.0)  # after the last time
    held = ForecastCurrent(_field(hold=True), 40.0, 2.0, START)
    assert held.current_nwu(7200.0, 100.0, -100.0)[1] == pytest.approx(-1.0, abs=1e-12)  # last step: u = 1
    with pytest.raises(OutOfDomainError, match="without data"):  # land at (41, 3)
        ForecastCurrent(_field(land=True), 40.0, 2.0, START).current_nwu(0.0, 100.0, -100.0)
    sim = Simulator(P, UniformWind(4.0, 0.0), _heading_hold(0.0), current=fc)
    with pytest.raises(OutOfDomainError, match="outside"):
        sim.run([-1000.0, 0.0, 0.0, 0.0, 0.0, 0.0], 1.0)


def test_simulator_with_a_uniform_forecast_current_matches_uniform_current():
    current = UniformCurrent(0.8, 110.0)
    c = current.current_nwu(0, 0, 0)
    u, v = -c[1], c[0]
    field = CurrentField.from_arrays([40.0, 41.0], [2.0, 3.0], [START], np.full((2, 2), u), np.full((2, 2), v),
                                     hold=True)
    runs = [Simulator(P, UniformWind(4.0, 300.0), _heading_hold(0.3), current=cur).run([0, 0, 0.3, 0.5, 0, 0], 10.0)
            for cur in (ForecastCurrent(field, 40.5, 2.5, START), current)]
    for key in STATE:
        np.testing.assert_allclose(runs[0][key].values, runs[1][key].values, rtol=0, atol=1e-9)


def test_non_finite_current_is_refused():
    class Broken:
        def current_nwu(self, t_s: float, x_m: float, y_m: float) -> tuple[float, float]:
            return (0.1, math.nan) if t_s >= 1.0 else (0.1, 0.0)

    sim = Simulator(P, UniformWind(4.0, 0.0), _heading_hold(0.0), current=Broken())
    with pytest.raises(ValueError, match=r"current provider gave \(0.1, nan\) m/s at t = 1 s"):
        sim.run([0, 0, 0, 0.5, 0, 0], 5.0)
