"""What the three laws share: their common configuration keys, checking them and packing them
for the kernels."""

from __future__ import annotations

import math
from typing import Any, ClassVar, Literal

import numpy as np
from pydantic import TypeAdapter, ValidationError, field_validator

from controller.dynamics import PI0, RHO
from controller.schema import (NonNegativeSix, Positive, PositivePair, PositiveSix, Section, Six,
                               dotted, validated)
from controller.trajectories import Trajectory
from controller.signals import LawSignals

from . import _kernels as k
from .base import SIGNAL_NAMES, ControlLaw

_ONE_POSITIVE = TypeAdapter(Positive)
_SIX_POSITIVE = TypeAdapter(PositiveSix)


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


class KernelConfig(Section):
    """The keys of docs/paper.md §3-§4 that every law of the paper has, with their defaults."""

    law: str
    Lambda: PositivePair = [30.0, 30.0]    # docs/paper.md §A6
    K: PositivePair = [60.0, 60.0]
    form: Literal["norm", "elementwise"] = "norm"
    eps_p: Any = 0.01                      # > 0; six of them in the element-wise form (§A5)
    pi0: Six | None = None                 # default controller.dynamics.PI0 (§A2)
    rho: NonNegativeSix | None = None      # default controller.dynamics.RHO

    @field_validator("eps_p", mode="before")
    @classmethod
    def _eps_p(cls, value, info):
        if isinstance(value, np.ndarray):
            value = value.tolist()
        adapter = _ONE_POSITIVE
        if isinstance(value, (list, tuple)):
            if info.data.get("form", "norm") == "norm":
                raise ValueError("one number in the norm form (six only with form = \"elementwise\")")
            adapter, value = _SIX_POSITIVE, list(value)
        try:
            return adapter.validate_python(value)
        except ValidationError as exc:
            error = exc.errors()[0]
            where = f"item {dotted(error['loc'])}: " if error["loc"] else ""
            raise ValueError(where + error["msg"]) from None  # the caller adds "(got ...)"


class KernelLaw(ControlLaw):
    """Checks and packs the parameters of docs/paper.md §3-§4 common to every law.

    A law is made from its configuration (`Config`, whose fields and defaults are the law's
    keys of a scenario's [controller] table), given whole as `config` or field by field as
    keyword arguments: ``RobustLaw(trajectory, 1e-4, eps_p=0.02)``. `g` is the gravity of the
    regressor (the plant's, m/s^2).
    """

    Config: ClassVar[type[KernelConfig]]

    def __init__(self, trajectory: Trajectory, period: float, config: KernelConfig | None = None,
                 *, g: float = 9.81, **params):
        if config is None:
            config = validated(self.Config, params, type(self).__name__)
        elif params:
            raise TypeError(f"{type(self).__name__}: give a config or keyword parameters, not both")
        elif not isinstance(config, self.Config):
            raise TypeError(f"{type(self).__name__}: config must be a {self.Config.__name__}, got {config!r}")
        k.recompile_if_the_table_changed()
        if not callable(getattr(trajectory, "at", None)):
            raise ValueError(f"trajectory must offer at(t), got {trajectory!r}")
        self.config = config
        self.trajectory = trajectory
        self.period = positive("period", period)
        c = config
        self.form = c.form
        p = np.zeros(k.P_SIZE)
        p[k.P_LAMBDA:k.P_LAMBDA + 2] = c.Lambda
        p[k.P_K:k.P_K + 2] = c.K
        p[k.P_PI0:k.P_PI0 + 6] = PI0 if c.pi0 is None else c.pi0
        rho = RHO if c.rho is None else np.array(c.rho)
        p[k.P_RHO:k.P_RHO + 6] = rho
        p[k.P_RHO_NORM] = float(np.linalg.norm(rho))
        p[k.P_EPS_P:k.P_EPS_P + 6] = c.eps_p
        p[k.P_EPS_D] = 0.01
        p[k.P_G] = finite("g", g)
        p[k.P_PERIOD] = self.period
        p[k.P_ELEMENTWISE] = 1.0 if c.form == "elementwise" else 0.0
        # A trajectory with a packed form is evaluated inside the kernels (k.*_step_packed).
        packer = getattr(trajectory, "packed", None)
        packed = k.pack_trajectory(packer() if callable(packer) else None)
        self._packed = packed[0] != 0.0
        self._p = np.concatenate((p, packed))
        self._sig = np.full(len(SIGNAL_NAMES), np.nan)
        self._scratch = np.full(len(SIGNAL_NAMES), np.nan)  # continuous() leaves signals() alone

    def signals(self) -> LawSignals:
        return LawSignals(self._sig.tolist())

    def _desired(self, t: float):
        (qd1, qd2), (dqd1, dqd2), (ddqd1, ddqd2) = self.trajectory.at(t)
        return qd1, qd2, dqd1, dqd2, ddqd1, ddqd2


class AdaptiveTermsConfig(KernelConfig):
    """Adds the keys of docs/paper.md §5 that the fixed-gain and the fuzzy law share."""

    eps_d: Positive = 0.01
    friction_gain: Literal["eq13", "eq21"] = "eq13"   # docs/paper.md §A3


class AdaptiveTerms(KernelLaw):
    """Adds the parameters of docs/paper.md §5 and the state (integral of sigma, omega_hat)."""

    Config: ClassVar[type[AdaptiveTermsConfig]]

    def __init__(self, trajectory, period, config=None, **kw):
        super().__init__(trajectory, period, config, **kw)
        self.friction_gain = self.config.friction_gain
        self._p[k.P_EPS_D] = self.config.eps_d
        self._p[k.P_GAIN_SQUARED] = 1.0 if self.friction_gain == "eq21" else 0.0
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
