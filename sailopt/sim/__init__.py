"""Simulation of the 3-DOF sailboat: wind and current environment, sensors, RK4 simulator, steady states.

Sail trim laws live in :mod:`sailopt.sail_trim`.

Importing this package imports CasADi (and the weather package for forecast winds and currents).
"""

from sailopt.sim.environment import (
    CurrentProvider,
    ForecastCurrent,
    ForecastWind,
    UniformCurrent,
    UniformWind,
    WindProvider,
)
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
    "CurrentProvider",
    "FaultySensors",
    "ForecastCurrent",
    "ForecastWind",
    "HeadingHoldController",
    "Measurement",
    "SensorNoise",
    "Sensors",
    "Simulator",
    "SteadyState",
    "UniformCurrent",
    "UniformWind",
    "WindProvider",
    "rk4_step_function",
    "steady_state",
]
