"""The paper's Fig. 1 closed: global route -> local planner -> compiled course controller -> 3-DOF boat.

The one package wiring the layers together:

* :mod:`~sailopt.closed_loop.guided`: :class:`GuidedController` (the local planner feeding the
  compiled C controller, as the simulator's controller), :func:`true_wind_estimate`,
  :class:`HeldWind`, the planner settings :data:`CLOSED_LOOP_PLANNER_PARAMS` and
  :func:`closed_loop_gains` (the default gains are :class:`~sailopt.control.ControllerGains`'s);
* :mod:`~sailopt.closed_loop.scenarios`: the paper's §IV, :func:`run_scenario` for Figs. 6 and 7
  (:class:`ScenarioResult`, :class:`ControllerRun` and their metrics);
* :mod:`~sailopt.closed_loop.mission`: :func:`run_mission`, a route planned on a forecast and
  sailed (:class:`MissionResult`), its legs merged by :mod:`~sailopt.closed_loop.legs` and measured
  by :mod:`~sailopt.closed_loop.mission_stats` (:class:`LegStats`, :class:`Manoeuvre`,
  :class:`SailingStats`).

Figures of the results are in :mod:`sailopt.plotting` (:func:`~sailopt.plotting.plot_scenario`,
:func:`~sailopt.plotting.plot_mission_map`,
:func:`~sailopt.plotting.plot_mission_timeseries`); invalid arguments raise :class:`ClosedLoopError`.
"""

from sailopt.closed_loop.guided import (
    CLOSED_LOOP_PLANNER_PARAMS,
    LOG_EXTRA_COLUMNS,
    MODE_CODES,
    ClosedLoopError,
    GuidedController,
    HeldWind,
    closed_loop_gains,
    true_wind_estimate,
)
from sailopt.closed_loop.legs import sailing_legs
from sailopt.closed_loop.mission import (
    MISSION_PLANNER_PARAMS,
    MISSION_ROUTING,
    LegStats,
    Manoeuvre,
    MissionResult,
    SailingStats,
    run_mission,
)
from sailopt.closed_loop.scenarios import (
    DEFAULT_WAYPOINT_BEARING_DEG,
    FINAL_WINDOW_S,
    JSON_INF_VCRIT,
    RUDDER_TV_WINDOW_S,
    SCENARIO_CONTROLLERS,
    SCENARIO_NOISE_MS,
    SWITCHING_VCRIT_FRACTION,
    TRANSIENT_S,
    ControllerRun,
    ScenarioResult,
    run_scenario,
    sailed_polar_speed_ms,
)

__all__ = [
    "CLOSED_LOOP_PLANNER_PARAMS",
    "DEFAULT_WAYPOINT_BEARING_DEG",
    "FINAL_WINDOW_S",
    "JSON_INF_VCRIT",
    "LOG_EXTRA_COLUMNS",
    "MISSION_PLANNER_PARAMS",
    "MISSION_ROUTING",
    "MODE_CODES",
    "RUDDER_TV_WINDOW_S",
    "SCENARIO_CONTROLLERS",
    "SCENARIO_NOISE_MS",
    "SWITCHING_VCRIT_FRACTION",
    "TRANSIENT_S",
    "ClosedLoopError",
    "ControllerRun",
    "GuidedController",
    "HeldWind",
    "LegStats",
    "Manoeuvre",
    "MissionResult",
    "SailingStats",
    "ScenarioResult",
    "closed_loop_gains",
    "run_mission",
    "run_scenario",
    "sailed_polar_speed_ms",
    "sailing_legs",
    "true_wind_estimate",
]
