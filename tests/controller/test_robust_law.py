"""Spong's robust law (eq. 36, 37; docs/paper.md §4)."""

import numpy as np
import pytest

from controller.dynamics import RHO
from controller.laws import RobustLaw
from controller.laws import _common as k
from controller.laws.base import SIGNAL_NAMES
from controller.trajectory import CosineTrajectory

from law_formulas import near_trajectory, robust_torque

TRAJ = CosineTrajectory()
RHO_NORM = np.linalg.norm(RHO)


def u_of(law, w):
    return np.array(k.robust_term(*map(float, w), law._p))


def test_norm_form_outside_the_layer_has_norm_rho_and_opposes_Yt_sigma():
    law = RobustLaw(TRAJ, 1e-4, eps_p=0.01)
    rng = np.random.default_rng(1)
    for _ in range(500):
        w = rng.normal(0, 1, 6) * 10.0 ** rng.uniform(-1.9, 3)  # ||w|| > eps_p
        assert np.linalg.norm(w) > 0.01
        u = u_of(law, w)
        assert np.linalg.norm(u) == pytest.approx(RHO_NORM, rel=1e-12)
        np.testing.assert_allclose(u / np.linalg.norm(u), -w / np.linalg.norm(w), atol=1e-12)


def test_norm_form_is_linear_inside_the_layer():
    law = RobustLaw(TRAJ, 1e-4, eps_p=0.05)
    w = np.array([0.01, -0.02, 0.0, 0.005, 0.005, 0.01])
    np.testing.assert_allclose(u_of(law, w), -RHO_NORM * w / 0.05, rtol=1e-14)


def test_element_wise_form_saturates_each_entry_outside_its_layer():
    eps = np.array([0.1, 0.2, 0.3, 0.4, 0.5, 0.6])
    law = RobustLaw(TRAJ, 1e-4, eps_p=eps, form="elementwise")
    w = np.array([1.0, -0.1, 0.31, -0.2, -7.0, 0.3])
    expected = [-RHO[0], RHO[1] * 0.1 / 0.2, -RHO[2], 0.0, RHO[4], -RHO[5] * 0.3 / 0.6]
    np.testing.assert_allclose(u_of(law, w), expected, rtol=1e-14)


@pytest.mark.parametrize("form", ["norm", "elementwise"])
def test_robust_term_is_continuous_across_the_boundary(form):
    eps = 0.01
    law = RobustLaw(TRAJ, 1e-4, eps_p=eps, form=form)
    rng = np.random.default_rng(2)
    for _ in range(100):
        d = rng.normal(0, 1, 6)
        if form == "norm":
            d /= np.linalg.norm(d)
        else:
            d = np.full(6, 1.0) * np.sign(d)
        inside, outside = u_of(law, d * eps * (1 - 1e-9)), u_of(law, d * eps * (1 + 1e-9))
        np.testing.assert_allclose(inside, outside, atol=1e-7 * RHO_NORM)


@pytest.mark.parametrize("form", ["norm", "elementwise"])
def test_torque_equals_the_formula_of_eq_36(form):
    law = RobustLaw(TRAJ, 1e-4, Lambda=(20, 30), K=(50, 60), eps_p=0.02, form=form)
    rng = np.random.default_rng(3)
    for scale in (1e-4, 1e-2, 1.0):  # inside and outside the boundary layer
        for _ in range(100):
            t, q, dq = near_trajectory(rng, TRAJ, scale)
            tau = law.step(t, *q, *dq)
            expected = robust_torque(TRAJ, t, q, dq, (20, 30), (50, 60), 0.02, form)
            np.testing.assert_allclose(tau, expected, rtol=1e-12, atol=1e-9)
            assert law.continuous(t, q, dq, np.zeros(0))[0] == tau


def test_signals_report_desired_angles_and_errors_and_nan_otherwise():
    law = RobustLaw(TRAJ, 1e-4)
    law.step(0.5, 0.1, 0.2, 0.0, 0.0)
    sig = law.signals()
    qd = TRAJ.at(0.5)[0]
    assert (sig["qd1"], sig["qd2"]) == qd
    assert (sig["e1"], sig["e2"]) == pytest.approx((0.1 - qd[0], 0.2 - qd[1]))
    assert all(np.isnan(sig[n]) for n in SIGNAL_NAMES if n not in ("qd1", "qd2", "e1", "e2"))
    assert law.n_states == 0 and law.initial_state().shape == (0,)


@pytest.mark.parametrize("kwargs, name", [({"form": "max"}, "form"), ({"period": 0.0}, "period"),
                                          ({"K": (60, -1)}, "K"), ({"eps_p": 0}, "eps_p"),
                                          ({"rho": [1, 2, 3]}, "rho")])
def test_bad_parameters_are_refused_naming_the_parameter(kwargs, name):
    args = {"trajectory": TRAJ, "period": 1e-4, **kwargs}
    with pytest.raises(ValueError, match=name):
        RobustLaw(**args)
