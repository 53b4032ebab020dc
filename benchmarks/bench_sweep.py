"""Sweep throughput and overhead: points per minute with 1 and 2 Dask workers on Fig. 11 at 2 s.

    python benchmarks/bench_sweep.py [--points 32] [--repeats 5] [--duration 2.0] [--fmu PATH]

Each repeat, for 1 and then 2 workers, starts fresh (not timed, and warmed up): a plain
process pool of that many spawned processes (no Dask, no sweep)
and the local cluster that run-sweep starts (``controller.sweep.cluster.sweep_client``,
single-threaded worker processes). It runs the same ``--points`` points (distinct alpha values, resolved as the
sweep resolves them) first on the pool, then as a sweep, back to back so that a change of
machine load hits both alike: on the pool, ``run_point`` of each point, the function a sweep
task runs, whose own clock is the point's own run time (and the pool's wall time what the
machine allows with 2 processes); as a sweep, into a fresh folder, timed from the call of
``run_sweep`` to its return (resolving the points, shipping the FMU, running, journaling,
writing the tables).
Overhead per point = sweep time / points (1 worker) - the points' own run time (1-process
pool), the median of that difference over the repeats (paired), split into the part outside
the tasks (sweep time - the tasks' own clocks) and inside them (a run in a worker against the
same run in the pool's process); target under 5 % of the own run time, and >= 1.8x points per
minute from 1 to 2 workers. Medians over the repeats.

    python benchmarks/bench_sweep.py --gains [--repeats 3]

``scenarios/sweeps/fig11_gains.toml`` (441 points of 10 s) instead, three ways per repeat, 1 and 2
workers alternated: the command ``run-sweep`` end to end (a fresh process: imports, the local
cluster, the points, the tables; target at most 12 s with 2 workers), and ``run_sweep`` on an
already started cluster with the points grouped (run-sweep's way; target >= 1.8x from 1 to 2
workers, the rate at which a cluster runs points, start-up aside) and one point per task (the
baseline, ``grouping.GROUP_S = 0``). The difference of the first two is the command's start and
finish (imports, cluster start, first run's compiled-code load, tables, shutdown), the same for
1 and 2 workers. Also the CPU time of this process, which holds the client, the scheduler and
the nannies, per grouped sweep: on 2 cores it is taken from the workers. The baseline: the
same points on a plain process pool of 1 and 2 processes (no Dask,
no sweep), whose speed-up is what the machine itself allows at that moment; each repeat's
speed-ups are printed side by side. Then, in this process, what a point
costs besides its steps: ``run_point`` of a point that diverges at its 9th step with the FMU
unzipped once per process and unzipped for each run (the previous way)."""

from __future__ import annotations

import argparse
import hashlib
import os
import statistics
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
FIG11 = REPO / "scenarios" / "fig11.toml"
GAINS = REPO / "scenarios" / "sweeps" / "fig11_gains.toml"


def _sweep_file(folder: Path, points: int, duration: float) -> Path:
    alphas = ", ".join(f"{50.0 + 10.0 * i}" for i in range(points))
    path = folder / "bench.toml"
    path.write_text(f'base = "{FIG11}"\n[fixed]\n"run.duration" = {duration}\n'
                    f'"run.settling_time" = {duration / 2}\n[grid]\n"controller.alpha" = [{alphas}]\n')
    return path


def _points(folder: Path, points: int, duration: float) -> tuple[Path, list[tuple]]:
    """The sweep file, and its points as the arguments of run_point (minus the FMU)."""
    sweep = _sweep_file(folder, points, duration)
    return sweep, _run_point_calls(sweep)


def _run_point_calls(sweep: Path) -> list[tuple]:
    """The points of a sweep file as the arguments of run_point (minus the FMU), as a sweep's
    task gets them: each resolved scenario with the base scenario as its source."""
    from controller.sweep.points import resolve_points
    from controller.sweep.spec import load_sweep_file

    spec = load_sweep_file(sweep)
    return [(p.scenario, str(spec.base)) for p in resolve_points(spec)]


def process_pool(processes: int) -> ProcessPoolExecutor:
    """The baseline: spawned processes, as the local cluster's workers are."""
    context = get_context("spawn")
    return ProcessPoolExecutor(processes, mp_context=context)


