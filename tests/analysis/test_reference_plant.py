"""The continuous-time reference's plant (docs/paper.md §1) against conservation laws and the
brief's friction/disturbance formulas written again here."""

import math

import numpy as np
import pytest

from controller.analysis.plant import PlantModel
from controller.analysis.reference import simulate_reference

TIGHT = dict(method="DOP853", rtol=1e-11, atol=1e-12)


def _energy_by_hand(frame, m1=10.0, m2=5.0, l1=1.0, lc1=0.5, lc2=0.5, I1=10 / 12, I2=5 / 12, g=9.81):
    """Kinetic + potential energy of the two bodies from their centre-of-mass velocities
    (not from M(q)): angles from the horizontal, so heights are l sin q."""
    q1, q2, w1, w2 = (frame[c].to_numpy() for c in ("q1", "q2", "dq1", "dq2"))
    v1_sq = (lc1 * w1) ** 2
    # centre of mass of link 2: x = l1 c1 + lc2 c12, y = l1 s1 + lc2 s12
    vx = -l1 * np.sin(q1) * w1 - lc2 * np.sin(q1 + q2) * (w1 + w2)
    vy = l1 * np.cos(q1) * w1 + lc2 * np.cos(q1 + q2) * (w1 + w2)
    kinetic = 0.5 * m1 * v1_sq + 0.5 * I1 * w1 ** 2 + 0.5 * m2 * (vx ** 2 + vy ** 2) + 0.5 * I2 * (w1 + w2) ** 2
    potential = m1 * g * lc1 * np.sin(q1) + m2 * g * (l1 * np.sin(q1) + lc2 * np.sin(q1 + q2))
    return kinetic + potential


def test_energy_of_the_passive_arm_is_conserved():
    plant = PlantModel.from_parameters({"q1_start": 0.4, "q2_start": -0.2, "dq2_start": 1.5})
    frame = simulate_reference(plant, None, 1.0, **TIGHT)
    energy = _energy_by_hand(frame)
    assert np.ptp(energy) < 1e-8 * abs(energy[0])
    # the arm really moved: it swings down through a large angle under gravity
    assert np.ptp(frame["q1"]) > 1.0


def test_angular_momentum_about_the_base_is_conserved_without_gravity():
    """With g = 0, q1 is a cyclic coordinate: p1 = dL/d(dq1) is constant. p1 written from
    the bodies: I1 w1 + m1 lc1^2 w1 + I2 (w1 + w2) + m2 (r x v) of link 2's centre."""
    plant = PlantModel.from_parameters({"g": 0.0, "dq1_start": 2.0, "dq2_start": -3.0})
    frame = simulate_reference(plant, None, 1.0, **TIGHT)
    q1, q2, w1, w2 = (frame[c].to_numpy() for c in ("q1", "q2", "dq1", "dq2"))
    x = np.cos(q1) + 0.5 * np.cos(q1 + q2)
    y = np.sin(q1) + 0.5 * np.sin(q1 + q2)
    vx = -np.sin(q1) * w1 - 0.5 * np.sin(q1 + q2) * (w1 + w2)
    vy = np.cos(q1) * w1 + 0.5 * np.cos(q1 + q2) * (w1 + w2)
    p1 = (10 / 12) * w1 + 10 * 0.25 * w1 + (5 / 12) * (w1 + w2) + 5 * (x * vy - y * vx)
    assert np.ptp(p1) < 1e-9 * abs(p1[0])
    assert np.ptp(q2) > 1.0


def test_viscous_friction_dissipates_exactly_the_energy_it_takes():
    """dE/dt = -dq . f(dq): E(t) - E(0) equals minus the integral of fv dq^2."""
    plant = PlantModel.from_parameters({"fv1": 2.0, "fv2": 1.0, "q1_start": 0.5})
    frame = simulate_reference(plant, None, 1.0, t_eval=np.linspace(0, 1, 10_001), **TIGHT)
    energy = _energy_by_hand(frame)
    power = 2.0 * frame["dq1"] ** 2 + 1.0 * frame["dq2"] ** 2
    dissipated = np.concatenate(([0.0], np.cumsum(0.5 * (power[1:].to_numpy() + power[:-1].to_numpy())
                                                  * np.diff(frame["t"].to_numpy()))))
    assert energy[-1] < energy[0] - 1.0
    np.testing.assert_allclose(energy - energy[0], -dissipated, atol=1e-5 * abs(energy[0]))


def test_friction_and_disturbance_follow_the_brief_formulas():
    plant = PlantModel.from_parameters({"fv1": 0.5, "fc1": 2.0, "fs1": 3.0, "v_s": 0.1, "v_t": 0.01,
                                        "d_c2": 10.0, "d_a2": 10.0, "d_w2": 10.0, "d_b2": 10.0, "d_v2": 15.0})
    v = 0.07
    f1 = 0.5 * v + (2.0 + (3.0 - 2.0) * math.exp(-(v / 0.1) ** 2)) * math.tanh(v / 0.01)
    assert plant.friction([v, 0.3]) == pytest.approx([f1, 0.0], rel=1e-14)
    t = 0.37
    d2 = 10 + 10 * math.sin(10 * t) + 10 * math.sin(15 * t)
    assert plant.disturbance(t) == pytest.approx([0.0, d2], rel=1e-14)
