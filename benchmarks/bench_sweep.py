"""Sweep throughput and overhead: points per minute with 1 and 2 Dask workers on Fig. 11 at 2 s.

    python benchmarks/bench_sweep.py [--points 8] [--repeats 3] [--duration 2.0]

Per worker count: a LocalCluster of that many single-threaded worker processes is started
once (not timed), then the same sweep (``--points`` distinct alpha values) is run
``--repeats`` times into fresh folders and timed from the call of ``run_sweep`` to its
return (resolving the points, shipping the FMU, running, journaling, writing the tables).
The baseline, measured in the same run, is one point's own run: ``run_scenario`` of the same
scenario in this process, without the sweep. Overhead per point with one worker =
sweep time / points - own run time; it must stay under 5 % of the own run time.
Medians throughout.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
FIG11 = REPO / "scenarios" / "fig11.toml"


def _sweep_file(folder: Path, points: int, duration: float) -> Path:
    alphas = ", ".join(f"{50.0 + 10.0 * i}" for i in range(points))
    path = folder / "bench.toml"
    path.write_text(f'base = "{FIG11}"\n[fixed]\n"run.duration" = {duration}\n'
                    f'"run.settling_time" = {duration / 2}\n[grid]\n"controller.alpha" = [{alphas}]\n')
    return path


def own_run_time(duration: float, fmu: Path, repeats: int) -> float:
    """Wall time of one point run directly (the same code a worker runs, without Dask)."""
    from controller.cosim import load_scenario, override, run_scenario

    scenario = override(load_scenario(FIG11), {"run.duration": duration, "run.settling_time": duration / 2,
                                               "controller.alpha": 50.0})
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        run_scenario(scenario, None, fmu_path=fmu, logs=False)
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def sweep_times(workers: int, sweep: Path, fmu: Path, repeats: int, scratch: Path) -> tuple[list[float], list[float]]:
    """Wall times of ``repeats`` sweeps on a ``workers``-process cluster, and the in-worker task times."""
    import logging

    from distributed import Client, LocalCluster

    from controller.sweep.runner import run_sweep

    walls, tasks = [], []
    with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None,
                      silence_logs=logging.ERROR) as cluster, Client(cluster) as client:
        client.wait_for_workers(workers)
        # warm-up: imports and the FMU cache in every worker, not part of a sweep's steady state
        run_sweep(sweep, scratch / f"warm{workers}", client=client, fmu_path=fmu, progress=False)
        for r in range(repeats):
            start = time.perf_counter()
            outcome = run_sweep(sweep, scratch / f"w{workers}r{r}", client=client, fmu_path=fmu, progress=False)
            walls.append(time.perf_counter() - start)
            assert outcome.counts.get("ok", 0) == outcome.points, outcome.counts
            tasks += list(outcome.table["task_time_s"] - outcome.table["wall_time_s"])
    return walls, tasks


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=int, default=8)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--duration", type=float, default=2.0)
    parser.add_argument("--fmu", type=Path, default=None, help="default: fmu_src.build.ensure_fmu(2)")
    args = parser.parse_args(argv)

    from fmu_src.build import ensure_fmu
    fmu = args.fmu or ensure_fmu(2, build_dir=REPO / "build")

    with tempfile.TemporaryDirectory(prefix="bench-sweep-") as tmp:
        scratch = Path(tmp)
        sweep = _sweep_file(scratch, args.points, args.duration)
        own = own_run_time(args.duration, fmu, args.repeats)
        results = {w: sweep_times(w, sweep, fmu, args.repeats, scratch) for w in (1, 2)}
        own_after = own_run_time(args.duration, fmu, args.repeats)  # the machine may have changed

    own = statistics.median([own, own_after])
    rate = {w: args.points / statistics.median(walls) * 60.0 for w, (walls, _) in results.items()}
    per_point_1 = statistics.median(results[1][0]) / args.points
    overhead = per_point_1 - own
    in_worker = statistics.median(results[1][1])
    print(f"Fig. 11 at {args.duration:g} s, {args.points} points per sweep, median of {args.repeats} sweeps")
    print(f"{'':36s}{'value':>12s}")
    print(f"{'own run time of a point (s)':36s}{own:12.3f}")
    for w in (1, 2):
        print(f"{f'points per minute, {w} worker(s)':36s}{rate[w]:12.1f}")
    print(f"{'speed-up 1 -> 2 workers':36s}{rate[2] / rate[1]:12.2f}x   (target >= 1.8x)")
    print(f"{'sweep time per point, 1 worker (s)':36s}{per_point_1:12.3f}")
    print(f"{'overhead per point (s)':36s}{overhead:12.4f}   ({100 * overhead / own:.2f} % of own run, target < 5 %)")
    print(f"{'  of which inside the worker (s)':36s}{in_worker:12.4f}   (task time - the run's wall_time_s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
