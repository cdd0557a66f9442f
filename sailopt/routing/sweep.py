"""Departure-time and ensemble sweeps: one least-time route per (departure, member), run on Dask.

"When should I leave, and how sure is the ETA?" :func:`run_sweep` routes every departure of a
regular window through every member of a forecast ensemble, in parallel on
:mod:`dask.distributed` — a :class:`~distributed.LocalCluster` of worker processes by default,
or an existing cluster given by its scheduler address — and returns a :class:`SweepResult`: the
table of runs, the ETA statistics per departure and the best departure.

How the work is split
---------------------
* The coarse roadmap (:func:`~sailopt.routing.passage.coarse_roadmap`) is built **once**, on the
  client, from the first forecast (``forecast``). It depends on the forecast only through its
  grid and a check that the route points are inside the grid at the reference time, which holds
  for every departure inside the forecast's span; so it serves every departure and every member
  on the same grid. Each run then does on its worker what
  :func:`~sailopt.routing.planner.plan_route` does after its coarse roadmap (same nodes, same
  seed, so the same result): the search, the corridor stages round the route found
  (:func:`~sailopt.routing.passage.corridor_stages`) and — unless ``refine=False`` — the
  continuous refinement of :func:`~sailopt.routing.refine.refine_route`. The coarse roadmap
  (with its land mask), polar and obstacles are one task of the graph (not scattered data), so
  the scheduler keeps them and computes them again when the workers holding them die; a worker
  fetches them once from another. Runs that find no route for a reason of
  :data:`~sailopt.routing.passage.WIDENING_REASONS` (the roadmap's edges do not lead to a
  waypoint) are run again on one coarse roadmap of the next, larger detour of
  :data:`~sailopt.routing.passage.DETOURS`, built once for them all: the widening ``plan_route``
  does run by run.
* Forecast data is read **lazily, on the workers**: a task receives file paths, opens the
  member with :func:`~sailopt.weather.open_forecast` and keeps it in a small per-process cache
  (keyed by path, size and modification time), so a worker reads each member once and no wind
  array travels from the client. The paths must therefore be readable by the workers (a shared
  filesystem on a real cluster).
* Each run is one task (``pure=False``) submitted with ``retries``: Dask retries a task that
  raised unexpectedly. Expected failures (a bad member file, a departure outside a member's span,
  no route) are caught in the task and recorded in the run's ``error``, naming the file, while the
  other runs complete. Results are gathered as they finish.

When workers die
----------------
Dask runs the tasks of a dead worker again elsewhere, or on the worker its nanny restarts (the
roadmap task included), so the sweep ends with the table an undisturbed one gives. A run is
*lost* when its future is cancelled (the scheduler went away), when the workers running it died
on each of its tries (:class:`~distributed.KilledWorker`, after
``distributed.scheduler.allowed-failures`` deaths), or when it still waits once the cluster has
had no worker for :data:`CONNECT_TIMEOUT_S`. Then :func:`run_sweep` stops after that pass and
raises :class:`ClusterLostError`, whose ``partial`` is the :class:`SweepResult` of the runs that
finished, the lost ones marked ``not run: ...`` in ``error``.

:mod:`dask` and :mod:`distributed` are imported inside the functions that need them, so
``import sailopt.routing.sweep`` stays light.
"""

from __future__ import annotations

import contextlib
import functools
import itertools
import logging
import math
import os
import re
import time as _time
import warnings
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd

from sailopt.errors import NoRouteError, SailoptError, WeatherDataError
from sailopt.routing.options import RoutingOptions, routing_options
from sailopt.timeutil import format_utc, parse_utc

if TYPE_CHECKING:
    from distributed import Client, Future

    from sailopt.boat import Polar
    from sailopt.routing.passage import CoarseRoadmap
    from sailopt.routing.roadmap import RoadmapStats
    from sailopt.weather import WindField

_LOG = logging.getLogger(__name__)

PathArg = str | os.PathLike
"""A file or directory path."""

RUN_COLUMNS = ("depart", "member", "duration_s", "arrive", "distance_m", "tacks", "gybes", "graph_duration_s", "error")
"""Columns of :attr:`SweepResult.runs`, in order."""

MAX_DEPARTURES = 10_000
"""Largest number of departures of one sweep (guards against a mistyped ``every``)."""

GRID_TOL_DEG = 1e-6
"""Largest difference between a member's grid axes and the roadmap forecast's, degrees."""

CONNECT_TIMEOUT_S = 30.0
"""How long to wait for a scheduler to answer and for workers to appear (at the start, or when all are gone), s."""

_POLL_S = 0.2
"""Interval at which the client looks for finished runs and live workers while it waits, s."""

