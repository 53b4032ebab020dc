"""The proposed law with fixed gains (eq. 8, 13, 14; reading.md §5):

    tau = Y (pi0 + u_p) - f_hat + d_hat + u_d - K sigma,
    z_i = alpha * integral(sigma_i dt),
    f_hat_i = beta^2 alpha arctan(z_i) / (z_i^2 + 1)    (eq. 13; "eq21": beta^2 alpha^2, §A3)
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

from controller.dynamics import PI0, RHO

from . import _kernels as k
from ._common import AdaptiveTerms, finite, non_negative


class AdaptiveLaw(AdaptiveTerms):
    def __init__(self, trajectory, period, alpha, beta, lam, b1, Lambda=(30.0, 30.0),
                 K=(60.0, 60.0), pi0=PI0, rho=RHO, eps_p=0.01, eps_d=0.01,
                 form: str = "norm", friction_gain: str = "eq13", g: float = 9.81):
        super().__init__(trajectory, period, Lambda=Lambda, K=K, pi0=pi0, rho=rho,
                         eps_p=eps_p, eps_d=eps_d, form=form, friction_gain=friction_gain, g=g)
        self.gains = (finite("alpha", alpha), finite("beta", beta), finite("lam", lam),
                      non_negative("b1", b1))

    def reset(self) -> None:
        self._x = self.initial_state()
        self._sig[:] = float("nan")

    def continuous(self, t, q, dq, x):
        return self._core(t, q, dq, x, self.gains)

    def step(self, t, q1, q2, dq1, dq2):
        if self._cosine:
            tau1, tau2, _, _ = self.step_errors(t, q1, q2, dq1, dq2)
            return tau1, tau2
        (qd1, qd2), (dqd1, dqd2), (ddqd1, ddqd2) = self.trajectory.at(t)
        alpha, beta, lam, b1 = self.gains
        return k.adaptive_step(q1, q2, dq1, dq2, qd1, qd2, dqd1, dqd2, ddqd1, ddqd2,
                               alpha, beta, lam, b1, self._p, self._x, self._sig)

    def step_errors(self, t, q1, q2, dq1, dq2):
        if self._cosine:
            alpha, beta, lam, b1 = self.gains
            return k.adaptive_step_cosine(t, q1, q2, dq1, dq2, alpha, beta, lam, b1,
                                          self._p, self._x, self._sig)
        return super().step_errors(t, q1, q2, dq1, dq2)
