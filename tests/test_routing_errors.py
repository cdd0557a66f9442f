"""Bad arguments to the routing package raise sailopt errors that are also the built-in ones."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

from sailopt.errors import ArgumentError, ArgumentTypeError, SailoptError
from sailopt.routing import evaluate, land, ompl_adapter, refine, region, roadmap, sailcheck, search


def _region(kind: str = "ellipse", sizes: tuple[float, ...] = (1000.0,)) -> region.Region:
    return region.Region(np.array([45.0, 45.5]), np.array([-5.0, -5.0]), np.array(sizes), kind)


BAD_CALLS: dict[str, tuple[Callable[[], object], str]] = {
    "region kind": (lambda: _region(kind="square"), "kind must be"),
    "region sizes": (lambda: _region(sizes=(-1.0,)), "positive size"),
    "region density": (lambda: _region().sample(0.0, np.random.default_rng(0)), "density must be positive"),
    "globe latitude": (lambda: land.globe_is_land(91.0, 0.0), "latitudes"),
    "waypoints": (lambda: search._check_waypoints([3], 10), "at least a start and a goal"),
    "manoeuvre time": (lambda: evaluate.check_manoeuvre_times(-1.0, 0.0), "tack_time_s"),
    "polyline": (lambda: evaluate.evaluate_path([45.0], [-5.0], None, None, 0.0, 0.0, 0.0), "1-D arrays"),
    "sail_check step": (lambda: sailcheck.sail_check([45.0, 45.1], [-5.0, -5.0], None, None, 0.0, step_s=0.0),
                        "step_s"),
    "roadmap points": (lambda: roadmap.build_roadmap([(45.0, -5.0)], wind=None, region=_region(), spacing_m=1.0,
                                                     radius_m=1.0), "at least two"),
    "roadmap spacing": (lambda: roadmap.build_roadmap([(45.0, -5.0), (45.5, -5.0)], wind=None, region=_region(),
                                                      spacing_m=-1.0, radius_m=1.0), "spacing_m must be positive"),
    "roadmap land": (lambda: roadmap.build_roadmap([(45.0, -5.0), (45.5, -5.0)], wind=None, region=_region(),
                                                   spacing_m=1.0, radius_m=1.0, land="moon"), "land must be"),
    "sampling bias": (lambda: roadmap.SamplingBias(coast=-0.1), "coast share"),
    "refine margin": (lambda: refine.refine_route(None, None, None, tack_time_s=0.0, gybe_time_s=0.0,
                                                  land_margin_m=-1.0), "land_margin_m"),
    "ompl planner": (lambda: ompl_adapter.grow_roadmap(bounds=(0, 1, 0, 1), is_valid=lambda x, y: True,
                                                       draw=lambda n: (np.zeros(n), np.zeros(n)), nodes=1,
                                                       planner="A*"), "planner must be one of"),
}


@pytest.mark.parametrize("name", sorted(BAD_CALLS))
def test_bad_arguments_raise_argument_errors(name: str) -> None:
    call, match = BAD_CALLS[name]
    with pytest.raises(ArgumentError, match=match) as info:
        call()
    assert isinstance(info.value, SailoptError) and isinstance(info.value, ValueError)


def test_a_refine_result_of_the_wrong_type_is_an_argument_type_error() -> None:
    with pytest.raises(ArgumentTypeError, match="must be a Route") as info:
        refine.RefineResult(route=None, graph_route=None, refined_route=None, improved=False, graph_duration_s=0.0,
                            refined_duration_s=None, reason="x")
    assert isinstance(info.value, TypeError) and isinstance(info.value, SailoptError)
