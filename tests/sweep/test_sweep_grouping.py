"""How the points of a sweep are cut into tasks (controller.sweep.grouping), and sweeps of
grouped points run for real: each point journaled as it finishes, a lost worker's group run
again without its reported points, and the same table as one point per task."""

from __future__ import annotations

import math
import os
import signal
import statistics
import threading
import time
from collections import Counter
from pathlib import Path

import pandas as pd
import pytest

from controller.sweep import grouping
from controller.sweep.grouping import Groups, StepCost
from controller.sweep.points import Point

TIMEOUT = 300  # s: generous, the machine is shared with other tests
TIMING_COLUMNS = {"worker", "task_time_s", "wall_time_s", "us_per_step"}


def _point(index: int, steps: int, fmi: int = 2, logs: bool = False) -> Point:
    period = 2.0 ** -13  # a power of two: duration / period is exactly ``steps``
    return Point(index, {"controller.alpha": float(index)},
                 {"run": {"duration": steps * period, "period": period, "fmi": fmi}}, f"{index:064x}", logs)


def _cost(per_step: float, steps: int = 1_000_000) -> StepCost:
    """A StepCost that has seen one point of ``steps`` steps at ``per_step`` (plus the fixed cost)."""
    cost = StepCost()
    cost.learn({"task_time_s": grouping.FIXED_S + steps * per_step}, steps)
    return cost


@pytest.fixture()
def one_task_for_all(monkeypatch):
    """Every point of a sweep in one task, however short the sweep."""
    monkeypatch.setattr(grouping, "GROUP_S", 1e9)
    monkeypatch.setattr(grouping, "TAIL_GROUPS_PER_THREAD", 1e-9)


def test_before_enough_results_the_step_cost_is_the_prior_then_the_measured_mean():
    cost = StepCost()
    assert cost.per_step == grouping.PRIOR_S_PER_STEP
    cost.learn({"task_time_s": grouping.FIXED_S + 0.01}, 1000)  # 10 ms: not enough yet
    assert cost.per_step == grouping.PRIOR_S_PER_STEP
    cost.learn({"task_time_s": float("nan")}, 5000)  # a failed point teaches nothing
    # a point that diverged after 1,000 of its 100,000 planned steps weighs by the planned ones
    cost.learn({"task_time_s": grouping.FIXED_S + 0.09, "summary": {"steps": 1000}}, 100_000)
    assert cost.per_step == pytest.approx((0.01 + 0.09) / 101_000, rel=1e-12)


def test_far_from_the_end_a_task_holds_as_many_points_as_fit_in_its_length():
    per_step, steps = 0.5e-6, 100_000
    groups = Groups([_point(i, steps) for i in range(1000)], _cost(per_step))
    one = grouping.FIXED_S + steps * per_step  # 52 ms
    assert grouping.GROUP_S / one == pytest.approx(9.6, rel=0.05)  # not near a whole number
    first = groups.next(threads=2)
    assert len(first) == math.floor(grouping.GROUP_S / one) == 9
    assert [p.index for p in first] == list(range(9))


def test_near_the_end_tasks_shrink_so_that_each_thread_gets_several_but_not_below_the_tail_length(
        monkeypatch):
    # powers of two throughout, so that every sum and ratio below is exact
    monkeypatch.setattr(grouping, "FIXED_S", 0.0)
    per_step, steps, n, threads = 2.0 ** -21, 2 ** 16, 100, 2
    groups = Groups([_point(i, steps) for i in range(n)], _cost(per_step, steps=2 ** 20))
    one = steps * per_step  # 1/32 s: GROUP_S holds 16
    monkeypatch.setattr(grouping, "TAIL_GROUP_S", 3 * one)
    sizes = []
    while len(groups):
        left = len(groups)
        fit_now = min(grouping.GROUP_S, max(left * one / (grouping.TAIL_GROUPS_PER_THREAD * threads),
                                            grouping.TAIL_GROUP_S)) / one
        sizes.append(len(groups.next(threads)))
        assert sizes[-1] == min(left, max(1, math.floor(fit_now))), (sizes, fit_now)
    assert sizes[:4] == [12, 11, 9, 8]  # 100/8, 88/8, 77/8, 68/8 points, rounded down
    assert sum(sizes) == n and sizes == sorted(sizes, reverse=True)
    assert min(sizes[:-1]) == 3 and sizes[-1] <= 3  # the tail's floor; the last takes what is left


