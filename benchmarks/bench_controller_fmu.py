"""Benchmark of the controller FMU and of the closed loop in libcosim, medians over repeats.

(a) One control step of ArmController through FMPy (FMU2Slave / FMU3Slave's public methods):
    set the 4 measurements, doStep, get the 2 torques, on 20 000 states near Fig. 19's
    trajectory; and the same through FMPy's bound FMI functions with ctypes arrays made once.
    Baseline in the same run: the Python law's step (FuzzyAdaptiveLaw.step) on the same
    states. Target: <= 8 us per step through FMPy.
(b) The whole closed loop of Fig. 19 (no logs) per control step, start-up taken out (the
    difference of a 2 s and a 1 s run): its SSP stepped by libcosim (run-scenario --engine
    libcosim) against run_scenario with our master, same scenario.

Usage: python benchmarks/bench_controller_fmu.py [--repeats N]
"""

from __future__ import annotations

import argparse
import ctypes
import os
import shutil
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave

from controller.controller_fmu import parameter_values
from controller.cosim import run_scenario
from controller.cosim.engines import fmu_pair
from controller.cosim.scenario import load_scenario, override
from controller.laws.registry import build_law

REPO = Path(__file__).resolve().parents[1]
STEPS = 20_000


def states(scenario) -> list[tuple]:
    """(t, q1, q2, dq1, dq2) near the desired trajectory, as a run would measure them."""
    rng = np.random.default_rng(0)
    law = build_law(scenario)
    out = []
    for k in range(STEPS):
        t = k * scenario.run.period
        (qd1, qd2), (dqd1, dqd2), _ = law.trajectory.at(t)
        e = rng.normal(0, 1e-4, 4)
        out.append((t, qd1 + e[0], qd2 + e[1], dqd1 + e[2], dqd2 + e[3]))
    return out


def fmu_step_us(path: Path, version: int, scenario, measured, bound: bool = False) -> float:
    """us per control step through FMPy's public methods, or (`bound`) through FMPy's bound FMI
    functions with ctypes arrays made once (FMPy still checks every status)."""
    md = read_model_description(str(path))
    unzip = extract(str(path))
    try:
        cls = FMU2Slave if version == 2 else FMU3Slave
        fmu = cls(guid=md.guid, unzipDirectory=unzip, modelIdentifier="ArmController")
        fmu.instantiate()
        vr = {v.name: v.valueReference for v in md.modelVariables}
        values = parameter_values(scenario)
        set_real = fmu.setReal if version == 2 else fmu.setFloat64
        get_real = fmu.getReal if version == 2 else fmu.getFloat64
        if version == 2:
            fmu.setupExperiment(startTime=0.0)
            fmu.enterInitializationMode()
        else:
            fmu.enterInitializationMode(startTime=0.0)
        reals = {k: v for k, v in values.items() if not isinstance(v, str)}
        set_real([vr[k] for k in reals], list(reals.values()))
        strings = {k: v for k, v in values.items() if isinstance(v, str)}
        fmu.setString([vr[k] for k in strings], list(strings.values()))
        fmu.exitInitializationMode()
        inputs = [vr[n] for n in ("q1", "q2", "dq1", "dq2")]
        outputs = [vr["tau1"], vr["tau2"]]
        h = scenario.run.period
        if bound:
            one = _bound_step(fmu, version, inputs, outputs, h)
            start = time.perf_counter()
            for row in measured:
                one(*row)
        else:
            start = time.perf_counter()
            for t, q1, q2, dq1, dq2 in measured:
                set_real(inputs, [q1, q2, dq1, dq2])
                fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
                get_real(outputs)
        seconds = time.perf_counter() - start
        fmu.terminate()
        fmu.freeInstance()
        return seconds / len(measured) * 1e6
    finally:
        shutil.rmtree(unzip, ignore_errors=True)


