"""Benchmark: the start-up of `run-scenario`, phase by phase, in fresh processes.

    python benchmarks/bench_startup.py [--repeats 5] [--scenario scenarios/fig11.toml] [--fmi 2|3]

Each repeat starts a new Python process that runs the scenario for one control step with
its logs, as `run-scenario` does, and times the phases of `run_scenario` where they happen
(its own functions wrapped with timers, so the path measured is the real one):
  imports             controller.cosim.cli and the modules a run imports
  scenario            reading and checking the TOML file
  FMU lookup          ensure_fmu: is build/fmi<N>/TwoLinkArm.fmu there and newer than fmu_src/
  FMU sha256          the FMU's digest for summary.json
  FMU load            model description, unzip, load the library, instantiate, initialise
  law                 the law's set-up (twice: once to start building its loop, once to run)
  compiled code       fingerprinting the loop's sources and importing its module from the cache
  result folder       the folder, scenario.toml, the log writers (and their process)
  finish              closing the writers, summary.json, the folder moved into place
Interpreter start-up is from the child's launch to its first line, process end from its last
line to its exit, which the child reaches as the console command does (controller/console.py:
atexit's handlers, then no teardown of the modules; `--end exit` for the interpreter's own end) (clock times the child prints), and `total` the child's wall time seen from
outside. Then `python -X importtime` of the same imports, self time summed
per top-level package: which imports dominate. Prints medians.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
PHASES = ("imports", "scenario", "FMU lookup", "FMU sha256", "FMU load", "law", "compiled code", "result folder",
          "finish")


def child(scenario_path: str, fmi: int, out: str) -> None:
    """One timed one-step run; prints {phase: seconds} as JSON."""
    t = {"launched": time.time()}
    start = time.perf_counter()
    import controller.cosim.cli  # noqa: F401  (what run-scenario imports)
    import controller.cosim.compiled  # noqa: F401
    from controller.cosim import aot, master, recorder

    t["imports"] = time.perf_counter() - start

    def timed(owner, name, phase, first_only=False):
        function = getattr(owner, name)
        calls = []

        def wrapper(*args, **kwargs):
            if first_only and calls:
                return function(*args, **kwargs)
            calls.append(1)
            begin = time.perf_counter()
            try:
                return function(*args, **kwargs)
            finally:
                t[phase] = t.get(phase, 0.0) + time.perf_counter() - begin

        setattr(owner, name, wrapper)

    timed(master, "_resolve_fmu", "FMU lookup")
    timed(master, "sha256", "FMU sha256")
    timed(master, "_open", "FMU load")
    timed(master, "build_law", "law")
    timed(master.results, "ResultFolder", "result folder")
    timed(master, "RunRecorder", "result folder")
    timed(aot, "load", "compiled code", first_only=True)
    timed(recorder.RunRecorder, "finish", "finish")
    scenario_start = time.perf_counter()
    scenario = master.load_scenario(scenario_path)
    scenario = master.override(scenario, {"run.fmi": fmi, "run.duration": scenario.run.period})
    t["scenario"] = time.perf_counter() - scenario_start
    master.run_scenario(scenario, Path(out), log_process=True)
    t["in-process total"] = time.perf_counter() - start
    t["ended"] = time.time()
    print(json.dumps(t))


def timed_child(command: list[str]) -> tuple[dict, float]:
    """Run ``command``, a child that prints its phases as JSON on its last line, with the clock
    times "launched" and "ended" of its first and last lines: those phases, with "interpreter
    start-up" and "process end" in place of the clock times, and its wall time seen from outside."""
    begin = time.time()
    result = subprocess.run(command, capture_output=True, text=True, cwd=REPO, env={**os.environ, "PYTHONPATH": str(REPO)})
    end = time.time()
    if result.returncode != 0:
        raise SystemExit(result.stderr)
    t = json.loads(result.stdout.strip().splitlines()[-1])
    t["interpreter start-up"] = t.pop("launched") - begin
    t["process end"] = end - t.pop("ended")
    return t, end - begin


def run_child(args, out: Path) -> tuple[dict, float]:
    return timed_child([sys.executable, __file__, "--child", str(args.scenario), str(args.fmi), str(out), args.end])


def import_self_times() -> dict[str, float]:
    """Self time of every import of run-scenario's modules, summed per top-level package (s)."""
    code = "import controller.cosim.cli, controller.cosim.master, controller.cosim.compiled"
    result = subprocess.run([sys.executable, "-X", "importtime", "-c", code], capture_output=True, text=True,
                            cwd=REPO, env={**os.environ, "PYTHONPATH": str(REPO)})
    totals: dict[str, float] = {}
    for line in result.stderr.splitlines():
        match = re.match(r"import time:\s+(\d+) \|\s+\d+ \|\s*(\S+)", line)
        if match:
            package = match.group(2).split(".")[0]
            totals[package] = totals.get(package, 0.0) + int(match.group(1)) * 1e-6
    return totals


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--scenario", type=Path, default=REPO / "scenarios" / "fig11.toml")
    p.add_argument("--fmi", type=int, choices=(2, 3), default=2)
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--end", choices=("console", "exit"), default="console",
                   help="how the child ends: as the console commands do (default), or sys.exit's full teardown")
    args = p.parse_args(argv)
    from fmu_src.build import ensure_fmu

    ensure_fmu(args.fmi)  # built once here, so that the runs measure the lookup only
    phases, walls, imports = [], [], []
    with tempfile.TemporaryDirectory() as tmp:
        run_child(args, Path(tmp) / "warm")  # the compiled loop built, the OS file cache warm
        for i in range(args.repeats):
            t, wall = run_child(args, Path(tmp) / f"run{i}")
            phases.append(t)
            walls.append(wall)
            imports.append(import_self_times())
    med = {k: statistics.median(t.get(k, 0.0) for t in phases)
           for k in (*PHASES, "in-process total", "interpreter start-up", "process end")}
    print(f"run-scenario {args.scenario.name} --fmi {args.fmi}, one control step, with logs, --end {args.end}; "
          f"median of {args.repeats} fresh processes (ms)")
    print(f"| {'phase':<22} | {'ms':>8} |")
    print(f"|{'-' * 24}|{'-' * 10}|")
    print(f"| {'interpreter start-up':<22} | {med['interpreter start-up'] * 1e3:8.1f} |")
    for k in PHASES:
        print(f"| {k:<22} | {med[k] * 1e3:8.1f} |")
    rest = med["in-process total"] - sum(med[k] for k in PHASES)
    print(f"| {'rest of run_scenario':<22} | {rest * 1e3:8.1f} |")
    print(f"| {'process end':<22} | {med['process end'] * 1e3:8.1f} |")
    print(f"| {'total (wall, outside)':<22} | {statistics.median(walls) * 1e3:8.1f} |")
    packages = {k: statistics.median(d.get(k, 0.0) for d in imports) for k in imports[0]}
    top = sorted(packages.items(), key=lambda kv: -kv[1])[:10]
    print("imports, self time per top-level package (python -X importtime, median, ms): "
          + ", ".join(f"{k} {v * 1e3:.0f}" for k, v in top))


if __name__ == "__main__":
    if len(sys.argv) > 1 and sys.argv[1] == "--child":
        if sys.argv[5] == "console":
            from controller import console  # first: its atexit handler runs last

            console.run(lambda: child(*sys.argv[2:3], int(sys.argv[3]), sys.argv[4]))
        child(*sys.argv[2:3], int(sys.argv[3]), sys.argv[4])
    else:
        main()
