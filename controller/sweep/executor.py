"""How a worker of the local cluster runs a point: in its task thread, with the event loop
waiting for it (up to a budget) instead of running beside it.

Dask runs a task in a thread while the worker's event loop goes on in the main thread; the
loop's Python work for each task then contends with a CPU-bound run for the GIL and slows it.
Waiting moves that work into the gap between two points, where it costs only its own time
(benchmarks/bench_sweep_worker.py compares both; docs/sweeps.md).

A waiting loop does nothing else: no heartbeat to the scheduler, no answer to a client asking
for a result. So it waits at most ``budget`` seconds per point; a longer run goes on beside the
loop as Dask would run it, and the worker stays as responsive as Dask expects. Only workers of
one thread take it: with more, the loop would wait on one thread's run before starting the next.
A task may end the wait early (:meth:`LoopWaitsThreadPoolExecutor.release`): a sweep's group
of points does, so that its points' reports leave as they are sent.
"""

from __future__ import annotations

import threading

from distributed import WorkerPlugin
from distributed.threadpoolexecutor import ThreadPoolExecutor


LOOP_WAIT_BUDGET_S = 2.0  # well inside Dask's timeouts (connect 30 s, worker TTL 5 min)


class LoopWaitsThreadPoolExecutor(ThreadPoolExecutor):
    """Dask's own task thread pool, whose ``submit`` returns once the call is done or
    ``budget`` seconds have passed, whichever comes first. ``submit`` is called from the
    worker's event loop, which therefore waits (without the GIL) while a short run goes on.

    The class name must contain "ThreadPoolExecutor": that is how a Dask worker decides to
    run a task with its thread state and context (``get_worker()`` inside the task)."""

    def __init__(self, *args, budget: float = LOOP_WAIT_BUDGET_S, **kwargs):
        super().__init__(*args, **kwargs)
        self.budget = budget
        self._waiting = threading.Event()  # set: the loop need not wait (any more)

    def submit(self, fn, /, *args, **kwargs):
        waiting = self._waiting = threading.Event()  # before the call can release it
        future = super().submit(fn, *args, **kwargs)
        future.add_done_callback(lambda _: waiting.set())
        waiting.wait(self.budget)
        return future

    def release(self) -> None:
        """Called by the running task: the loop stops waiting for it and goes on beside it
        (a task that sends events or asks the scheduler while it runs needs the loop)."""
        self._waiting.set()


class LoopWaitsForShortRuns(WorkerPlugin):
    """Replace each worker's default executor by a :class:`LoopWaitsThreadPoolExecutor` of as many
    threads (registered with the scheduler, so a restarted worker gets it too)."""

    name = "twolink-loop-waits-for-short-runs"

    def __init__(self, budget: float = LOOP_WAIT_BUDGET_S):
        self.budget = budget

    def setup(self, worker) -> None:
        if worker.state.nthreads != 1:  # Dask's pool keeps its threads running side by side
            return
        old = worker.executors["default"]
        if isinstance(old, LoopWaitsThreadPoolExecutor):  # registered again: a new budget
            old.budget = self.budget
            return
        worker.executors["default"] = LoopWaitsThreadPoolExecutor(
            worker.state.nthreads, thread_name_prefix="Dask-Default-Threads", budget=self.budget)
        old.shutdown(wait=False)


def dask_setup(worker) -> None:
    """Dask's preload hook, for workers started elsewhere:
    ``dask worker ADDRESS --nthreads 1 --preload controller.sweep.executor``."""
    LoopWaitsForShortRuns().setup(worker)
    from controller.sweep.cluster import import_what_a_point_runs

    import_what_a_point_runs()
