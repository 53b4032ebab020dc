"""Benchmark of the TwoLinkArm FMU, on one pinned core, medians over repeats.

(a) RK4 sub-steps per second inside the FMU: one long doStep with a tiny h_max, for the default
    arm and for the arm with payload, Stribeck friction and the paper's sine disturbances on.
    Baseline in the same run: the same RK4 step of the same equations in pure Python.
    Target: >= 2 million sub-steps/s.
(b) Cost of one communication step seen from Python: set 2 inputs, doStep, get 4 outputs, value
    references batched, through FMPy's FMU2Slave/FMU3Slave (its public methods, and its bound FMI
    functions with prebuilt arrays); baseline in the same run: the same loop on raw ctypes calls
    into the same shared library with prebuilt ctypes arrays.
    Target: <= 8 us per communication step through FMPy.

Usage: python benchmarks/bench_fmu.py [--repeats N] [--steps N] [--out DIR]
"""

from __future__ import annotations

import argparse
import ctypes
import math
import os
import statistics
import tempfile
import time
from pathlib import Path

from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave

from fmu_src.build import build_fmus

FULL_PLANT = dict(m_load=2.0, fv1=0.5, fv2=0.5, fc1=1.0, fc2=1.0, fs1=1.5, fs2=1.5,
                  **{f"{k}{i}": v for i in (1, 2) for k, v in dict(d_c=10, d_a=10, d_w=10, d_b=10, d_v=15).items()})


# The thread's CPU time, not wall time: on a shared 2-core machine other processes' load would
# otherwise count as ours (the wall / CPU ratio of the run is printed as a load indicator).
clock = time.thread_time
WALL = {"wall": 0.0, "cpu": 0.0}


class timed:
    def __enter__(self):
        self.wall, self.cpu = time.perf_counter(), clock()
        return self

    def __exit__(self, *exc):
        self.seconds = clock() - self.cpu
        WALL["wall"] += time.perf_counter() - self.wall
        WALL["cpu"] += self.seconds


def pin_to_one_core() -> str:
    try:
        cpu = min(os.sched_getaffinity(0))
        os.sched_setaffinity(0, {cpu})
        return f"pinned to CPU {cpu}"
    except (AttributeError, OSError):
        return "not pinned"


class Instance:
    """An initialised FMU instance through FMPy, with the version's get/set functions."""

    def __init__(self, path: Path, version: int, **parameters):
        md = read_model_description(str(path))
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        cls = FMU2Slave if version == 2 else FMU3Slave
        self.fmu = cls(guid=md.guid, unzipDirectory=extract(str(path)), modelIdentifier="TwoLinkArm")
        self.version = version
        self.fmu.instantiate()
        self.set_values = self.fmu.setReal if version == 2 else self.fmu.setFloat64
        self.get_values = self.fmu.getReal if version == 2 else self.fmu.getFloat64
        if parameters:
            self.set_values([self.vr[n] for n in parameters], list(parameters.values()))
        if version == 2:
            self.fmu.setupExperiment(startTime=0.0)
            self.fmu.enterInitializationMode()
        else:
            self.fmu.enterInitializationMode(startTime=0.0)
        self.fmu.exitInitializationMode()

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()


# --- (a) sub-steps per second ------------------------------------------------------------------

def substeps_per_second(path: Path, plant: dict, substeps: int, repeats: int) -> float:
    h_max = 1e-6
    rates = []
    arm = Instance(path, 2, h_max=h_max, q1_start=0.3, dq2_start=0.5, **plant)
    try:
        t = 0.0
        arm.set_values([arm.vr["tau1"], arm.vr["tau2"]], [5.0, -1.0])
        for _ in range(repeats):
            h = substeps * h_max
            with timed() as run:
                arm.fmu.doStep(t, h)
            rates.append(substeps / run.seconds)
            t += h
    finally:
        arm.close()
    return statistics.median(rates)


