"""The trajectory kinds (docs/paper.md §6 for the cosine; the quintic move is ours): their
derivatives, their boundary conditions, and which of them the compiled master runs."""

import math

import numpy as np
import pytest

from controller.laws import AdaptiveLaw, FuzzyAdaptiveLaw, RobustLaw
from controller.cosim import compiled
from controller.trajectories import KINDS, CosineTrajectory, QuinticTrajectory, Trajectory

COSINES = [CosineTrajectory(), CosineTrajectory(amplitude=(2, 2), frequency=(2, 2), offset=(-2, -2)),
           CosineTrajectory(amplitude=(0.3, -1.0), frequency=(3.0, 0.5), offset=(0.1, 0.2))]
QUINTICS = [QuinticTrajectory(end=(-1.0, 0.5), duration=(2.0, 2.0)),
            QuinticTrajectory(start=(0.2, -0.3), end=(-1.2, 0.9), duration=(1.5, 0.4))]
# One example per kind: every kind shipped must run compiled.
EXAMPLES = {"cosine": COSINES[2], "quintic": QUINTICS[1]}


def test_every_kind_has_an_example_here():
    assert set(EXAMPLES) == set(KINDS)


def _finite_differences(traj, times, atol_dq, atol_ddq, h=1e-5):
    for t in times:
        q = lambda s: np.array(traj.at(s)[0])
        dq = lambda s: np.array(traj.at(s)[1])
        np.testing.assert_allclose(traj.at(t)[1], (q(t + h) - q(t - h)) / (2 * h), atol=atol_dq)
        np.testing.assert_allclose(traj.at(t)[2], (dq(t + h) - dq(t - h)) / (2 * h), atol=atol_ddq)


@pytest.mark.parametrize("traj", COSINES)
def test_cosine_derivatives_match_finite_differences(traj):
    _finite_differences(traj, np.linspace(0, 7, 15), 1e-8, 1e-7)


@pytest.mark.parametrize("traj", COSINES[:2])
def test_paper_trajectories_start_at_rest_at_zero(traj):
    qd, dqd, _ = traj.at(0.0)
    assert qd == (0.0, 0.0) and dqd == (0.0, 0.0)


@pytest.mark.parametrize("traj", QUINTICS)
def test_quintic_derivatives_match_finite_differences_inside_the_move(traj):
    T = min(traj.duration)
    _finite_differences(traj, np.linspace(0.01 * T, 0.99 * T, 23), 1e-7, 1e-5, h=1e-6)


@pytest.mark.parametrize("traj", QUINTICS)
def test_quintic_starts_and_ends_at_rest_and_holds_outside_the_move(traj):
    for t in (-1.0, 0.0):
        assert traj.at(t) == (tuple(traj.start), (0.0, 0.0), (0.0, 0.0))
    for t in (max(traj.duration), max(traj.duration) + 3.0):
        assert traj.at(t) == (tuple(traj.end), (0.0, 0.0), (0.0, 0.0))
    # Continuous at both ends: position, velocity and acceleration (rest-to-rest).
    for j in (0, 1):
        T, h = traj.duration[j], 1e-7
        peak = abs(traj.end[j] - traj.start[j]) / T**2  # the scale of qd''
        q0, dq0, ddq0 = (v[j] for v in traj.at(h))
        q1, dq1, ddq1 = (v[j] for v in traj.at(T - h))
        assert q0 == pytest.approx(traj.start[j], abs=1e-12) and abs(dq0) < 1e-10 and abs(ddq0) < 1e-4 * peak
        assert q1 == pytest.approx(traj.end[j], abs=1e-12) and abs(dq1) < 1e-10 and abs(ddq1) < 1e-4 * peak


@pytest.mark.parametrize("traj", QUINTICS)
def test_quintic_is_the_minimum_jerk_profile(traj):
    # Written again from the textbook form: q0 + d (10 s^3 - 15 s^4 + 6 s^5); by symmetry the
    # midpoint is halfway with the peak speed 15/8 d / T and no acceleration.
    for j in (0, 1):
        q0, q1, T = traj.start[j], traj.end[j], traj.duration[j]
        d = q1 - q0
        for s in np.linspace(0.05, 0.95, 19):
            expected = q0 + d * (10 * s**3 - 15 * s**4 + 6 * s**5)
            assert traj.at(s * T)[0][j] == pytest.approx(expected, abs=1e-13)
        q, dq, ddq = (v[j] for v in traj.at(T / 2))
        assert q == pytest.approx((q0 + q1) / 2, abs=1e-14)
        assert dq == pytest.approx(15 / 8 * d / T, rel=1e-13)
        assert ddq == pytest.approx(0.0, abs=1e-12)


class PythonOnly(Trajectory):
    """A user's trajectory with no packed form: the laws call its at(t) from Python."""

    def __init__(self, inner):
        self.inner = inner

    def at(self, t):
        return self.inner.at(t)


def _laws(traj):
    return [RobustLaw(traj, 1e-4), AdaptiveLaw(traj, 1e-4, alpha=100, beta=10, lam=-40, b1=120),
            FuzzyAdaptiveLaw(traj, 1e-4, schedule_period=3e-4)]


@pytest.mark.parametrize("kind", sorted(EXAMPLES))
def test_every_kind_has_a_compiled_form_and_a_trajectory_without_one_runs_in_python(kind):
    # tests/cosim/test_cosim_compiled.py runs every law on every kind through both loops
    traj = EXAMPLES[kind]
    for law, python in zip(_laws(traj), _laws(PythonOnly(traj))):
        step = compiled.compiled_step(law)
        assert step is not None and step.desired is type(traj).desired
        assert compiled.compiled_step(python) is None
        for t in (0.0, 0.3, 7.0):
            assert law.step(t, 0.1, 0.2, 0.0, 0.0) == python.step(t, 0.1, 0.2, 0.0, 0.0)


def test_values_are_plain_float_pairs():
    for traj in (CosineTrajectory(amplitude=[1, 1]), QuinticTrajectory(end=[1, 1], duration=[1, 1])):
        qd, dqd, ddqd = traj.at(0.3)
        assert all(type(v) is float for v in (*qd, *dqd, *ddqd))


@pytest.mark.parametrize("make, name", [
    (lambda: CosineTrajectory(amplitude=(1.0,)), "amplitude"),
    (lambda: CosineTrajectory(offset=(float("nan"), 0.0)), "offset"),
    (lambda: QuinticTrajectory(end=(1.0, 1.0), duration=(1.0, 0.0)), "duration"),
    (lambda: QuinticTrajectory(duration=(1.0, 1.0)), "end"),
    (lambda: QuinticTrajectory(end=(1.0, 1.0), duration=(1.0, 1.0), amplitude=(1, 1)), "amplitude"),
])
def test_bad_parameters_are_refused_with_their_name(make, name):
    with pytest.raises(ValueError, match=name):
        make()


def test_a_trajectory_is_frozen():
    with pytest.raises(ValueError):
        CosineTrajectory().amplitude = [1.0, 1.0]
    assert math.isfinite(CosineTrajectory().at(1.0)[0][0])
