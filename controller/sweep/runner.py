"""Run a sweep: each point without a result becomes one Dask task, results are journaled as
they arrive, and the tables are rebuilt from the journal (see :mod:`controller.sweep.store`).
"""

from __future__ import annotations

import hashlib
import itertools
import sys
import time
from collections import Counter
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path

import pandas as pd
import tomli_w
from distributed import Client, as_completed
from distributed.client import FutureCancelledError

from controller.sweep.cluster import sweep_client
from controller.sweep.points import Point, resolve_points
from controller.sweep.spec import SweepError, SweepSpec, load_sweep_file
from controller.sweep.store import ResultStore, write_atomically
from controller.sweep.task import run_point

TABLE_EVERY_S = 10.0  # rewrite the tables at most this often while running (and at the end)


@dataclass
class SweepOutcome:
    out_dir: Path
    points: int                      # points in the sweep
    skipped: int                     # already had a result when the run started
    counts: Counter = field(default_factory=Counter)  # status -> points run now
    table: pd.DataFrame | None = None
    interrupted: bool = False

    @property
    def failed(self) -> int:
        return self.counts.get("failed", 0)


def default_out_dir(spec: SweepSpec) -> Path:
    return Path("results") / spec.stem


def fmus_for(points: list[Point], fmu_path: str | Path | None = None) -> dict[int, tuple[bytes, str, str]]:
    """{FMI version: (FMU bytes, SHA-256, path here)} for the versions the points use, built once here in
    the client (``fmu_src.build.ensure_fmu``) so that workers need no compiler and no shared disk."""
    versions = sorted({p.fmi for p in points})
    if fmu_path is not None and len(versions) > 1:
        raise SweepError("run-sweep", "--fmu", f"gives one FMU but the points use FMI versions {versions}")
    fmus = {}
    for version in versions:
        if fmu_path is None:
            from fmu_src.build import ensure_fmu
            path = ensure_fmu(version)
        else:
            path = Path(fmu_path)
        content = path.read_bytes()
        fmus[version] = (content, hashlib.sha256(content).hexdigest(), str(path.resolve()))
    return fmus


def run_sweep(sweep: SweepSpec | str | Path, out_dir: str | Path | None = None, *,
              client: Client | None = None, scheduler: str | None = None,
              workers: int | None = None, fmu_path: str | Path | None = None,
              retry_failed: bool = False, progress: bool | None = None) -> SweepOutcome:
    """Run every point of ``sweep`` that has no result in ``out_dir`` yet.

    ``client``: an existing Dask client (kept open); otherwise one from
    :func:`controller.sweep.cluster.sweep_client` (``scheduler``, ``workers``).
    ``progress``: a progress bar on stderr (default: when stderr is a terminal).
    Raises SweepError for a bad sweep file, before anything is written.
    """
    spec = sweep if isinstance(sweep, SweepSpec) else load_sweep_file(sweep)
    points = resolve_points(spec)
    out = Path(out_dir) if out_dir is not None else default_out_dir(spec)
    with ResultStore(out) as store:
        # the sweep as run (it may have been built in code rather than read from this file)
        text = tomli_w.dumps({**spec.raw, "base": str(spec.base.resolve())})
        write_atomically(out / "sweep.toml", lambda p: p.write_text(text))
        if retry_failed:
            store.forget("failed")
        todo = [p for p in points if not store.has(p.hash)]
        outcome = SweepOutcome(out, len(points), len(points) - len(todo))
        try:
            if todo:
                fmus = fmus_for(todo, fmu_path)
                refresh = partial(store.write_tables, points, spec.varied_keys)
                if client is not None:
                    _run_points(client, spec, todo, fmus, store, outcome, progress, refresh)
                else:
                    with sweep_client(scheduler, workers) as own:
                        _run_points(own, spec, todo, fmus, store, outcome, progress, refresh)
        except KeyboardInterrupt:
            outcome.interrupted = True
        finally:
            outcome.table = store.write_tables(points, spec.varied_keys)
    return outcome


def _run_points(client: Client, spec: SweepSpec, todo: list[Point],
                fmus: dict[int, tuple[bytes, str, str]], store: ResultStore,
                outcome: SweepOutcome, progress: bool | None, refresh_tables) -> None:
    # The FMU goes to the cluster once; each task names it as a dependency.
    shipped = {v: (client.scatter(content, broadcast=True, hash=True), sha, path)
               for v, (content, sha, path) in fmus.items()}
    source = str(spec.base)
    queue = iter(todo)
    running = as_completed()
    by_key: dict[str, Point] = {}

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
        futures = client.map(run_point, [point.scenario for point in batch], [source] * len(batch),
                             fmu, sha, path, [point.logs for point in batch],
                             key=[f"run_point-{point.hash}" for point in batch], retries=0)
        for point, future in zip(batch, futures):
            by_key[future.key] = point
            running.add(future)

    bar = _progress_bar(len(todo) + outcome.skipped, outcome.skipped, progress)
    limit, limit_at = window(), time.monotonic()
    tables_at, table_every = time.monotonic(), TABLE_EVERY_S
    try:
        submit_more(limit)
        # Every result finished by now, fetched in one request per worker: a worker answers
        # only between two runs, so a client that fell behind (an fsync, a table written)
        # would otherwise catch up by one result per run. With 2 workers on 2 cores, 2 or 3
        # results come together more often than one alone.
        for batch in running.batches():
            for future, result in zip(batch, _results(client, batch)):
                point = by_key.pop(future.key)
                future.release()
                files = result.pop("files", {})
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


def _results(client: Client, futures: list) -> list[dict]:
    """The results of finished futures, fetched together; a task that ended in an error (e.g.
    KilledWorker: it killed workers too often) becomes a ``failed`` result of its point."""
    try:
        return client.gather(futures)
    except FutureCancelledError:
        raise  # the client lost the cluster: not a result of these points
    except Exception:
        pass  # one of them failed: take each on its own
    results = []
    for future in futures:
        try:
            results.append(future.result())
        except FutureCancelledError:
            raise
        except Exception as err:
            results.append({"status": "failed", "reason": f"{type(err).__name__}: {err}".replace("\n", " "),
                            "summary": {}, "files": {}, "worker": "", "task_time_s": float("nan")})
    return results


def _postfix(counts: Counter) -> dict:
    return {"ok": counts.get("ok", 0), "diverged": counts.get("diverged", 0),
            "failed": counts.get("failed", 0)}


def _progress_bar(total: int, initial: int, progress: bool | None):
    if progress is None:
        progress = sys.stderr.isatty()
    if not progress:
        return None
    from tqdm import tqdm
    return tqdm(total=total, initial=initial, unit="pt", file=sys.stderr,
                desc="sweep", smoothing=0.05)
