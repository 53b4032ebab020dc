"""Which Dask cluster a sweep runs on: one it starts itself, or one already running elsewhere."""

from __future__ import annotations

import logging
import os
import signal
import tempfile
import threading
from contextlib import contextmanager
from multiprocessing import resource_tracker
from typing import Iterator

import dask
from distributed import Client, LocalCluster, WorkerPlugin
from distributed.core import Status

from controller.sweep.executor import LoopWaitsForShortRuns
from controller.sweep.stopping import STOP_SIGNALS, signalled

# Dask's housekeeping, tuned for a cluster whose only job is long CPU-bound tasks. The
# nannies and the scheduler live in this process and every worker in its own; at the
# defaults they burn ~35 ms/s here and ~24 ms/s per worker while idle, CPU that a 2-core
# machine takes from the runs (benchmarks/bench_sweep.py).
LOCAL_CLUSTER_CONFIG = {
    # the statistical profiler samples the running task every 10 ms, ~5 % of a run's time;
    # nobody reads it here
    "distributed.worker.profile.enabled": False,
    # the event-loop watchdog: 20 ms is half of the idle cost; it warns only after 3 s
    "distributed.admin.tick.interval": "200ms",
    # feeds the dashboard's resource graphs only
    "distributed.admin.system-monitor.interval": "2s",
    # process memory as seen by the pause/kill limits: a run holds a few MB
    "distributed.worker.memory.monitor-interval": "1s",
    # a worker holds its running point and two more (Dask: one more than its threads). Its
    # event loop waits during short runs (controller.sweep.executor), so a finished point is
    # reported up to one point late: with one spare it sometimes ran dry, and with every
    # task sent at once (inf) one worker got a whole batch that stealing, which needs the
    # busy worker's loop, moved ~0.3 s later (~15 % of the time idle with 2 workers)
    "distributed.scheduler.worker-saturation": 3.0,
    # the memory manager drops replicas that no waiting task needs, every 2 s: the FMU, which
    # run-sweep puts on every worker, would then live on one, and that worker's loss would
    # cancel every task still to run (a task runs many points; the runner replicates it)
    "distributed.scheduler.active-memory-manager.start": False,
}


def scheduler_address(explicit: str | None = None) -> str | None:
    """``--scheduler``, else Dask's own setting (env var DASK_SCHEDULER_ADDRESS), else None."""
    return explicit or dask.config.get("scheduler-address", None) or None


@contextmanager
def sweep_client(scheduler: str | None = None, workers: int | None = None,
                 connect_timeout: float | None = None, wait_timeout: float = 600.0) -> Iterator[Client]:
    """A client for the sweep.

    With a scheduler address: connect to that cluster and start nothing (``workers`` = wait
    until that many workers have joined); the connection is given up after ``connect_timeout``
    seconds, by default Dask's ``distributed.comm.timeouts.connect`` (30 s unless configured,
    e.g. by DASK_DISTRIBUTED__COMM__TIMEOUTS__CONNECT=5s), with an OSError. Without: a
    LocalCluster of ``workers`` (default: one per core) single-threaded worker processes,
    stopped on exit. One thread per process because a run is pure-Python CPU work that the
    GIL would serialise; the worker's event loop waits while a short run goes on
    (:mod:`controller.sweep.executor`).
    """
    address = scheduler_address(scheduler)
    if address:
        timeout = {} if connect_timeout is None else {"timeout": connect_timeout}
        with _QuietAfterAStop() as quiet, Client(address, **timeout) as client:
            if workers:
                client.wait_for_workers(workers, timeout=wait_timeout)
            with quiet.stopped_by_errors():
                yield client
        return
    n = workers or os.cpu_count() or 1
    # the workers' scratch space (their lock files) goes with the cluster, not into /tmp for good
    with tempfile.TemporaryDirectory(prefix="run-sweep-dask-") as scratch, \
            _QuietAfterAStop() as quiet, \
            dask.config.set(LOCAL_CLUSTER_CONFIG), \
            _local_cluster(n_workers=n, threads_per_worker=1, processes=True, local_directory=scratch,
                           dashboard_address=":0", silence_logs=logging.ERROR,
                           plugins=(QuietWhileClosing(), ReadyToRun())) as cluster, \
            Client(cluster) as client:
        client.register_plugin(LoopWaitsForShortRuns())
        with quiet.stopped_by_errors():
            yield client


