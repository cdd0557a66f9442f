"""Sweeps whose workers die: killed, restarted by their nanny, dying on each try, or all lost for good.

Workers are killed from the client's ``progress`` hook, when a result arrives, so what has finished
at that moment is known: no sleeps, no races on timing.
"""

from __future__ import annotations

import contextlib
import os
import signal
from collections.abc import Iterator

import dask
import numpy as np
import pandas as pd
import pytest
from test_sweep import CLUSTER_TIMEOUT_S, NODES, POINTS, SAMPLE, dask_processes

from sailopt.boat import ROBOTIC_SAILBOAT_POLAR_PATH, robotic_sailboat_polar
from sailopt.cli import main
from sailopt.routing.sweep import LOOPBACK_HTTP, ClusterLostError, SailoptError, run_sweep

distributed = pytest.importorskip("distributed")

WINDOW = {"depart_from": "2026-01-15T00:00Z", "depart_to": "2026-01-16T00:00Z", "every": "6h"}  # 5 runs
NO_WORKER_WAIT_S = 3.0
"""CONNECT_TIMEOUT_S in these tests: how long a sweep waits for a worker once all are gone, s."""
NOT_RUN = "not run: the cluster lost its workers"

# a longer passage on a denser roadmap, so that runs last long enough to kill a worker mid-sweep
KILL_POINTS = [(46.5, -5.0), (44.5, -8.0)]
KILL_NODES = 2000
KILL_WINDOW = {"depart_from": "2026-01-15T00:00Z", "depart_to": "2026-01-17T18:00Z", "every": "3h"}


@pytest.fixture(scope="module")
def polar():
    return robotic_sailboat_polar()


@pytest.fixture(scope="module")
def in_process():
    """A LocalCluster of one single-thread worker in this process: the undisturbed runs."""
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None,
                                  scheduler_kwargs=LOOPBACK_HTTP) as cluster, distributed.Client(cluster) as client:
        yield client


@pytest.fixture(scope="module")
def reference(in_process, polar):
    """The undisturbed sweep: 5 departures of the forecast, without refinement."""
    result = run_sweep(SAMPLE, polar, POINTS, nodes=NODES, refine=False, client=in_process, **WINDOW)
    assert result.runs["error"].isna().all()
    return result


@contextlib.contextmanager
def worker_processes(n_workers: int) -> Iterator[tuple[distributed.LocalCluster, distributed.Client]]:
    """A LocalCluster of ``n_workers`` single-thread worker processes, each with its nanny (Dask's default)."""
    with distributed.LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                                  dashboard_address=None, scheduler_kwargs=LOOPBACK_HTTP) as cluster, \
            distributed.Client(cluster) as client:
        yield cluster, client


def on_first_result(action):
    """A ``progress`` hook that calls ``action()`` once, when the first run has finished."""
    def hook(done: int, total: int) -> None:
        if done == 1:
            action()
    return hook


def assert_partial(partial: pd.DataFrame, reference: pd.DataFrame, lost_error: str) -> pd.Series:
    """The runs that finished are the reference's, the others marked ``lost_error``; returns which were lost."""
    lost = partial["error"] == lost_error
    assert lost.any() and not lost.all()
    assert (partial["error"].isna() | lost).all()
    assert partial.loc[lost, "duration_s"].isna().all() and partial.loc[lost, "arrive"].isna().all()
    pd.testing.assert_frame_equal(partial[~lost], reference[~lost])
    return lost


def test_nanny_restarted_worker_picks_the_sweep_up(reference, polar) -> None:
    # One worker holding the roadmap task and the runs: killed when the first result arrives, so
    # every other run, and the roadmap they need, is computed again on the worker its nanny starts.
    with worker_processes(1) as (_, own):
        (pid,) = own.run(os.getpid).values()
        result = run_sweep(SAMPLE, polar, POINTS, nodes=NODES, refine=False, client=own,
                           progress=on_first_result(lambda: os.kill(pid, signal.SIGKILL)), **WINDOW)
        (restarted,) = own.run(os.getpid).values()
    assert restarted != pid
    pd.testing.assert_frame_equal(result.runs, reference.runs)


def test_killed_worker_loses_no_result(in_process, polar) -> None:
    reference = run_sweep(SAMPLE, polar, KILL_POINTS, nodes=KILL_NODES, refine=False, client=in_process,
                          **KILL_WINDOW)
    assert reference.runs["error"].isna().all()
    with worker_processes(2) as (_, own):
        pids = own.run(os.getpid)
        killed: dict[str, int] = {}

        def kill_a_busy_worker() -> None:
            busy = {address: len(keys) for address, keys in own.processing().items() if keys}
            address = max(busy, key=busy.get)
            killed[address] = busy[address]
            os.kill(pids[address], signal.SIGKILL)

        result = run_sweep(SAMPLE, polar, KILL_POINTS, nodes=KILL_NODES, refine=False, client=own,
                           progress=on_first_result(kill_a_busy_worker), **KILL_WINDOW)
        (address, in_flight), = killed.items()
        assert in_flight >= 1
        assert pids[address] not in own.run(os.getpid).values()
    assert result.runs["error"].isna().all()
    pd.testing.assert_frame_equal(result.runs, reference.runs)


