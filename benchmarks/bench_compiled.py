"""Benchmark: the compiled master against the Python loop and the bare FMPy loop, per control step.

    python benchmarks/bench_compiled.py [--repeats 5] [--fmi 2|3] [--duration 10] [--set KEY=VALUE]...

For Fig. 19 and Fig. 11 (10 s at 10 kHz: 1e5 steps), without logs (`logs=False`: nothing is
written), in the same process, each repeat alternating:
  1. `run_scenario(master="compiled")` and `run_scenario(master="python")`, end to end, and the
     same with the start-up taken out (a one-step run of the same scenario measures it: FMU
     unzip, instantiation, law set-up);
  2. the bare FMPy loop: the plant's own stepper (set the two torques, doStep, get the outputs)
     for as many steps, replaying the run's torques (every logged row's, held over log_every
     steps), with nothing else.
`--set` changes both scenarios as run-scenario's does (a plant that measures: `--set plant.q_noise_std=1e-5
--set plant.measurement_delay=1`). The compiled code is loaded from Numba's cache by a first run before the repeats (its time,
the once-per-process cost, is printed too). Prints medians; the target is <= 0.6 us per step
for the compiled loop without start-up. Also the compiled loop's process CPU time per step
(start-up taken out): on a shared machine wall time counts the time other processes hold the
core, CPU time far less.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import pandas as pd

from bench_scenario import bare_fmu_loop
from controller.cosim import load_scenario, override, run_scenario

REPO = Path(__file__).resolve().parents[1]


def timed_run(scenario, fmu: Path, master: str) -> tuple[float, dict, float]:
    """(wall seconds, summary, process CPU seconds) of one run without logs."""
    start, cpu = time.perf_counter(), time.process_time()
    summary = run_scenario(scenario, None, fmu_path=fmu, logs=False, master=master)
    return time.perf_counter() - start, summary, time.process_time() - cpu


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--fmi", type=int, choices=(2, 3), default=2)
    p.add_argument("--duration", type=float, default=10.0)
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="a scenario key for both runs")
    args = p.parse_args(argv)
    from controller.cosim.cli import parse_set

    changes = parse_set(args.set, "--set")
    from fmu_src.build import ensure_fmu

    fmu = Path(ensure_fmu(args.fmi, build_dir=REPO / "build"))
    print(f"FMI {args.fmi}, {args.duration:g} s, no logs, median of {args.repeats}"
          + (f", {' '.join(args.set)}" if args.set else ""))
    print(f"| {'scenario':<8} | {'compiled':>9} | {'- start-up':>10} | {'CPU':>6} | {'python':>9} | {'- start-up':>10} | "
          f"{'bare FMPy':>9} | {'first compiled run':>18} |")
    print(f"|{'-' * 10}|{'-' * 11}|{'-' * 12}|{'-' * 8}|{'-' * 11}|{'-' * 12}|{'-' * 11}|{'-' * 20}|")
    for name in ("fig19", "fig11"):
        scenario = override(load_scenario(REPO / "scenarios" / f"{name}.toml"),
                            {"run.duration": args.duration, "run.fmi": args.fmi, **changes})
        one_step = override(scenario, {"run.duration": scenario.run.period})
        steps, log_every = scenario.run.steps, scenario.run.log_every
        first, _, _ = timed_run(scenario, fmu, "compiled")  # loads the compiled code once per process
        with tempfile.TemporaryDirectory() as tmp:
            run_scenario(scenario, Path(tmp) / "run", fmu_path=fmu, log_process=False)
            tau = pd.read_csv(Path(tmp) / "run" / "timeseries.csv")[["tau1", "tau2"]].to_numpy()
        us = {k: [] for k in ("compiled", "compiled_loop", "compiled_cpu", "python", "python_loop", "bare")}
        for _ in range(args.repeats):
            for master in ("compiled", "python"):
                startup, _, startup_cpu = timed_run(one_step, fmu, master)
                total, summary, cpu = timed_run(scenario, fmu, master)
                if summary["status"] != "ok" or summary["steps"] != steps:
                    raise SystemExit(f"{name}: {summary['status']}: {summary['reason']}")
                us[master].append(total / steps * 1e6)
                us[master + "_loop"].append((total - startup) / steps * 1e6)
                if master == "compiled":
                    us["compiled_cpu"].append((cpu - startup_cpu) / steps * 1e6)
            us["bare"].append(bare_fmu_loop(fmu, scenario, tau, steps, log_every) / steps * 1e6)
        m = {k: statistics.median(v) for k, v in us.items()}
        print(f"| {name:<8} | {m['compiled']:9.3f} | {m['compiled_loop']:10.3f} | {m['compiled_cpu']:6.3f} | {m['python']:9.3f} | "
              f"{m['python_loop']:10.3f} | {m['bare']:9.3f} | {first:16.2f} s |")
    print("us per control step; '- start-up': a one-step run's time taken out; CPU: the compiled loop's process "
          "CPU time, start-up taken out")


if __name__ == "__main__":
    main()
