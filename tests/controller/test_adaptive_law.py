"""The proposed law with fixed gains (eq. 8, 13, 14; docs/paper.md §5) and its discretisation."""

import math

import numpy as np
import pytest

from controller.laws import AdaptiveLaw, RobustLaw
from controller.signals import LawSignals
from controller.trajectory import CosineTrajectory

from law_formulas import adaptive_torque, near_trajectory

TRAJ = CosineTrajectory()
T = 1e-4


def signals(law):
    return law.signals()


def scratch(law):
    """The signals that the last continuous() call left (it leaves signals() alone)."""
    return LawSignals(law._scratch.tolist())


def test_hand_computed_case_matches_eq_13_and_14():
    # alpha = 10, beta = 20, lambda = -80, b1 = 100 (Fig. 6-7 gains), state x chosen by hand.
    law = AdaptiveLaw(TRAJ, T, alpha=10, beta=20, lam=-80, b1=100)
    x = np.array([0.01, -0.02, 3.0])
    q, dq = np.array([0.01, -0.02]), np.array([0.3, -0.1])   # at t = 0, qd = qd' = 0
    (tau1, tau2), dxdt = law.continuous(0.0, q, dq, x)
    # z = alpha * integral sigma = (0.1, -0.2); f_hat = 400 * 10 * atan(z) / (z^2 + 1)
    sig = scratch(law)
    assert sig["f_hat1"] == pytest.approx(4000 * math.atan(0.1) / 1.01, rel=1e-14)
    assert sig["f_hat2"] == pytest.approx(4000 * math.atan(-0.2) / 1.04, rel=1e-14)
    assert sig["d_hat1"] == pytest.approx(-80 / 1.01, rel=1e-14)
    assert sig["d_hat2"] == pytest.approx(-80 / 1.04, rel=1e-14)
    # sigma = e' + Lambda e = (0.3 + 0.3, -0.1 - 0.6); omega_hat' = b1 ||sigma||
    sigma = np.array([0.6, -0.7])
    np.testing.assert_allclose(dxdt, [0.6, -0.7, 100 * math.hypot(0.6, 0.7)], rtol=1e-14)
    tau_ref, _, _, _ = adaptive_torque(TRAJ, 0.0, q, dq, x, 10, 20, -80, 100)
    np.testing.assert_allclose((tau1, tau2), tau_ref, rtol=1e-12)
    # u_d alone: the same state with omega_hat = 0 differs by omega_hat sigma / ||sigma||
    (t1, t2), _ = law.continuous(0.0, q, dq, np.array([0.01, -0.02, 0.0]))
    np.testing.assert_allclose(np.array([tau1 - t1, tau2 - t2]),
                               -3.0 * sigma / np.linalg.norm(sigma), rtol=1e-12)


def test_switching_term_is_linear_inside_its_boundary_layer():
    law = AdaptiveLaw(TRAJ, T, alpha=0, beta=0, lam=0, b1=0, eps_d=0.5)
    q, dq = np.array([0.001, 0.0]), np.array([0.0, 0.002])     # ||sigma|| < eps_d
    sigma = np.array([0.03, 0.002])
    (a1, a2), _ = law.continuous(0.0, q, dq, np.array([0, 0, 2.0]))
    (b1, b2), _ = law.continuous(0.0, q, dq, np.zeros(3))
    np.testing.assert_allclose([a1 - b1, a2 - b2], -2.0 * sigma / 0.5, rtol=1e-10)


