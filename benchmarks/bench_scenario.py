"""Benchmark: Fig. 19 end to end with its logging, Python loop, against a bare FMU loop of the same length.

    python benchmarks/bench_scenario.py [--repeats 3] [--scenario scenarios/fig19.toml] [--fmi 2|3] [--fmu PATH]

The runs use the Python loop (`master="python"`, `run-scenario --master python`), the one
whose time this script takes apart; the compiled master, where the law and the loop are one
piece of machine code, is measured by bench_compiled.py (no logs) and bench_logs.py (logs).
Each repeat, in the same process:
  1. `run_scenario` on the scenario with its logs (CSV + MCAP + summary) into a temporary
     folder: wall time per control step, end to end (start-up included: FMU unzip and
     instantiation, law set-up, the compiled step's module, writer process), and the same with the
     start-up taken out (a one-step run of the same scenario measures it);
     The same end to end with the logs written in the master's own process (log_process=False);
  2. a loop of as many steps that only steps the FMU (set the two torques, doStep, get the
     outputs; the torques are the run's own, replayed from its CSV);
  3. where the time goes: the control law alone (`step` + `signals` on the logged states,
     replayed), the log writers alone (the run's rows written again, in this process; in a run
     they work in their own process beside the loop), and the rest of the run (master loop,
     statistics, hand-over of the rows to the writer process, start-up and finish).
Prints the medians as a table and the ratio of 1 to 2 (target: <= 30 us per step, ratio <= 5).
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

from controller.cosim import build_law, load_scenario, master, override, run_scenario
from controller.cosim.logs import CsvLog, McapLog
from controller.cosim.plant import FmuPlant

REPO = Path(__file__).resolve().parents[1]
MASTER = "python"  # the loop whose time is taken apart below (see the docstring)


def bare_fmu_loop(fmu: Path, scenario, tau: np.ndarray, steps: int, log_every: int) -> float:
    """Seconds for `steps` FMU steps with the given torques, nothing else."""
    plant = FmuPlant(fmu, scenario.plant.overrides(), stop_time=scenario.run.duration, fmi=scenario.run.fmi,
                     measured=scenario.plant.measures())
    try:
        step, h = plant.stepper(), scenario.run.period
        taus = [tuple(row) for row in tau.tolist()]
        start = time.perf_counter()
        for k in range(steps):
            tau1, tau2 = taus[k // log_every]
            step(k * h, h, tau1, tau2)
        return time.perf_counter() - start
    finally:
        plant.close()


def law_alone(scenario, df: pd.DataFrame, steps: int, log_every: int) -> float:
    """Seconds for `steps` calls of the law (step + signals) on the logged states, replayed, as
    the Python loop calls it (its step compiled, where it has a compiled form)."""
    law = build_law(scenario)
    law.reset()
    law, _ = master._python_caller(law)
    states = [tuple(r) for r in df[["q1", "q2", "dq1", "dq2"]].to_numpy().tolist()]
    law_step, signals, h = law.step_errors, law.signals, scenario.run.period
    start = time.perf_counter()
    for k in range(steps):
        q1, q2, dq1, dq2 = states[k // log_every]
        law_step(k * h, q1, q2, dq1, dq2)
        signals()
    return time.perf_counter() - start


def writers_alone(df: pd.DataFrame, folder: Path) -> float:
    """Seconds to write the run's rows again as CSV + MCAP."""
    rows = df.to_numpy()
    start = time.perf_counter()
    csv, mcap = CsvLog(folder / "again.csv"), McapLog(folder / "again.mcap")
    for i in range(0, len(rows), 2000):
        csv.write_rows(rows[i:i + 2000])
        mcap.write_rows(rows[i:i + 2000])
    csv.close()
    mcap.close()
    return time.perf_counter() - start


