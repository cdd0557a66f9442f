"""RoutingOptions: one validated set of routing settings, and the routing package's public API."""

from __future__ import annotations

import dataclasses
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import sailopt.routing
from sailopt.errors import ArgumentError
from sailopt.routing import RoutingOptions
from sailopt.routing.defaults import DEFAULT_GYBE_TIME_S, DEFAULT_NODES, DEFAULT_TACK_TIME_S, MAX_NODES
from sailopt.routing.land import DEFAULT_DISTANCE_CAP_M
from sailopt.routing.obstacles import CircleObstacle, Obstacles

REPO = Path(__file__).resolve().parents[1]
SAMPLE = REPO / "weather_samples" / "gfs-synthetic-biscay-0p25.grb2"


def test_defaults_are_the_documented_constants() -> None:
    options = RoutingOptions()
    assert (options.nodes, options.seed, options.tack_time_s, options.gybe_time_s) == (
        DEFAULT_NODES, 0, DEFAULT_TACK_TIME_S, DEFAULT_GYBE_TIME_S)
    assert options.obstacles is None and options.land_margin_m == 0.0 and options.refine is True


def test_frozen() -> None:
    with pytest.raises(dataclasses.FrozenInstanceError):
        RoutingOptions().nodes = 10  # type: ignore[misc]


@given(nodes=st.integers(1, MAX_NODES), seed=st.integers(0, 2**63 - 1),
       tack=st.floats(0.0, 1e9), gybe=st.floats(0.0, 1e9),
       margin=st.floats(0.0, DEFAULT_DISTANCE_CAP_M, exclude_max=True))
def test_values_in_range_are_kept_as_given(nodes: int, seed: int, tack: float, gybe: float, margin: float) -> None:
    options = RoutingOptions(nodes=np.int64(nodes), seed=seed, tack_time_s=tack, gybe_time_s=np.float32(gybe),
                             land_margin_m=margin)
    assert type(options.nodes) is int and options.nodes == nodes
    assert type(options.gybe_time_s) is float and options.gybe_time_s == float(np.float32(gybe))
    assert (options.seed, options.tack_time_s, options.land_margin_m) == (seed, tack, margin)


@pytest.mark.parametrize(("field", "value"), [
    ("nodes", 0), ("nodes", MAX_NODES + 1), ("nodes", 100.0), ("nodes", True), ("nodes", "100"),
    ("seed", -1), ("seed", 1.5),
    ("tack_time_s", -1.0), ("tack_time_s", math.inf), ("tack_time_s", math.nan), ("gybe_time_s", "40"),
    ("land_margin_m", -0.1), ("land_margin_m", DEFAULT_DISTANCE_CAP_M), ("land_margin_m", math.nan),
    ("obstacles", [CircleObstacle(45.0, -5.0, 100.0)]), ("refine", 1), ("refine", None),
])
def test_out_of_range_values_are_refused_by_name(field: str, value: object) -> None:
    with pytest.raises(ArgumentError, match=field):
        RoutingOptions(**{field: value})


def test_obstacles_are_accepted() -> None:
    obstacles = Obstacles(circles=[CircleObstacle(45.0, -5.0, 100.0)])
    assert RoutingOptions(obstacles=obstacles).obstacles is obstacles


def test_replace_validates_and_names_unknown_fields() -> None:
    base = RoutingOptions(nodes=500)
    assert base.replace(seed=3) == RoutingOptions(nodes=500, seed=3)
    assert base.replace() is base
    with pytest.raises(ArgumentError, match="nodes"):
        base.replace(nodes=-5)
    with pytest.raises(ArgumentError, match="node_count.*the options are: nodes, seed"):
        base.replace(node_count=5)


def test_plan_route_takes_options_or_their_fields_alike() -> None:
    from sailopt.boat import robotic_sailboat_polar
    from sailopt.routing import plan_route
    from sailopt.weather import open_forecast

    wind = open_forecast(SAMPLE)
    polar = robotic_sailboat_polar()
    points = [(46.0, -6.0), (45.2, -7.5)]
    by_value = plan_route(wind, polar, points, wind.time[0], RoutingOptions(nodes=300, seed=2, refine=False)).route
    by_keyword = plan_route(wind, polar, points, wind.time[0], nodes=300, seed=2, refine=False).route
    overridden = plan_route(wind, polar, points, wind.time[0], RoutingOptions(nodes=300, seed=7), seed=2,
                            refine=False).route
    for other in (by_keyword, overridden):
        np.testing.assert_array_equal(other.lat, by_value.lat)
        np.testing.assert_array_equal(other.lon, by_value.lon)
        assert other.duration_s == by_value.duration_s
    with pytest.raises(ArgumentError, match="unknown routing option"):
        plan_route(wind, polar, points, wind.time[0], nodez=300)


def test_public_api_resolves_and_stays_light() -> None:
    for name in sailopt.routing.__all__:
        assert getattr(sailopt.routing, name).__name__ == name
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        sailopt.routing.nope  # noqa: B018
    code = ("import sys, sailopt.routing; from sailopt.routing import RoutingOptions; RoutingOptions(); "
            "print(sorted(m for m in ('ompl', 'casadi', 'dask', 'distributed') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"