def test_points_with_logs_run_alone_and_a_task_keeps_to_one_fmi_version(one_task_for_all):
    points = [_point(0, 10), _point(1, 10), _point(2, 10, logs=True), _point(3, 10), _point(4, 10, fmi=3),
              _point(5, 10, fmi=3)]
    groups = Groups(points, _cost(0.5e-6))
    cut = []
    while len(groups):
        cut.append([p.index for p in groups.next(threads=1)])
    assert cut == [[0, 1], [2], [3], [4, 5]]


# --- sweeps of grouped points on real clusters ---------------------------------------------

def _tasks_seen(client) -> set[str]:
    return client.run_on_scheduler(lambda dask_scheduler: sorted(
        {str(t[0]) for t in dask_scheduler.transition_log if str(t[0]).startswith("run_points-")}))


def _journal(out: Path) -> list[dict]:
    import json

    path = out / "journal.jsonl"
    return [json.loads(line) for line in path.read_text().splitlines()] if path.is_file() else []


def _in_thread(target) -> tuple[threading.Thread, dict]:
    outcome = {}
    thread = threading.Thread(target=lambda: outcome.update(r=target()))
    thread.start()
    return thread, outcome


def test_each_point_of_a_group_is_journaled_while_its_task_still_runs(tmp_path, fmu2_path, one_task_for_all,
                                                                     alpha_sweep):
    from controller.sweep.cluster import sweep_client
    from controller.sweep.runner import run_sweep

    n = 8
    # points of ~0.25 s: longer than REPORT_EVERY_S, so that each leaves in an event of its own
    sweep, out = alpha_sweep(n, 80.0), tmp_path / "out"
    with sweep_client(workers=1) as client:
        runner, outcome = _in_thread(lambda: run_sweep(sweep, out, client=client, fmu_path=fmu2_path, progress=False))
        seen_while_running = set()
        while runner.is_alive():
            lines = len(_journal(out))
            running = [k for keys in client.run(lambda dask_worker: [str(ts.key) for ts in dask_worker.state.executing]).values()
                       for k in keys]
            if running and len(_journal(out)) == lines:  # the count held while the task was seen running
                seen_while_running.add(lines)
            time.sleep(0.01)
        runner.join(timeout=TIMEOUT)
        tasks = _tasks_seen(client)
    assert outcome["r"].counts == {"ok": n}
    assert len(tasks) == 1  # one task ran all the points
    # journal lines came one by one during that one task, not all at its end
    assert len({c for c in seen_while_running if 0 < c < n}) >= 2, seen_while_running
    finished = [r["finished_at"] for r in _journal(out)]
    assert finished == sorted(finished) and len(finished) == n


def test_short_points_finished_together_leave_in_one_event_and_are_each_journaled_once(
        tmp_path, fmu2_path, one_task_for_all, alpha_sweep):
    from controller.sweep.cluster import sweep_client
    from controller.sweep.points import resolve_points
    from controller.sweep.runner import run_sweep
    from controller.sweep.spec import load_sweep_file
    from controller.sweep.task import REPORT_EVERY_S, REPORTS_TOPIC

    n = 24
    sweep, out = alpha_sweep(n, 1.0), tmp_path / "out"  # ~5 ms a point
    hashes = sorted(p.hash for p in resolve_points(load_sweep_file(sweep)))
    with sweep_client(workers=1) as client:
        start = time.monotonic()
        outcome = run_sweep(sweep, out, client=client, fmu_path=fmu2_path, progress=False)
        took = time.monotonic() - start
        events = [msg for _, msg in client.get_events(REPORTS_TOPIC)]
    journal = _journal(out)
    assert outcome.counts == {"ok": n}
    assert sorted(r["hash"] for r in journal) == hashes
    assert sorted(r["hash"] for m in events for r in m["reports"]) == hashes
    # an event leaves once REPORT_EVERY_S has passed since the last one (then one at the end):
    # no more events than such spans in the task's time, which the sweep's time bounds
    assert len(events) <= 1 + took / REPORT_EVERY_S
    assert len(events) < n and max(len(m["reports"]) for m in events) > 1
    # the premise: a point is shorter than the report window (the first one loads the compiled
    # loop in the new worker); ~5 ms idle, several times that with both cores busy elsewhere
    assert statistics.median(r["task_time_s"] for r in journal) < REPORT_EVERY_S


