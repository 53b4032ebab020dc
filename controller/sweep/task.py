"""What a Dask worker runs: a group of points, each one whole scenario, start to end.

Workers need not share a filesystem with the client: the FMU arrives as bytes (scattered once
per cluster) and is kept per worker host in a temp folder named by its SHA-256, and unzipped
once per worker process; a run writes nothing, or, when its logs are wanted, into a private
temp folder whose files travel back. An exception in a run becomes a ``failed`` result, so one
bad point never stops a sweep. Each point's result travels to the client in an event on the
sweep's topic as it is done (the points done within :data:`REPORT_EVERY_S` share one); only
the files of a point with logs are fetched from the worker, as the task's value. A group run
again after its worker was lost skips the points whose results the scheduler already passed
on (:func:`reported_before`).
"""

from __future__ import annotations

import gc
import hashlib
import multiprocessing.util
import os
import socket
import tempfile
import time
import traceback
from pathlib import Path

from controller.cosim.plant import UnzippedFmu, sha256 as file_sha256

FMU_CACHE = Path(tempfile.gettempdir()) / "twolink-sweep-fmu"
_checked: dict[tuple[str, str], bool] = {}  # (path, sha256) -> that file has that content
_unzipped: dict[str, UnzippedFmu] = {}  # sha256 -> the FMU unzipped once for this process's runs
_heap_frozen = False
# One topic for every sweep, whose task keys are their own: the scheduler keeps the last 1000
# events of a topic (distributed.admin.low-level-log-length), so a long-lived scheduler holds
# a few MB of them however many sweeps it has seen
REPORTS_TOPIC = "twolink-sweep-results"
# A finished point's result waits at most this long, plus the next point's run, before it leaves
# with the others finished meanwhile: one event per ~10 short points rather than one each halves
# what the client's process spends on a sweep (docs/sweeps.md)
REPORT_EVERY_S = 0.2


def _freeze_long_lived_heap() -> None:
    """Once per worker process, after its first run: collect, then move every object alive
    (the worker's own state, our modules, numba, FMPy) out of reach of the cyclic collector.

    A Dask worker's heap is larger than a bare process's, and every full (generation 2)
    collection walks all of it, often enough to slow the runs (benchmarks/bench_sweep.py).
    After the freeze a full collection walks only what later runs left alive. What is frozen
    is never freed, so the freeze happens once, on a heap that has just been collected."""
    global _heap_frozen
    if not _heap_frozen:
        gc.collect()
        gc.freeze()
        _heap_frozen = True


def _same_content(path: Path, sha256: str) -> bool:
    key = (str(path), sha256)
    if key not in _checked:
        try:
            _checked[key] = file_sha256(path) == sha256
        except OSError:
            _checked[key] = False
    return _checked[key]


def fmu_on_this_host(content: bytes, sha256: str, client_path: str | None = None) -> Path:
    """The FMU as a local file: the client's own file when this host sees it with the same
    content (a shared disk, a LocalCluster), else a copy written once per host (atomically)."""
    if client_path and _same_content(Path(client_path), sha256):
        return Path(client_path)
    path = FMU_CACHE / f"{sha256}.fmu"
    if path.is_file():
        return path
    if hashlib.sha256(content).hexdigest() != sha256:
        raise ValueError("FMU bytes do not match their SHA-256")
    FMU_CACHE.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_bytes(content)
    os.replace(tmp, path)
    return path


def unzipped_on_this_host(content: bytes, sha256: str, client_path: str | None = None) -> UnzippedFmu:
    """The FMU unzipped once per process (:func:`fmu_on_this_host`), by its SHA-256; the folder
    goes when the process exits (or, killed, with the next plant that any process unzips)."""
    if sha256 not in _unzipped:
        if not _unzipped:
            # at the process's exit: multiprocessing's finalizers also run in a worker forked from
            # a forkserver (Dask's distributed.worker.multiprocessing-method), which ends without
            # atexit's handlers
            multiprocessing.util.Finalize(None, lambda: [u.remove() for u in _unzipped.values()], exitpriority=0)
        _unzipped[sha256] = UnzippedFmu.of(fmu_on_this_host(content, sha256, client_path), sha256)
    return _unzipped[sha256]


def _worker_name() -> str:
    try:
        from distributed import get_worker
        return get_worker().address
    except (ImportError, ValueError):
        return f"{socket.gethostname()}:{os.getpid()}"


