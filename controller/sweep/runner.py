"""Run a sweep: the points without a result are cut into Dask tasks of several points
(:mod:`controller.sweep.grouping`), each point's result is journaled as it arrives, and the
tables are rebuilt from the journal (see :mod:`controller.sweep.store`).

A task reports its points' results in events as they are done, several short points to an
event (:func:`controller.sweep.task.run_group_and_report`); the client journals them then, one
line per point and one fsync for whatever arrived together, and fetches
a task's value only for the files of points with logs, when the task has finished. One client
runs one sweep at a time: it has one handler for the reports.
"""

from __future__ import annotations

import queue
import time
import uuid
from collections import Counter
from contextlib import ExitStack
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path

import pandas as pd
import tomli_w
from distributed import Client
from distributed.client import FutureCancelledError

from controller.cosim import aot
from controller.sweep.cluster import scheduler_address, sweep_client
from controller.sweep.fmus import fmus_for
from controller.sweep.grouping import Groups, planned_steps
from controller.sweep.points import Point, resolve_points
from controller.sweep.progress import progress_bar
from controller.sweep.spec import SweepSpec, load_sweep_file
from controller.sweep.stopping import StopOnSignals, stop_if_signalled
from controller.sweep.store import ResultStore, write_atomically
from controller.sweep.task import REPORTS_TOPIC, run_group_and_report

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
    :func:`controller.sweep.cluster.sweep_client` (``scheduler``, ``workers``): connected to
    a scheduler before ``out_dir`` is made, a local cluster started only when points are left.
    ``progress``: a progress bar on stderr (default: when stderr is a terminal).
    Raises SweepError for a bad sweep file or an FMU that does not start
    (:func:`controller.sweep.fmus.fmus_for`), before anything is written. SIGINT, SIGTERM or
    a KeyboardInterrupt while the points run drop the points running, write the tables and
    return with ``interrupted`` (:mod:`controller.sweep.stopping`).
    """
    with StopOnSignals() as stop, ExitStack() as connection:
        spec = sweep if isinstance(sweep, SweepSpec) else load_sweep_file(sweep)
        points = resolve_points(spec)
        fmus = fmus_for(points, spec.source, fmu_path)
        loops = _start_compiling(points, str(spec.base))  # as the tasks: relative paths are the base's
        out = Path(out_dir) if out_dir is not None else default_out_dir(spec)
        stop_if_signalled()
        if client is None and scheduler_address(scheduler):
            # before the folder is made: a scheduler that does not answer leaves nothing behind
            client = connection.enter_context(sweep_client(scheduler, workers))
        with ResultStore(out) as store:
            outcome = SweepOutcome(out, len(points), 0)
            try:
                # the sweep as run (it may have been built in code rather than read from this file)
                text = tomli_w.dumps(spec.as_run())
                write_atomically(out / "sweep.toml", lambda p: p.write_text(text))
                if spec.mode == "box":  # the box as run, its base absolute: what sweep.toml names
                    box_text = tomli_w.dumps({**spec.box.raw, "base": str(spec.base.resolve())})
                    write_atomically(out / "box.toml", lambda p: p.write_text(box_text))
                if retry_failed:
                    store.forget("failed")
                todo, queued = [], set()  # a box's two samples of one scenario share a run
                for p in points:
                    if not store.has(p.hash) and p.hash not in queued:
                        queued.add(p.hash)
                        todo.append(p)
                outcome.skipped = sum(store.has(p.hash) for p in points)
                if todo:
                    for unit in loops:  # built here, once, rather than by each worker
                        aot.load(unit)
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


def _start_compiling(points: list[Point], source: str) -> list:
    """Start building the compiled loop of each law and trajectory kind the points run, if it is
    not built yet; their aot.Units."""
    from controller.cosim.master import start_compiling
    from controller.cosim.scenario import scenario_from_dict

    first = {}
    for p in points:
        s = p.scenario
        first.setdefault((s["controller"]["law"], s["trajectory"]["kind"], str(s["run"])), p)
    units = (start_compiling(scenario_from_dict(p.scenario, source)) for p in first.values())
    return [u for u in units if u is not None]


def _run_points(client: Client, spec: SweepSpec, todo: list[Point],
                fmus: dict[int, tuple[bytes, str, str]], store: ResultStore,
                outcome: SweepOutcome, progress: bool | None, refresh_tables, stop: StopOnSignals) -> None:
    # The FMU goes to the cluster once; each task names it as a dependency. A scatter puts it
    # on one worker whatever broadcast says (Dask 2026.11); replicated, it outlives that one
    # worker, whose loss would otherwise take it and cancel every task still to run.
    shipped = {v: (client.scatter(content, broadcast=True, hash=True), sha, path)
               for v, (content, sha, path) in fmus.items()}
    client.replicate([future for future, _, _ in shipped.values()])
    source = str(spec.base)
    groups = Groups(todo)
    # This run's tasks have keys of their own, so that another sweep running the same points on
    # the same cluster at the same time does not share (and report) them under its own run.
    run = uuid.uuid4().hex[:12]
    by_key: dict[str, dict[str, Point]] = {}  # task key -> {hash: point} of its points not recorded yet
    held: dict[str, dict[str, dict]] = {}     # task key -> {hash: result} of points whose files are due
    futures: dict[str, object] = {}
    # Reports and finished tasks arrive in one queue, in the order the client's event loop
    # handles them: a task's reports before the message that it finished (a task run again
    # after its worker died reports its other points under the same key). Other sweeps'
    # reports are dropped.
    inbox: queue.SimpleQueue = queue.SimpleQueue()

    def on_report(event) -> None:
        if event[1]["key"].endswith(run):
            inbox.put(("report", event[1]))

    client.subscribe_topic(REPORTS_TOPIC, on_report)

    def threads() -> int:
        return sum(client.nthreads().values())

    def window(threads: int) -> int:
        # Bound what sits in the scheduler: enough tasks to keep every thread busy, not a million;
        # refilled at half, so that a worker still has tasks queued meanwhile
        return max(16, 8 * threads)

    def submit_more(limit: int, threads: int) -> None:
        # Refill in batches, not one task per finished one: each submission is one graph
        # update on the scheduler (~2 ms of CPU in this process, which the workers need on a
        # small machine), whatever the number of tasks in it.
        if len(futures) > limit // 2:
            return
        batch = []
        while len(futures) + len(batch) < limit:
            group = groups.next(threads)
            if not group:
                break
            batch.append(group)
        if not batch:
            return
        fmu, sha, path = zip(*(shipped[group[0].fmi] for group in batch))
        keys = [f"run_points-{group[0].hash}-{run}" for group in batch]
        for key, group in zip(keys, batch):  # before the tasks can report
            by_key[key] = {point.hash: point for point in group}
        for key, future in zip(keys, client.map(
                run_group_and_report, [[(p.hash, p.scenario, p.logs) for p in group] for group in batch],
                [source] * len(batch), fmu, sha, path, key=keys, retries=0,
                # the keys are given: pure=False spares Dask hashing every scenario of the batch
                pure=False)):
            futures[key] = future
            future.add_done_callback(lambda f: inbox.put(("done", f)))

    def record(finished: list[tuple[Point, dict]]) -> None:
        if not finished:
            return
        records = []
        with stop.deferred():  # their files, their journal lines and their counts, or none of them
            for point, result in finished:
                files = result.pop("files", {})
                if files:
                    store.write_point_files(point, files)
                records.append({"hash": point.hash, "index": point.index, "values": point.values,
                                **result, "finished_at": time.time()})
            store.append(*records)
            outcome.counts.update(result["status"] for _, result in finished)
        for point, result in finished:
            groups.cost.learn(result, planned_steps(point))
        if bar is not None:
            bar.set_postfix(_postfix(outcome.counts), refresh=False)
            bar.update(len(finished))

    bar = progress_bar(len(todo) + outcome.skipped, outcome.skipped, progress)
    nthreads, threads_at = threads(), time.monotonic()
    tables_at, table_every = time.monotonic(), TABLE_EVERY_S
    try:
        submit_more(window(nthreads), nthreads)
        while futures:
            try:
                arrived = [inbox.get(timeout=1.0)]
            except queue.Empty:
                arrived = []
            while arrived:  # what else arrived meanwhile shares the journal's fsync
                try:
                    arrived.append(inbox.get_nowait())
                except queue.Empty:
                    break
            finished = []
            try:
                for kind, item in arrived:
                    if kind == "report":
                        points = by_key.get(item["key"], {})
                        for report in item["reports"]:
                            point, result = points.get(report["hash"]), report["result"]
                            if point is None:  # already recorded (a task run again), or not this run's
                                continue
                            if result["files"]:  # recorded with its files, when its task has finished
                                held.setdefault(item["key"], {})[point.hash] = result
                            else:
                                del points[point.hash]
                                finished.append((point, result))
                    elif kind == "done" and item.key in futures:
                        del futures[item.key]
                        finished += _results(client, item, by_key.pop(item.key), held.pop(item.key, {}))
                        item.release()
            finally:  # also when the cluster went away mid-batch: what arrived before is kept
                record(finished)
            now = time.monotonic()
            if now - threads_at > 10.0:
                nthreads, threads_at = threads(), now
            if now - tables_at > table_every:
                refresh_tables()
                # a big table takes long to write: keep that under ~5 % of the client's time
                table_every = max(TABLE_EVERY_S, 20 * (time.monotonic() - now))
                tables_at = time.monotonic()
            submit_more(window(nthreads), nthreads)
    finally:
        if bar is not None:
            bar.close()
        for future in futures.values():
            future.release()
        if client.status == "running":  # a closed client can no longer tell the scheduler
            client.unsubscribe_topic(REPORTS_TOPIC)


def _results(client: Client, future, unrecorded: dict[str, Point],
             held: dict[str, dict]) -> list[tuple[Point, dict]]:
    """The results of a finished task's points not yet recorded: those held for their files,
    with the files fetched from the task's value, and a ``failed`` result for any point the
    task never reported (e.g. KilledWorker: the task killed workers too often)."""
    files = {}
    if held and future.status == "finished":
        files = client.gather(future) or {}
    out, reason = [], None
    for digest, point in unrecorded.items():
        result = held.get(digest)
        if result is not None:
            result["files"] = files.get(digest) or {}
            out.append((point, result))
            continue
        if reason is None:
            try:
                future.result()
                reason = "the task finished without reporting this point's result"
            except FutureCancelledError:
                raise  # the client lost the cluster: not a result of these points
            except Exception as err:
                reason = f"{type(err).__name__}: {err}".replace("\n", " ")
        out.append((point, {"status": "failed", "reason": reason, "summary": {}, "files": {}, "worker": "",
                            "task_time_s": float("nan")}))
    return out


def _postfix(counts: Counter) -> dict:
    return {"ok": counts.get("ok", 0), "diverged": counts.get("diverged", 0),
            "failed": counts.get("failed", 0)}
