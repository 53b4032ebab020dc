"""How the workers of a local sweep cluster start: forked from one server process that has
imported, once, what a worker needs for its first point (:mod:`controller.sweep.warm`), rather
than each worker starting an interpreter of its own and importing it all (Dask's default,
spawn).

``run-sweep`` starts that server as soon as its sweep file has been read, so that the server
imports while the command imports the rest and resolves the points; every worker then starts
in milliseconds with Dask, our modules and Numba's registries loaded. A local cluster started
otherwise (``run_sweep`` from Python, ``tune-fuzzy``) starts the server with its first workers.
A forked process keeps its server's environment, not the one Dask's nanny sets around the
fork, so the server starts with the variables the nanny would give a spawned worker
(:func:`worker_environ`). Where there is no forkserver (Windows), workers are spawned.
"""

from __future__ import annotations

import multiprocessing
import os
from contextlib import contextmanager
from typing import Iterator

CAN_FORK_SERVER = "forkserver" in multiprocessing.get_all_start_methods()
START_METHOD = "forkserver" if CAN_FORK_SERVER else "spawn"  # distributed.worker.multiprocessing-method
PRELOAD = "controller.sweep.warm"


def worker_environ() -> dict[str, str]:
    """The variables Dask's nanny sets before a worker's interpreter starts, computed as Dask
    2026.11 does: ``distributed.nanny.pre-spawn-environ``, a variable this process already has
    keeping its value, and a fixed PYTHONHASHSEED so that every worker hashes alike."""
    import dask
    import distributed  # noqa: F401  (its defaults of that key)

    config = dask.config.get("distributed.nanny.pre-spawn-environ")
    environ = {key: os.environ.get(key, str(value)) for key, value in config.items() if value is not None}
    if environ.get("PYTHONHASHSEED") in (None, "0"):
        environ["PYTHONHASHSEED"] = "6640"
    return environ


def start_forkserver() -> None:
    """Start this process's forkserver, unless it runs already, with :data:`PRELOAD` imported
    and :func:`worker_environ` in its environment (this process's own is left as it was)."""
    if not CAN_FORK_SERVER:
        return
    from multiprocessing import forkserver

    multiprocessing.get_context("forkserver").set_forkserver_preload([PRELOAD])
    with _environ(worker_environ()):
        forkserver.ensure_running()


def start_forkserver_for(scheduler: str | None) -> None:
    """:func:`start_forkserver` if the sweep's cluster will be a local one (no scheduler address
    given, nor set in Dask's configuration)."""
    from controller.sweep.cluster import scheduler_address

    if scheduler_address(scheduler) is None:
        start_forkserver()


@contextmanager
def _environ(values: dict[str, str]) -> Iterator[None]:
    before = {key: os.environ.get(key) for key in values}
    os.environ.update(values)
    try:
        yield
    finally:
        for key, value in before.items():
            if value is None:
                os.environ.pop(key, None)
            else:
                os.environ[key] = value