_NOT_RUN = "not run: the cluster lost its workers"
_NOT_RUN_KILLED = "not run: its workers died on each try (KilledWorker)"

LOOPBACK_HTTP = {"dashboard_address": "127.0.0.1:0"}
"""Scheduler options of the LocalCluster: its HTTP (metrics) server on a free loopback port, no dashboard."""

_FORECAST_CACHE_SIZE = 4
"""Forecasts kept open per worker process."""

_UNITS_S = {
    "s": 1, "sec": 1, "second": 1, "seconds": 1,
    "min": 60, "minute": 60, "minutes": 60,
    "h": 3600, "hr": 3600, "hour": 3600, "hours": 3600,
    "d": 86400, "day": 86400, "days": 86400,
    "w": 604800, "week": 604800, "weeks": 604800,
}
_NUMBER = r"(\d+(?:\.\d*)?|\.\d+)"
_SHORT_PART = re.compile(rf"\s*{_NUMBER}\s*([a-z]+)\s*")
_ISO = re.compile(
    rf"P(?:{_NUMBER}W)?(?:{_NUMBER}D)?(?:T(?:{_NUMBER}H)?(?:{_NUMBER}M)?(?:{_NUMBER}S)?)?"
)


class SweepError(SailoptError, ValueError):
    """A sweep argument is malformed (duration, window, output format) or the cluster is unusable."""


class ClusterLostError(SailoptError, RuntimeError):
    """The cluster lost its workers before every run finished.

    Parameters
    ----------
    message : str
        What was lost.
    partial : SweepResult
        The runs that finished (kept as the attribute ``partial``); those that did not have
        ``error`` ``"not run: ..."``.
    """

    def __init__(self, message: str, partial: SweepResult) -> None:
        super().__init__(message)
        self.partial = partial


# ----------------------------------------------------------------------------- departures


def parse_duration(text: str) -> np.timedelta64:
    """Parse a positive duration: ``6h``, ``90min``, ``1h30min``, ``2d`` or ISO 8601 ``PT6H``, ``P1DT12H``.

    Short form: one or more ``<number><unit>`` parts, units ``s``/``sec``, ``min``, ``h``/``hr``,
    ``d``, ``w`` (and their long names), case-insensitive. ISO 8601 form:
    ``P[nW][nD][T[nH][nM][nS]]``; years and months are refused (their length varies).

    Parameters
    ----------
    text : str
        The duration.

    Returns
    -------
    numpy.timedelta64
        The duration, second resolution.

    Raises
    ------
    SweepError
        Unparsable text, a unit of months or years, a zero duration or one finer than a second.
    """
    cleaned = str(text).strip()
    seconds = _iso_seconds(cleaned.upper()) if cleaned.upper().startswith("P") else _short_seconds(cleaned.lower())
    if seconds is None:
        raise SweepError(
            f"not a duration: {text!r} (expected e.g. 6h, 90min, 1h30min, PT6H or P1DT12H)"
        )
    whole = round(seconds)
    if whole <= 0 or abs(seconds - whole) > 1e-6:
        raise SweepError(f"duration {text!r} must be a positive whole number of seconds")
    return np.timedelta64(int(whole), "s")


def _short_seconds(text: str) -> float | None:
    total, pos = 0.0, 0
    while pos < len(text):
        match = _SHORT_PART.match(text, pos)
        if match is None or match.group(2) not in _UNITS_S:
            return None
        total += float(match.group(1)) * _UNITS_S[match.group(2)]
        pos = match.end()
    return total if text else None


def _iso_seconds(text: str) -> float | None:
    match = _ISO.fullmatch(text)
    if match is None or text in ("P", "PT") or text.endswith("T"):
        return None
    weights = (604800, 86400, 3600, 60, 1)
    return sum(float(value) * w for value, w in zip(match.groups(), weights, strict=True) if value is not None)


