"""Simulation of the 3-DOF sailboat: wind environment, sensors, sail trim, RK4 simulator, steady states.

Importing this package imports CasADi (and the weather package for forecast winds).
"""

from sailopt.sail_trim import ardupilot_trim, jaulin_trim, piecewise_linear_trim
from sailopt.sim.environment import ForecastWind, UniformWind, WindProvider
from sailopt.sim.sail_trim import OptimalSailTrim
from sailopt.sim.sensors import FaultySensors, Measurement, SensorNoise, Sensors
from sailopt.sim.simulator import (
    Controller,
    HeadingHoldController,
    Simulator,
    rk4_step_function,
)
from sailopt.sim.steady import SteadyState, steady_state

__all__ = [
    "Controller",
    "FaultySensors",
    "ForecastWind",
    "HeadingHoldController",
    "Measurement",
    "OptimalSailTrim",
    "SensorNoise",
    "Sensors",
    "Simulator",
    "SteadyState",
    "UniformWind",
    "WindProvider",
    "ardupilot_trim",
    "jaulin_trim",
    "piecewise_linear_trim",
    "rk4_step_function",
    "steady_state",
]
