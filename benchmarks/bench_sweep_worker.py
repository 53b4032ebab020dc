"""Where a sweep's per-point overhead sits in a worker: the same runs in the same worker process,
run three ways.

    python benchmarks/bench_sweep_worker.py [--clusters 4] [--rounds 2] [--points 32] [--duration 2.0] [--fmu PATH]

Each of ``--clusters`` fresh local clusters (``sweep_client(workers=1)``, as run-sweep starts
it) gets, ``--rounds`` times and in turn:
  * **loop stopped** (the baseline): ``client.run`` calls ``run_point`` for each point in the
    worker's main thread, so its event loop does nothing meanwhile;
  * **Dask's thread pool**: one task per point on a stock ``ThreadPoolExecutor`` of the
    worker (how Dask runs tasks: the event loop goes on beside the run);
  * **run-sweep's executor**: one task per point on the worker's default executor, which
    run-sweep replaces (``controller.sweep.executor``: the loop waits for a short run).
The tasks are submitted in a window of futures, as ``run-sweep`` does, and each result is
fetched when it finishes (run-sweep takes it as an event instead: the same for both ways of
running tasks, so it does not change their comparison). Comparing within one process removes the ~5 % by which two identical
processes can differ. Printed, per way: the median of the runs' own clocks, and the median
cycle from the start of one run to the start of the next on the worker (the run plus the
worker's work between two points), each against the baseline's run.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "benchmarks"))
from bench_sweep import _points, add_point_arguments, fmu_and_sha256, own_run  # noqa: E402  (as bench_sweep.py)


def timed_point(*call) -> tuple[float, float]:
    """(wall-clock start, own run time) of one run_point call."""
    return time.time(), own_run(*call)


def in_main_thread(calls: list[tuple]) -> list[tuple[float, float]]:
    return [timed_point(*call) for call in calls]


def add_stock_executor(dask_worker) -> None:
    from distributed.threadpoolexecutor import ThreadPoolExecutor
    dask_worker.executors["stock"] = ThreadPoolExecutor(1, thread_name_prefix="stock")


def as_tasks(client, calls: list[tuple], executor: str | None) -> list[tuple[float, float]]:
    import dask
    from distributed import as_completed

    window, queue, done = 16, iter(calls), []
    running = as_completed()

    def submit_more():
        batch = [c for _, c in zip(range(window - running.count()), queue)]
        if batch:
            with dask.annotate(**({"executor": executor} if executor else {})):
                for future in client.map(timed_point, *zip(*batch), pure=False):
                    running.add(future)

    submit_more()
    for future in running:
        done.append(future.result())
        future.release()
        if running.count() <= window // 2:
            submit_more()
    return done


def cycles(timings: list[tuple[float, float]]) -> list[float]:
    starts = sorted(start for start, _ in timings)
    return [b - a for a, b in zip(starts, starts[1:])]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_point_arguments(parser)
    parser.add_argument("--clusters", type=int, default=4)
    parser.add_argument("--rounds", type=int, default=2)
    args = parser.parse_args(argv)

    from controller.sweep.cluster import sweep_client

    args.fmu, sha = fmu_and_sha256(args.fmu)
    with tempfile.TemporaryDirectory(prefix="bench-worker-") as tmp:
        _, points = _points(Path(tmp), args.points, args.duration)
    calls = [(scenario, source, str(args.fmu), sha) for scenario, source in points]

    ways = {"loop stopped (worker's main thread)": None,
            "Dask's thread pool, loop beside the run": "stock",
            "run-sweep's executor, loop waits": "default"}
    runs = {way: [] for way in ways}
    cycle = {way: [] for way in ways}
    for _ in range(args.clusters):
        with sweep_client(workers=1) as client:
            client.run(add_stock_executor)
            for executor in ("stock", "default"):  # warm-up: imports, numba's cache, the FMU
                as_tasks(client, calls[:2], executor)
            for _ in range(args.rounds):
                for way, executor in ways.items():
                    if executor is None:
                        timings = next(iter(client.run(in_main_thread, calls).values()))
                    else:
                        timings = as_tasks(client, calls, executor)
                    runs[way] += [own for _, own in timings]
                    cycle[way] += cycles(timings)

    base = statistics.median(runs["loop stopped (worker's main thread)"])
    print(f"Fig. 11 at {args.duration:g} s, {args.points} points, {args.clusters} clusters x {args.rounds} rounds;"
          f" medians, against the run with the loop stopped ({base:.4f} s)")
    print(f"{'':42s}{'run':>10s}{'':9s}{'cycle':>10s}")
    for way in ways:
        run, cyc = statistics.median(runs[way]), statistics.median(cycle[way])
        print(f"{way:42s}{run:10.4f} ({100 * (run / base - 1):+5.1f} %){cyc:10.4f} ({100 * (cyc / base - 1):+5.1f} %)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