def departure_times(depart_from: Any, depart_to: Any, every: Any) -> np.ndarray:
    """Departures ``depart_from, depart_from + every, ...`` up to and including ``depart_to``.

    Parameters
    ----------
    depart_from, depart_to : numpy.datetime64 or str
        First and latest departure, UTC (ISO 8601 text accepted; no offset means UTC).
    every : numpy.timedelta64 or str
        Interval; text is read by :func:`parse_duration`.

    Returns
    -------
    numpy.ndarray of datetime64[s]

    Raises
    ------
    SweepError
        ``depart_to`` before ``depart_from``, a bad interval, or more than ``MAX_DEPARTURES``.
    """
    first, last = (_utc(value, name) for value, name in ((depart_from, "depart_from"), (depart_to, "depart_to")))
    step = parse_duration(every) if isinstance(every, str) else np.timedelta64(every, "s")
    if step <= np.timedelta64(0, "s"):
        raise SweepError(f"the departure interval must be positive, got {every!r}")
    if last < first:
        raise SweepError(f"the latest departure {format_utc(last)} is before the first {format_utc(first)}")
    count = int((last - first) // step) + 1
    if count > MAX_DEPARTURES:
        raise SweepError(f"{count} departures from {format_utc(first)} to {format_utc(last)} every "
                         f"{every}: more than {MAX_DEPARTURES}; use a longer interval")
    return first + step * np.arange(count)


def _utc(value: Any, name: str) -> np.datetime64:
    if isinstance(value, str):
        try:
            return parse_utc(value)
        except ValueError as exc:
            raise SweepError(f"{name}: {exc}") from None
    moment = np.datetime64(value, "s")
    if np.isnat(moment):
        raise SweepError(f"{name} must be a valid time, got {value!r}")
    return moment


# ----------------------------------------------------------------------------- worker side


@dataclass(frozen=True, eq=False)
class _Shared:
    """What every run needs besides its member and departure; scattered to the workers once."""

    coarse: CoarseRoadmap
    points: tuple[tuple[float, float], ...]
    polar: Polar
    options: RoutingOptions
    grid_lat: np.ndarray
    grid_lon: np.ndarray


def _stamp(paths: tuple[str, ...]) -> tuple[tuple[int, int] | None, ...]:
    """Size and modification time of each path (None if missing), so an edited file is re-read."""
    out = []
    for path in paths:
        try:
            info = os.stat(path)
        except OSError:
            out.append(None)
        else:
            out.append((info.st_size, info.st_mtime_ns))
    return tuple(out)


@functools.lru_cache(maxsize=_FORECAST_CACHE_SIZE)
def _open_cached(paths: tuple[str, ...], stamp: tuple[tuple[int, int] | None, ...]) -> WindField:
    """:func:`open_forecast` of ``paths``, cached per process (``stamp`` is part of the key)."""
    from sailopt.weather import open_forecast

    _LOG.debug("worker %d opens %s (%s)", os.getpid(), paths, stamp)
    return open_forecast(list(paths))


def _route_run(shared: _Shared, paths: tuple[str, ...], start_s: float) -> dict[str, Any]:
    """One run, on a worker: open (or reuse) the member, check it, route it from the shared coarse roadmap.

    The steps after the coarse roadmap (its search, the corridor stages, the refinement) are
    those of :func:`~sailopt.routing.planner.plan_route`.
    Returns a dict with ``duration_s``, ``arrive`` (datetime64[s]), ``distance_m``, ``tacks``,
    ``gybes``, ``graph_duration_s``, or with ``error`` (the message of the
    :class:`SailoptError` that stopped it; with ``widen`` True for the no-route reasons for
    which ``plan_route`` widens its region, :func:`~sailopt.routing.passage.widens`).
    """
    from sailopt.routing.passage import corridor_stages, widens
    from sailopt.routing.planner import departure_seconds, refine_graph_route

    options = shared.options
    try:
        wind = _open_cached(paths, _stamp(paths))
        same = (wind.lat.shape == shared.grid_lat.shape and wind.lon.shape == shared.grid_lon.shape
                and np.allclose(wind.lat, shared.grid_lat, rtol=0.0, atol=GRID_TOL_DEG)
                and np.allclose(wind.lon, shared.grid_lon, rtol=0.0, atol=GRID_TOL_DEG))
        if not same:
            raise WeatherDataError(
                f"{', '.join(paths)}: grid ({wind.lat.size}x{wind.lon.size}, lat {wind.lat[0]:g}..{wind.lat[-1]:g}, "
                f"lon {wind.lon[0]:g}..{wind.lon[-1]:g}) differs from the forecast the roadmap was built on "
                f"({shared.grid_lat.size}x{shared.grid_lon.size}, lat {shared.grid_lat[0]:g}..{shared.grid_lat[-1]:g}, "
                f"lon {shared.grid_lon[0]:g}..{shared.grid_lon[-1]:g})"
            )
        departure_seconds(wind, start_s)
        graph_route = corridor_stages(shared.coarse, wind, shared.polar, shared.points, start_s, seed=options.seed,
                                      obstacles=options.obstacles, land_margin_m=options.land_margin_m,
                                      tack_time_s=options.tack_time_s, gybe_time_s=options.gybe_time_s,
                                      conditions=options.conditions).route
        route = refine_graph_route(graph_route, wind, shared.polar, options).route if options.refine else graph_route
    except NoRouteError as exc:
        return {"error": str(exc), "widen": widens(exc)}
    except SailoptError as exc:
        return {"error": str(exc)}
    return {"duration_s": route.duration_s, "arrive": route.arrive, "distance_m": route.distance_m,
            "tacks": route.tacks, "gybes": route.gybes, "graph_duration_s": graph_route.duration_s}


# ----------------------------------------------------------------------------- result


@dataclass(frozen=True)
class BestDeparture:
    """The departure with the shortest median passage across members.

    Attributes
    ----------
    depart : numpy.datetime64
        Departure, UTC (second resolution).
    duration_s : float
        Median passage time across the members that routed, s.
    min_duration_s, max_duration_s : float
        Shortest and longest passage across those members, s.
    arrive : numpy.datetime64
        ``depart + duration_s`` rounded to the second.
    members : int
        Number of members the statistics are over.
    """

    depart: np.datetime64
    duration_s: float
    min_duration_s: float
    max_duration_s: float
    arrive: np.datetime64
    members: int

    def __post_init__(self) -> None:
        if not (0 < self.min_duration_s <= self.duration_s <= self.max_duration_s < math.inf):
            raise SweepError(f"inconsistent best departure durations {self.min_duration_s}, "
                             f"{self.duration_s}, {self.max_duration_s}")
        if self.members < 1:
            raise SweepError(f"a best departure needs at least one member, got {self.members}")

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: ``depart``, ``arrive`` (ISO 8601 UTC), durations (s), ``members``."""
        return {"depart": format_utc(self.depart), "duration_s": self.duration_s,
                "min_duration_s": self.min_duration_s, "max_duration_s": self.max_duration_s,
                "arrive": format_utc(self.arrive), "members": self.members}


@dataclass(frozen=True, eq=False)
class SweepResult:
    """All runs of a sweep, the ETA statistics per departure and the best departure.

    Parameters
    ----------
    runs : pandas.DataFrame
        One row per (departure, member), sorted by departure then member order, with columns
        ``RUN_COLUMNS``: ``depart`` and ``arrive`` (datetime64, UTC; NaT on failure),
        ``member`` (the member's path as given), ``duration_s`` and ``distance_m`` (s, m; NaN on
        failure), ``tacks``, ``gybes`` (nullable ``Int64``, NA on failure), ``graph_duration_s``
        (the roadmap route's passage before refinement, s), ``error`` (None, or why the run
        failed).
    roadmap : RoadmapStats
        Statistics of the shared coarse roadmap of the first detour (runs that found no route
        there for a reason of :data:`~sailopt.routing.passage.WIDENING_REASONS` were run again on
        the coarse roadmap of the next of :data:`~sailopt.routing.passage.DETOURS`, as
        ``plan_route`` does); each run's corridor stages are its own.
    timings_s : dict of str to float
        Wall time of ``"roadmap"`` (build on the client), ``"sweep"`` (connecting to, or
        starting, the cluster and all runs) and ``"total"``, s.
    workers : int
        Dask workers when the runs were submitted.

    Attributes
    ----------
    best : BestDeparture or None
        Derived: see :meth:`by_departure`; None when no departure routed.
    """

    runs: pd.DataFrame
    roadmap: RoadmapStats
    timings_s: dict[str, float]
    workers: int
    best: BestDeparture | None = field(init=False)

    def __post_init__(self) -> None:
        if tuple(self.runs.columns) != RUN_COLUMNS:
            raise SweepError(f"runs must have the columns {RUN_COLUMNS}, got {tuple(self.runs.columns)}")
        if self.workers < 0:
            raise SweepError(f"workers must be >= 0, got {self.workers}")
        object.__setattr__(self, "best", self._best())

    def by_departure(self) -> pd.DataFrame:
        """Passage statistics per departure over the members that routed.

        Returns
        -------
        pandas.DataFrame
            Indexed by ``depart``; columns ``min_s``, ``median_s``, ``max_s`` (s; NaN when no
            member routed), ``routed`` and ``runs`` (counts), and ``eligible``: True when as
            many members routed as at the best-covered departure. A departure where some member
            that routes elsewhere finds no route is not eligible, so the best departure is not
            chosen on partial information; a member that fails everywhere (a bad file) does not
            disqualify any departure.
        """
        grouped = self.runs.groupby("depart", sort=True)["duration_s"]
        table = pd.DataFrame({
            "min_s": grouped.min(), "median_s": grouped.median(), "max_s": grouped.max(),
            "routed": grouped.count(), "runs": grouped.size(),
        })
        table["eligible"] = (table["routed"] > 0) & (table["routed"] == table["routed"].max())
        return table

    def _best(self) -> BestDeparture | None:
        table = self.by_departure()
        eligible = table[table["eligible"]]
        if eligible.empty:
            return None
        depart = eligible["median_s"].idxmin()  # first (earliest) of equal minima
        row = eligible.loc[depart]
        moment = np.datetime64(depart, "s")
        median = float(row["median_s"])
        return BestDeparture(
            depart=moment, duration_s=median, min_duration_s=float(row["min_s"]),
            max_duration_s=float(row["max_s"]), arrive=moment + np.timedelta64(round(median), "s"),
            members=int(row["routed"]),
        )

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: ``runs`` (one object per run), ``best``, ``roadmap``, ``timings_s``, ``workers``.

        Each run has ``depart``, ``member``, ``duration_s``, ``arrive``, ``distance_m``,
        ``tacks``, ``gybes``, ``graph_duration_s`` and ``error``; times are ISO 8601 UTC, missing
        values None.

        Returns
        -------
        dict
            The JSON-ready sweep.
        """
        runs = []
        for row in self.runs.itertuples(index=False):
            ok = row.error is None
            runs.append({
                "depart": format_utc(np.datetime64(row.depart, "s")),
                "member": row.member,
                "duration_s": float(row.duration_s) if ok else None,
                "arrive": format_utc(np.datetime64(row.arrive, "s")) if ok else None,
                "distance_m": float(row.distance_m) if ok else None,
                "tacks": int(row.tacks) if ok else None,
                "gybes": int(row.gybes) if ok else None,
                "graph_duration_s": float(row.graph_duration_s) if ok else None,
                "error": row.error,
            })
        stats = self.roadmap
        return {
            "runs": runs,
            "best": self.best.to_dict() if self.best is not None else None,
            "roadmap": {"nodes": stats.n_nodes, "edges": stats.n_edges, "mean_degree": stats.mean_degree},
            "timings_s": dict(self.timings_s),
            "workers": self.workers,
        }

    def write(self, path: PathArg) -> Path:
        """Write the runs atomically: ``.csv`` (one row per run) or ``.nc`` (netCDF4).

        The netCDF file holds ``duration_s``, ``arrive``, ``distance_m``, ``tacks``, ``gybes``,
        ``graph_duration_s`` and ``error`` (empty string when the run routed) on the dimensions ``depart`` and
        ``member``.

        Parameters
        ----------
        path : str or os.PathLike
            Output file, ``.csv`` or ``.nc``.

        Returns
        -------
        pathlib.Path
            The written file.

        Raises
        ------
        SweepError
            Any other extension.
        """
        from sailopt.fileio import atomic_path

        target = Path(path)
        suffix = target.suffix.lower()
        if suffix not in (".csv", ".nc"):
            raise SweepError(f"cannot write a sweep to {os.fspath(path)!r}: use .csv or .nc")
        with atomic_path(target) as tmp:
            if suffix == ".csv":
                table = self.runs.copy()
                for name in ("depart", "arrive"):
                    table[name] = [format_utc(np.datetime64(t, "s")) if not pd.isna(t) else "" for t in table[name]]
                table.to_csv(tmp, index=False)
            else:
                self._dataset().to_netcdf(tmp, engine="h5netcdf")
        return target

    def _dataset(self) -> Any:
        import xarray as xr

        departs = pd.unique(self.runs["depart"])
        members = pd.unique(self.runs["member"])
        table = self.runs.set_index(["depart", "member"]).reindex(pd.MultiIndex.from_product([departs, members]))
        shape = (departs.size, members.size)

        def grid(column: str) -> np.ndarray:
            values = table[column]
            if values.dtype == "Int64":
                values = values.astype(float)  # NaN where the run failed
            return values.to_numpy().reshape(shape)

        dims = ("depart", "member")
        ds = xr.Dataset(
            {
                "duration_s": (dims, grid("duration_s").astype(float), {"units": "s", "long_name": "passage time"}),
                "arrive": (dims, grid("arrive").astype("datetime64[ns]"), {"long_name": "arrival time, UTC"}),
                "distance_m": (dims, grid("distance_m").astype(float), {"units": "m", "long_name": "distance sailed"}),
                "tacks": (dims, grid("tacks"), {"long_name": "number of tacks"}),
                "gybes": (dims, grid("gybes"), {"long_name": "number of gybes"}),
                "graph_duration_s": (dims, grid("graph_duration_s").astype(float),
                                     {"units": "s", "long_name": "passage time of the roadmap route, unrefined"}),
                "error": (dims, np.where(pd.isna(grid("error")), "", grid("error")).astype(str),
                          {"long_name": "why the run failed, empty when it routed"}),
            },
            coords={"depart": ("depart", np.asarray(departs, dtype="datetime64[ns]")),
                    "member": ("member", np.asarray(members, dtype=str))},
            attrs={"title": "sailopt departure/ensemble sweep", "roadmap_nodes": self.roadmap.n_nodes},
        )
        if self.best is not None:
            ds.attrs.update(best_depart=format_utc(self.best.depart), best_duration_s=self.best.duration_s)
        return ds


# ----------------------------------------------------------------------------- driver


@contextlib.contextmanager
def _quiet_distributed() -> Iterator[None]:
    """Keep the ``distributed`` logger at WARNING or above while sailopt runs its own cluster.

    Dask sets it to INFO, and its records reach the application's root handlers; they are kept
    when sailopt itself logs at DEBUG (``sailopt -v``).
    """
    logger = logging.getLogger("distributed")
    old = logger.level
    if not _LOG.isEnabledFor(logging.DEBUG) and logger.getEffectiveLevel() < logging.WARNING:
        logger.setLevel(logging.WARNING)
    try:
        yield
    finally:
        logger.setLevel(old)


@contextlib.contextmanager
def _connect(scheduler: str | None, workers: int | None, client: Client | None) -> Iterator[Client]:
    """The client to run on: the caller's, one connected to ``scheduler``, or a new LocalCluster's."""
    from distributed import Client, LocalCluster

    if client is not None:
        yield client
        return
    with _quiet_distributed():
        if scheduler is not None:
            try:
                remote = Client(scheduler, timeout=CONNECT_TIMEOUT_S)
            except (OSError, TimeoutError, ValueError) as exc:
                raise SweepError(f"cannot connect to the dask scheduler at {scheduler}: {exc}") from None
            with remote:
                try:
                    remote.wait_for_workers(workers or 1, timeout=CONNECT_TIMEOUT_S)
                except TimeoutError:
                    raise SweepError(f"the dask scheduler at {scheduler} has {len(remote.nthreads())} "
                                     f"worker(s); waited {CONNECT_TIMEOUT_S:g} s for {workers or 1}") from None
                yield remote
            return
        with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                          dashboard_address=None, scheduler_kwargs=LOOPBACK_HTTP) as cluster, \
                Client(cluster) as local:
            yield local


