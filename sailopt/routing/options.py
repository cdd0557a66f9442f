"""The settings of a route computation, in one validated value shared by every caller.

:func:`~sailopt.routing.planner.plan_route`, :func:`~sailopt.routing.sweep.run_sweep`,
:func:`~sailopt.closed_loop.run_mission` and the CLI take a :class:`RoutingOptions` (or its
fields as keywords), so a setting is named, defaulted, checked and documented here only.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from sailopt.errors import ArgumentError
from sailopt.routing.conditions import STILL_WATER, SailingConditions, condition_fields
from sailopt.routing.defaults import DEFAULT_GYBE_TIME_S, DEFAULT_NODES, DEFAULT_TACK_TIME_S, MAX_NODES

if TYPE_CHECKING:
    from sailopt.routing.obstacles import Obstacles


@dataclass(frozen=True)
class RoutingOptions:
    """How a route is computed.

    Parameters
    ----------
    nodes : int
        Nodes of the coarse roadmap round the legs, 1 to :data:`~sailopt.routing.defaults.MAX_NODES`;
        the corridor stages' node counts follow from it and the passage
        (:mod:`sailopt.routing.passage`). More nodes: finer stages, more work.
    seed : int
        Sampler seed, >= 0; equal inputs and seeds give equal routes.
    tack_time_s : float
        Time lost per tack, s (>= 0).
    gybe_time_s : float
        Time lost per gybe, s (>= 0).
    obstacles : Obstacles or None
        Circles (with their horizon radius), lines and exclusion zones to keep out of.
    land_margin_m : float
        Safety margin kept from land, m: from 0 up to (not including) the land raster's reach,
        :data:`~sailopt.routing.land.DEFAULT_DISTANCE_CAP_M`.
    refine : bool
        Polish each graph route with the continuous optimisation of
        :func:`~sailopt.routing.refine.refine_route` (kept only when valid and faster).
    conditions : SailingConditions
        Currents, hard limits, polar efficiency and motoring (default: still water, none of them).
        :meth:`replace` and the keyword settings of the routing calls also take its fields by
        name (``currents=...``, ``max_tws_kn=30``).

    Raises
    ------
    sailopt.errors.ArgumentError
        A field of the wrong type or out of its range.
    """

    nodes: int = DEFAULT_NODES
    seed: int = 0
    tack_time_s: float = DEFAULT_TACK_TIME_S
    gybe_time_s: float = DEFAULT_GYBE_TIME_S
    obstacles: Obstacles | None = None
    land_margin_m: float = 0.0
    refine: bool = True
    conditions: SailingConditions = STILL_WATER

    def __post_init__(self) -> None:
        from sailopt.routing.land import DEFAULT_DISTANCE_CAP_M
        from sailopt.routing.obstacles import Obstacles

        _whole(self, "nodes", 1, MAX_NODES)
        _whole(self, "seed", 0, None)
        for name in ("tack_time_s", "gybe_time_s"):
            _number(self, name, math.inf)
        _number(self, "land_margin_m", DEFAULT_DISTANCE_CAP_M)
        if self.obstacles is not None and not isinstance(self.obstacles, Obstacles):
            raise ArgumentError(f"obstacles must be an Obstacles or None, got {type(self.obstacles).__name__}")
        if not isinstance(self.refine, bool):
            raise ArgumentError(f"refine must be True or False, got {self.refine!r}")
        if not isinstance(self.conditions, SailingConditions):
            raise ArgumentError(f"conditions must be a SailingConditions, got {type(self.conditions).__name__}")

    def replace(self, **changes: Any) -> RoutingOptions:
        """A copy with ``changes`` (field names as keywords), validated like a new one.

        Parameters
        ----------
        **changes
            New values of fields, or of fields of ``conditions``, by name.

        Returns
        -------
        RoutingOptions
            The copy (``self`` when there are no changes).

        Raises
        ------
        sailopt.errors.ArgumentError
            An unknown field name, or a value out of its range.
        """
        own = {f.name for f in dataclasses.fields(self)}
        unknown = sorted(set(changes) - own - set(condition_fields()))
        if unknown:
            fields = ", ".join([*(f.name for f in dataclasses.fields(self)), *condition_fields()])
            raise ArgumentError(f"unknown routing option(s) {', '.join(unknown)} (the options are: {fields})")
        mine = {k: v for k, v in changes.items() if k in own}
        theirs = {k: v for k, v in changes.items() if k not in own}
        if theirs:
            mine["conditions"] = mine.get("conditions", self.conditions).replace(**theirs)
        return dataclasses.replace(self, **mine) if mine else self


def routing_options(options: RoutingOptions | None, settings: Mapping[str, Any]) -> RoutingOptions:
    """``options`` (default :class:`RoutingOptions`) with the keyword ``settings`` of a call applied."""
    if options is not None and not isinstance(options, RoutingOptions):
        raise ArgumentError(f"options must be a RoutingOptions, got {type(options).__name__}")
    return (options or RoutingOptions()).replace(**settings)


def _whole(options: RoutingOptions, name: str, low: int, high: int | None) -> None:
    """Check field ``name`` is a whole number in [low, high] and store it as an int."""
    value = getattr(options, name)
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < low or (
            high is not None and value > high):
        bound = f"from {low} to {high}" if high is not None else f">= {low}"
        raise ArgumentError(f"{name} must be a whole number {bound}, got {value!r}")
    object.__setattr__(options, name, int(value))


def _number(options: RoutingOptions, name: str, below: float) -> None:
    """Check field ``name`` is a real number in [0, below) and store it as a float."""
    value = getattr(options, name)
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not 0.0 <= value < below:
        limit = "finite" if below == math.inf else f"below {below:g}"
        raise ArgumentError(f"{name} must be a number >= 0 and {limit}, got {value!r}")
    object.__setattr__(options, name, float(value))


FILE_ONLY_KEYS = ("currents_hold", "currents_gaps_still")
"""Keys of a routing options file that are not fields: how its ``currents`` files are opened."""


def read_options_file(path: str | os.PathLike) -> dict[str, Any]:
    """The settings of a routing options file (TOML), as keywords for :meth:`RoutingOptions.replace`.

    The keys are the names of the fields of :class:`RoutingOptions` and
    :class:`~sailopt.routing.conditions.SailingConditions` (``nodes``, ``tack_time_s``,
    ``max_tws_kn``, ``motor_below_kn``, ...). ``obstacles`` is a GeoJSON file and ``currents`` a
    file, folder or list of them, relative to the options file; ``currents_hold`` and
    ``currents_gaps_still`` (booleans) say how the currents are opened
    (:func:`~sailopt.weather.open_currents`'s ``hold`` and ``nan_as_zero``). Values are checked
    by the fields themselves.

    Parameters
    ----------
    path : str or PathLike
        The TOML file.

    Returns
    -------
    dict of str to Any
        Field name to value, with the obstacles and currents loaded.

    Raises
    ------
    sailopt.errors.ArgumentError
        An unreadable file, invalid TOML, an unknown key or a value of the wrong kind (the
        message names the file and the key).
    """
    import tomllib

    file = Path(path)
    try:
        table = tomllib.loads(file.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as exc:
        raise ArgumentError(f"routing options file {file}: cannot read it ({exc})") from None
    except tomllib.TOMLDecodeError as exc:
        raise ArgumentError(f"routing options file {file}: invalid TOML ({exc})") from None
    known = {f.name for f in dataclasses.fields(RoutingOptions)} - {"conditions"}
    known |= set(condition_fields()) | set(FILE_ONLY_KEYS)
    unknown = sorted(set(table) - known)
    if unknown:
        raise ArgumentError(f"routing options file {file}: unknown key(s) {', '.join(unknown)} "
                            f"(the keys are: {', '.join(sorted(known))})")
    for key in FILE_ONLY_KEYS:
        if not isinstance(table.get(key, False), bool):
            raise ArgumentError(f"routing options file {file}: {key} must be true or false")
    settings = {k: v for k, v in table.items() if k not in FILE_ONLY_KEYS}
    base = file.parent
    if "obstacles" in settings:
        from sailopt.routing.obstacles import load_obstacles_geojson

        settings["obstacles"] = load_obstacles_geojson(base / _file_name(file, "obstacles", settings["obstacles"]))
    if "currents" in settings:
        from sailopt.weather import open_currents

        names = settings["currents"] if isinstance(settings["currents"], list) else [settings["currents"]]
        settings["currents"] = open_currents([base / _file_name(file, "currents", n) for n in names],
                                             hold=table.get("currents_hold", False),
                                             nan_as_zero=table.get("currents_gaps_still", False))
    try:
        RoutingOptions().replace(**settings)
    except ArgumentError as exc:
        raise ArgumentError(f"routing options file {file}: {exc}") from None
    return settings


def _file_name(file: Path, key: str, value: Any) -> str:
    """``value`` of ``key`` as a file name; ArgumentError when it is not text."""
    if not isinstance(value, str) or not value:
        raise ArgumentError(f"routing options file {file}: {key} must name a file, got {value!r}")
    return value