def run_point(scenario: dict, source: str, fmu: bytes, fmu_sha256: str, fmu_client_path: str,
              logs: bool) -> dict:
    """Run one resolved scenario; return its status, reason, summary and (if ``logs``) files."""
    from controller.cosim import run_scenario
    from controller.cosim.scenario import scenario_from_dict

    start = time.perf_counter()
    result = {"status": "failed", "reason": None, "summary": {}, "files": {},
              "worker": _worker_name()}
    try:
        unzipped = unzipped_on_this_host(fmu, fmu_sha256, fmu_client_path)
        run = scenario_from_dict(scenario, source)
        if logs:
            with tempfile.TemporaryDirectory(prefix="sweep-point-") as tmp:
                summary = run_scenario(run, Path(tmp), unzipped=unzipped, logs=True, quiet=True)
                result["files"] = {p.name: p.read_bytes() for p in Path(tmp).iterdir() if p.is_file()}
        else:  # no folder: nothing is written
            summary = run_scenario(run, None, unzipped=unzipped, logs=False, quiet=True)
        result["summary"] = dict(summary)
        result["status"] = summary["status"]
        result["reason"] = summary.get("reason")  # None when ok, as in summary.json
    except Exception as err:  # any failure of the run is a result of the sweep, not its end
        last = traceback.extract_tb(err.__traceback__)[-1]
        result["reason"] = (f"{type(err).__name__}: {err} "
                            f"({Path(last.filename).name}:{last.lineno})").replace("\n", " ")
    result["task_time_s"] = time.perf_counter() - start
    _freeze_long_lived_heap()  # after the clock: task_time_s stays the run's own time
    return result


def run_group_and_report(points: list[tuple[str, dict, bool]], source: str, fmu: bytes, fmu_sha256: str,
                         fmu_client_path: str) -> dict[str, dict[str, bytes]] | None:
    """What a sweep task runs: :func:`run_point` for each ``(hash, resolved scenario, logs)``
    in turn, the results sent to the client as they are done, as events on
    :data:`REPORTS_TOPIC` (``{"key": task key, "reports": [{"hash": point hash, "result":
    result without its files}, ...]}``): one event for the points finished within
    :data:`REPORT_EVERY_S` of the last one sent, and one for the rest at the end. The task's
    own value is ``{hash: files}`` of the points with logs (None without).

    An event rides the worker's stream to the scheduler, ahead of the task-finished message,
    and the scheduler passes it on in that order. Fetching each result instead would cost a
    request per point (docs/sweeps.md). The worker's event loop must run to send it, so a
    group first lets the loop go on beside it (:meth:`LoopWaitsThreadPoolExecutor.release`).
    A run again of the task (its first worker was lost) skips the points without logs already
    reported; the files of those with logs were lost with that worker, so they run again."""
    from distributed import get_worker

    worker = get_worker()
    key = worker.get_current_task()
    release = getattr(worker.executors.get("default"), "release", None)
    if release is not None:
        release()
    done = reported_before(worker, key)
    files, reports, sent_at = {}, [], time.monotonic()
    for digest, scenario, logs in points:
        if digest in done and not logs:
            continue
        result = run_point(scenario, source, fmu, fmu_sha256, fmu_client_path, logs)
        point_files = result.pop("files")
        result["files"] = sorted(point_files)  # names only: msgpack-able and small
        if point_files:
            files[digest] = point_files
        reports.append({"hash": digest, "result": result})
        if time.monotonic() - sent_at >= REPORT_EVERY_S:
            worker.log_event(REPORTS_TOPIC, {"key": key, "reports": reports})
            reports, sent_at = [], time.monotonic()
    if reports:
        worker.log_event(REPORTS_TOPIC, {"key": key, "reports": reports})
    return files or None


def reported_before(worker, key: str) -> set[str]:
    """The hashes of the points that earlier attempts of task ``key`` reported, as the
    scheduler holds them: it reads a lost worker's last events before it hands that worker's
    tasks to others, so a point whose report left is here, one whose report did not is not.
    The scheduler keeps the last ``distributed.admin.low-level-log-length`` events of the topic
    (1000 by default): an older report is missed, and its point runs again (the client keeps
    the first result). A first attempt (no worker died running the task, as the scheduler
    counts them) is answered without reading the events; nothing (also from a scheduler that
    refuses to run functions) is the empty set."""
    from distributed.protocol import pickle
    from distributed.utils import sync

    def on_scheduler(topic, key, dask_scheduler=None):  # a closure, pickled by value: nothing to import there
        task = dask_scheduler.tasks.get(key)
        if task is not None and not task.suspicious:  # no worker died running it: a first attempt
            return []
        return [report["hash"] for _, msg in dask_scheduler.get_events(topic)
                if isinstance(msg, dict) and msg.get("key") == key for report in msg["reports"]]

    try:
        reply = sync(worker.loop, worker.scheduler.run_function, function=pickle.dumps(on_scheduler),
                     args=pickle.dumps((REPORTS_TOPIC, key)))
    except Exception:
        return set()
    return set(reply["result"]) if isinstance(reply, dict) and reply.get("status") == "OK" else set()
