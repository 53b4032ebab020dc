"""What a Dask worker runs for one point: one whole scenario, start to end (one task per run).

Workers need not share a filesystem with the client: the FMU arrives as bytes (scattered once
per cluster) and is kept per worker host in a temp folder named by its SHA-256; a run writes
nothing, or, when its logs are wanted, into a private temp folder whose files travel back.
An exception in the run becomes a ``failed`` result, so one bad point never stops a sweep.
The result travels to the client as an event on the sweep's topic, with the message that
reports the task finished; only the files of a point with logs are fetched from the worker.
"""

from __future__ import annotations

import gc
import hashlib
import os
import socket
import tempfile
import time
import traceback
from pathlib import Path

from controller.cosim.plant import sha256 as file_sha256

FMU_CACHE = Path(tempfile.gettempdir()) / "twolink-sweep-fmu"
_checked: dict[tuple[str, str], bool] = {}  # (path, sha256) -> that file has that content
_heap_frozen = False
# One topic for every sweep, whose task keys are their own: the scheduler keeps the last 1000
# events of a topic (distributed.admin.low-level-log-length), so a long-lived scheduler holds
# ~1 MB of them however many sweeps it has seen
REPORTS_TOPIC = "twolink-sweep-results"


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
        fmu_path = fmu_on_this_host(fmu, fmu_sha256, fmu_client_path)
        run = scenario_from_dict(scenario, source)
        if logs:
            with tempfile.TemporaryDirectory(prefix="sweep-point-") as tmp:
                summary = run_scenario(run, Path(tmp), fmu_path=fmu_path, logs=True, quiet=True)
                result["files"] = {p.name: p.read_bytes() for p in Path(tmp).iterdir() if p.is_file()}
        else:  # no folder: nothing is written
            summary = run_scenario(run, None, fmu_path=fmu_path, logs=False, quiet=True)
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


def run_point_and_report(*args) -> dict[str, bytes] | None:
    """What a sweep task runs: :func:`run_point`, whose result goes to the client as an event
    on :data:`REPORTS_TOPIC` (``{"key": task key, "result": result without its files}``); the
    task's own value is the files of its logs (None without).

    An event rides the worker's stream to the scheduler, batched with the task-finished
    message that follows it, and the scheduler passes it on in that order. Fetching the value
    instead would cost the worker's event loop a request of its own and a size estimate of
    the result between two runs (docs/sweeps.md)."""
    from distributed import get_worker

    result = run_point(*args)
    files = result.pop("files")
    result["files"] = sorted(files)  # names only: msgpack-able and small
    worker = get_worker()
    worker.log_event(REPORTS_TOPIC, {"key": worker.get_current_task(), "result": result})
    return files or None