@pytest.mark.parametrize("friction_gain", ["eq13", "eq21"])
@pytest.mark.parametrize("form", ["norm", "elementwise"])
def test_torque_and_state_rate_equal_the_formulas_at_random_states(form, friction_gain):
    gains = dict(alpha=100.0, beta=10.0, lam=-40.0, b1=120.0)
    law = AdaptiveLaw(TRAJ, T, **gains, Lambda=(25, 30), K=(60, 70), eps_p=0.02, eps_d=0.03,
                      form=form, friction_gain=friction_gain)
    rng = np.random.default_rng(7)
    for scale in (1e-4, 1e-2, 0.5):
        for _ in range(60):
            t, q, dq = near_trajectory(rng, TRAJ, scale)
            x = np.array([*rng.normal(0, 0.01, 2), rng.uniform(0, 50)])
            tau, dx = law.continuous(t, q, dq, x)
            ref_tau, ref_dx, f_hat, d_hat = adaptive_torque(
                TRAJ, t, q, dq, x, *gains.values(), Lambda=(25, 30), K=(60, 70), eps_p=0.02,
                eps_d=0.03, form=form, friction_gain=friction_gain)
            np.testing.assert_allclose(tau, ref_tau, rtol=1e-11, atol=1e-8)
            np.testing.assert_allclose(dx, ref_dx, rtol=1e-13)
            sig = scratch(law)
            np.testing.assert_allclose([sig[n] for n in ("f_hat1", "f_hat2", "d_hat1", "d_hat2")],
                                       [*f_hat, *d_hat], rtol=1e-13)


def test_step_uses_the_state_then_advances_it_by_forward_euler():
    law = AdaptiveLaw(TRAJ, T, alpha=100, beta=10, lam=-40, b1=120)
    rng = np.random.default_rng(8)
    for k in range(200):
        t = k * T
        _, q, dq = near_trajectory(rng, TRAJ, 1e-2)
        x = law.state
        tau_c, dx = law.continuous(t, q, dq, x)
        assert law.step(t, *q, *dq) == tau_c
        np.testing.assert_allclose(law.state, x + T * dx, rtol=1e-15, atol=1e-300)
        sig = signals(law)
        assert sig["omega_hat"] == x[2]
        assert (sig["alpha"], sig["beta"], sig["lambda"], sig["b1"]) == (100, 10, -40, 120)


def test_omega_hat_never_decreases():
    law = AdaptiveLaw(TRAJ, T, alpha=10, beta=20, lam=-80, b1=100)
    rng = np.random.default_rng(9)
    omega = []
    for k in range(2000):
        _, q, dq = near_trajectory(rng, TRAJ, 10.0 ** rng.uniform(-6, 0))
        law.step(k * T, *q, *dq)
        omega.append(signals(law)["omega_hat"])
    assert omega[0] == 0.0
    assert np.all(np.diff(omega) >= 0.0) and omega[-1] > 0.0


@pytest.mark.parametrize("form", ["norm", "elementwise"])
def test_zero_gains_reduce_exactly_to_the_robust_law(form):
    adaptive = AdaptiveLaw(TRAJ, T, alpha=0, beta=0, lam=0, b1=0, form=form)
    robust = RobustLaw(TRAJ, T, form=form)
    rng = np.random.default_rng(10)
    for k in range(500):
        _, q, dq = near_trajectory(rng, TRAJ, 10.0 ** rng.uniform(-5, 0))
        assert adaptive.step(k * T, *q, *dq) == robust.step(k * T, *q, *dq)
    sig = signals(adaptive)
    assert (sig["omega_hat"], sig["f_hat1"], sig["d_hat2"]) == (0.0, 0.0, 0.0)


def test_reset_returns_to_the_initial_state():
    law = AdaptiveLaw(TRAJ, T, alpha=10, beta=20, lam=-80, b1=100)
    first = [law.step(k * T, 0.01, 0.0, 0.1, 0.0) for k in range(10)]
    assert law.state[2] > 0
    law.reset()
    np.testing.assert_array_equal(law.state, law.initial_state())
    assert [law.step(k * T, 0.01, 0.0, 0.1, 0.0) for k in range(10)] == first


@pytest.mark.parametrize("kwargs, name", [({"friction_gain": "eq22"}, "friction_gain"),
                                          ({"eps_d": -1.0}, "eps_d"), ({"b1": -1.0}, "b1"),
                                          ({"alpha": float("inf")}, "alpha")])
def test_bad_parameters_are_refused_naming_the_parameter(kwargs, name):
    args = {**dict(alpha=10, beta=20, lam=-80, b1=100), **kwargs}
    with pytest.raises(ValueError, match=name):
        AdaptiveLaw(TRAJ, T, **args)
