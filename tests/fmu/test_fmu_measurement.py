"""What a real loop has (docs/fmu.md#the-measurement): the measured outputs' noise against its generator written
again here and against the statistics of a normal sample, the quantisation, the delay and the actuator limit
against a second instance driven by hand, the FMU state carrying the measurement, Model Exchange measuring nothing.
"""

import math

import numpy as np
import pytest
from scipy import stats

from fmu_arm import Arm, ModelExchangeArm

H = 1e-3
MEASURED = ("q1_measured", "q2_measured", "dq1_measured", "dq2_measured")
TRUE = ("q1", "q2", "dq1", "dq2")
# An arm without gravity at rest stays exactly where it starts (no force acts): its measurement is then
# the start state plus the noise alone.
AT_REST = dict(g=0.0, q1_start=0.4, q2_start=-0.3)


@pytest.fixture
def fmu_of(fmu2_path, fmu3_path):
    return {2: fmu2_path, 3: fmu3_path}


def _run(path, version, steps, torques=None, **parameters):
    """(true, measured) at t_0 .. t_steps, each (steps + 1, 4); torques[k] held over step k."""
    true, measured = [], []
    with Arm(path, version, **parameters) as arm:
        for k in range(steps + 1):
            true.append(arm.get(*TRUE))
            measured.append(arm.get(*MEASURED))
            if k < steps:
                if torques is not None:
                    arm.set(tau1=torques[k][0], tau2=torques[k][1])
                arm.step(H)
    return np.array(true), np.array(measured)


# --- the generator, written again: splitmix64 and Box-Muller (docs/fmu.md#the-measurement) ----------------------

_MASK = (1 << 64) - 1
_GAMMA = 0x9E3779B97F4A7C15


def _mix(z):
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & _MASK
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & _MASK
    return z ^ (z >> 31)


def _normals(seed, k):
    """The four standard normal numbers of step k: (q1, q2) from outputs 4k, 4k + 1, (dq1, dq2) from 4k + 2, 4k + 3."""
    key = _mix(seed)
    u = [((_mix((key + (4 * k + i + 1) * _GAMMA) & _MASK) >> 11) + 1) * 2.0 ** -53 for i in range(4)]
    z = []
    for a, b in ((u[0], u[1]), (u[2], u[3])):
        r = math.sqrt(-2.0 * math.log(a))
        z += [r * math.cos(2 * math.pi * b), r * math.sin(2 * math.pi * b)]
    return z


@pytest.mark.parametrize("version", [2, 3])
def test_noise_is_splitmix64_box_muller_of_seed_and_step_bit_for_bit(fmu_of, version):
    q_std, dq_std, seed = 1e-3, 2e-2, 12345
    true, measured = _run(fmu_of[version], version, 50, q_noise_std=q_std, dq_noise_std=dq_std, noise_seed=seed,
                          **AT_REST)
    expected = [[x + s * z for x, s, z in zip(true[k], (q_std, q_std, dq_std, dq_std), _normals(seed, k))]
                for k in range(len(true))]
    assert measured.tolist() == expected


@pytest.mark.parametrize("version", [2, 3])
def test_noise_has_the_mean_and_standard_deviation_it_is_given(fmu_of, version):
    n, q_std, dq_std = 4000, 1e-3, 5e-2
    true, measured = _run(fmu_of[version], version, n - 1, q_noise_std=q_std, dq_noise_std=dq_std, noise_seed=7,
                          **AT_REST)
    noise = (measured - true) / np.array([q_std, q_std, dq_std, dq_std])  # standard normal if right
    # CLT: the mean of n standard normal numbers has standard deviation 1/sqrt(n); 5 of those is missed
    # with probability 6e-7. (n - 1) s^2 is chi-square with n - 1 degrees of freedom.
    assert np.all(np.abs(noise.mean(axis=0)) < 5 / math.sqrt(n)), noise.mean(axis=0)
    chi2 = (n - 1) * noise.var(axis=0, ddof=1)
    low, high = stats.chi2.ppf([1e-6, 1 - 1e-6], n - 1)
    assert np.all((low < chi2) & (chi2 < high)), (chi2, low, high)
    # the four channels are independent: correlations of order 1/sqrt(n)
    corr = np.corrcoef(noise.T)
    assert np.all(np.abs(corr[np.triu_indices(4, 1)]) < 5 / math.sqrt(n)), corr
    # and normal (Kolmogorov-Smirnov, a false alarm once in a million)
    assert all(stats.kstest(noise[:, j], "norm").pvalue > 1e-6 for j in range(4))


@pytest.mark.parametrize("version", [2, 3])
def test_noise_is_reproducible_and_differs_between_seeds(fmu_of, version):
    runs = {seed: _run(fmu_of[version], version, 200, q_noise_std=1e-3, dq_noise_std=1e-2, noise_seed=seed)[1]
            for seed in (1, 2)}
    again = _run(fmu_of[version], version, 200, q_noise_std=1e-3, dq_noise_std=1e-2, noise_seed=1)[1]
    assert np.array_equal(again, runs[1])
    assert np.mean(runs[1] != runs[2]) > 0.99


def test_noise_is_the_same_in_both_fmi_versions(fmu_of):
    a, b = (_run(fmu_of[v], v, 100, q_noise_std=1e-3, dq_noise_std=1e-2, noise_seed=3, q1_start=0.3)[1] for v in (2, 3))
    assert np.array_equal(a, b)


# --- quantisation -------------------------------------------------------------------------------------------------