def test_runs_whose_workers_die_on_each_try_are_lost(reference, polar) -> None:
    # allowed-failures 0: a run on a worker that dies is KilledWorker at once; the runs queued
    # after it complete on the restarted worker, then the sweep says what it lost.
    with dask.config.set({"distributed.scheduler.allowed-failures": 0}), worker_processes(1) as (_, own):
        (pid,) = own.run(os.getpid).values()
        with pytest.raises(ClusterLostError) as caught:
            run_sweep(SAMPLE, polar, POINTS, nodes=NODES, refine=False, client=own,
                      progress=on_first_result(lambda: os.kill(pid, signal.SIGKILL)), **WINDOW)
    lost = assert_partial(caught.value.partial.runs, reference.runs,
                          "not run: its workers died on each try (KilledWorker)")
    assert str(caught.value) == f"the dask cluster lost its workers: {lost.sum()} of 5 runs did not finish"


@pytest.mark.parametrize("loss", ["scale to 0", "close"])
def test_losing_every_worker_keeps_the_finished_runs(reference, polar, monkeypatch, loss) -> None:
    # "scale to 0": the scheduler stays, with no worker, until the sweep stops waiting for one;
    # "close": the scheduler goes too, and the client cancels what was left.
    monkeypatch.setattr("sailopt.routing.sweep.CONNECT_TIMEOUT_S", NO_WORKER_WAIT_S)
    with worker_processes(2) as (cluster, own):
        lose = (lambda: cluster.scale(0)) if loss == "scale to 0" else cluster.close
        with pytest.raises(ClusterLostError) as caught:
            run_sweep(SAMPLE, polar, POINTS, nodes=NODES, refine=False, client=own,
                      progress=on_first_result(lose), **WINDOW)
        assert not own.nthreads() if loss == "scale to 0" else own.status == "closed"
    error = caught.value
    assert isinstance(error, SailoptError) and isinstance(error, RuntimeError)
    lost = assert_partial(error.partial.runs, reference.runs, NOT_RUN)
    assert str(error) == f"the dask cluster lost its workers: {lost.sum()} of 5 runs did not finish"
    assert error.partial.best is not None and error.partial.workers == 2


def test_cli_writes_the_partial_table_and_exits_2(reference, tmp_path, monkeypatch, capsys) -> None:
    # A scheduler whose only worker (no nanny) is killed when the first result arrives: nothing
    # comes back, the sweep stops waiting after CONNECT_TIMEOUT_S.
    monkeypatch.setattr("sailopt.routing.sweep.CONNECT_TIMEOUT_S", NO_WORKER_WAIT_S)
    out = tmp_path / "runs.csv"
    with dask_processes(tmp_path, "--no-nanny") as (address, worker):

        def kill_at_the_first_result(self, name: str, done: int, total: int) -> None:
            if done == 1:
                worker.kill()

        monkeypatch.setattr("sailopt.cli._Progress.stage", kill_at_the_first_result)
        code = main(["sweep", "--grib", str(SAMPLE), "--polar", str(ROBOTIC_SAILBOAT_POLAR_PATH),
                     "--start", ",".join(map(str, POINTS[0])), "--goal", ",".join(map(str, POINTS[-1])),
                     "--depart-from", WINDOW["depart_from"], "--depart-to", WINDOW["depart_to"],
                     "--every", WINDOW["every"], "--nodes", str(NODES), "--no-refine", "--scheduler", address,
                     "--out", str(out), "--quiet"])
        assert worker.wait(timeout=CLUSTER_TIMEOUT_S) == -signal.SIGKILL
    captured = capsys.readouterr()
    assert code == 2 and captured.out == ""
    table = pd.read_csv(out)
    lost = table["error"] == NOT_RUN
    assert captured.err == (f"sailopt: error: the dask cluster lost its workers: {lost.sum()} of 5 runs did not "
                            f"finish; wrote the partial table to {out}\n")
    assert 1 <= (~lost).sum() < 5 and table.loc[~lost, "error"].isna().all()
    np.testing.assert_array_equal(table.loc[~lost, "duration_s"], reference.runs.loc[~lost.to_numpy(), "duration_s"])
