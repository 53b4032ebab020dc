"""Run a sweep: each point without a result becomes one Dask task, results are journaled as
they arrive, and the tables are rebuilt from the journal (see :mod:`controller.sweep.store`).

A task reports its result as an event (:func:`controller.sweep.task.run_point_and_report`);
the client reads it when Dask says the task finished, and fetches a task's value only for the
files of a point with logs. One client runs one sweep at a time: it has one handler for the
reports.
"""

from __future__ import annotations

import itertools
import time
import uuid
from collections import Counter
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path

import pandas as pd
import tomli_w
from distributed import Client, as_completed
from distributed.client import FutureCancelledError

from controller.sweep.cluster import sweep_client
from controller.sweep.fmus import fmus_for
from controller.sweep.points import Point, resolve_points
from controller.sweep.progress import progress_bar
from controller.sweep.spec import SweepSpec, load_sweep_file
from controller.sweep.stopping import StopOnSignals
from controller.sweep.store import ResultStore, write_atomically
from controller.sweep.task import REPORTS_TOPIC, run_point_and_report

TABLE_EVERY_S = 10.0  # rewrite the tables at most this often while running (and at the end)


@dataclass
class SweepOutcome:
    out_dir: Path
    points: int                      # points in the sweep
    skipped: int                     # already had a result when the run started
    counts: Counter = field(default_factory=Counter)  # status -> points run now
    table: pd.DataFrame | None = None
    interrupted: bool = False
    signum: int | None = None        # the signal that interrupted it (None: a plain KeyboardInterrupt)

    @property
    def failed(self) -> int:
        """Points that failed in this run."""
        return self.counts.get("failed", 0)

    @property
    def failed_rows(self) -> int:
        """Rows of the table whose status is 'failed', from this run or earlier ones."""
        return 0 if self.table is None else int((self.table["status"] == "failed").sum())


def default_out_dir(spec: SweepSpec) -> Path:
    return Path("results") / spec.stem


def run_sweep(sweep: SweepSpec | str | Path, out_dir: str | Path | None = None, *,
              client: Client | None = None, scheduler: str | None = None,
              workers: int | None = None, fmu_path: str | Path | None = None,
              retry_failed: bool = False, progress: bool | None = None) -> SweepOutcome:
    """Run every point of ``sweep`` that has no result in ``out_dir`` yet.

    ``client``: an existing Dask client (kept open; one sweep at a time on it, other clients
    may run theirs on the same cluster); otherwise one from
    :func:`controller.sweep.cluster.sweep_client` (``scheduler``, ``workers``).
    ``progress``: a progress bar on stderr (default: when stderr is a terminal).
    Raises SweepError for a bad sweep file or an FMU that does not start
    (:func:`controller.sweep.fmus.fmus_for`), before anything is written. SIGINT, SIGTERM or
    a KeyboardInterrupt while the points run drop the points running, write the tables and
    return with ``interrupted`` (:mod:`controller.sweep.stopping`).
    """
    with StopOnSignals() as stop:
        spec = sweep if isinstance(sweep, SweepSpec) else load_sweep_file(sweep)
        points = resolve_points(spec)
        fmus = fmus_for(points, spec.source, fmu_path)
        out = Path(out_dir) if out_dir is not None else default_out_dir(spec)
        with ResultStore(out) as store:
            outcome = SweepOutcome(out, len(points), 0)
            try:
                # the sweep as run (it may have been built in code rather than read from this file)
                text = tomli_w.dumps({**spec.raw, "base": str(spec.base.resolve())})
                write_atomically(out / "sweep.toml", lambda p: p.write_text(text))
                if retry_failed:
                    store.forget("failed")
                todo = [p for p in points if not store.has(p.hash)]
                outcome.skipped = len(points) - len(todo)
                if todo:
                    needed = {v: fmus[v] for v in {p.fmi for p in todo}}
                    refresh = partial(store.write_tables, points, spec.varied_keys)
                    if client is not None:
                        _run_points(client, spec, todo, needed, store, outcome, progress, refresh, stop)
                    else:
                        with sweep_client(scheduler, workers) as own:
                            _run_points(own, spec, todo, needed, store, outcome, progress, refresh, stop)
            except KeyboardInterrupt as stopped:
                outcome.interrupted = True
                outcome.signum = getattr(stopped, "signum", None)
            finally:
                with stop.deferred():  # a second signal waits for the tables
                    outcome.table = store.write_tables(points, spec.varied_keys)
    return outcome