def own_run(scenario: dict, source: str, fmu: str, sha: str) -> float:
    """One point as a sweep task runs it (controller.sweep.task.run_point); its own clock."""
    from controller.sweep.task import run_point

    result = run_point(scenario, source, b"", sha, fmu, False)
    assert result["status"] != "failed", result  # a diverged point is a result too (fig11_gains)
    return result["task_time_s"]


def plain_pool(pool, calls: list[tuple], fmu: Path, sha: str) -> tuple[float, float]:
    """The points on a plain process pool (no Dask, no sweep): (wall time, sum of own clocks)."""
    start = time.perf_counter()
    own = list(pool.map(own_run, *zip(*calls), [str(fmu)] * len(calls), [sha] * len(calls)))
    return time.perf_counter() - start, sum(own)


def add_point_arguments(parser: argparse.ArgumentParser) -> None:
    """The options both sweep benchmarks share: which points, and which FMU."""
    parser.add_argument("--points", type=int, default=32)
    parser.add_argument("--duration", type=float, default=2.0)
    parser.add_argument("--fmu", type=Path, default=None, help="default: fmu_src.build.ensure_fmu(2)")


def fmu_and_sha256(path: Path | None) -> tuple[Path, str]:
    """``--fmu``, or the FMI 2 FMU built here, and its SHA-256."""
    if path is None:
        from fmu_src.build import ensure_fmu
        path = ensure_fmu(2, build_dir=REPO / "build")
    return path, hashlib.sha256(path.read_bytes()).hexdigest()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_point_arguments(parser)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--gains", action="store_true", help="fig11_gains.toml instead (see above)")
    args = parser.parse_args(argv)
    if args.gains:
        return gains(args.repeats, args.fmu)

    from controller.sweep.cluster import sweep_client
    from controller.sweep.runner import run_sweep

    args.fmu, sha = fmu_and_sha256(args.fmu)
    sweep_s = {1: [], 2: []}
    plain_s = {1: [], 2: []}
    own_s, outside_s = [], []
    with tempfile.TemporaryDirectory(prefix="bench-sweep-") as tmp:
        scratch = Path(tmp)
        sweep, calls = _points(scratch, args.points, args.duration)
        for r in range(args.repeats):
            for workers in (1, 2):
                # Fresh processes every repeat: two identical Python processes can differ by
                # ~5 % for good (memory layout, hash seed), so one pool and one cluster kept
                # for all repeats would compare two lottery tickets. One cluster up at a
                # time: an idle one costs CPU (heartbeats, monitors) that the other would pay.
                with process_pool(workers) as pool, sweep_client(workers=workers) as client:
                    # warm-up, not timed: imports, numba's cache and the FMU in every process
                    plain_pool(pool, calls[:1] * workers * 2, args.fmu, sha)
                    run_sweep(sweep, scratch / f"warm{workers}r{r}", client=client, fmu_path=args.fmu,
                              progress=False)
                    wall, own = plain_pool(pool, calls, args.fmu, sha)
                    plain_s[workers].append(wall)
                    start = time.perf_counter()
                    outcome = run_sweep(sweep, scratch / f"w{workers}r{r}", client=client,
                                        fmu_path=args.fmu, progress=False)
                    sweep_s[workers].append(time.perf_counter() - start)
                assert outcome.counts.get("ok", 0) == outcome.points, outcome.counts
                if workers == 1:  # the points' own run time, and the sweep's time outside the tasks
                    own_s.append(own)
                    outside_s.append((sweep_s[1][-1] - outcome.table["task_time_s"].sum()) / args.points)

    def per_minute(seconds: list[float]) -> float:
        return args.points / statistics.median(seconds) * 60.0

    own = statistics.median(own_s) / args.points
    per_point = statistics.median(sweep_s[1]) / args.points
    # paired by repeat (sweep and pool ran back to back), so that load bursts of other
    # processes on the machine cancel as far as they can
    paired = [(a - b) / args.points for a, b in zip(sweep_s[1], own_s)]
    overhead = statistics.median(paired)
    outside = statistics.median(outside_s)
    rate = {w: per_minute(t) for w, t in sweep_s.items()}
    plain = {w: per_minute(t) for w, t in plain_s.items()}
    print(f"Fig. 11 at {args.duration:g} s, {args.points} points per sweep, median of {args.repeats} repeats")
    print(f"{'':40s}{'1 worker':>10s}{'2 workers':>11s}{'speed-up':>10s}")
    print(f"{'run-sweep, points per minute':40s}{rate[1]:10.1f}{rate[2]:11.1f}{rate[2] / rate[1]:9.2f}x  (target >= 1.8x)")
    print(f"{'baseline: plain process pool, points/min':40s}{plain[1]:10.1f}{plain[2]:11.1f}{plain[2] / plain[1]:9.2f}x  (no Dask)")
    print(f"{'own run time of a point (s)':40s}{own:10.4f}   (run_point's own clock, 1-process pool)")
    print(f"{'sweep time per point, 1 worker (s)':40s}{per_point:10.4f}")
    print(f"{'overhead per point (s)':40s}{overhead:10.4f}   ({100 * overhead / own:.1f} % of the own run, target < 5 %;"
          " median of the paired differences)")
    print(f"{'  of it outside the tasks (s)':40s}{outside:10.4f}   ({100 * outside / own:.1f} %: worker between tasks, client,"
          " scheduler, journal)")
    print(f"{'  of it inside the tasks (s)':40s}{overhead - outside:10.4f}   ({100 * (overhead - outside) / own:.1f} %: "
          "a run in a worker vs in the pool's process)")
    if len(paired) > 1:
        spread = statistics.quantiles([d / own * 100 for d in paired], n=4)
        print(f"{'  paired overhead, quartiles (%)':40s}{spread[0]:10.1f}{spread[2]:11.1f}")
    print("per repeat, s per point:", "; ".join(
        f"{name} " + " ".join(f"{t / args.points:.3f}" for t in times)
        for name, times in (("sweep1", sweep_s[1]), ("pool1", plain_s[1]),
                            ("sweep2", sweep_s[2]), ("pool2", plain_s[2]), ("own1", own_s))))
    return 0