@contextmanager
def _local_cluster(**options) -> Iterator[LocalCluster]:
    """A LocalCluster whose worker processes never see SIGINT, and which a stop signal cannot
    leave half started.

    Ctrl-C on a terminal sends SIGINT to the whole foreground process group: each worker would
    die of it printing its traceback while this process stops the sweep and the cluster in
    order. So the cluster starts with SIGINT blocked in this thread, hence in the thread it
    starts (where the scheduler and the nannies run), in the threads that one starts and in
    the worker processes they spawn, now or to replace a lost one: a child keeps its parent
    thread's signal mask through fork and exec, and a worker never unblocks it. The
    multiprocessing resource tracker is started first, because starting it unblocks SIGINT in
    the thread that does.

    A stop signal while the cluster starts (which other threads of this process may take)
    is held until it has, then raised again inside ``with cluster``, which closes it; a
    cluster stopped halfway would fail to close again at exit, with a traceback."""
    resource_tracker.ensure_running()
    came: list[int] = []
    held = ({s: signal.signal(s, lambda signum, frame: came.append(signum)) for s in STOP_SIGNALS}
            if threading.current_thread() is threading.main_thread() else {})
    blocked = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        cluster = LocalCluster(**options)
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, blocked)
        for s, handler in held.items():
            signal.signal(s, handler)
    with cluster:
        for signum in came[:1]:
            signal.raise_signal(signum)
        yield cluster


class _QuietAfterAStop(logging.Filter):
    """While inside, Dask's log handlers in this process drop every record from the moment the
    command is stopped: by a signal (:data:`controller.sweep.stopping.signalled`; a record may
    come from the cluster's thread before the stop has unwound to here), or by an exception
    leaving :meth:`stopped_by_errors`. What the client and the cluster log then, while the
    tasks are dropped and the workers closed, is the stop's doing, not news: for instance
    Dask's own ``NameError`` in a ``sync`` cancelled by Ctrl-C (distributed 2026.11)."""

    LOGGERS = ("distributed", "distributed.client", "tornado", "tornado.application")

    def filter(self, record: logging.LogRecord) -> bool:
        return not (self.stopped or signalled.is_set())

    def __enter__(self) -> "_QuietAfterAStop":
        self.stopped = False
        self._handlers = {h for name in self.LOGGERS for h in logging.getLogger(name).handlers}
        for handler in self._handlers:
            handler.addFilter(self)
        return self

    @contextmanager
    def stopped_by_errors(self) -> Iterator[None]:
        try:
            yield
        except BaseException:
            self.stopped = True
            raise

    def __exit__(self, *exc) -> None:
        for handler in self._handlers:
            handler.removeFilter(self)


class ReadyToRun(WorkerPlugin):
    """A worker of the local cluster imports what a point runs as it starts (about 0.3 s of our
    modules, pydantic, FMPy), so that its first point costs what a later one does; a worker
    started elsewhere does it in the preload (controller.sweep.executor.dask_setup)."""

    name = "twolink-ready-to-run"

    def setup(self, worker) -> None:
        import_what_a_point_runs()


def import_what_a_point_runs() -> None:
    import controller.cosim.compiled  # noqa: F401
    import controller.sweep.task  # noqa: F401


class QuietWhileClosing(WorkerPlugin):
    """A worker of the local cluster logs nothing once it is closing: stopped in the middle of
    a run, it may find its connection to the scheduler closed under a heartbeat still on its
    way, and print that error and its traceback onto the command's terminal; what happens
    while it closes is the stop's doing, not news. Given to the workers as they start, so
    that it holds however early the stop comes."""

    name = "twolink-quiet-while-closing"

    def setup(self, worker) -> None:
        def still_open(record) -> bool:
            return worker.status not in (Status.closing, Status.closing_gracefully, Status.closed)

        for handler in logging.getLogger("distributed").handlers:
            handler.addFilter(still_open)
