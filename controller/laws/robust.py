"""Spong's robust law (1992), the baseline of the paper (eq. 36, 37; docs/paper.md §4):

    tau = Y(q, q', qr', qr'') (pi0 + u) - K sigma,
    u = -||rho|| Y^T sigma / max(||Y^T sigma||, eps_p)                    (norm form, default)
    u_i = -rho_i sgn((Y^T sigma)_i) outside |(Y^T sigma)_i| <= eps_p,i,
          -rho_i (Y^T sigma)_i / eps_p,i inside                        (element-wise form)

A static law: no states of its own, so the sampled and the continuous law are the same function.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from . import _kernels as k
from ._common import KernelConfig, KernelLaw
from .base import CompiledStep


class RobustConfig(KernelConfig):
    """`[controller] law = "robust"`: the keys common to every law, nothing more."""

    law: Literal["robust"] = "robust"


class RobustLaw(KernelLaw):
    Config = RobustConfig

    @property
    def n_states(self) -> int:
        return 0

    def initial_state(self) -> np.ndarray:
        return np.zeros(0)

    def reset(self) -> None:
        self._sig[:] = np.nan

    def continuous(self, t, q, dq, x=None):
        tau = k.robust_step(float(q[0]), float(q[1]), float(dq[0]), float(dq[1]),
                            *self._desired(t), self._p, self._scratch)
        return tau, np.zeros(0)

    def step(self, t, q1, q2, dq1, dq2):
        if self._packed:
            tau1, tau2, _, _ = k.robust_step_packed(t, q1, q2, dq1, dq2, self._p, self._sig)
            return tau1, tau2
        (qd1, qd2), (dqd1, dqd2), (ddqd1, ddqd2) = self.trajectory.at(t)
        return k.robust_step(q1, q2, dq1, dq2, qd1, qd2, dqd1, dqd2, ddqd1, ddqd2,
                             self._p, self._sig)

    def compiled_step(self):
        return CompiledStep("robust", self._p, self._sig) if self._packed else None

    def step_errors(self, t, q1, q2, dq1, dq2):
        if self._packed:
            return k.robust_step_packed(t, q1, q2, dq1, dq2, self._p, self._sig)
        return super().step_errors(t, q1, q2, dq1, dq2)
