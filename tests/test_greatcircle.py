"""The one great-circle geometry of sailopt.geo: its numpy, numba (kernels) and CasADi forms agree.

Tolerances: 1e-6 m plus 1e-9 of the distance, 1e-12 rad for bearings, plus the conditioning of
each quantity where it is ill-conditioned (round-off ``eps`` amplified): a bearing by
``1 / sin(delta)`` (very short and near-antipodal legs) and by ``1 / cos(lat)`` (near a pole),
a distance by ``1 / g`` and a point at a fraction (and the course there) by ``1 / g**2``, with
``g = pi - delta`` the leg's gap to the antipode (``delta`` its angle): the three forms compute
``delta`` through an arcsine near 1 there. On legs of 1 to 1000 km below 89° of latitude these
terms stay under 1e-8 m and 1e-10 rad. Points and courses are not compared within 1e-3 rad
(6 km) of the antipode, where the circle through the two points is barely determined.
"""

from __future__ import annotations

import functools
import math
import subprocess
import sys

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from sailopt import geo
from sailopt.routing import kernels

R = geo.EARTH_RADIUS_M
EPS = np.finfo(float).eps
ABS_M = 1e-6
REL = 1e-9
ABS_RAD = 1e-12
ANTIPODE_SKIP_RAD = 1e-3

_floats = functools.partial(st.floats, allow_nan=False, allow_infinity=False)
_lat = _floats(-90.0, 90.0)
_lon = _floats(-180.0, 180.0)


@st.composite
def legs(draw: st.DrawFn) -> tuple[float, float, float, float]:
    """(lat1, lon1, lat2, lon2), degrees: anywhere, short, near-antipodal, across ±180°, near a pole."""
    kind = draw(st.sampled_from(["any", "short", "antipodal", "dateline", "pole"]))
    if kind == "any":
        return draw(_lat), draw(_lon), draw(_lat), draw(_lon)
    if kind == "short":  # from 0 to about a kilometre
        lat1, lon1 = draw(_floats(-89.0, 89.0)), draw(_lon)
        return lat1, lon1, lat1 + draw(_floats(-1e-2, 1e-2)), lon1 + draw(_floats(-1e-2, 1e-2))
    if kind == "antipodal":  # within about 100 km of the antipode
        lat1, lon1 = draw(_floats(-89.9, 89.9)), draw(_lon)
        lat2 = min(90.0, max(-90.0, -lat1 + draw(_floats(-1.0, 1.0))))
        return lat1, lon1, lat2, lon1 + 180.0 + draw(_floats(-1.0, 1.0))
    if kind == "dateline":
        lat1, lat2 = draw(_floats(-80.0, 80.0)), draw(_floats(-80.0, 80.0))
        east, west = draw(_floats(170.0, 180.0)), draw(_floats(-180.0, -170.0))
        return (lat1, east, lat2, west) if draw(st.booleans()) else (lat1, west, lat2, east)
    sign = draw(st.sampled_from([-1.0, 1.0]))
    lat2 = draw(_lat) if draw(st.booleans()) else sign * draw(_floats(89.0, 90.0))
    return sign * draw(_floats(89.0, 90.0)), draw(_lon), lat2, draw(_lon)


@functools.lru_cache(maxsize=1)
def _casadi_forms():
    """``f([lat1, lon1, lat2, lon2, f]) -> [distance, length, lat, lon, sin_course, cos_course]``.

    Built on MX symbols, as the refinement builds its program.
    """
    import casadi as ca

    s = ca.MX.sym("s", 5)
    length, lat, lon, sin_c, cos_c = geo.leg_point_casadi(s[0], s[1], s[2], s[3], s[4])
    return ca.Function("gc", [s], [ca.vertcat(geo.distance_m_casadi(s[0], s[1], s[2], s[3]), length, lat, lon,
                                              sin_c, cos_c)])


def _casadi(lat1: float, lon1: float, lat2: float, lon2: float, f: float) -> np.ndarray:
    return np.asarray(_casadi_forms()([lat1, lon1, lat2, lon2, f]), dtype=float).ravel()


def _numba(lat1: float, lon1: float, lat2: float, lon2: float, f: float) -> tuple[float, float, float, float]:
    """Distance, and point and course at ``f``, as the route physics computes them (``kernels.sail_leg``)."""
    p1, p2 = kernels.unit_vector(lat1, lon1), kernels.unit_vector(lat2, lon2)
    length = kernels.chord_length(*p1, *p2)
    lat, lon, course = kernels.point_and_course(f, length / R, *p1, *p2)
    return length, lat, lon, course


def _angle_gap(a: float, b: float) -> float:
    return abs((a - b + math.pi) % (2.0 * math.pi) - math.pi)


def _near_pole(lat: float, error_rad: float = 32.0 * EPS) -> float:
    """A bearing's round-off near a pole, rad: a position's error (rad on the sphere; default a unit
    vector's round-off) over the distance to the pole."""
    return error_rad / max(math.cos(math.radians(lat)), 1e-300)


def _conditioning(lat1: float, lon1: float, lat2: float, lon2: float) -> tuple[float, float, float]:
    """``(delta, sin(delta), g)`` of the leg (rad), ``g`` its gap to the antipode (known to about 1e-8 rad)."""
    delta = float(geo.distance_m(lat1, lon1, lat2, lon2)) / R
    return delta, math.sin(delta), max(math.pi - delta, 1e-8)


