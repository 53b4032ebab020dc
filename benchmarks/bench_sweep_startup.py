"""Benchmark: `run-sweep`'s start and finish, phase by phase, in fresh processes, 1 and 2 workers.

    python benchmarks/bench_sweep_startup.py [--repeats 5] [--sweep scenarios/sweeps/fig11_gains.toml]

Each repeat starts, for 1 and then 2 workers, a new Python process that runs the command's own
``main`` (``controller.sweep.cli``) on the sweep file into a fresh folder, and times the phases
where they happen (the runner's cluster and the store's journal and tables wrapped with timers,
so the path measured is the real one):
  imports            what run-sweep imports: its argument parser, then the runner
  before the cluster the sweep file, its points, the FMU built or found and started once, the
                     results folder and its journal
  cluster start      the local cluster: scheduler, nannies, worker processes and their imports
  first result       from the cluster up to the first journal line: the FMU shipped, the first
                     tasks sent, each worker's first run (our modules, Numba's registries, the
                     compiled loop from its cache) and its first report
  points             from the first journal line to the last
  cluster stop       the workers and the scheduler closed
  tables             sweep.csv and sweep.parquet written from the journal
Interpreter start-up is from the child's launch to its first line, process end from its last
line to its exit (clock times the child prints), and `total` the child's wall time seen from
outside; `start and finish` is the total less the points. Also each worker's first run
against the median of the later ones (the task's own clock, ``task_time_s``): what warming a
worker costs. Prints medians.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
from contextlib import contextmanager
from pathlib import Path

from bench_startup import timed_child  # the same child protocol (benchmarks/ is on sys.path)

REPO = Path(__file__).resolve().parents[1]
GAINS = REPO / "scenarios" / "sweeps" / "fig11_gains.toml"
PHASES = ("interpreter start-up", "imports", "before the cluster", "cluster start", "first result", "points",
          "cluster stop", "tables", "rest", "process end")


def child(sweep: str, workers: int, out: str, fmu: str) -> None:
    """One timed run-sweep; prints its phases (s), clock times and first runs as JSON."""
    t = {"launched": time.time()}
    start = time.perf_counter()
    from controller.sweep import cli
    from controller.sweep import runner, store  # cli imports the runner once the options are read

    t["imports"] = time.perf_counter() - start
    marks, first_runs = {}, {}
    own_client = runner.sweep_client

    @contextmanager
    def timed_client(*args, **kwargs):
        marks["cluster begin"] = time.perf_counter()
        with own_client(*args, **kwargs) as client:
            marks["cluster up"] = time.perf_counter()
            try:
                yield client
            finally:
                marks["stop begin"] = time.perf_counter()
        marks["stop end"] = time.perf_counter()

    own_append = store.ResultStore.append

    def timed_append(self, *records):
        own_append(self, *records)
        marks.setdefault("first result", time.perf_counter())
        marks["last result"] = time.perf_counter()
        for record in records:
            runs = first_runs.setdefault(record["worker"], [])
            runs.append(record["task_time_s"])

    own_tables = store.ResultStore.write_tables

    def timed_tables(self, *args, **kwargs):
        begin = time.perf_counter()
        try:
            return own_tables(self, *args, **kwargs)
        finally:
            t["tables"] = t.get("tables", 0.0) + time.perf_counter() - begin

    runner.sweep_client = timed_client
    store.ResultStore.append = timed_append
    store.ResultStore.write_tables = timed_tables
    status = cli.main([sweep, "--out", out, "--workers", str(workers), "--fmu", fmu, "--no-progress"])
    end = time.perf_counter()
    if status != 0:
        raise SystemExit(f"run-sweep exited {status}")
    t["before the cluster"] = marks["cluster begin"] - start - t["imports"]
    t["cluster start"] = marks["cluster up"] - marks["cluster begin"]
    t["first result"] = marks["first result"] - marks["cluster up"]
    t["points"] = marks["last result"] - marks["first result"]
    t["cluster stop"] = marks["stop end"] - marks["stop begin"]
    t["rest"] = end - start - sum(t[k] for k in ("imports", "before the cluster", "cluster start", "first result",
                                                  "points", "cluster stop", "tables"))
    # a worker's first run against the median of every later one (a worker's results come in order)
    t["first run"] = statistics.median(runs[0] for runs in first_runs.values())
    t["later run"] = statistics.median(run for runs in first_runs.values() for run in runs[1:])
    t["ended"] = time.time()
    print(json.dumps(t))


def run_child(sweep: Path, workers: int, out: Path, fmu: Path) -> tuple[dict, float]:
    return timed_child([sys.executable, __file__, "--child", str(sweep), str(workers), str(out), str(fmu)])


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sweep", type=Path, default=GAINS)
    p.add_argument("--repeats", type=int, default=5)
    args = p.parse_args(argv)
    from fmu_src.build import ensure_fmu

    fmu = Path(ensure_fmu(2))  # built once here, so that the runs measure none of it
    phases: dict[int, list[dict]] = {1: [], 2: []}
    walls: dict[int, list[float]] = {1: [], 2: []}
    with tempfile.TemporaryDirectory() as tmp:
        run_child(args.sweep, 2, Path(tmp) / "warm", fmu)  # Numba's cache and the OS's file cache warm
        for i in range(args.repeats):
            for workers in (1, 2):  # alternated, so that the machine's load weighs on both alike
                t, wall = run_child(args.sweep, workers, Path(tmp) / f"w{workers}r{i}", fmu)
                phases[workers].append(t)
                walls[workers].append(wall)

    def med(workers: int, key: str) -> float:
        return statistics.median(t[key] for t in phases[workers])

    print(f"run-sweep {args.sweep.name}, fresh process each time, median of {args.repeats} "
          "(1 and 2 workers alternated), s")
    print(f"| {'phase':<22} | {'1 worker':>9} | {'2 workers':>9} |")
    print(f"|{'-' * 24}|{'-' * 11}|{'-' * 11}|")
    for key in PHASES:
        print(f"| {key:<22} | {med(1, key):9.3f} | {med(2, key):9.3f} |")
    total = {w: statistics.median(walls[w]) for w in (1, 2)}
    fixed = {w: statistics.median(wall - t["points"] for wall, t in zip(walls[w], phases[w])) for w in (1, 2)}
    print(f"| {'total (wall, outside)':<22} | {total[1]:9.3f} | {total[2]:9.3f} |")
    print(f"| {'start and finish':<22} | {fixed[1]:9.3f} | {fixed[2]:9.3f} |")
    print(f"speed-up end to end {total[1] / total[2]:.2f}x, of the points alone "
          f"{med(1, 'points') / med(2, 'points'):.2f}x")
    print(f"a worker's first run {med(1, 'first run') * 1e3:.0f} / {med(2, 'first run') * 1e3:.0f} ms, "
          f"a later one {med(1, 'later run') * 1e3:.0f} / {med(2, 'later run') * 1e3:.0f} ms (1 / 2 workers)")


if __name__ == "__main__":
    if len(sys.argv) > 1 and sys.argv[1] == "--child":
        child(sys.argv[2], int(sys.argv[3]), sys.argv[4], sys.argv[5])
    else:
        main()
