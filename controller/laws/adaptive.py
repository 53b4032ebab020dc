"""The proposed law with fixed gains (eq. 8, 13, 14; docs/paper.md §5):

    tau = Y (pi0 + u_p) - f_hat + d_hat + u_d - K sigma,
    z_i = alpha * integral(sigma_i dt),
    f_hat_i = beta^2 alpha arctan(z_i) / (z_i^2 + 1)    (eq. 13; "eq21": beta^2 alpha^2, docs/paper.md §A3)
    d_hat_i = lambda / (z_i^2 + 1),
    omega_hat' = b1 ||sigma||, omega_hat(0) = 0,
    u_d = -omega_hat sigma / max(||sigma||, eps_d),     u_p as u of the robust law (eq. 14).

Discretisation. The law's states x = (integral sigma1, integral sigma2, omega_hat) are sampled
with the control period T: step k at t_k = k T computes the torque from x_k and the measured
(q, q') at t_k, the master holds it over [t_k, t_k + T), and x advances by the forward-Euler
(left-rectangle) rule x_{k+1} = x_k + T dx/dt(t_k, q_k, q'_k, x_k), with dx/dt =
(sigma1, sigma2, b1 ||sigma||) from `continuous()`. So the torque at t_k never depends on
measurements after t_k, and omega_hat never decreases for b1 >= 0. `continuous()` is the exact
continuous-time law (torque and dx/dt) for integrating plant and law together with solve_ivp.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field

from controller.schema import NonNegative, Real

from . import _kernels as k
from ._common import AdaptiveTerms, AdaptiveTermsConfig
from .base import CompiledStep


class AdaptiveConfig(AdaptiveTermsConfig):
    """`[controller] law = "adaptive"`: the fixed gains are required (Figs. 6-11, 16-17)."""

    law: Literal["adaptive"] = "adaptive"
    alpha: NonNegative
    beta: Real
    lam: Real = Field(alias="lambda")
    b1: NonNegative


class AdaptiveLaw(AdaptiveTerms):
    Config = AdaptiveConfig

    def __init__(self, trajectory, period, config=None, **kw):
        super().__init__(trajectory, period, config, **kw)
        c = self.config
        self.gains = (c.alpha, c.beta, c.lam, c.b1)

    def reset(self) -> None:
        self._x = self.initial_state()
        self._sig[:] = float("nan")

    def continuous(self, t, q, dq, x):
        return self._core(t, q, dq, x, self.gains)

    def step(self, t, q1, q2, dq1, dq2):
        if self._packed:
            tau1, tau2, _, _ = self.step_errors(t, q1, q2, dq1, dq2)
            return tau1, tau2
        (qd1, qd2), (dqd1, dqd2), (ddqd1, ddqd2) = self.trajectory.at(t)
        alpha, beta, lam, b1 = self.gains
        return k.adaptive_step(q1, q2, dq1, dq2, qd1, qd2, dqd1, dqd2, ddqd1, ddqd2,
                               alpha, beta, lam, b1, self._p, self._x, self._sig)

    def compiled_step(self):
        if not self._packed:
            return None
        return CompiledStep("adaptive", self._p, self._sig, x=self._x, gains=np.array(self.gains, dtype=float))

    def step_errors(self, t, q1, q2, dq1, dq2):
        if self._packed:
            alpha, beta, lam, b1 = self.gains
            return k.adaptive_step_packed(t, q1, q2, dq1, dq2, alpha, beta, lam, b1,
                                          self._p, self._x, self._sig)
        return super().step_errors(t, q1, q2, dq1, dq2)
