"""The local cluster's workers run a point with their event loop waiting for it, up to a budget
(controller.sweep.executor), and a sweep on that cluster survives a killed worker."""

from __future__ import annotations

import os
import signal
import threading
import time
from pathlib import Path

import pandas as pd
import pytest

from controller.sweep.executor import LoopWaitsThreadPoolExecutor, LoopWaitsForShortRuns

TIMEOUT = 300  # s: generous, the machine is shared with other tests


def test_submit_returns_when_the_call_is_done_or_the_budget_is_spent():
    with LoopWaitsThreadPoolExecutor(1, budget=0.3) as executor:
        assert executor.submit(time.sleep, 0.05).done()  # short: waited for
        start = time.monotonic()
        long = executor.submit(time.sleep, 2.0)
        waited = time.monotonic() - start
        assert not long.done() and 0.25 <= waited < 1.5  # long: given up after the budget
        assert long.result(timeout=10) is None


def _when_the_loop_ran(seconds: float) -> tuple[float, float, float]:
    """In a task: (start, end, when a callback put on the worker's event loop at the start ran)."""
    from distributed import get_worker

    ran = []
    start = time.monotonic()
    get_worker().loop.add_callback(lambda: ran.append(time.monotonic()))
    deadline = start + seconds
    while time.monotonic() < deadline:  # busy, holding the GIL as a run does
        sum(range(1000))
    end = time.monotonic()
    while not ran:  # the loop runs the callback once this call has returned, at the latest
        time.sleep(0.01)
        if time.monotonic() > end + 30:
            raise TimeoutError("the callback never ran")
    return start, end, ran[0]


def test_the_worker_loop_waits_during_a_short_run_and_not_past_the_budget():
    from controller.sweep.cluster import sweep_client

    with sweep_client(workers=1) as client:
        # (get_worker() inside the task: Dask gives it the worker's context on this executor too)
        start, end, ran = client.submit(_when_the_loop_ran, 0.5, pure=False).result(timeout=TIMEOUT)
        assert ran >= end  # short run: the loop did nothing until it was over

        client.register_plugin(LoopWaitsForShortRuns(budget=0.3))  # the same plugin, replaced
        start, end, ran = client.submit(_when_the_loop_ran, 3.0, pure=False).result(timeout=TIMEOUT)
        assert ran < end - 1.0  # long run: the loop went on after ~0.3 s, beside it


BARRIER = threading.Barrier(2)  # the worker runs in this process (processes=False)


def _meet(_task: int) -> bool:
    """Both tasks must be running within 1.5 s: a loop that waited for the first (up to its 2 s
    budget) before starting the second would break the barrier."""
    BARRIER.wait(timeout=1.5)
    return True


def test_a_worker_of_several_threads_keeps_dasks_pool(tmp_path):
    from distributed import Client, LocalCluster

    with LocalCluster(n_workers=1, threads_per_worker=2, processes=False, dashboard_address=":0",
                      local_directory=str(tmp_path)) as cluster, \
            Client(cluster) as client:
        client.register_plugin(LoopWaitsForShortRuns())
        both = client.map(_meet, [0, 1], pure=False)  # each waits for the other: at once or never
        assert client.gather(both) == [True, True]


def _sweep_with_a_worker_killed_midway(tmp_path: Path, fmu2_path: Path, config: dict) -> tuple[Path, dict]:
    """Twelve points of about 0.6 s on a 2-worker local cluster; once the first is journaled,
    one worker process is killed. A waiting worker reports up to two points late, so the first
    result may arrive after ~1.8 s; each worker still has points to run then."""
    import dask

    from controller.sweep.cluster import sweep_client
    from controller.sweep.runner import run_sweep

    base = Path(__file__).resolve().parents[2] / "scenarios" / "fig11.toml"
    sweep = tmp_path / "kill.toml"
    sweep.write_text(f'base = "{base}"\n[fixed]\n"run.duration" = 6.0\n"run.settling_time" = 3.0\n'
                     '[grid]\n"controller.alpha" = [50.0, 55.0, 60.0, 65.0, 70.0, 75.0, 80.0, 85.0, 90.0, 95.0, 100.0, 105.0]\n')
    out = tmp_path / "out"
    with dask.config.set(config), sweep_client(workers=2) as client:
        pids = client.run(os.getpid)
        outcome = {}
        runner = threading.Thread(target=lambda: outcome.update(
            r=run_sweep(sweep, out, client=client, fmu_path=fmu2_path, progress=False)))
        runner.start()
        journal = out / "journal.jsonl"
        deadline = time.monotonic() + TIMEOUT
        while time.monotonic() < deadline and runner.is_alive() and not (
                journal.is_file() and journal.read_text().count("\n") >= 1):
            time.sleep(0.02)
        os.kill(pids[sorted(pids)[0]], signal.SIGKILL)
        runner.join(timeout=TIMEOUT)
        assert not runner.is_alive()
    assert journal.read_text().count("\n") == 12  # each point exactly once
    return out, outcome["r"].counts


def test_a_sweep_on_the_local_cluster_survives_a_killed_worker(tmp_path, fmu2_path):
    out, counts = _sweep_with_a_worker_killed_midway(tmp_path, fmu2_path, {})
    table = pd.read_parquet(out / "sweep.parquet")
    assert sorted(table["point"]) == list(range(12)) and set(table["status"]) == {"ok"}
    assert counts == {"ok": 12}


def test_tasks_that_killed_their_worker_are_failed_points_and_the_others_complete(tmp_path, fmu2_path):
    # no retry: the tasks on the worker that dies end as KilledWorker errors on the client
    out, counts = _sweep_with_a_worker_killed_midway(tmp_path, fmu2_path,
                                                     {"distributed.scheduler.allowed-failures": 0})
    table = pd.read_parquet(out / "sweep.parquet")
    assert sorted(table["point"]) == list(range(12))
    failed = table[table["status"] == "failed"]
    assert len(failed) >= 1 and all("KilledWorker" in reason for reason in failed["reason"])
    assert set(table["status"]) <= {"ok", "failed"} and (table["status"] == "ok").sum() >= 1
    assert counts["failed"] == len(failed)