def python_rk4_substeps_per_second(plant: dict, substeps: int, repeats: int) -> float:
    """The FMU's sub-step (eq. 1, docs/paper.md §1, RK4) in pure Python: the baseline."""
    p = dict(m1=10.0, m2=5.0, l1=1.0, l2=1.0, lc1=0.5, lc2=0.5, I1=10 / 12, I2=5 / 12, g=9.81, m_load=0.0,
             v_s=0.01, v_t=1e-3, tau=(5.0, -1.0))
    p.update(plant)
    m2 = p["m2"] + p["m_load"]
    lc2 = (p["m2"] * p["lc2"] + p["m_load"] * p["l2"]) / m2
    I2 = p["I2"] + p["m2"] * (lc2 - p["lc2"]) ** 2 + p["m_load"] * (p["l2"] - lc2) ** 2
    pi = (p["m1"] * p["lc1"] ** 2 + m2 * p["l1"] ** 2 + p["I1"], m2 * lc2 ** 2 + I2, m2 * p["l1"] * lc2,
          p["m1"] * p["lc1"], m2 * p["l1"], m2 * lc2)
    g = p["g"]
    fv = (p.get("fv1", 0.0), p.get("fv2", 0.0))
    fc = (p.get("fc1", 0.0), p.get("fc2", 0.0))
    fs = (p.get("fs1", 0.0), p.get("fs2", 0.0))
    dist = [(p.get(f"d_c{i}", 0.0), p.get(f"d_a{i}", 0.0), p.get(f"d_w{i}", 0.0), p.get(f"d_b{i}", 0.0),
             p.get(f"d_v{i}", 0.0)) for i in (1, 2)]

    def f(t, x):
        q1, q2, dq1, dq2 = x
        c2, s2, c1, c12 = math.cos(q2), math.sin(q2), math.cos(q1), math.cos(q1 + q2)
        M11, M12, M22 = pi[0] + pi[1] + 2 * pi[2] * c2, pi[1] + pi[2] * c2, pi[1]
        h = pi[2] * s2
        G2 = pi[5] * g * c12
        G1 = (pi[3] + pi[4]) * g * c1 + G2
        r = []
        for i, (dq, tau, Cdq, G) in enumerate(((dq1, p["tau"][0], -h * (2 * dq1 * dq2 + dq2 * dq2), G1),
                                                (dq2, p["tau"][1], h * dq1 * dq1, G2))):
            fr = fv[i] * dq + (fc[i] + (fs[i] - fc[i]) * math.exp(-(dq / p["v_s"]) ** 2)) * math.tanh(dq / p["v_t"])
            dc, da, dw, db, dv = dist[i]
            d = dc + da * math.sin(dw * t) + db * math.sin(dv * t)
            r.append(tau - Cdq - G - fr - d)
        det = M11 * M22 - M12 * M12
        return (dq1, dq2, (M22 * r[0] - M12 * r[1]) / det, (M11 * r[1] - M12 * r[0]) / det)

    hs = 1e-6

    def rk4_loop(x, n):
        for k in range(n):
            t = k * hs
            k1 = f(t, x)
            k2 = f(t + hs / 2, tuple(a + hs / 2 * b for a, b in zip(x, k1)))
            k3 = f(t + hs / 2, tuple(a + hs / 2 * b for a, b in zip(x, k2)))
            k4 = f(t + hs, tuple(a + hs * b for a, b in zip(x, k3)))
            x = tuple(a + hs / 6 * (b + 2 * (c + d) + e) for a, b, c, d, e in zip(x, k1, k2, k3, k4))
        return x

    rates = []
    for _ in range(repeats):
        with timed() as run:
            rk4_loop((0.3, 0.0, 0.0, 0.5), substeps)
        rates.append(substeps / run.seconds)
    return statistics.median(rates)


