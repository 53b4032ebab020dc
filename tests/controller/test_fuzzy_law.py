"""The proposed law with the Table 1 gains (docs/paper.md §5, §7)."""

import numpy as np
import pytest

from controller.fuzzy import paper_scheduler
from controller.laws import AdaptiveLaw, FuzzyAdaptiveLaw
from controller.trajectory import CosineTrajectory

from law_formulas import near_trajectory

TRAJ = CosineTrajectory()
T = 1e-4
SCHEDULER = paper_scheduler()


def gains_and_errors(law):
    sig = law.signals()
    return [sig[n] for n in ("alpha", "beta", "lambda", "b1")], (sig["e1"], sig["e2"])


def states(n, seed):
    rng = np.random.default_rng(seed)
    return [near_trajectory(rng, TRAJ, 10.0 ** rng.uniform(-4, -1))[1:] for _ in range(n)]


def test_gains_follow_the_scheduler_at_every_step_by_default():
    law = FuzzyAdaptiveLaw(TRAJ, T)
    for k, (q, dq) in enumerate(states(100, 1)):
        law.step(k * T, *q, *dq)
        gains, e = gains_and_errors(law)
        np.testing.assert_allclose(gains, SCHEDULER(*e), rtol=1e-13)


def test_gains_are_held_between_evaluations_of_the_schedule_period():
    law = FuzzyAdaptiveLaw(TRAJ, T, schedule_period=5 * T)
    held = None
    for k, (q, dq) in enumerate(states(23, 2)):
        law.step(k * T, *q, *dq)
        gains, e = gains_and_errors(law)
        if k % 5 == 0:
            held = SCHEDULER(*e)
        np.testing.assert_allclose(gains, held, rtol=1e-13)


def test_a_python_scheduler_gives_the_same_law_as_the_compiled_one():
    compiled = FuzzyAdaptiveLaw(TRAJ, T, schedule_period=3 * T)
    python = FuzzyAdaptiveLaw(TRAJ, T, scheduler=lambda e1, e2: SCHEDULER(e1, e2),
                              schedule_period=3 * T)
    for k, (q, dq) in enumerate(states(50, 3)):
        np.testing.assert_allclose(compiled.step(k * T, *q, *dq), python.step(k * T, *q, *dq),
                                   rtol=1e-12)
    np.testing.assert_allclose(compiled.state, python.state, rtol=1e-12)


def test_a_constant_scheduler_reduces_to_the_fixed_gain_law():
    fixed = AdaptiveLaw(TRAJ, T, alpha=100, beta=10, lam=-40, b1=120, friction_gain="eq21")
    fuzzy = FuzzyAdaptiveLaw(TRAJ, T, scheduler=lambda e1, e2: (100, 10, -40, 120),
                             friction_gain="eq21")
    for k, (q, dq) in enumerate(states(50, 4)):
        assert fuzzy.step(k * T, *q, *dq) == fixed.step(k * T, *q, *dq)


def test_continuous_law_takes_the_gains_of_the_current_error():
    law = FuzzyAdaptiveLaw(TRAJ, T)
    rng = np.random.default_rng(5)
    for (q, dq) in states(30, 6):
        t = rng.uniform(0, 5)
        x = np.array([*rng.normal(0, 1e-3, 2), rng.uniform(0, 10)])
        qd = TRAJ.at(t)[0]
        alpha, beta, lam, b1 = SCHEDULER(q[0] - qd[0], q[1] - qd[1])
        fixed = AdaptiveLaw(TRAJ, T, alpha=alpha, beta=beta, lam=lam, b1=b1)
        tau, dx = law.continuous(t, q, dq, x)
        ref_tau, ref_dx = fixed.continuous(t, q, dq, x)
        assert tau == ref_tau
        np.testing.assert_array_equal(dx, ref_dx)


def test_reset_restarts_the_schedule_and_the_state():
    law = FuzzyAdaptiveLaw(TRAJ, T, schedule_period=4 * T)
    seq = states(10, 7)
    first = [law.step(k * T, *q, *dq) for k, (q, dq) in enumerate(seq)]
    law.reset()
    assert [law.step(k * T, *q, *dq) for k, (q, dq) in enumerate(seq)] == first


@pytest.mark.parametrize("period", [1.5e-4, 0.0, -T])
def test_a_schedule_period_that_is_not_a_whole_number_of_control_periods_is_refused(period):
    with pytest.raises(ValueError, match="schedule_period"):
        FuzzyAdaptiveLaw(TRAJ, T, schedule_period=period)
