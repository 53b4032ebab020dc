"""Which cores the processes of a local sweep keep to (Linux; elsewhere nothing is pinned).

Worker ``i`` of the local cluster runs on the ``i``-th usable core, and while the cluster is
up the sweep's own process (client, scheduler, nannies) keeps off the workers' cores when
there are cores to spare. That process works for every point; left free, Linux can wake it on
a worker's core, where it cuts into the run (benchmarks/bench_sweep.py; docs/sweeps.md)."""

from __future__ import annotations

import os
from contextlib import contextmanager
from typing import Iterator

CAN_PIN = hasattr(os, "sched_setaffinity")


def usable_cores() -> list[int]:
    """The cores this process may run on (all of them where affinity is unknown)."""
    return sorted(os.sched_getaffinity(0)) if CAN_PIN else list(range(os.cpu_count() or 1))


def _thread_ids() -> list[int]:
    return [int(tid) for tid in os.listdir("/proc/self/task")]


def _set_affinity(tid: int, cores: set[int]) -> None:
    try:
        os.sched_setaffinity(tid, cores)
    except OSError:  # the thread ended meanwhile, or the cores are not ours to use
        pass


def pin_threads(cores: set[int]) -> None:
    """Every thread of this process onto ``cores`` (on Linux an affinity is per thread; threads
    started later inherit their starter's)."""
    for tid in _thread_ids():
        _set_affinity(tid, cores)


@contextmanager
def kept_off_the_workers(cores: list[int], workers: int) -> Iterator[None]:
    """While inside: this process's threads on ``cores[workers:]``, if any are left; on exit,
    each thread back on the cores it had (threads started meanwhile: the process's own)."""
    spare = set(cores[workers:])
    if not CAN_PIN or not spare:
        yield
        return
    before = {}
    for tid in _thread_ids():
        try:
            before[tid] = os.sched_getaffinity(tid)
        except OSError:  # the thread ended meanwhile
            pass
    pin_threads(spare)
    try:
        yield
    finally:
        own = before.get(os.getpid(), set(cores))
        for tid in _thread_ids():
            _set_affinity(tid, before.get(tid, own))
