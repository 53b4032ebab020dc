"""A second co-simulation engine (libcosim, through libcosimpy) steps the FMI 2.0 FMU to the same
numbers as FMPy. libcosim runs in a subprocess: it can crash the whole process (docs/dependencies.md)."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np

from fmu_arm import Arm

STEP_NS = 1_000_000  # 1 ms; libcosim's time is integer nanoseconds
STEPS = 300
PLANT = dict(m_load=1.0, fv1=0.4, fc2=0.7, fs2=1.1,
             **{f"{k}{i}": v for i in (1, 2) for k, v in dict(d_c=10, d_a=10, d_w=10, d_b=10, d_v=15).items()},
             q1_start=-0.3, dq1_start=0.2, h_max=2.5e-4)
OUTPUTS = ("q1", "q2", "dq1", "dq2", "ddq1", "ddq2", "tau_f1", "tau_f2", "tau_d1", "tau_d2")


def test_libcosim_steps_the_fmi2_fmu_to_the_same_numbers_as_fmpy(fmu2_path, tmp_path):
    inputs = [[40 * np.sin(0.02 * k), -15 * np.cos(0.013 * k)] for k in range(STEPS)]
    with Arm(fmu2_path, 2, **PLANT) as arm:
        vr = arm.vr
        fmpy_rows = []
        for k, (tau1, tau2) in enumerate(inputs):
            # libcosim's time points: the integer nanosecond count / 1e9; the step is their difference
            t0, t1 = k * STEP_NS / 1e9, (k + 1) * STEP_NS / 1e9
            arm.set(tau1=tau1, tau2=tau2)
            arm.fmu.doStep(t0, t1 - t0)
            fmpy_rows.append(arm.get(*OUTPUTS))
    spec = {"step_ns": STEP_NS, "parameters": {vr[n]: v for n, v in PLANT.items()}, "inputs": inputs,
            "outputs": [vr[n] for n in OUTPUTS]}
    spec_file = tmp_path / "spec.json"
    spec_file.write_text(json.dumps(spec))
    script = Path(__file__).with_name("libcosim_run.py")
    result_file = tmp_path / "result.json"
    done = subprocess.run([sys.executable, str(script), str(fmu2_path), str(spec_file), str(result_file)],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr[-2000:]
    libcosim_rows = np.array([[float.fromhex(x) for x in row] for row in json.loads(result_file.read_text())["outputs"]])
    fmpy_rows = np.array(fmpy_rows)
    assert libcosim_rows.shape == (STEPS, len(OUTPUTS))
    assert np.ptp(fmpy_rows[:, 0]) > 1e-2  # it moved
    assert np.array_equal(libcosim_rows, fmpy_rows)
