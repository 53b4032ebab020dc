"""Closed loop with an in-test plant: the arm of docs/paper.md §1, written again here, integrated
with RK4 under a zero-order hold of the torque, and f + d = 10 sin 10t + 10 sin 15t + 10 N m
per joint (Figs. 5, 7)."""

import functools
import math

import numpy as np
from scipy.integrate import solve_ivp

from controller.dynamics import RHO
from controller.laws import AdaptiveLaw, RobustLaw
from controller.trajectory import CosineTrajectory

# Table II arm, Appendix A parameters written out again.
P1, P2, P3, P4, P5, P6 = (10 * 0.25 + 5 * 1 + 10 / 12, 5 * 0.25 + 5 / 12, 2.5, 5.0, 5.0, 2.5)
G = 9.81
FIG5 = CosineTrajectory(amplitude=(1.5, 1.5), frequency=(1.0, 1.0), offset=(-1.5, -1.5))


def friction_and_disturbance(t):
    return 10 * math.sin(10 * t) + 10 * math.sin(15 * t) + 10


def arm_rhs(t, s, tau1, tau2, disturbed=True):
    q1, q2, dq1, dq2 = s
    c2, s2 = math.cos(q2), math.sin(q2)
    m11, m12, m22 = P1 + P2 + 2 * P3 * c2, P2 + P3 * c2, P2
    h = P3 * s2
    cq1 = h * (-dq2 * dq1 - (dq1 + dq2) * dq2)
    cq2 = h * dq1 * dq1
    g1 = (P4 + P5) * G * math.cos(q1) + P6 * G * math.cos(q1 + q2)
    g2 = P6 * G * math.cos(q1 + q2)
    fd = friction_and_disturbance(t) if disturbed else 0.0
    r1, r2 = tau1 - cq1 - g1 - fd, tau2 - cq2 - g2 - fd
    det = m11 * m22 - m12 * m12
    return np.array([dq1, dq2, (m22 * r1 - m12 * r2) / det, (m11 * r2 - m12 * r1) / det])


def simulate(law, duration, period, disturbed=True):
    """Sampled law, torque held over each period, one RK4 step of the plant per period."""
    s = np.zeros(4)
    n = round(duration / period)
    errors = np.empty((n, 2))
    for k in range(n):
        t = k * period
        tau = law.step(t, *s)
        f = lambda tt, ss: arm_rhs(tt, ss, *tau, disturbed)
        k1 = f(t, s)
        k2 = f(t + period / 2, s + period / 2 * k1)
        k3 = f(t + period / 2, s + period / 2 * k2)
        k4 = f(t + period, s + period * k3)
        s = s + period / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        errors[k] = s[:2] - FIG5.at(t + period)[0]
    return errors


@functools.lru_cache
def robust_errors(rho_scale=1.0):
    return simulate(RobustLaw(FIG5, 1e-4, rho=rho_scale * RHO), 2.0, 1e-4)


def test_robust_law_tracks_the_fig5_trajectory_with_bounded_error():
    errors, nominal = robust_errors(), robust_errors(0.0)
    assert np.all(np.isfinite(errors))
    # Without the robust term (rho = 0: nominal model plus PD) the 30 N m of f + d leave an
    # error of order |f + d| / (K Lambda) = 30 / 1800 rad; the robust term must beat that by
    # an order of magnitude, and stay well inside the 0.05 rad universe of the scheduler.
    assert np.abs(nominal).max() > 0.5 * 30 / 1800
    assert np.abs(errors).max() < 0.1 * np.abs(nominal).max()
    assert np.abs(errors).max() < 0.05


def test_adaptive_law_with_fig7_gains_tracks_better_than_the_robust_law_after_1s():
    gains = dict(alpha=10, beta=20, lam=-80, b1=100)
    robust = np.abs(robust_errors()[10000:]).max()
    adaptive = np.abs(simulate(AdaptiveLaw(FIG5, 1e-4, **gains), 2.0, 1e-4)[10000:]).max()
    assert adaptive < robust


def test_continuous_law_integrated_with_solve_ivp_agrees_with_the_sampled_law():
    law = AdaptiveLaw(FIG5, 1e-4, alpha=10, beta=20, lam=-80, b1=100)

    def rhs(t, y):
        tau, dx = law.continuous(t, y[:2], y[2:4], y[4:])
        return np.concatenate([arm_rhs(t, y[:4], *tau), dx])

    # LSODA: the boundary layers make the loop stiff (RK45 needs 100x more evaluations)
    sol = solve_ivp(rhs, (0, 0.25), np.zeros(7), method="LSODA", rtol=1e-8, atol=1e-12,
                    t_eval=[0.25])
    assert sol.success
    e_continuous = sol.y[:2, -1] - np.array(FIG5.at(0.25)[0])
    sampled = AdaptiveLaw(FIG5, 1e-5, alpha=10, beta=20, lam=-80, b1=100)
    e_sampled = simulate(sampled, 0.25, 1e-5)[-1]
    # zero-order hold and forward-Euler states: the sampled law converges to the continuous
    # one as T -> 0 (at T = 1e-5 they agree to ~1e-5 of the error)
    np.testing.assert_allclose(e_sampled, e_continuous, atol=1e-3 * np.abs(e_continuous).max())