# --- (b) one communication step from Python ------------------------------------------------------
# Each loop factory returns one(t): set tau1, tau2; doStep(t, 1e-4); get q1, q2, dq1, dq2.

H = 1e-4


def fmpy_api_loop(arm: Instance):
    """FMPy's public methods, value references batched in one list per call."""
    vr_in = [arm.vr["tau1"], arm.vr["tau2"]]
    vr_out = [arm.vr[n] for n in ("q1", "q2", "dq1", "dq2")]
    set_values, get_values, do_step = arm.set_values, arm.get_values, arm.fmu.doStep

    def one(t):
        set_values(vr_in, [1.0, -0.5])
        do_step(t, H)
        return get_values(vr_out)
    return one


def _arrays(arm: Instance):
    vr_in = (ctypes.c_uint32 * 2)(arm.vr["tau1"], arm.vr["tau2"])
    vr_out = (ctypes.c_uint32 * 4)(*(arm.vr[n] for n in ("q1", "q2", "dq1", "dq2")))
    return vr_in, vr_out, (ctypes.c_double * 2)(), (ctypes.c_double * 4)()


def _prebuilt_array_step(version: int, component, set_real, do_step, get_real, arrays):
    """One communication step through the given FMI functions, on arrays made once."""
    vr_in, vr_out, values_in, values_out = arrays
    if version == 2:
        def one(t):
            values_in[0], values_in[1] = 1.0, -0.5
            set_real(component, vr_in, 2, values_in)
            do_step(component, t, H, 1)
            get_real(component, vr_out, 4, values_out)
        return one
    refs = [ctypes.byref(ctypes.c_bool()) for _ in range(3)] + [ctypes.byref(ctypes.c_double())]

    def one(t):
        values_in[0], values_in[1] = 1.0, -0.5
        set_real(component, vr_in, 2, values_in, 2)
        do_step(component, t, H, True, *refs)
        get_real(component, vr_out, 4, values_out, 4)
    return one


def fmpy_bound_loop(arm: Instance):
    """FMPy's own bound FMI functions (FMPy checks the status) with prebuilt ctypes arrays."""
    fmu = arm.fmu
    if arm.version == 2:
        functions = fmu.fmi2SetReal, fmu.fmi2DoStep, fmu.fmi2GetReal
    else:
        functions = fmu.fmi3SetFloat64, fmu.fmi3DoStep, fmu.fmi3GetFloat64
    return _prebuilt_array_step(arm.version, fmu.component, *functions, _arrays(arm))


def raw_ctypes_loop(arm: Instance):
    """The library's functions called directly with prebuilt arrays: the floor of any Python importer."""
    lib = ctypes.CDLL(str(arm.fmu.dll._name))  # the same, already loaded library: fresh function objects
    component = ctypes.c_void_p(arm.fmu.component)
    arrays = _arrays(arm)
    vr_in, vr_out, values_in, values_out = arrays
    c_double, c_size, c_void_p = ctypes.c_double, ctypes.c_size_t, ctypes.c_void_p
    if arm.version == 2:
        set_real, do_step, get_real = lib.fmi2SetReal, lib.fmi2DoStep, lib.fmi2GetReal
        set_real.argtypes = [c_void_p, type(vr_in), c_size, type(values_in)]
        get_real.argtypes = [c_void_p, type(vr_out), c_size, type(values_out)]
        do_step.argtypes = [c_void_p, c_double, c_double, ctypes.c_int]
    else:
        set_real, do_step, get_real = lib.fmi3SetFloat64, lib.fmi3DoStep, lib.fmi3GetFloat64
        set_real.argtypes = [c_void_p, type(vr_in), c_size, type(values_in), c_size]
        get_real.argtypes = [c_void_p, type(vr_out), c_size, type(values_out), c_size]
        do_step.argtypes = [c_void_p, c_double, c_double, ctypes.c_bool] + [c_void_p] * 4
    return _prebuilt_array_step(arm.version, component, set_real, do_step, get_real, arrays)