def _command(workers: int, out: Path, fmu: Path) -> float:
    """``run-sweep fig11_gains.toml`` in a fresh process, end to end: its wall time."""
    start = time.perf_counter()
    subprocess.run([str(Path(sys.executable).parent / "run-sweep"), str(GAINS), "--out", str(out),
                    "--workers", str(workers), "--fmu", str(fmu), "--no-progress"],
                   check=True, capture_output=True, cwd=REPO)
    return time.perf_counter() - start


def _startup(fmu: Path, sha: str, runs: int = 40) -> tuple[float, float]:
    """The own time of a point that diverges at its 9th step (fig11_gains' alpha = 150, beta =
    -500): (FMU unzipped once per process, FMU unzipped for each run), medians."""
    from controller.cosim import load_scenario, override, run_scenario
    from controller.sweep.task import run_point

    scenario = override(load_scenario(FIG11), {"controller.alpha": 150.0, "controller.beta": -500.0})
    resolved, source = scenario.to_dict(), str(FIG11)
    once, each = [], []
    for _ in range(runs):  # alternated, so that the machine's load weighs on both alike
        start = time.perf_counter()
        result = run_point(resolved, source, b"", sha, str(fmu), False)
        once.append(time.perf_counter() - start)
        assert result["status"] == "diverged" and result["summary"]["steps"] == 9, result
        start = time.perf_counter()
        run_scenario(scenario, None, fmu_path=fmu, logs=False)
        each.append(time.perf_counter() - start)
    return statistics.median(once[2:]), statistics.median(each[2:])


