"""Which cores the processes of a local sweep keep to (Linux; elsewhere nothing is pinned).

Worker ``i`` of the local cluster runs on the ``i``-th usable core, and while the cluster is
up the sweep's own process (client, scheduler, nannies) keeps off the workers' cores when
there are cores to spare. That process spends 5-8 ms of CPU per point; left free, Linux often
woke it on a worker's core, where it cut into the run: with 1 worker on 2 cores the runs took
2-3 % longer than in a plain process, and 2 % less than that with the client kept off
(benchmarks/bench_sweep.py)."""

from __future__ import annotations

import os
from contextlib import contextmanager
from typing import Iterator

CAN_PIN = hasattr(os, "sched_setaffinity")


def usable_cores() -> list[int]:
    """The cores this process may run on (all of them where affinity is unknown)."""
    return sorted(os.sched_getaffinity(0)) if CAN_PIN else list(range(os.cpu_count() or 1))


def pin_threads(cores: set[int]) -> None:
    """Every thread of this process onto ``cores`` (on Linux an affinity is per thread; threads
    started later inherit their starter's)."""
    for tid in os.listdir("/proc/self/task"):
        try:
            os.sched_setaffinity(int(tid), cores)
        except OSError:  # the thread ended meanwhile, or the cores are not ours to use
            pass


def _affinities() -> dict[int, set[int]]:
    found = {}
    for tid in os.listdir("/proc/self/task"):
        try:
            found[int(tid)] = os.sched_getaffinity(int(tid))
        except OSError:
            pass
    return found


@contextmanager
def kept_off_the_workers(cores: list[int], workers: int) -> Iterator[None]:
    """While inside: this process's threads on ``cores[workers:]``, if any are left; on exit,
    each thread back on the cores it had (threads started meanwhile: the process's own)."""
    spare = set(cores[workers:])
    if not CAN_PIN or not spare:
        yield
        return
    before = _affinities()
    pin_threads(spare)
    try:
        yield
    finally:
        own = before.get(os.getpid(), set(cores))
        for tid in os.listdir("/proc/self/task"):
            try:
                os.sched_setaffinity(int(tid), before.get(int(tid), own))
            except OSError:
                pass
