"""Boat performance: polar tables, their interpolation and VMG, and polar file formats."""

from sailopt.boat.polar import Polar
from sailopt.boat.readers import (
    ROBOTIC_SAILBOAT_COURSE_POLAR_PATH,
    ROBOTIC_SAILBOAT_POLAR_PATH,
    polar_from_orc,
    read_expedition,
    read_opencpn,
    read_orc,
    read_polar,
    robotic_sailboat_course_polar,
    robotic_sailboat_polar,
    write_opencpn,
)

__all__ = [
    "ROBOTIC_SAILBOAT_COURSE_POLAR_PATH",
    "ROBOTIC_SAILBOAT_POLAR_PATH",
    "Polar",
    "polar_from_orc",
    "read_expedition",
    "read_opencpn",
    "read_orc",
    "read_polar",
    "robotic_sailboat_course_polar",
    "robotic_sailboat_polar",
    "write_opencpn",
]