LOOPS = {"FMPy API": fmpy_api_loop, "FMPy bound fns": fmpy_bound_loop, "raw ctypes": raw_ctypes_loop}


def step_loop_us(path: Path, version: int, steps: int, repeats: int) -> dict[str, tuple[float, float]]:
    """{loop: (median, best) us per communication step}; the loops take turns within each repeat,
    each on its own instance, so that all of them see the same machine load."""
    arms = {name: Instance(path, version) for name in LOOPS}
    loops = {name: factory(arms[name]) for name, factory in LOOPS.items()}
    counts = dict.fromkeys(LOOPS, 0)
    samples = {name: [] for name in LOOPS}
    try:
        for _ in range(repeats):
            for name, one in loops.items():
                n = counts[name]
                with timed() as run:
                    for k in range(n, n + steps):
                        one(k * H)
                counts[name] = n + steps
                samples[name].append(run.seconds / steps * 1e6)
    finally:
        for arm in arms.values():
            arm.close()
    return {name: (statistics.median(v), min(v)) for name, v in samples.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--steps", type=int, default=20000, help="communication steps per repeat in (b)")
    parser.add_argument("--substeps", type=int, default=1_000_000, help="RK4 sub-steps per repeat in (a)")
    parser.add_argument("--out", default=None, help="build folder for the FMUs (default: a temporary folder)")
    args = parser.parse_args()

    pinned = pin_to_one_core()
    out = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix="bench-fmu-"))
    fmus = build_fmus((2, 3), out)
    print(f"TwoLinkArm FMU benchmark ({pinned}; medians of {args.repeats} repeats)\n")

    print("(a) RK4 sub-steps per second inside the FMU (FMI 2, h_max = 1e-6, one doStep of "
          f"{args.substeps:,} sub-steps); target >= 2,000,000")
    print(f"{'plant':<46}{'FMU (C)':>16}{'pure Python':>16}{'ratio':>8}")
    python_substeps = max(1000, args.substeps // 100)
    for label, plant in (("default (no friction, no disturbance)", {}),
                         ("payload + Stribeck friction + sine disturbance", FULL_PLANT)):
        fmu_rate = substeps_per_second(fmus[2], plant, args.substeps, args.repeats)
        py_rate = python_rk4_substeps_per_second(plant, python_substeps, max(3, args.repeats // 2))
        print(f"{label:<46}{fmu_rate:>14,.0f}/s{py_rate:>14,.0f}/s{fmu_rate / py_rate:>7.0f}x")

    print(f"\n(b) one communication step from Python: set 2 inputs, doStep (h = h_max = 1e-4), get 4 outputs; "
          f"{args.steps:,} steps per repeat; target <= 8 us through FMPy")
    print(f"{'interface':<12}" + "".join(f"{name:>18}" for name in LOOPS) + f"{'API - raw':>12}")
    for version in (2, 3):
        result = step_loop_us(fmus[version], version, args.steps, args.repeats)
        cells = "".join(f"{f'{med:.2f} ({best:.2f})':>16}us" for med, best in result.values())
        print(f"{'FMI ' + str(version) + '.0':<12}{cells}{result['FMPy API'][0] - result['raw ctypes'][0]:>10.2f}us")
    print("median (best) per communication step. FMPy API: fmu.setReal(vrs, values), fmu.doStep(t, h), "
          "fmu.getReal(vrs)\n(setFloat64/getFloat64 for FMI 3); FMPy bound fns: FMPy's fmi2SetReal/... attributes "
          "(FMPy checks the status)\nwith prebuilt ctypes arrays; raw ctypes: the library's functions called directly.")
    print(f"\nTimes are this thread's CPU time; wall / CPU time over the run = {WALL['wall'] / WALL['cpu']:.2f} "
          "(near 1: the core was ours)")


if __name__ == "__main__":
    main()
