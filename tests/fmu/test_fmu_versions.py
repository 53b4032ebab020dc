"""FMI 2 and FMI 3 agree with each other, and the FMU state can be saved and restored exactly."""

import numpy as np
import pytest

from fmu_arm import Arm

OUTPUTS = ("q1", "q2", "dq1", "dq2", "ddq1", "ddq2", "tau_f1", "tau_f2", "tau_d1", "tau_d2")
# friction, payload and the paper's f + d = 10 sin(10 t) + 10 sin(15 t) + 10 on both joints
PLANT = dict(m_load=2.0, fv1=0.5, fv2=0.3, fc1=1.0, fc2=0.8, fs1=1.5, fs2=1.2,
             **{f"{k}{i}": v for i in (1, 2) for k, v in dict(d_c=10, d_a=10, d_w=10, d_b=10, d_v=15).items()},
             q1_start=-0.2, dq2_start=0.4)


def torques(k):
    """An input sequence that exercises both joints and changes sign."""
    return 30 * np.sin(0.05 * k), -10 * np.cos(0.031 * k)


def run(arm, n, h, first=0):
    rows = []
    for k in range(first, first + n):
        tau1, tau2 = torques(k)
        arm.set(tau1=tau1, tau2=tau2)
        arm.fmu.doStep(k * h, h)
        rows.append(arm.get(*OUTPUTS))
    return np.array(rows)


@pytest.mark.parametrize("h", [1e-4, 7e-4])
def test_fmi2_and_fmi3_give_identical_trajectories(fmu2_path, fmu3_path, h):
    with Arm(fmu2_path, 2, **PLANT) as a2, Arm(fmu3_path, 3, **PLANT) as a3:
        r2, r3 = run(a2, 500, h), run(a3, 500, h)
    assert np.ptp(r2[:, 0]) > 1e-3  # the arm moves
    assert np.array_equal(r2, r3)


@pytest.mark.parametrize("version", [2, 3])
def test_restoring_a_saved_state_reproduces_the_trajectory_bit_for_bit(fmu2_path, fmu3_path, version):
    path = fmu2_path if version == 2 else fmu3_path
    h = 5e-4
    with Arm(path, version, **PLANT) as arm:
        run(arm, 100, h)
        state = arm.save()
        first = run(arm, 200, h, first=100)
        run(arm, 50, h, first=300)  # move on, so the restore has something to undo
        arm.restore(state, 100 * h)
        again = run(arm, 200, h, first=100)
        arm.free_state(state)
    assert not np.array_equal(first[0], first[-1])
    assert np.array_equal(first, again)


@pytest.mark.parametrize("version", [2, 3])
def test_serialized_state_restores_into_another_instance(fmu2_path, fmu3_path, version):
    path = fmu2_path if version == 2 else fmu3_path
    h = 1e-3
    with Arm(path, version, **PLANT) as a, Arm(path, version, **PLANT) as b:
        run(a, 50, h)
        state = a.save()
        serialize = a.fmu.serializeFMUstate if version == 2 else a.fmu.serializeFMUState
        deserialize = b.fmu.deSerializeFMUstate if version == 2 else b.fmu.deserializeFMUState
        blob = serialize(state)
        a.free_state(state)
        copy = deserialize(blob)
        b.restore(copy, 50 * h)
        b.free_state(copy)
        assert np.array_equal(run(a, 100, h, first=50), run(b, 100, h, first=50))


@pytest.mark.parametrize("version", [2, 3])
def test_reset_returns_to_the_defaults_and_the_same_trajectory(fmu2_path, fmu3_path, version):
    path = fmu2_path if version == 2 else fmu3_path
    with Arm(path, version, **PLANT) as arm:
        first = run(arm, 100, 1e-3)
        arm.fmu.reset()
        assert arm.get("m_load", "d_c1", "q1_start") == [0.0, 0.0, 0.0]
        arm.set(**PLANT)
        arm.time = 0.0
        arm.initialize()
        assert np.array_equal(run(arm, 100, 1e-3), first)


@pytest.mark.parametrize("version", [2, 3])
def test_model_description_start_values_are_the_fmu_defaults(fmu2_path, fmu3_path, version):
    """The XML and the C start values are generated separately from fmu_src/variables.py; the built FMU
    must agree with itself, and every variable has a unit and a description."""
    path = fmu2_path if version == 2 else fmu3_path
    with Arm(path, version, initialize=False) as arm:
        variables = arm.model_description.modelVariables
        with_start = [v for v in variables if v.start is not None]
        assert {v.name for v in with_start} >= {"m1", "I2", "v_s", "v_t", "h_max", "tau1", "d_ext2"}
        got = arm.get(*(v.name for v in with_start))
        assert got == [float(v.start) for v in with_start]
        # FMI gives integers no unit: every Real has one
        assert all(v.unit for v in variables if v.type in ("Real", "Float64")), [v.name for v in variables if not v.unit]
        assert {v.name for v in variables if v.type not in ("Real", "Float64")} == {"noise_seed", "measurement_delay"}
        assert all(v.description for v in variables)
        de = arm.model_description.defaultExperiment
        assert (de.startTime, de.stopTime, de.stepSize) == ("0", "10", "0.0001") or \
               (float(de.startTime), float(de.stopTime), float(de.stepSize)) == (0.0, 10.0, 1e-4)
