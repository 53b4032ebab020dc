"""How the runner turns a finished task into the results of its points not recorded yet: the
files of a logged point fetched from its worker, or a failure with the task's reason."""

from __future__ import annotations

import pytest

from controller.sweep.points import Point


def _returns(files):
    return files


def _raises():
    raise RuntimeError("the worker could not even start it")


def _point(index: int) -> Point:
    return Point(index, {"controller.alpha": float(index)}, {"run": {"duration": 1.0, "period": 1e-4, "fmi": 2}},
                 f"{index:064x}", logs=False)


@pytest.fixture(scope="module")
def client(tmp_path_factory):
    from distributed import Client, LocalCluster

    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=":0",
                      local_directory=str(tmp_path_factory.mktemp("dask"))) as cluster, \
            Client(cluster) as client:
        yield client


def test_a_finished_task_gives_its_held_points_their_files_and_unreported_points_a_failure(client):
    from distributed import wait

    from controller.sweep.runner import _results

    logged = {"status": "ok", "reason": None, "summary": {"max_abs_e1": 0.25}, "files": ["run.mcap"],
              "worker": "w", "task_time_s": 0.1}
    a, b = _point(0), _point(1)
    future = client.submit(_returns, {a.hash: {"run.mcap": b"\x89MCAP"}}, key="files")
    wait([future], timeout=60)
    results = _results(client, future, {a.hash: a, b.hash: b}, {a.hash: dict(logged)})
    assert results[0] == (a, {**logged, "files": {"run.mcap": b"\x89MCAP"}})
    assert results[1][0] == b and results[1][1]["status"] == "failed"
    assert results[1][1]["reason"] == "the task finished without reporting this point's result"


def test_a_task_that_failed_fails_each_of_its_unreported_points_with_its_reason(client):
    from distributed import wait

    from controller.sweep.runner import _results

    points = [_point(i) for i in range(3)]
    future = client.submit(_raises, key="raises")
    wait([future], timeout=60)
    results = _results(client, future, {p.hash: p for p in points}, {})
    assert [point for point, _ in results] == points
    assert {r["reason"] for _, r in results} == {"RuntimeError: the worker could not even start it"}
    assert {r["status"] for _, r in results} == {"failed"}
