"""Candidates evaluated on Dask: one task per (candidate, tuning scenario), each the real
``run_scenario`` without logs, with the candidate's scenario keys set and ``controller.scheduler``
set to the candidate's scheduler file, written into a temp folder of the worker (workers need
no shared disk). The FMU travels
as run-sweep's does (:mod:`controller.sweep.task`)."""

from __future__ import annotations

import copy
import tempfile
import time
import uuid
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

from distributed import Client, as_completed

from controller.sweep.task import run_point


@dataclass(frozen=True)
class Candidate:
    """What one evaluation runs: the scheduler of the fuzzy scenarios (None when nothing of it
    is tuned and the scenarios keep theirs) and the dotted scenario keys set on every scenario."""

    scheduler: object | None
    keys: dict = field(default_factory=dict)


def _set_keys(scenario: dict, keys: dict) -> None:
    for dotted_key, value in keys.items():
        *parents, leaf = dotted_key.split(".")
        table = scenario
        for part in parents:
            table = table.setdefault(part, {})
        table[leaf] = value


def run_candidate(candidate: Candidate, scenario: dict, source: str, fmu: bytes, fmu_sha256: str,
                  fmu_client_path: str) -> dict:
    """What a worker runs: the candidate's keys set on the scenario, its scheduler (if any)
    written as a scheduler file for a fuzzy scenario, then the scenario
    (:func:`controller.sweep.task.run_point`: status, reason, summary, worker, task_time_s)."""
    from controller.fuzzy.scheduler_file import write_scheduler

    start = time.perf_counter()
    run = copy.deepcopy(scenario)
    _set_keys(run, candidate.keys)
    with tempfile.TemporaryDirectory(prefix="tune-candidate-") as tmp:
        if candidate.scheduler is not None and run["controller"].get("law") == "fuzzy":
            path = Path(tmp) / "scheduler.toml"
            try:
                write_scheduler(candidate.scheduler, path)
            except Exception as err:  # a candidate that cannot be written is a failed evaluation
                return {"status": "failed", "reason": f"{type(err).__name__}: {err}", "summary": {},
                        "files": {}, "worker": "", "task_time_s": time.perf_counter() - start}
            run["controller"]["scheduler"] = str(path)
        result = run_point(run, source, fmu, fmu_sha256, fmu_client_path, logs=False)
    result.pop("files", None)
    return result


@dataclass(frozen=True)
class _FmuPoint:
    """What :func:`controller.sweep.fmus.fmus_for` reads of a point."""

    index: int
    scenario: dict

    @property
    def fmi(self) -> int:
        return int(self.scenario["run"]["fmi"])


def fmus_of(scenarios, source, fmu_path=None) -> dict[int, tuple[bytes, str, str]]:
    """The plant FMU of each FMI version the scenarios use, built or read and started once here
    (a bad FMU is one line before anything runs)."""
    from controller.sweep.fmus import fmus_for

    return fmus_for([_FmuPoint(i, s.scenario) for i, s in enumerate(scenarios)], source, fmu_path)


class Evaluator:
    """Runs batches of candidates on ``client``: ``task(candidate, scenario, source, fmu,
    fmu_sha256, fmu_client_path)`` on a worker for each (candidate, scenario), by default
    :func:`run_candidate` (the candidate a :class:`Candidate`)."""

    def __init__(self, client: Client, scenarios, fmus: dict[int, tuple[bytes, str, str]],
                 task: Callable[..., dict] = run_candidate, prefix: str = "tune"):
        self.client = client
        self.scenarios = scenarios
        self.task = task
        self.prefix = prefix
        self.shipped = {v: (client.scatter(content, broadcast=True, hash=True), sha, path)
                        for v, (content, sha, path) in fmus.items()}
        self.run = uuid.uuid4().hex[:12]  # this run's task keys are its own

    def evaluate(self, candidates: list[tuple[int, object]],
                 on_done: Callable[[int, dict[str, dict]], None]) -> None:
        """Run every tuning scenario of every (evaluation number, candidate); call ``on_done(number,
        {scenario name: result})`` as each candidate's last scenario finishes."""
        pending: dict[int, dict[str, dict]] = {n: {} for n, _ in candidates}
        futures = {}
        for n, spec in candidates:
            for s in self.scenarios:
                fmu, sha, path = self.shipped[int(s.scenario["run"]["fmi"])]
                future = self.client.submit(self.task, spec, s.scenario, s.source, fmu, sha, path,
                                            key=f"{self.prefix}-{self.run}-{n}-{s.name}", retries=0, pure=False)
                futures[future] = (n, s.name)
        done = as_completed(futures)
        try:
            for future in done:
                n, name = futures[future]
                try:
                    result = future.result()
                except Exception as err:  # e.g. KilledWorker: the candidate failed, not the run
                    result = {"status": "failed", "reason": f"{type(err).__name__}: {err}".replace("\n", " "),
                              "summary": {}, "worker": "", "task_time_s": float("nan")}
                future.release()
                pending[n][name] = result
                if len(pending[n]) == len(self.scenarios):
                    on_done(n, pending.pop(n))
        finally:
            done.clear()
            for future in futures:
                if not future.done():
                    future.cancel()
