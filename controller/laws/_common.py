"""What the three laws share: checking their parameters and packing them for the kernels."""

from __future__ import annotations

import math

import numpy as np

from controller.dynamics import PI0, RHO
from controller.signals import LawSignals
from controller.trajectory import CosineTrajectory, Trajectory

from . import _kernels as k
from .base import SIGNAL_NAMES, ControlLaw

FORMS = ("norm", "elementwise")
FRICTION_GAINS = ("eq13", "eq21")


def finite(name: str, value) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(v):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return v


def positive(name: str, value) -> float:
    v = finite(name, value)
    if v <= 0.0:
        raise ValueError(f"{name} must be > 0, got {value!r}")
    return v


def vector(name: str, value, n: int, check=finite) -> np.ndarray:
    try:
        items = [float(v) for v in np.broadcast_to(np.asarray(value, dtype=float), (n,))]
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be {n} numbers (or one), got {value!r}") from None
    return np.array([check(f"{name}[{i}]", v) for i, v in enumerate(items)])


def non_negative(name: str, value) -> float:
    v = finite(name, value)
    if v < 0.0:
        raise ValueError(f"{name} must be >= 0, got {value!r}")
    return v


class KernelLaw(ControlLaw):
    """Checks and packs the parameters of reading.md §3-§4 common to every law."""

    def __init__(self, trajectory: Trajectory, period: float, *, Lambda=(30.0, 30.0),
                 K=(60.0, 60.0), pi0=PI0, rho=RHO, eps_p=0.01, form: str = "norm",
                 g: float = 9.81):
        k.recompile_if_the_table_changed()
        if not callable(getattr(trajectory, "at", None)):
            raise ValueError(f"trajectory must offer at(t), got {trajectory!r}")
        if form not in FORMS:
            raise ValueError(f"form must be one of {FORMS}, got {form!r}")
        self.trajectory = trajectory
        self.period = positive("period", period)
        self.form = form
        p = np.zeros(k.P_SIZE)
        p[k.P_LAMBDA:k.P_LAMBDA + 2] = vector("Lambda", Lambda, 2, positive)
        p[k.P_K:k.P_K + 2] = vector("K", K, 2, positive)
        p[k.P_PI0:k.P_PI0 + 6] = vector("pi0", pi0, 6)
        rho = vector("rho", rho, 6, non_negative)
        p[k.P_RHO:k.P_RHO + 6] = rho
        p[k.P_RHO_NORM] = float(np.linalg.norm(rho))
        if form == "norm":
            p[k.P_EPS_P:k.P_EPS_P + 6] = positive("eps_p", eps_p)
        else:
            p[k.P_EPS_P:k.P_EPS_P + 6] = vector("eps_p", eps_p, 6, positive)
        p[k.P_EPS_D] = 0.01
        p[k.P_G] = finite("g", g)
        p[k.P_PERIOD] = self.period
        p[k.P_ELEMENTWISE] = 1.0 if form == "elementwise" else 0.0
        # A CosineTrajectory (frozen) is evaluated inside the kernels (k.*_step_cosine).
        self._cosine = type(trajectory) is CosineTrajectory
        if self._cosine:
            p[k.P_COSINE:k.P_COSINE + 6] = (*trajectory.amplitude, *trajectory.frequency,
                                            *trajectory.offset)
        self._p = p
        self._sig = np.full(len(SIGNAL_NAMES), np.nan)
        self._scratch = np.full(len(SIGNAL_NAMES), np.nan)  # continuous() leaves signals() alone

    def signals(self) -> LawSignals:
        return LawSignals(self._sig.tolist())

    def _desired(self, t: float):
        (qd1, qd2), (dqd1, dqd2), (ddqd1, ddqd2) = self.trajectory.at(t)
        return qd1, qd2, dqd1, dqd2, ddqd1, ddqd2


class AdaptiveTerms(KernelLaw):
    """Adds the parameters of reading.md §5 and the state (integral of sigma, omega_hat)."""

    def __init__(self, trajectory, period, *, eps_d=0.01, friction_gain: str = "eq13", **kw):
        super().__init__(trajectory, period, **kw)
        if friction_gain not in FRICTION_GAINS:
            raise ValueError(f"friction_gain must be one of {FRICTION_GAINS}, got {friction_gain!r}")
        self.friction_gain = friction_gain
        self._p[k.P_EPS_D] = positive("eps_d", eps_d)
        self._p[k.P_GAIN_SQUARED] = 1.0 if friction_gain == "eq21" else 0.0
        self._x = self.initial_state()

    @property
    def n_states(self) -> int:
        return 3

    def initial_state(self) -> np.ndarray:
        """[integral sigma1, integral sigma2, omega_hat] at t = 0: all zero (eq. 13)."""
        return np.zeros(3)

    @property
    def state(self) -> np.ndarray:
        """A copy of the sampled state x_k the next step starts from."""
        return self._x.copy()

    def _core(self, t, q, dq, x, gains):
        qd = self._desired(t)
        tau1, tau2, d0, d1, d2 = k.adaptive_core(
            float(q[0]), float(q[1]), float(dq[0]), float(dq[1]), *qd,
            float(x[0]), float(x[1]), float(x[2]), *gains, self._p, self._scratch)
        return (tau1, tau2), np.array([d0, d1, d2])
