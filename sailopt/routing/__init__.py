"""Global path planning: least-time routes from a forecast and a polar.

>>> from sailopt.routing import RoutingOptions, plan_route
>>> plan = plan_route(wind, polar, [(47.3, -3.6), (43.7, -8.3)], wind.time[0],
...                   RoutingOptions(nodes=1500))                          # doctest: +SKIP
>>> plan.route.duration_s / 3600                                         # doctest: +SKIP

The names below are imported on first use, so ``import sailopt.routing`` stays light (no OMPL,
CasADi or Dask until a route is computed).
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from sailopt.routing.conditions import SailingConditions
    from sailopt.routing.export import write_gpx_track, write_route
    from sailopt.routing.obstacles import Obstacles, load_obstacles_geojson
    from sailopt.routing.options import RoutingOptions, read_options_file
    from sailopt.routing.passage import check_points
    from sailopt.routing.planner import RoutePlan, departure_seconds, plan_route
    from sailopt.routing.refine import RefineResult, refine_route
    from sailopt.routing.route import Route
    from sailopt.routing.sailcheck import SailCheck, sail_check
    from sailopt.routing.sweep import ClusterLostError, SweepResult, run_sweep

_HOMES = {
    "ClusterLostError": "sweep",
    "Obstacles": "obstacles",
    "RefineResult": "refine",
    "Route": "route",
    "RoutePlan": "planner",
    "RoutingOptions": "options",
    "SailCheck": "sailcheck",
    "SailingConditions": "conditions",
    "SweepResult": "sweep",
    "check_points": "passage",
    "departure_seconds": "planner",
    "load_obstacles_geojson": "obstacles",
    "plan_route": "planner",
    "read_options_file": "options",
    "refine_route": "refine",
    "run_sweep": "sweep",
    "sail_check": "sailcheck",
    "write_gpx_track": "export",
    "write_route": "export",
}

__all__ = [
    "ClusterLostError",
    "Obstacles",
    "RefineResult",
    "Route",
    "RoutePlan",
    "RoutingOptions",
    "SailCheck",
    "SailingConditions",
    "SweepResult",
    "check_points",
    "departure_seconds",
    "load_obstacles_geojson",
    "plan_route",
    "read_options_file",
    "refine_route",
    "run_sweep",
    "sail_check",
    "write_gpx_track",
    "write_route",
]


def __getattr__(name: str) -> Any:
    """Import a public name from its module on first use."""
    if name not in _HOMES:
        raise AttributeError(f"module 'sailopt.routing' has no attribute {name!r}")
    value = getattr(importlib.import_module(f"sailopt.routing.{_HOMES[name]}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted([*globals(), *__all__])