def _identity(value: Any) -> Any:
    """``value``, as a task: the scheduler keeps its graph and can compute it again, unlike scattered data."""
    return value


def _dispatch(
    dask_client: Client, shared: _Shared, runs: list[tuple[tuple[str, ...], np.datetime64]],
    keys: list[tuple[int, int]], retries: int,
) -> Iterator[tuple[tuple[int, int], dict[str, Any]]]:
    """Submit one :func:`_route_run` per ``(member paths, departure)`` and yield ``(key, result)`` as they end.

    A lost run (see the module docstring) is yielded with its ``error`` and ``lost`` True; once the
    cluster has had no worker for :data:`CONNECT_TIMEOUT_S`, every run still waiting is.
    """
    from distributed import as_completed

    with warnings.catch_warnings():  # the roadmap is in the graph on purpose, sent once
        warnings.filterwarnings("ignore", message="Sending large graph", category=UserWarning)
        shared_future = dask_client.submit(_identity, shared, pure=False)
    pending = {
        dask_client.submit(_route_run, shared_future, paths, float(depart.astype(np.int64)),
                           pure=False, retries=retries): key
        for (paths, depart), key in zip(runs, keys)
    }
    finished = as_completed(list(pending))
    seen_worker = _time.monotonic()
    try:
        while not finished.is_empty():
            batch = finished.next_batch(block=False)
            for future in batch:
                out = _outcome(future)
                if out is None:
                    finished.add(future)
                else:
                    yield pending.pop(future), out  # dropping the last reference releases the result on the cluster
            if not batch:
                if _has_workers(dask_client):
                    seen_worker = _time.monotonic()
                elif _time.monotonic() - seen_worker > CONNECT_TIMEOUT_S:
                    break
                _time.sleep(_POLL_S)
        for key in pending.values():
            yield key, {"error": _NOT_RUN, "lost": True}
    finally:
        if dask_client.status == "running":  # a closed client has cancelled them already
            dask_client.cancel([*pending, shared_future])


