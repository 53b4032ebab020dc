"""Spong's robust law (1992), the baseline of the paper (eq. 36, 37; docs/paper.md §4):

    tau = Y(q, q', qr', qr'') (pi0 + u) - K sigma,
    u = -||rho|| Y^T sigma / max(||Y^T sigma||, eps_p)                    (norm form, default)
    u_i = -rho_i sgn((Y^T sigma)_i) outside |(Y^T sigma)_i| <= eps_p,i,
          -rho_i (Y^T sigma)_i / eps_p,i inside                        (element-wise form)

A static law: no states of its own, so the sampled and the continuous law are the same function.
"""

from __future__ import annotations

from typing import ClassVar, Literal

import numpy as np

from controller.compiling import compiled

from ._common import P_K, S_E1, S_E2, S_QD1, S_QD2, KernelConfig, KernelLaw, robust_part


@compiled
def kernel(k, t, q1, q2, dq1, dq2, qd1, qd2, dqd1, dqd2, ddqd1, ddqd2, p, state, sig):
    """tau = Y (pi0 + u) - K sigma (eq. 36)."""
    yth1, yth2, s1, s2, e1, e2 = robust_part(q1, q2, dq1, dq2, qd1, qd2, dqd1, dqd2,
                                             ddqd1, ddqd2, p)
    sig[S_QD1] = qd1
    sig[S_QD2] = qd2
    sig[S_E1] = e1
    sig[S_E2] = e2
    return yth1 - p[P_K] * s1, yth2 - p[P_K + 1] * s2


class RobustConfig(KernelConfig):
    """`[controller] law = "robust"`: the keys common to every law, nothing more."""

    law: Literal["robust"] = "robust"


class RobustLaw(KernelLaw):
    Config = RobustConfig
    kernel: ClassVar = staticmethod(kernel)

    def continuous(self, t, q, dq, x=None):
        tau = kernel(0, t, float(q[0]), float(q[1]), float(dq[0]), float(dq[1]),
                     *self._desired(t), self._pt, [], self._scratch)
        return tau, np.zeros(0)
