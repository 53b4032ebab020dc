"""How the runner turns done futures into results: a task's report (an event on the sweep's
topic), the files of a logged point fetched from its worker, or a failure with its reason."""

from __future__ import annotations

import pytest


def _reports_then_returns(topic: str, result: dict, files: dict | None):
    from distributed import get_worker

    worker = get_worker()
    worker.log_event(topic, {"key": worker.get_current_task(), "result": result})
    return files


def _returns_quietly():
    return None


def _raises():
    raise RuntimeError("the worker could not even start it")


@pytest.fixture(scope="module")
def client(tmp_path_factory):
    from distributed import Client, LocalCluster

    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=":0",
                      local_directory=str(tmp_path_factory.mktemp("dask"))) as cluster, \
            Client(cluster) as client:
        yield client


def test_done_futures_become_their_reports_their_files_or_a_failure_with_its_reason(client):
    from distributed import wait

    from controller.sweep.runner import _results

    topic, reports = "twolink-sweep-test", {}
    client.subscribe_topic(topic, lambda event: reports.__setitem__(event[1]["key"], event[1]["result"]))
    plain = {"status": "ok", "reason": None, "summary": {"max_abs_e1": 0.5}, "files": [], "worker": "w",
             "task_time_s": 0.1}
    logged = {**plain, "files": ["run.mcap"], "summary": {"max_abs_e1": 0.25}}
    futures = [client.submit(_reports_then_returns, topic, plain, None, key="a"),
               client.submit(_reports_then_returns, topic, logged, {"run.mcap": b"\x89MCAP"}, key="b"),
               client.submit(_returns_quietly, key="c"),
               client.submit(_raises, key="d")]
    wait(futures, timeout=60)
    results = _results(client, futures, reports)

    assert results[0] == {**plain, "files": {}}
    assert results[1] == {**logged, "files": {"run.mcap": b"\x89MCAP"}}
    assert results[2]["status"] == "failed" and results[2]["reason"] == "the task finished without reporting its result"
    assert results[3]["status"] == "failed" and results[3]["reason"] == "RuntimeError: the worker could not even start it"
    assert reports == {}  # each report taken once
    client.unsubscribe_topic(topic)