def _bound_step(fmu, version, inputs, outputs, h):
    vr_in, vr_out = (ctypes.c_uint32 * 4)(*inputs), (ctypes.c_uint32 * 2)(*outputs)
    values_in, values_out = (ctypes.c_double * 4)(), (ctypes.c_double * 2)()
    c = fmu.component
    if version == 2:
        set_real, do_step, get_real = fmu.fmi2SetReal, fmu.fmi2DoStep, fmu.fmi2GetReal

        def one(t, q1, q2, dq1, dq2):
            values_in[0], values_in[1], values_in[2], values_in[3] = q1, q2, dq1, dq2
            set_real(c, vr_in, 4, values_in)
            do_step(c, t, h, 1)
            get_real(c, vr_out, 2, values_out)
        return one
    set_real, do_step, get_real = fmu.fmi3SetFloat64, fmu.fmi3DoStep, fmu.fmi3GetFloat64
    refs = [ctypes.byref(ctypes.c_bool()) for _ in range(3)] + [ctypes.byref(ctypes.c_double())]

    def one(t, q1, q2, dq1, dq2):
        values_in[0], values_in[1], values_in[2], values_in[3] = q1, q2, dq1, dq2
        set_real(c, vr_in, 4, values_in, 4)
        do_step(c, t, h, True, *refs)
        get_real(c, vr_out, 2, values_out, 2)
    return one


def law_step_us(scenario, measured) -> float:
    law = build_law(scenario)
    law.reset()
    step = law.step
    start = time.perf_counter()
    for row in measured:
        step(*row)
    return (time.perf_counter() - start) / len(measured) * 1e6


def loop_us(scenario) -> float:
    """Wall time per control step of a 2 s run minus a 1 s run (the start-up cancels)."""
    runs = [run_scenario(override(scenario, {"run.duration": d}), None, logs=False) for d in (1.0, 2.0)]
    return (runs[1]["wall_time_s"] - runs[0]["wall_time_s"]) / (runs[1]["steps"] - runs[0]["steps"]) * 1e6


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args(argv)
    scenario = load_scenario(REPO / "scenarios" / "fig19.toml")
    measured = states(scenario)
    pair = {v: fmu_pair(v, str(scenario.source)) for v in (2, 3)}
    rows = {"ArmController step through FMPy, FMI 2 (set 4, doStep, get 2)": lambda: fmu_step_us(pair[2][1], 2, scenario, measured),
            "ArmController step through FMPy, FMI 3": lambda: fmu_step_us(pair[3][1], 3, scenario, measured),
            "the same through FMPy's bound FMI functions, arrays made once, FMI 2":
                lambda: fmu_step_us(pair[2][1], 2, scenario, measured, bound=True),
            "the same, FMI 3": lambda: fmu_step_us(pair[3][1], 3, scenario, measured, bound=True),
            "Python law step (FuzzyAdaptiveLaw.step), baseline": lambda: law_step_us(scenario, measured)}
    loop = scenario
    lib = override(loop, {"run.engine": "libcosim", "run.exchange": "jacobi", "run.clock": "nanoseconds"})
    rows["Fig. 19 closed loop in libcosim (the SSP), per control step"] = lambda: loop_us(lib)
    rows["Fig. 19 closed loop in run-scenario (our master), per control step"] = lambda: loop_us(loop)
    with tempfile.TemporaryDirectory():
        results = {label: statistics.median(f() for _ in range(args.repeats)) for label, f in rows.items()}
    print(f"median of {args.repeats} repeats ({os.cpu_count()} CPUs, load average "
          f"{os.getloadavg()[0]:.1f} at the end)")
    print(f"{'what':<70} {'us':>8}")
    for label, us in results.items():
        print(f"{label:<70} {us:>8.2f}")
    fmu2 = results["ArmController step through FMPy, FMI 2 (set 4, doStep, get 2)"]
    print(f"target <= 8 us per controller FMU step through FMPy: {'met' if fmu2 <= 8 else 'not met'} (FMI 2)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