def _outcome(future: Future) -> dict[str, Any] | None:
    """A done run's result, its error, or a lost run; None when its result died with its worker (it is computed again)."""
    from distributed import KilledWorker

    if future.status in ("pending", "lost"):
        return None
    if future.status == "finished":
        try:
            return future.result(timeout=CONNECT_TIMEOUT_S)
        except TimeoutError:
            return None
    if future.status == "cancelled":
        return {"error": _NOT_RUN, "lost": True}
    exc = future.exception()
    if isinstance(exc, KilledWorker):
        return {"error": _NOT_RUN_KILLED, "lost": True}
    return {"error": f"{type(exc).__name__}: {exc}"}


def _has_workers(dask_client: Client) -> bool:
    """Whether the scheduler has a worker (False when it does not answer or the client is closed)."""
    try:
        return dask_client.status == "running" and bool(dask_client.nthreads())
    except OSError:
        return False


def run_sweep(
    forecast: PathArg | Sequence[PathArg],
    polar: Polar,
    points: Sequence[tuple[float, float]],
    *,
    depart_from: Any,
    depart_to: Any,
    every: Any,
    members: Sequence[PathArg] = (),
    options: RoutingOptions | None = None,
    scheduler: str | None = None,
    workers: int | None = None,
    client: Client | None = None,
    retries: int = 2,
    progress: Callable[[int, int], None] | None = None,
    **settings: Any,
) -> SweepResult:
    """Route every departure of a window through every forecast member, in parallel on Dask.

    Parameters
    ----------
    forecast : path or sequence of paths
        The forecast (GRIB/netCDF files or a directory, as :func:`~sailopt.weather.open_forecast`
        takes): the roadmap is built on its grid, and it is the first member.
    polar : sailopt.boat.Polar
        Boat polar.
    points : sequence of (lat, lon)
        Start, via points, goal, degrees.
    depart_from, depart_to : numpy.datetime64 or str
        First and latest departure, UTC; both inside the forecast's span.
    every : numpy.timedelta64 or str
        Interval between departures (``"6h"``, ``"90min"``, ``"PT6H"``; see :func:`parse_duration`).
    members : sequence of paths
        Further ensemble members, one forecast (a file or a directory) each, on the forecast's
        grid; a member that is the forecast itself is skipped.
    options : RoutingOptions, optional
        As for :func:`~sailopt.routing.planner.plan_route`: every run is routed with them.
    scheduler : str, optional
        Address of an existing Dask scheduler (``tcp://host:port``); default a new LocalCluster
        of worker processes (one thread each) on 127.0.0.1, closed at the end.
    workers : int, optional
        Worker processes of the LocalCluster (default: one per CPU); with ``scheduler``, the
        number of workers to wait for (default 1); unused with ``client``.
    client : distributed.Client, optional
        Run on this client instead (not closed); excludes ``scheduler``. Give its workers one
        thread each when ``refine`` is on: the refinement's IPOPT solver is not known to be
        thread-safe.
    retries : int
        Times Dask re-runs a task that raised an unexpected exception (a worker's death is not
        counted here: Dask runs its tasks again elsewhere).
    progress : callable, optional
        ``progress(done, total)`` on the client as runs complete.
    **settings
        Fields of :class:`~sailopt.routing.options.RoutingOptions` overriding those of ``options``.

    Returns
    -------
    SweepResult
        The table of runs, the ETA statistics per departure and the best departure.

    Raises
    ------
    SweepError
        Bad window or interval, both ``scheduler`` and ``client``, unreachable scheduler.
    ClusterLostError
        Some runs did not finish because the cluster lost its workers; ``partial`` holds the
        others (see the module docstring).
    OutOfDomainError
        A departure of the window is outside the forecast's span.
    WeatherDataError
        The forecast (not a member) cannot be read.
    sailopt.routing.roadmap.InvalidPointError, NoRouteError
        From the roadmap build: a route point on land or outside the grid, a point without edges.
    """
    from sailopt.routing.passage import DETOURS, coarse_roadmap
    from sailopt.routing.planner import departure_seconds
    from sailopt.weather import open_forecast

    t_begin = _time.perf_counter()
    options = routing_options(options, settings)
    if scheduler is not None and client is not None:
        raise SweepError("give a scheduler address or a client, not both")
    if workers is not None and workers < 1:
        raise SweepError(f"workers must be at least 1, got {workers}")
    if retries < 0:
        raise SweepError(f"retries must be >= 0, got {retries}")
    departs = departure_times(depart_from, depart_to, every)
    base_paths = _path_tuple(forecast)
    member_paths = [base_paths]
    labels = [" ".join(os.fspath(p) for p in ([forecast] if isinstance(forecast, str | os.PathLike) else forecast))]
    for member in members:
        paths = _path_tuple(member)
        if paths in member_paths:
            _LOG.info("member %s is already in the sweep; skipped", os.fspath(member))
            continue
        member_paths.append(paths)
        labels.append(os.fspath(member))

    wind = open_forecast(list(base_paths))
    for moment in (departs[0], departs[-1]):
        departure_seconds(wind, moment)

    def shared_roadmap(wind: WindField, detour: float) -> tuple[_Shared, RoadmapStats, float]:
        t0 = _time.perf_counter()
        coarse = coarse_roadmap(wind, points, nodes=options.nodes, detour=detour, seed=options.seed,
                                obstacles=options.obstacles, land_margin_m=options.land_margin_m, time=departs[0])
        shared = _Shared(
            coarse=coarse, points=tuple((float(a), float(b)) for a, b in points), polar=polar, options=options,
            grid_lat=np.asarray(wind.lat), grid_lon=np.asarray(wind.lon),
        )
        return shared, coarse.roadmap.stats, _time.perf_counter() - t0

    shared, roadmap_stats, roadmap_s = shared_roadmap(wind, DETOURS[0])  # before any cluster starts
    first_roadmap_s = roadmap_s
    del wind  # the workers read the members; a wider roadmap reopens the forecast
    jobs = [(m, d) for m in range(len(member_paths)) for d in range(departs.size)]
    results: dict[tuple[int, int], dict[str, Any]] = {}
    t_connect = _time.perf_counter()
    with _connect(scheduler, workers, client) as dask_client:
        n_workers = len(dask_client.nthreads())
        _LOG.info("sweep: %d departures x %d members on %d workers (%s)", departs.size, len(member_paths),
                  n_workers, dask_client.scheduler.address)
        todo, total, done = jobs, len(jobs), 0
        for detour, wider in itertools.pairwise([*DETOURS, None]):
            for job, out in _dispatch(dask_client, shared, [(member_paths[m], departs[d]) for m, d in todo],
                                      todo, retries):
                results[job] = out
                if out.get("lost"):
                    continue
                done += 1
                if progress is not None:
                    progress(done, total)
            lost = sum(bool(results[job].get("lost")) for job in todo)
            todo = [job for job in todo if results[job].get("widen")]
            if lost or not todo or wider is None:
                break
            _LOG.warning("%d run(s) found no route with paths up to %.1f x each leg; widening the roadmap's "
                         "region to %.1f x for them", len(todo), 1 + detour, 1 + wider)
            total += len(todo)
            shared, _, seconds = shared_roadmap(open_forecast(list(base_paths)), wider)
            roadmap_s += seconds
    sweep_s = _time.perf_counter() - t_connect - (roadmap_s - first_roadmap_s)  # wider roadmaps count as roadmap

    rows = []
    for m, d in jobs:
        out = results[(m, d)]
        error = out.get("error")
        rows.append({
            "depart": departs[d], "member": labels[m],
            "duration_s": out.get("duration_s", np.nan),
            "arrive": out.get("arrive", np.datetime64("NaT", "s")),
            "distance_m": out.get("distance_m", np.nan),
            "tacks": out.get("tacks", np.nan), "gybes": out.get("gybes", np.nan),
            "graph_duration_s": out.get("graph_duration_s", np.nan), "error": error,
        })
    table = pd.DataFrame(rows, columns=list(RUN_COLUMNS)).astype(
        {"depart": "datetime64[ns]", "arrive": "datetime64[ns]", "duration_s": float, "distance_m": float,
         "tacks": "Int64", "gybes": "Int64", "graph_duration_s": float, "error": object})
    table = table.sort_values(["depart"], kind="stable").reset_index(drop=True)
    table["error"] = table["error"].where(table["error"].notna(), None)
    failed = table["error"].notna() & ~table["error"].isin([_NOT_RUN, _NOT_RUN_KILLED])  # lost: said once, by the error
    for label, group in table[failed].groupby("member", sort=False):
        _LOG.warning("member %s: %d of %d runs failed: %s", label, len(group), departs.size, group["error"].iloc[0])
    result = SweepResult(runs=table, roadmap=roadmap_stats, workers=n_workers,
                         timings_s={"roadmap": roadmap_s, "sweep": sweep_s, "total": _time.perf_counter() - t_begin})
    if lost:
        raise ClusterLostError(f"the dask cluster lost its workers: {lost} of {len(jobs)} runs did not finish",
                               result)
    return result


def _path_tuple(paths: PathArg | Sequence[PathArg]) -> tuple[str, ...]:
    """Absolute paths as a tuple of str (the workers may run in another folder)."""
    items = [paths] if isinstance(paths, str | os.PathLike) else list(paths)
    if not items:
        raise SweepError("a forecast needs at least one file")
    return tuple(os.path.abspath(os.path.expanduser(p)) for p in items)