@pytest.mark.parametrize("version", [2, 3])
def test_quantised_values_are_multiples_of_the_resolution_within_half_a_step(fmu_of, version):
    q_res, dq_res = 2 * math.pi / 4096, 1e-3  # a 12-bit encoder
    true, measured = _run(fmu_of[version], version, 300, q_resolution=q_res, dq_resolution=dq_res, q1_start=0.3)
    res = np.array([q_res, q_res, dq_res, dq_res])
    assert np.array_equal(measured, res * np.round(measured / res))
    assert np.all(np.abs(measured - true) <= res / 2 * (1 + 1e-12))
    assert len(np.unique(measured[:, 0])) > 10  # the falling arm crosses many counts


@pytest.mark.parametrize("version", [2, 3])
def test_noise_comes_before_the_quantisation(fmu_of, version):
    q_res, q_std = 1e-3, 2e-3
    true, measured = _run(fmu_of[version], version, 300, q_resolution=q_res, q_noise_std=q_std, noise_seed=5,
                          **AT_REST)
    assert np.array_equal(measured[:, :2], q_res * np.round(measured[:, :2] / q_res))
    assert np.all(np.abs(measured[:, :2] - true[:, :2]) <= q_res / 2 + 6 * q_std)
    # noise of twice the step spreads the counts: many distinct values although the arm stands still
    assert len(np.unique(measured[:, 0])) > 5


# --- delay --------------------------------------------------------------------------------------------------------

@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("delay", [1, 3])
def test_delayed_outputs_are_the_true_state_d_steps_earlier_bit_for_bit(fmu_of, version, delay):
    true, measured = _run(fmu_of[version], version, 60, measurement_delay=delay, q1_start=0.3, dq2_start=0.5)
    assert np.array_equal(measured[delay:], true[:-delay])
    assert np.array_equal(measured[:delay], np.repeat(true[:1], delay, axis=0))  # before t_0: the initial state


@pytest.mark.parametrize("version", [2, 3])
def test_a_delay_shifts_the_noisy_quantised_measurement_and_changes_nothing_else(fmu_of, version):
    realism = dict(q_noise_std=1e-3, dq_noise_std=1e-2, q_resolution=1e-4, noise_seed=9, q1_start=0.3)
    true0, now = _run(fmu_of[version], version, 80, **realism)
    true2, late = _run(fmu_of[version], version, 80, measurement_delay=2, **realism)
    assert np.array_equal(true0, true2)
    assert np.array_equal(late[2:], now[:-2])


@pytest.mark.parametrize("version", [2, 3])
def test_the_largest_delay_fills_the_ring_buffer(fmu_of, version):
    true, measured = _run(fmu_of[version], version, 250, measurement_delay=100, q1_start=0.3)
    assert np.array_equal(measured[100:], true[:-100])


# --- saturation ---------------------------------------------------------------------------------------------------

def _torques(n):
    t = np.arange(n) * H
    return np.column_stack((200 * np.sin(7 * t) + 80, 60 * np.cos(11 * t)))


@pytest.mark.parametrize("version", [2, 3])
def test_a_saturated_plant_equals_an_unlimited_one_driven_by_the_clipped_torques(fmu_of, version):
    n, limits = 400, (120.0, 25.0)
    tau = _torques(n)
    saturated, _ = _run(fmu_of[version], version, n, torques=tau, tau_max1=limits[0], tau_max2=limits[1])
    replay, _ = _run(fmu_of[version], version, n, torques=np.clip(tau, -np.array(limits), limits))
    free, _ = _run(fmu_of[version], version, n, torques=tau)
    assert np.array_equal(saturated, replay)
    assert not np.array_equal(saturated, free)
    assert np.mean(np.abs(tau) > limits) > 0.2  # the limit is reached often


@pytest.mark.parametrize("version", [2, 3])
def test_a_limit_on_one_joint_leaves_the_other_free(fmu_of, version):
    n = 200
    tau = _torques(n)
    only_1, _ = _run(fmu_of[version], version, n, torques=tau, tau_max1=120.0)
    replay, _ = _run(fmu_of[version], version, n, torques=np.column_stack((np.clip(tau[:, 0], -120, 120), tau[:, 1])))
    assert np.array_equal(only_1, replay)


# --- FMU state, Model Exchange ------------------------------------------------------------------------------------

@pytest.mark.parametrize("version", [2, 3])
def test_the_fmu_state_carries_the_measurement_buffer_and_step_count(fmu_of, version):
    realism = dict(q_noise_std=1e-3, dq_noise_std=1e-2, measurement_delay=3, noise_seed=4, q1_start=0.3)
    with Arm(fmu_of[version], version, **realism) as arm:
        for _ in range(10):
            arm.step(H)
        saved, time = arm.save(), arm.time
        first = []
        for _ in range(10):
            arm.step(H)
            first.append(arm.get(*MEASURED, *TRUE))
        arm.restore(saved, time)
        again = []
        for _ in range(10):
            arm.step(H)
            again.append(arm.get(*MEASURED, *TRUE))
        arm.free_state(saved)
    assert again == first
    assert first[0][:4] != first[1][:4]


@pytest.mark.parametrize("version", [2, 3])
def test_model_exchange_measures_nothing_the_measured_outputs_are_the_states(fmu_of, version):
    with ModelExchangeArm(fmu_of[version], version, q_noise_std=0.1, dq_resolution=0.5, measurement_delay=2,
                          tau_max1=1.0) as arm:
        for x in ([0.3, -0.2, 0.02, -0.01], [1.0, 2.0, -3.0, 0.25]):
            arm.set_states(x)
            assert arm.get(*MEASURED) == x