def scenario_arguments(description: str, repeats: int, argv=None):
    """(args, scenario) from --scenario (default Fig. 19), --fmi, --fmu (default: the checkout's
    build/, built if needed) and --repeats; bench_logs.py takes the same options."""
    p = argparse.ArgumentParser(description=description)
    p.add_argument("--scenario", type=Path, default=REPO / "scenarios" / "fig19.toml")
    p.add_argument("--fmu", type=Path, default=None, help="default: build/fmi<N>/TwoLinkArm.fmu (built if needed)")
    p.add_argument("--fmi", type=int, choices=(2, 3), default=None, help="default: the scenario's run.fmi")
    p.add_argument("--repeats", type=int, default=repeats)
    args = p.parse_args(argv)
    scenario = load_scenario(args.scenario)
    if args.fmi is not None:
        scenario = override(scenario, {"run.fmi": args.fmi})
    if args.fmu is None:
        from fmu_src.build import ensure_fmu

        args.fmu = Path(ensure_fmu(scenario.run.fmi, build_dir=REPO / "build"))
    return args, scenario


def main(argv=None) -> None:
    args, scenario = scenario_arguments(__doc__.splitlines()[0], repeats=3, argv=argv)
    steps, log_every = scenario.run.steps, scenario.run.log_every
    one_step = override(scenario, {"run.duration": scenario.run.period})
    results = {k: [] for k in ("run", "loop", "inline", "bare", "law", "writers")}
    for _ in range(args.repeats):
        with tempfile.TemporaryDirectory() as tmp:
            out = Path(tmp) / scenario.name
            start = time.perf_counter()
            run_scenario(one_step, Path(tmp) / "one_step", fmu_path=args.fmu, master=MASTER)
            startup = time.perf_counter() - start
            start = time.perf_counter()
            summary = run_scenario(scenario, out, fmu_path=args.fmu, master=MASTER)
            total = time.perf_counter() - start
            results["run"].append(total / summary["steps"])
            results["loop"].append((total - startup) / summary["steps"])
            start = time.perf_counter()
            run_scenario(scenario, Path(tmp) / "inline", fmu_path=args.fmu, log_process=False, master=MASTER)
            results["inline"].append((time.perf_counter() - start) / summary["steps"])
            if summary["status"] != "ok":
                raise SystemExit(f"{scenario.name}: {summary['status']}: {summary['reason']}")
            df = pd.read_csv(out / "timeseries.csv")
            tau = df[["tau1", "tau2"]].to_numpy()
            results["bare"].append(bare_fmu_loop(args.fmu, scenario, tau, steps, log_every) / steps)
            results["law"].append(law_alone(scenario, df, steps, log_every) / steps)
            results["writers"].append(writers_alone(df, Path(tmp)) / steps)
    us = {k: statistics.median(v) * 1e6 for k, v in results.items()}
    rest = us["loop"] - us["bare"] - us["law"]
    print(f"{scenario.name}: {steps} control steps of {scenario.run.period:g} s, logged every {log_every}, "
          f"FMI {scenario.run.fmi}, the Python loop (--master python), median of {args.repeats}")
    print(f"| {'what':<48} | {'us/step':>8} |")
    print(f"|{'-' * 50}|{'-' * 10}|")
    for label, value in (
        ("run_scenario end to end, with its logs", us["run"]),
        ("the same without start-up (one-step run)", us["loop"]),
        ("end to end, logs written in this process", us["inline"]),
        ("bare FMU loop (set inputs, doStep, get outputs)", us["bare"]),
        ("control law alone (step + signals)", us["law"]),
        ("loop - bare FMU - law: master, logs hand-over", rest),
        ("CSV + MCAP writers alone (own process in a run)", us["writers"]),
    ):
        print(f"| {label:<48} | {value:8.2f} |")
    print(f"ratio to the bare FMU loop: end to end {us['run'] / us['bare']:.2f}, without start-up "
          f"{us['loop'] / us['bare']:.2f} (goal <= 5); end to end <= 30 us per step: "
          f"{'met' if us['run'] <= 30 else 'not met'}")


if __name__ == "__main__":
    main()