def gains(repeats: int, fmu: Path | None) -> int:
    from controller.sweep import grouping
    from controller.sweep.cluster import sweep_client
    from controller.sweep.runner import run_sweep

    fmu, sha = fmu_and_sha256(fmu)
    n = 441
    once, each = _startup(fmu, sha)
    command = {1: [], 2: []}
    grouped = {1: [], 2: []}
    alone = {1: [], 2: []}
    tasks_s = []
    client_cpu = {1: [], 2: []}  # CPU of this process (client, scheduler, nannies) per grouped sweep
    pool_s = {1: [], 2: []}
    with tempfile.TemporaryDirectory(prefix="bench-gains-") as tmp:
        scratch = Path(tmp)
        calls = _run_point_calls(GAINS)
        for r in range(repeats):
            for workers in (1, 2):
                command[workers].append(_command(workers, scratch / f"cmd{workers}r{r}", fmu))
                with process_pool(workers) as pool:  # what the machine allows: no Dask, no sweep
                    plain_pool(pool, calls[:1] * workers * 2, fmu, sha)  # warm-up, not timed
                    pool_s[workers].append(plain_pool(pool, calls, fmu, sha)[0])
                with sweep_client(workers=workers) as client:
                    # warm-up, not timed: imports, numba's cache and the FMU in every worker
                    run_sweep(GAINS, scratch / f"warm{workers}r{r}", client=client, fmu_path=fmu, progress=False)
                    for name, times, group_s in (("grouped", grouped, grouping.GROUP_S), ("alone", alone, 0.0)):
                        saved, grouping.GROUP_S = grouping.GROUP_S, group_s
                        try:
                            start, cpu = time.perf_counter(), time.process_time()
                            outcome = run_sweep(GAINS, scratch / f"{name}{workers}r{r}", client=client,
                                                fmu_path=fmu, progress=False)
                            times[workers].append(time.perf_counter() - start)
                            if name == "grouped":
                                client_cpu[workers].append(time.process_time() - cpu)
                        finally:
                            grouping.GROUP_S = saved
                        assert sum(outcome.counts.values()) == n, outcome.counts
                        if name == "grouped" and workers == 1:
                            tasks_s.append(outcome.table["task_time_s"].sum())

    def line(name: str, times: dict[int, list[float]], note: str = "") -> None:
        one, two = statistics.median(times[1]), statistics.median(times[2])
        print(f"{name:46s}{one:8.2f} s {n / one:7.1f}/s {two:8.2f} s {n / two:7.1f}/s {one / two:7.2f}x  {note}")

    print(f"fig11_gains.toml, {n} points of 10 s, median of {repeats} repeats (1 and 2 workers alternated)")
    print(f"{'':46s}{'1 worker':>20s}{'2 workers':>21s}{'speed-up':>9s}")
    line("run-sweep, end to end (fresh process)", command, "(target: <= 12 s with 2)")
    line("run_sweep on a started cluster, grouped", grouped, "(target: >= 1.8x)")
    line("  the same, one point per task (baseline)", alone)
    line("baseline: plain process pool (no Dask)", pool_s, "(the machine's own speed-up)")
    paired = [a / b for a, b in zip(grouped[1], grouped[2])]
    paired_pool = [a / b for a, b in zip(pool_s[1], pool_s[2])]
    print(f"{'speed-up per repeat, grouped / pool':46s}" + " ".join(f"{x:.2f}" for x in paired) + "  /  "
          + " ".join(f"{x:.2f}" for x in paired_pool))
    fixed = {w: statistics.median(command[w]) - statistics.median(grouped[w]) for w in (1, 2)}
    print(f"{'  start and finish of the command (difference)':46s}{fixed[1]:8.2f} s {'':9s}{fixed[2]:8.2f} s")
    print(f"{'CPU of the process holding client, scheduler':46s}{statistics.median(client_cpu[1]):8.2f} s "
          f"{'':9s}{statistics.median(client_cpu[2]):8.2f} s   (grouped, started cluster)")
    print(f"{'sum of the points own run times, 1 worker':46s}{statistics.median(tasks_s):8.2f} s")
    print(f"a point that diverges at its 9th step: {1e3 * once:.2f} ms with the FMU unzipped once per process, "
          f"{1e3 * each:.2f} ms unzipped for each run")
    print("per repeat, s:", "; ".join(f"{name}{w} " + " ".join(f"{t:.2f}" for t in times[w])
                                      for name, times in (("cmd", command), ("grouped", grouped), ("alone", alone),
                                                          ("pool", pool_s))
                                      for w in (1, 2)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
