"""Which Dask cluster a sweep runs on: one it starts itself, or one already running elsewhere."""

from __future__ import annotations

import logging
import os
import tempfile
from contextlib import contextmanager
from typing import Iterator

import dask
from distributed import Client, LocalCluster

from controller.sweep.cores import kept_off_the_workers, usable_cores
from controller.sweep.executor import LoopWaitsForShortRuns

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
                 connect_timeout: float = 20.0, wait_timeout: float = 600.0) -> Iterator[Client]:
    """A client for the sweep.

    With a scheduler address: connect to that cluster and start nothing (``workers`` = wait
    until that many workers have joined). Without: a LocalCluster of ``workers`` (default: one
    per core) single-threaded worker processes, stopped on exit. One thread per process
    because a run is pure-Python CPU work that the GIL would serialise; the worker's event
    loop waits while a short run goes on (:mod:`controller.sweep.executor`); each worker has
    a core of its own, and this process keeps to the others while there are any
    (:mod:`controller.sweep.cores`).
    """
    address = scheduler_address(scheduler)
    if address:
        with Client(address, timeout=connect_timeout) as client:
            if workers:
                client.wait_for_workers(workers, timeout=wait_timeout)
            yield client
        return
    n = workers or os.cpu_count() or 1
    cores = usable_cores()
    # the workers' scratch space (their lock files) goes with the cluster, not into /tmp for good
    with tempfile.TemporaryDirectory(prefix="run-sweep-dask-") as scratch, \
            dask.config.set(LOCAL_CLUSTER_CONFIG), \
            LocalCluster(n_workers=n, threads_per_worker=1, processes=True, local_directory=scratch,
                         dashboard_address=":0", silence_logs=logging.ERROR) as cluster, \
            Client(cluster) as client:
        client.register_plugin(LoopWaitsForShortRuns(cores=cores))
        with kept_off_the_workers(cores, n):
            yield client
