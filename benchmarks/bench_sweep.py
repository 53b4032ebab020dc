"""Sweep throughput and overhead: points per minute with 1 and 2 Dask workers on Fig. 11 at 2 s.

    python benchmarks/bench_sweep.py [--points 32] [--repeats 5] [--duration 2.0] [--fmu PATH]

Two LocalClusters (1 and 2 single-threaded worker processes) are started and warmed up once
(not timed). Each repeat then measures, one after the other so that a change of machine
load hits all alike: a point's own run time (``run_scenario`` of the same scenario in this
process, without Dask or the sweep; median of 5 after a warm-up run), and the same sweep of
``--points`` distinct alpha values on each cluster, into fresh folders, timed from the call
of ``run_sweep`` to its return (resolving the points, shipping the FMU, running, journaling,
writing the tables). Overhead per point with one worker = sweep time / points - own run
time; the target is under 5 % of the own run time, and >= 1.8x points per minute from 1 to
2 workers. Medians over the repeats."""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from contextlib import ExitStack
from multiprocessing import get_context
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
FIG11 = REPO / "scenarios" / "fig11.toml"


def _sweep_file(folder: Path, points: int, duration: float) -> Path:
    alphas = ", ".join(f"{50.0 + 10.0 * i}" for i in range(points))
    path = folder / "bench.toml"
    path.write_text(f'base = "{FIG11}"\n[fixed]\n"run.duration" = {duration}\n'
                    f'"run.settling_time" = {duration / 2}\n[grid]\n"controller.alpha" = [{alphas}]\n')
    return path


def own_run_times(duration: float, fmu: Path, runs: int) -> list[float]:
    """Wall times of one point run directly in this process (the same call a worker makes,
    without Dask or the sweep), after one warm-up run (numba's cache, the FMU's first load)."""
    from controller.cosim import run_scenario

    scenario = _scenario(duration, 50.0)
    times = []
    for _ in range(runs + 1):
        start = time.perf_counter()
        run_scenario(scenario, None, fmu_path=fmu, logs=False)
        times.append(time.perf_counter() - start)
    return times[1:]


def _scenario(duration: float, alpha: float):
    from controller.cosim import load_scenario, override

    return override(load_scenario(FIG11), {"run.duration": duration, "run.settling_time": duration / 2,
                                           "controller.alpha": alpha})


def _plain_run(duration: float, alpha: float, fmu: str) -> None:
    from controller.cosim import run_scenario

    run_scenario(_scenario(duration, alpha), None, fmu_path=fmu, logs=False)


def plain_pool_seconds(workers: int, duration: float, points: int, fmu: Path, pool) -> float:
    """The same points on a plain process pool (no Dask, no sweep): what the machine allows."""
    start = time.perf_counter()
    list(pool.map(_plain_run, [duration] * points, [50.0 + 10.0 * i for i in range(points)],
                  [str(fmu)] * points))
    return time.perf_counter() - start


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=int, default=32)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--duration", type=float, default=2.0)
    parser.add_argument("--fmu", type=Path, default=None, help="default: fmu_src.build.ensure_fmu(2)")
    args = parser.parse_args(argv)

    import logging

    from distributed import Client, LocalCluster

    from controller.sweep.runner import run_sweep

    if args.fmu is None:
        from fmu_src.build import ensure_fmu
        args.fmu = ensure_fmu(2, build_dir=REPO / "build")

    sweep_s = {1: [], 2: []}
    plain_s = {1: [], 2: []}
    own_s, overhead_s, outside_s = [], [], []
    with tempfile.TemporaryDirectory(prefix="bench-sweep-") as tmp, ExitStack() as stack:
        scratch = Path(tmp)
        sweep = _sweep_file(scratch, args.points, args.duration)
        clients = {}
        for workers in (1, 2):  # both kept up; idle workers cost nothing
            cluster = stack.enter_context(LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                                       dashboard_address=":0", silence_logs=logging.ERROR))
            clients[workers] = stack.enter_context(Client(cluster))
            # warm-up: imports, numba's cache and the FMU in every worker
            run_sweep(sweep, scratch / f"warm{workers}", client=clients[workers], fmu_path=args.fmu, progress=False)
        pools = {}
        for workers in (1, 2):
            pools[workers] = stack.enter_context(ProcessPoolExecutor(workers, mp_context=get_context("spawn")))
            list(pools[workers].map(_plain_run, [args.duration] * workers * 2, [50.0] * workers * 2,
                                    [str(args.fmu)] * workers * 2))  # warm-up of every process
        for r in range(args.repeats):  # interleaved, so that a change of machine load hits all alike
            for workers, pool in pools.items():
                plain_s[workers].append(plain_pool_seconds(workers, args.duration, args.points, args.fmu, pool))
            own = statistics.median(own_run_times(args.duration, args.fmu, 5))
            own_s.append(own)
            for workers, client in clients.items():
                start = time.perf_counter()
                outcome = run_sweep(sweep, scratch / f"w{workers}r{r}", client=client, fmu_path=args.fmu,
                                    progress=False)
                sweep_s[workers].append(time.perf_counter() - start)
                assert outcome.counts.get("ok", 0) == outcome.points, outcome.counts
                if workers == 1:  # time of the sweep outside the tasks, per point
                    outside_s.append((sweep_s[1][-1] - outcome.table["task_time_s"].sum()) / args.points)
            overhead_s.append(sweep_s[1][-1] / args.points - own)

    own = statistics.median(own_s)
    rate = {w: args.points / statistics.median(t) * 60.0 for w, t in sweep_s.items()}
    overhead = statistics.median(overhead_s)
    print(f"Fig. 11 at {args.duration:g} s, {args.points} points per sweep, median of {args.repeats} repeats")
    print(f"{'':38s}{'value':>10s}")
    print(f"{'own run time of a point (s)':38s}{own:10.3f}   (run_scenario in this process, median of 5 per repeat)")
    for w in (1, 2):
        print(f"{f'points per minute, {w} worker(s)':38s}{rate[w]:10.1f}")
    print(f"{'speed-up 1 -> 2 workers':38s}{rate[2] / rate[1]:10.2f}x  (target >= 1.8x)")
    plain = {w: args.points / statistics.median(t) * 60.0 for w, t in plain_s.items()}
    print(f"{'baseline: plain process pool, 1 | 2':38s}{plain[1]:10.1f} | {plain[2]:.1f} points/min "
          f"= {plain[2] / plain[1]:.2f}x  (no Dask: what this machine allows)")
    print(f"{'sweep time per point, 1 worker (s)':38s}{statistics.median(sweep_s[1]) / args.points:10.3f}")
    print(f"{'overhead per point (s)':38s}{overhead:10.4f}   ({100 * overhead / own:.1f} % of the own run, target < 5 %)")
    outside = statistics.median(outside_s)
    print(f"{'  of it outside the tasks (s)':38s}{outside:10.4f}   ({100 * outside / own:.1f} %: client, scheduler, journal)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