@settings(max_examples=400, deadline=None)
@given(legs())
def test_distance_agrees(leg: tuple[float, float, float, float]) -> None:
    d_numpy = float(geo.distance_m(*leg))
    d_numba = _numba(*leg, 0.0)[0]
    d_casadi, length_casadi = _casadi(*leg, 0.0)[:2]
    _, _, g = _conditioning(*leg)
    tol = ABS_M + REL * d_numpy + 16.0 * EPS * R / g
    assert length_casadi == d_casadi  # leg_point_casadi's length is distance_m_casadi
    assert abs(d_numba - d_numpy) <= tol
    assert abs(d_casadi - d_numpy) <= tol
    assert abs(d_casadi - d_numba) <= tol


@settings(max_examples=400, deadline=None)
@given(legs())
def test_initial_bearing_agrees(leg: tuple[float, float, float, float]) -> None:
    lat1 = leg[0]
    _, sin_delta, g = _conditioning(*leg)
    if abs(lat1) == 90.0 or float(geo.distance_m(*leg)) < 1e-3 or g < 1e-6:
        return  # no bearing from a pole or along a vanishing or antipodal leg
    b_numpy = float(geo.initial_bearing_rad(*leg))
    b_numba = _numba(*leg, 0.0)[3]
    out = _casadi(*leg, 0.0)
    b_casadi = math.atan2(out[4], out[5])
    tol = ABS_RAD + 32.0 * EPS / sin_delta + _near_pole(lat1)
    assert 0.0 <= b_numba <= 2.0 * math.pi  # 2π: round-off of a bearing just west of north, as numpy's
    assert _angle_gap(b_numba, b_numpy) <= tol
    assert _angle_gap(b_casadi, b_numpy) <= tol
    assert _angle_gap(b_casadi, b_numba) <= tol


@settings(max_examples=400, deadline=None)
@given(legs(), _floats(0.0, 1.0))
def test_point_and_course_at_a_fraction_agree(leg: tuple[float, float, float, float], f: float) -> None:
    delta, sin_delta, g = _conditioning(*leg)
    if delta * R < 1e-3 or g < ANTIPODE_SKIP_RAD:
        return
    lat_numpy, lon_numpy = (float(v) for v in geo.intermediate_points(*leg, f))
    _, lat_numba, lon_numba, course_numba = _numba(*leg, f)
    out = _casadi(*leg, f)
    lat_casadi, lon_casadi, course_casadi = out[2], out[3], math.atan2(out[4], out[5])
    tol_m = ABS_M + 16.0 * EPS * R / g**2
    assert float(geo.distance_m(lat_numba, lon_numba, lat_numpy, lon_numpy)) <= tol_m
    assert float(geo.distance_m(lat_casadi, lon_casadi, lat_numpy, lon_numpy)) <= tol_m
    assert float(geo.distance_m(lat_casadi, lon_casadi, lat_numba, lon_numba)) <= tol_m
    # the longitudes of the numpy and CasADi forms stay continuous with lon1
    assert abs(lon_numpy - leg[1]) <= 180.0 + 1e-9 and abs(lon_casadi - leg[1]) <= 180.0 + 1e-9
    # the point's own error (rad), and near a pole any position error turns the course by 1 / cos(lat)
    tol_rad = ABS_RAD + 32.0 * EPS / sin_delta + _near_pole(lat_numba, 32.0 * EPS + 16.0 * EPS / g**2)
    if abs(lat_numba) < 90.0 - 1e-6:  # the course at a pole follows a convention
        assert _angle_gap(course_casadi, course_numba) <= tol_rad
    if f < 0.999 and float(geo.distance_m(lat_numpy, lon_numpy, *leg[2:])) > 1.0 and abs(lat_numpy) < 90.0 - 1e-6:
        # the course at the point is the initial bearing from there to the leg's end (same circle)
        rest = (lat_numpy, lon_numpy, leg[2], leg[3])
        sin_rest = math.sin(float(geo.distance_m(*rest)) / R)
        tol_rest = tol_rad + (32.0 * EPS + tol_m / R) / sin_rest  # the point's own error, seen from the end
        assert _angle_gap(course_numba, float(geo.initial_bearing_rad(*rest))) <= tol_rest


def test_kernels_compile_the_geometry_of_geo() -> None:
    """The kernels' cache records the geometry forms they compiled (else they compile uncached)."""
    assert kernels.geometry_digest() == kernels.GEOMETRY_DIGEST, (
        f"sailopt.geo's scalar forms changed: set kernels.GEOMETRY_DIGEST = {kernels.geometry_digest()!r}")
    assert kernels.unit_vector.py_func is geo.unit_vector
    assert kernels.chord_length.py_func is geo.chord_length_m
    assert kernels.point_and_course.py_func is geo.point_and_course


def test_compiled_forms_equal_the_plain_python_ones() -> None:
    """numba runs the very code of sailopt.geo: on ordinary legs it matches the interpreted forms."""
    rng = np.random.default_rng(3)
    for _ in range(200):
        lat1, lat2 = rng.uniform(-80, 80, 2)
        lon1, lon2 = rng.uniform(-180, 180, 2)
        f = rng.uniform()
        p1, p2 = geo.unit_vector(lat1, lon1), geo.unit_vector(lat2, lon2)
        np.testing.assert_allclose(kernels.unit_vector(lat1, lon1), p1, rtol=0, atol=4 * EPS)
        length = geo.chord_length_m(*p1, *p2)
        assert abs(kernels.chord_length(*p1, *p2) - length) <= 1e-6
        expected = geo.point_and_course(f, length / R, *p1, *p2)
        np.testing.assert_allclose(kernels.point_and_course(f, length / R, *p1, *p2), expected, rtol=1e-12, atol=1e-12)


def test_geo_imports_neither_numba_nor_casadi() -> None:
    code = ("import sys, sailopt.geo, sailopt.weather; "
            "print(sorted(m for m in ('numba', 'casadi') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"