def test_a_worker_lost_mid_group_has_only_the_unreported_points_of_its_group_run_again(tmp_path, fmu2_path,
                                                                                      one_task_for_all, alpha_sweep):
    from controller.sweep.cluster import sweep_client
    from controller.sweep.points import resolve_points
    from controller.sweep.runner import run_sweep
    from controller.sweep.spec import load_sweep_file
    from controller.sweep.task import REPORTS_TOPIC

    n = 8
    # points of ~0.25 s: longer than REPORT_EVERY_S, so that each leaves in an event of its own
    sweep, out = alpha_sweep(n, 80.0), tmp_path / "out"
    hashes = {p.hash for p in resolve_points(load_sweep_file(sweep))}
    # two workers: the FMU's bytes are scattered to both, so one outlives the other's loss
    with sweep_client(workers=2) as client:
        pids = client.run(os.getpid)
        runner, outcome = _in_thread(lambda: run_sweep(sweep, out, client=client, fmu_path=fmu2_path, progress=False))
        deadline = time.monotonic() + TIMEOUT
        while runner.is_alive() and time.monotonic() < deadline and len(_journal(out)) < 2:
            time.sleep(0.005)
        before_kill = {r["hash"] for r in _journal(out)}
        running = {r["worker"] for r in _journal(out)}
        assert len(running) == 1  # one task: one worker
        os.kill(pids[running.pop()], signal.SIGKILL)  # the task runs again on the other worker
        runner.join(timeout=TIMEOUT)
        assert not runner.is_alive()
        reported = [r["hash"] for _, msg in client.get_events(REPORTS_TOPIC) for r in msg["reports"]
                    if r["hash"] in hashes]
        tasks = _tasks_seen(client)
    assert 2 <= len(before_kill) < n, "the kill came too late to test a group run again"
    journal = _journal(out)
    assert sorted(r["hash"] for r in journal) == sorted(hashes)  # each point journaled exactly once
    assert len(tasks) == 1 and outcome["r"].counts == {"ok": n}
    # no point was reported twice: the second attempt ran none of the first attempt's reported points
    assert Counter(reported) == Counter(hashes)
    workers = {r["hash"]: r["worker"] for r in journal}
    assert len({workers[h] for h in before_kill}) == 1
    assert len(set(workers.values())) == 2  # the rest ran on the new worker


def test_grouped_points_give_the_same_table_as_one_point_per_task(tmp_path, fmu2_path, monkeypatch, alpha_sweep):
    from controller.sweep.cluster import sweep_client
    from controller.sweep.runner import run_sweep

    sweep, tables, tasks = alpha_sweep(12, 2.0), {}, {}
    with sweep_client(workers=2) as client:
        for name, group_s, tail in (("grouped", 1e9, 1e-9), ("alone", 0.0, 4)):
            monkeypatch.setattr(grouping, "GROUP_S", group_s)
            monkeypatch.setattr(grouping, "TAIL_GROUPS_PER_THREAD", tail)
            before = set(_tasks_seen(client))
            outcome = run_sweep(sweep, tmp_path / name, client=client, fmu_path=fmu2_path, progress=False)
            assert outcome.counts == {"ok": 12}
            tasks[name] = len(set(_tasks_seen(client)) - before)
            tables[name] = pd.read_parquet(tmp_path / name / "sweep.parquet")
    assert tasks == {"grouped": 1, "alone": 12}
    compared = [c for c in tables["alone"].columns if c not in TIMING_COLUMNS]
    assert len(compared) >= 20
    pd.testing.assert_frame_equal(tables["grouped"][compared], tables["alone"][compared], check_exact=True)