def _run_points(client: Client, spec: SweepSpec, todo: list[Point],
                fmus: dict[int, tuple[bytes, str, str]], store: ResultStore,
                outcome: SweepOutcome, progress: bool | None, refresh_tables, stop: StopOnSignals) -> None:
    # The FMU goes to the cluster once; each task names it as a dependency.
    shipped = {v: (client.scatter(content, broadcast=True, hash=True), sha, path)
               for v, (content, sha, path) in fmus.items()}
    source = str(spec.base)
    queue = iter(todo)
    running = as_completed()
    by_key: dict[str, Point] = {}  # task key -> its point, for the tasks in flight
    # This run's tasks have keys of their own, so that another sweep running the same point on
    # the same cluster at the same time does not share (and report) it under its own run.
    run = uuid.uuid4().hex[:12]
    # The client's event loop handles a report before the task-finished message that follows
    # it, so a result is here by the time its future is done (a task rerun after its worker
    # died reports again, under the same key). Other sweeps' reports are dropped.
    reports: dict[str, dict] = {}

    def on_report(event) -> None:
        key, result = event[1]["key"], event[1]["result"]
        if key in by_key:
            reports[key] = result

    client.subscribe_topic(REPORTS_TOPIC, on_report)

    def window() -> int:
        # Bound what sits in the scheduler: enough to keep every thread busy, not a million;
        # refilled at half, so that a worker still has several points queued meanwhile
        return max(16, 8 * sum(client.nthreads().values()))

    def submit_more(limit: int) -> None:
        # Refill in batches, not one task per finished one: each submission is one graph
        # update on the scheduler (~2 ms of CPU in this process, which the workers need on a
        # small machine), whatever the number of tasks in it.
        if running.count() > limit // 2:
            return
        batch = list(itertools.islice(queue, limit - running.count()))
        if not batch:
            return
        fmu, sha, path = zip(*(shipped[point.fmi] for point in batch))
        keys = [f"run_point-{point.hash}-{run}" for point in batch]
        by_key.update(zip(keys, batch))  # before the tasks can report
        futures = client.map(run_point_and_report, [point.scenario for point in batch],
                             [source] * len(batch), fmu, sha, path, [point.logs for point in batch],
                             key=keys, retries=0)
        for future in futures:
            running.add(future)

    bar = progress_bar(len(todo) + outcome.skipped, outcome.skipped, progress)
    limit, limit_at = window(), time.monotonic()
    tables_at, table_every = time.monotonic(), TABLE_EVERY_S
    try:
        submit_more(limit)
        # Every future done by now: with 2 workers on 2 cores, 2 or 3 come together more often
        # than one alone, and the files of those with logs are fetched in one request per worker
        for batch in running.batches():
            for future, result in zip(batch, _results(client, batch, reports)):
                point = by_key.pop(future.key)
                future.release()
                files = result.pop("files", {})
                with stop.deferred():  # its files, its journal line and its count, or none of them
                    if files:
                        store.write_point_files(point, files)
                    store.append({"hash": point.hash, "index": point.index, "values": point.values,
                                  **result, "finished_at": time.time()})
                    outcome.counts[result["status"]] += 1
                if bar is not None:
                    bar.set_postfix(_postfix(outcome.counts), refresh=False)
                    bar.update(1)
            now = time.monotonic()
            if now - limit_at > 10.0:
                limit, limit_at = window(), now
            if now - tables_at > table_every:
                refresh_tables()
                # a big table takes long to write: keep that under ~5 % of the client's time
                table_every = max(TABLE_EVERY_S, 20 * (time.monotonic() - now))
                tables_at = time.monotonic()
            submit_more(limit)
    finally:
        if bar is not None:
            bar.close()
        running.clear()
        if client.status == "running":  # a closed client can no longer tell the scheduler
            client.unsubscribe_topic(REPORTS_TOPIC)


def _results(client: Client, futures: list, reports: dict[str, dict]) -> list[dict]:
    """The results of done futures, as their tasks reported them (``reports``, by key), with the
    files of those with logs fetched together. A task that ended in an error without a report
    (e.g. KilledWorker: it killed workers too often) becomes a ``failed`` result of its point."""
    results = [reports.pop(future.key, None) for future in futures]
    logged = [future for future, result in zip(futures, results)
              if result and result["files"] and future.status == "finished"]
    files = dict(zip([future.key for future in logged], client.gather(logged))) if logged else {}
    for i, (future, result) in enumerate(zip(futures, results)):
        if result is not None:
            result["files"] = files.get(future.key) or {}
            continue
        try:
            future.result()
            reason = "the task finished without reporting its result"
        except FutureCancelledError:
            raise  # the client lost the cluster: not a result of these points
        except Exception as err:
            reason = f"{type(err).__name__}: {err}".replace("\n", " ")
        results[i] = {"status": "failed", "reason": reason, "summary": {}, "files": {}, "worker": "",
                      "task_time_s": float("nan")}
    return results


def _postfix(counts: Counter) -> dict:
    return {"ok": counts.get("ok", 0), "diverged": counts.get("diverged", 0),
            "failed": counts.get("failed", 0)}
