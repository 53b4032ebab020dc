"""The arm model of docs/paper.md §1-§2 against mechanics derived again here."""

import math

import numpy as np
import pytest

from controller.dynamics import (PI, PI0, RHO, ArmParameters, coriolis, gravity, mass_matrix,
                                 regressor)

G = 9.81


def random_states(rng, n):
    return (rng.uniform(-math.pi, math.pi, (n, 2)), rng.uniform(-5, 5, (n, 2)),
            rng.uniform(-5, 5, (n, 2)), rng.uniform(-50, 50, (n, 2)))


def test_regressor_times_pi_equals_M_ddq_plus_C_dq_plus_G_at_1000_states():
    rng = np.random.default_rng(1)
    for q, dq, _, ddq in zip(*random_states(rng, 1000)):
        lhs = regressor(q, dq, dq, ddq) @ PI
        rhs = mass_matrix(PI, q) @ ddq + coriolis(PI, q, dq) @ dq + gravity(PI, q, G)
        np.testing.assert_allclose(lhs, rhs, rtol=0, atol=1e-12 * max(1.0, np.abs(rhs).max()))


def test_regressor_is_linear_in_pi_with_separate_reference_velocity():
    # Y(q, q', v, a) pi = M a + C(q, q') v + G for any parameter vector (eq. 7).
    rng = np.random.default_rng(2)
    for q, dq, v, a in zip(*random_states(rng, 200)):
        pi = rng.uniform(0.1, 20.0, 6)
        rhs = mass_matrix(pi, q) @ a + coriolis(pi, q, dq) @ v + gravity(pi, q, G)
        np.testing.assert_allclose(regressor(q, dq, v, a) @ pi, rhs, rtol=1e-12, atol=1e-10)


def kinetic_energy(arm: ArmParameters, q, dq):
    """Link centres of mass and the tip point mass, written from the geometry (angles from the
    horizontal)."""
    q1, q2 = q
    w1, w12 = dq[0], dq[0] + dq[1]
    v1 = np.array([-arm.lc1 * math.sin(q1), arm.lc1 * math.cos(q1)]) * w1
    elbow = np.array([-arm.l1 * math.sin(q1), arm.l1 * math.cos(q1)]) * w1

    def on_link2(r):
        return elbow + np.array([-r * math.sin(q1 + q2), r * math.cos(q1 + q2)]) * w12

    v2, vtip = on_link2(arm.lc2), on_link2(arm.l2)
    return (0.5 * arm.m1 * v1 @ v1 + 0.5 * arm.I1 * w1 ** 2 + 0.5 * arm.m2 * v2 @ v2
            + 0.5 * arm.I2 * w12 ** 2 + 0.5 * arm.m_load * vtip @ vtip)


def potential_energy(arm: ArmParameters, q):
    q1, q2 = q
    h2 = arm.l1 * math.sin(q1)
    return G * (arm.m1 * arm.lc1 * math.sin(q1) + arm.m2 * (h2 + arm.lc2 * math.sin(q1 + q2))
                + arm.m_load * (h2 + arm.l2 * math.sin(q1 + q2)))


@pytest.mark.parametrize("m_load", [0.0, 2.5])
def test_mass_matrix_gives_the_kinetic_energy_of_links_and_payload(m_load):
    arm = ArmParameters(m_load=m_load)
    rng = np.random.default_rng(3)
    for q, dq, _, _ in zip(*random_states(rng, 100)):
        assert 0.5 * dq @ mass_matrix(arm.pi(), q) @ dq == pytest.approx(
            kinetic_energy(arm, q, dq), rel=1e-12)


@pytest.mark.parametrize("m_load", [0.0, 2.5])
def test_gravity_is_the_gradient_of_the_potential_energy(m_load):
    arm = ArmParameters(m_load=m_load)
    rng = np.random.default_rng(4)
    h = 1e-6
    for q in rng.uniform(-math.pi, math.pi, (50, 2)):
        grad = [(potential_energy(arm, q + h * d) - potential_energy(arm, q - h * d)) / (2 * h)
                for d in np.eye(2)]
        np.testing.assert_allclose(gravity(arm.pi(), q, G), grad, rtol=1e-7, atol=1e-7)


def test_dM_dt_minus_2C_is_skew_symmetric():
    rng = np.random.default_rng(5)
    h = 1e-6
    for q, dq, _, _ in zip(*random_states(rng, 200)):
        dM = (mass_matrix(PI, q + h * dq) - mass_matrix(PI, q - h * dq)) / (2 * h)
        N = dM - 2 * coriolis(PI, q, dq)
        np.testing.assert_allclose(N + N.T, 0.0, atol=1e-7)


def test_coriolis_term_follows_from_the_lagrangian():
    # C(q, q') q' = M' q' - 1/2 d/dq (q'^T M q')
    rng = np.random.default_rng(6)
    h = 1e-6
    for q, dq, _, _ in zip(*random_states(rng, 200)):
        dM = (mass_matrix(PI, q + h * dq) - mass_matrix(PI, q - h * dq)) / (2 * h)
        grad = np.array([(dq @ mass_matrix(PI, q + h * d) @ dq - dq @ mass_matrix(PI, q - h * d) @ dq)
                         / (2 * h) for d in np.eye(2)])
        np.testing.assert_allclose(coriolis(PI, q, dq) @ dq, dM @ dq - 0.5 * grad, atol=1e-6)


def test_pi_matches_table_III_to_the_printed_digits():
    assert np.round(PI, 2).tolist() == [8.33, 1.67, 2.5, 5.0, 5.0, 2.5]


def test_rho_is_table_V_and_pi0_is_pi_plus_rho():
    assert RHO.tolist() == [5.0, 7.29, 6.25, 0.0, 5.0, 6.25]
    np.testing.assert_array_equal(PI0, PI + RHO)
    assert np.round(PI0, 2).tolist() == [13.33, 8.96, 8.75, 5.0, 10.0, 8.75]


def test_payload_folding_preserves_mass_and_moments():
    arm = ArmParameters(m_load=3.0)
    folded = arm.folded()
    assert folded.m2 == pytest.approx(8.0)
    assert folded.m2 * folded.lc2 == pytest.approx(arm.m2 * arm.lc2 + 3.0 * arm.l2)
    # inertia about the elbow joint is additive
    assert folded.I2 + folded.m2 * folded.lc2 ** 2 == pytest.approx(
        arm.I2 + arm.m2 * arm.lc2 ** 2 + 3.0 * arm.l2 ** 2)
