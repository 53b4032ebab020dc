"""Where a sweep's in-task overhead comes from: one run in a Dask worker against one run alone.

    python benchmarks/bench_sweep_worker.py [--processes 4] [--runs 24] [--duration 2.0] [--fmu PATH]

No sweep machinery: the same ``run_point`` (controller.sweep.task) of the same points, one call
at a time, timed inside the call, in four settings:
  * a plain spawned process, the call in its main thread (the baseline);
  * a plain spawned process, the call in a second thread (the main thread waits);
  * a plain spawned process, the call in a second thread beside an asyncio loop in the main
    thread (how a Dask worker runs a task, without Dask);
  * a worker of the local cluster that run-sweep starts (``sweep_client(workers=1)``), one
    task per call, submitted one after the other (nothing else runs meanwhile).
Two identical Python processes can differ by ~5 % for good (memory layout, hash seed), so each
kind is started ``--processes`` times afresh, warmed up, and timed over ``--runs`` calls; the
kinds take turns. Prints, per kind, the median over its processes of each process's median.
"""

from __future__ import annotations

import argparse
import asyncio
import hashlib
import statistics
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor
from multiprocessing import get_context
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "benchmarks"))
from bench_sweep import _sweep_file  # noqa: E402  (the same points as bench_sweep.py)


def timed_run_point(scenario, source, fmu, sha, path) -> float:
    from controller.sweep.task import run_point

    start = time.perf_counter()
    result = run_point(scenario, source, fmu, sha, path, False)
    assert result["status"] == "ok", result
    return time.perf_counter() - start


def calls_in_main_thread(calls: list[tuple]) -> list[float]:
    return [timed_run_point(*call) for call in calls]


def calls_in_a_thread(calls: list[tuple]) -> list[float]:
    with ThreadPoolExecutor(1) as executor:
        return [executor.submit(timed_run_point, *call).result() for call in calls]


def calls_beside_an_event_loop(calls: list[tuple]) -> list[float]:
    async def main():
        loop = asyncio.get_running_loop()
        with ThreadPoolExecutor(1) as executor:
            return [await loop.run_in_executor(executor, timed_run_point, *call) for call in calls]
    return asyncio.run(main())


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--processes", type=int, default=4)
    parser.add_argument("--runs", type=int, default=24)
    parser.add_argument("--duration", type=float, default=2.0)
    parser.add_argument("--fmu", type=Path, default=None, help="default: fmu_src.build.ensure_fmu(2)")
    args = parser.parse_args(argv)

    from controller.sweep.cluster import sweep_client
    from controller.sweep.points import resolve_points
    from controller.sweep.spec import load_sweep_file

    if args.fmu is None:
        from fmu_src.build import ensure_fmu
        args.fmu = ensure_fmu(2, build_dir=REPO / "build")
    content = args.fmu.read_bytes()
    sha = hashlib.sha256(content).hexdigest()
    with tempfile.TemporaryDirectory(prefix="bench-worker-") as tmp:
        spec = load_sweep_file(_sweep_file(Path(tmp), 8, args.duration))
    points = resolve_points(spec)
    calls = [(p.scenario, str(spec.base), content, sha, str(args.fmu)) for p in points]
    calls = (calls * (args.runs // len(calls) + 1))[:args.runs]

    # kind -> the body a plain process runs, or None for a run-sweep worker
    bodies = {"plain process, main thread": calls_in_main_thread,
              "plain process, a second thread": calls_in_a_thread,
              "plain process, thread beside asyncio": calls_beside_an_event_loop,
              "run-sweep worker, one task per run": None}
    kinds = {kind: [] for kind in bodies}
    for _ in range(args.processes):
        for kind, medians in kinds.items():
            body = bodies[kind]
            if body is not None:
                with ProcessPoolExecutor(1, mp_context=get_context("spawn")) as pool:
                    pool.submit(body, calls[:2]).result()  # warm-up: imports, numba's cache, the FMU
                    medians.append(statistics.median(pool.submit(body, calls).result()))
            else:
                with sweep_client(workers=1) as client:
                    shipped = client.scatter(content, broadcast=True, hash=True)
                    def run(call):
                        return client.submit(timed_run_point, call[0], call[1], shipped, *call[3:],
                                             pure=False).result()
                    [run(call) for call in calls[:2]]
                    medians.append(statistics.median(run(call) for call in calls))

    base = statistics.median(kinds["plain process, main thread"])
    print(f"Fig. 11 at {args.duration:g} s: run_point, median over {args.processes} fresh processes "
          f"of each one's median of {args.runs} runs")
    for kind, medians in kinds.items():
        mid = statistics.median(medians)
        print(f"{kind:38s}{mid:9.4f} s  ({100 * (mid / base - 1):+5.1f} %)   per process: "
              + " ".join(f"{m:.4f}" for m in medians))
    return 0


if __name__ == "__main__":
    sys.exit(main())
