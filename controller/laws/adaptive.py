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

from typing import ClassVar, Literal

from pydantic import Field

from controller.compiling import compiled
from controller.schema import NonNegative, Real

from ._common import P_END, AdaptiveTerms, AdaptiveTermsConfig, adaptive_step

P_ALPHA = P_END  # the fixed gains: alpha, beta, lambda, b1


@compiled
def kernel(k, t, q1, q2, dq1, dq2, qd1, qd2, dqd1, dqd2, ddqd1, ddqd2, p, state, sig):
    """One control period with the fixed gains."""
    return adaptive_step(q1, q2, dq1, dq2, qd1, qd2, dqd1, dqd2, ddqd1, ddqd2, p[P_ALPHA],
                         p[P_ALPHA + 1], p[P_ALPHA + 2], p[P_ALPHA + 3], p, state, sig)


class AdaptiveConfig(AdaptiveTermsConfig):
    """`[controller] law = "adaptive"`: the fixed gains are required (Figs. 6-11, 16-17)."""

    law: Literal["adaptive"] = "adaptive"
    alpha: NonNegative
    beta: Real
    lam: Real = Field(alias="lambda")
    b1: NonNegative


class AdaptiveLaw(AdaptiveTerms):
    Config = AdaptiveConfig
    kernel: ClassVar = staticmethod(kernel)

    @property
    def gains(self) -> tuple[float, float, float, float]:
        c = self.config
        return (c.alpha, c.beta, c.lam, c.b1)

    def numbers(self):
        return list(self.gains)

    def continuous(self, t, q, dq, x):
        return self._continuous(t, q, dq, x, self.gains)
