"""A law that is not from the paper, as a plug-in (docs/extending.md): PD control with gravity
compensation (Takegaki & Arimoto 1981; Spong, Hutchinson & Vidyasagar, "Robot Modeling and
Control", sec. on PD control with gravity compensation):

    tau = G(q) - Kp e - Kd e',    e = q - qd.

It lives under tests/ and reaches the package only through the entry-point group
``twolink.laws``, as a user's own law would.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from controller.dynamics import PI, gravity
from controller.laws.base import SIGNAL_NAMES, ControlLaw
from controller.schema import PositivePair, Section, Six, validated


class PDGravityConfig(Section):
    """`[controller] law = "pd_gravity"`."""

    law: Literal["pd_gravity"] = "pd_gravity"
    Kp: PositivePair = [400.0, 400.0]   # N m / rad
    Kd: PositivePair = [40.0, 40.0]     # N m s / rad
    pi: Six | None = None               # the arm's parameters for G(q); default Table III's


class PDGravityLaw(ControlLaw):
    Config = PDGravityConfig

    def __init__(self, trajectory, period, config=None, *, g=9.81, **params):
        self.config = config if config is not None else validated(PDGravityConfig, params, "PDGravityLaw")
        self.trajectory, self.period, self.g = trajectory, period, g
        self._pi = PI if self.config.pi is None else np.array(self.config.pi)
        self._index = {name: i for i, name in enumerate(SIGNAL_NAMES)}
        self.reset()

    @property
    def n_states(self) -> int:
        return 0

    def initial_state(self):
        return np.zeros(0)

    def reset(self):
        self._sig = [float("nan")] * len(SIGNAL_NAMES)

    def continuous(self, t, q, dq, x=None):
        qd, dqd, _ = self.trajectory.at(t)
        e = np.subtract(q, qd)
        de = np.subtract(dq, dqd)
        tau = gravity(self._pi, q, self.g) - np.multiply(self.config.Kp, e) - np.multiply(self.config.Kd, de)
        return (float(tau[0]), float(tau[1])), np.zeros(0)

    def step(self, t, q1, q2, dq1, dq2):
        tau, _ = self.continuous(t, (q1, q2), (dq1, dq2))
        qd = self.trajectory.at(t)[0]
        for name, value in (("qd1", qd[0]), ("qd2", qd[1]), ("e1", q1 - qd[0]), ("e2", q2 - qd[1])):
            self._sig[self._index[name]] = value
        return tau

    def signals(self):
        return tuple(self._sig)
