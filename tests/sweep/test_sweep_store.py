"""The results journal: durable per point, survives a cut line, one table row per point."""

from __future__ import annotations

import json

import pandas as pd
import pytest

from controller.sweep.points import Point
from controller.sweep.store import ResultStore, StoreBusy


def _points(n: int) -> list[Point]:
    return [Point(i, {"controller.alpha": float(i)}, {"i": i}, f"{i:064x}", False) for i in range(n)]


def _record(point: Point, status: str = "ok") -> dict:
    summary = {"scenario": "x", "status": status, "description": "the base scenario's", "max_abs_e1": point.index / 10,
               "wall_time_s": 1.0}
    return {"hash": point.hash, "index": point.index, "values": point.values, "status": status,
            "reason": "", "summary": summary, "worker": "w", "task_time_s": 1.1}


def test_a_line_cut_by_a_kill_is_dropped_and_the_journal_stays_appendable(tmp_path):
    points = _points(3)
    with ResultStore(tmp_path) as store:
        store.append(_record(points[0]))
    journal = tmp_path / "journal.jsonl"
    whole = journal.read_bytes()
    journal.write_bytes(whole + json.dumps(_record(points[1])).encode()[:25])  # a kill mid-write
    with ResultStore(tmp_path) as store:
        assert set(store.records) == {points[0].hash}
        store.append(_record(points[2]))
    lines = journal.read_text().splitlines()
    assert [json.loads(line)["index"] for line in lines] == [0, 2]


def test_results_appended_together_are_one_line_each_with_one_fsync(tmp_path, monkeypatch):
    import os

    points = _points(5)
    synced = []
    real_fsync = os.fsync
    monkeypatch.setattr(os, "fsync", lambda fd: (synced.append(fd), real_fsync(fd))[-1])
    with ResultStore(tmp_path) as store:
        store.append(*[_record(p) for p in points[:4]])
        assert len(synced) == 1
        store.append(_record(points[4]))
        assert len(synced) == 2
    lines = (tmp_path / "journal.jsonl").read_text().splitlines()
    assert [json.loads(line)["index"] for line in lines] == [0, 1, 2, 3, 4]
    with ResultStore(tmp_path) as store:
        assert set(store.records) == {p.hash for p in points}


def test_tables_have_one_row_per_point_with_result_in_point_order(tmp_path):
    points = _points(4)
    with ResultStore(tmp_path) as store:
        for p in (points[2], points[0], points[3]):
            store.append(_record(p, "diverged" if p.index == 3 else "ok"))
        store.write_tables(points, ["controller.alpha"])
    for frame in (pd.read_parquet(tmp_path / "sweep.parquet"), pd.read_csv(tmp_path / "sweep.csv")):
        assert list(frame["point"]) == [0, 2, 3]
        assert list(frame["controller.alpha"]) == [0.0, 2.0, 3.0]
        assert list(frame["status"]) == ["ok", "ok", "diverged"]
        assert list(frame["max_abs_e1"]) == [0.0, 0.2, 0.3]
        assert list(frame.columns[:6]) == ["point", "hash", "controller.alpha", "status", "reason", "description"]
        # what each point varies, not the base scenario's description on every row
        assert list(frame["description"]) == ["controller.alpha = 0", "controller.alpha = 2", "controller.alpha = 3"]
        assert list(frame.columns).count("description") == 1
    assert not list(tmp_path.glob(".*.tmp"))


def test_a_failed_point_without_a_summary_still_says_what_it_varies(tmp_path):
    point = Point(0, {"controller.alpha": 12.5, "controller.beta": 1 / 3, "trajectory.amplitude": [1.5, 1.0]},
                  {}, "0" * 64, False)
    with ResultStore(tmp_path) as store:
        store.append({**_record(point, "failed"), "summary": {}, "reason": "KilledWorker: ..."})
        frame = store.write_tables([point], list(point.values))
    assert frame["description"].item() == ("controller.alpha = 12.5, controller.beta = 0.3333333333333333, "
                                           "trajectory.amplitude = [1.5, 1]")


def test_a_second_writer_of_the_same_folder_is_refused(tmp_path):
    with ResultStore(tmp_path):
        with pytest.raises(StoreBusy):
            ResultStore(tmp_path)
    ResultStore(tmp_path).close()  # free again once the first one is closed
