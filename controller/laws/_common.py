"""What the three laws share: their common configuration keys, checking them and laying them
out for the laws' steps, and the arithmetic of eq. 4-5 and 36-37 (the robust part) and eq. 8,
13-14 (the adaptive terms), written once.

The arithmetic is plain-float code marked `@compiled` (controller.compiling): Python runs it as
written, the compiled master compiles it into its loop. On vectors of length 2 and 6 a NumPy
operation costs about a microsecond, more than the arithmetic itself, so every quantity is a
scalar. A law's numbers travel in one sequence `p`, laid out by name (LAYOUT below); its state
(integral sigma1, integral sigma2, omega_hat, then the gains in use) in `state`; the signals
it computes in `sig`, by the names of the table of controller/signals.py.
"""

from __future__ import annotations

import math
from typing import Any, ClassVar, Literal

import numpy as np
from pydantic import TypeAdapter, ValidationError, field_validator

from controller.compiling import compiled
from controller.dynamics import PI0, RHO, regressor_entries
from controller.schema import (NonNegativeSix, Positive, PositivePair, PositiveSix, Section, Six,
                               dotted, validated)
from controller.signals import TABLE, LawSignals
from controller.trajectories import Trajectory

from .base import SIGNAL_NAMES, CompiledStep, ControlLaw

_ONE_POSITIVE = TypeAdapter(Positive)
_SIX_POSITIVE = TypeAdapter(PositiveSix)

# The law's numbers in p: (name, how many), in order. The adaptive laws' gains (alpha, beta,
# lambda, b1) follow: the fixed ones, or the fuzzy law's schedule (its period in steps, then
# the scheduler's numbers, controller.fuzzy.fast.LAYOUT).
LAYOUT: tuple[tuple[str, int], ...] = (
    ("Lambda", 2), ("K", 2), ("pi0", 6), ("rho", 6), ("rho_norm", 1), ("eps_p", 6),
    ("eps_d", 1), ("g", 1), ("period", 1),
    ("elementwise", 1),     # 1.0: element-wise robust term, 0.0: norm form (eq. 37)
    ("gain_squared", 1),    # 1.0: friction gain beta^2 alpha^2 (eq. 21), 0.0: beta^2 alpha (eq. 13)
)


def offsets(layout) -> dict[str, int]:
    """Where each name of a layout starts, and "end": its length."""
    at, out = 0, {}
    for name, n in layout:
        out[name] = at
        at += n
    out["end"] = at
    return out


# Module-level constants, which the compiled code freezes in.
_P = offsets(LAYOUT)
P_LAMBDA, P_K, P_PI0, P_RHO, P_RHO_NORM = _P["Lambda"], _P["K"], _P["pi0"], _P["rho"], _P["rho_norm"]
P_EPS_P, P_EPS_D, P_G, P_PERIOD = _P["eps_p"], _P["eps_d"], _P["g"], _P["period"]
P_ELEMENTWISE, P_GAIN_SQUARED = _P["elementwise"], _P["gain_squared"]
P_END = _P["end"]            # where a law's own numbers begin

# state: x = (integral sigma1, integral sigma2, omega_hat), then the gains in use
X0, X1, OMEGA_HAT, GAINS = 0, 1, 2, 3
STATE_SIZE = 7

_S = TABLE.law_index
S_QD1, S_QD2, S_E1, S_E2 = _S["qd1"], _S["qd2"], _S["e1"], _S["e2"]
S_ALPHA, S_BETA, S_LAMBDA, S_B1 = _S["alpha"], _S["beta"], _S["lambda"], _S["b1"]
S_OMEGA_HAT = _S["omega_hat"]
S_F_HAT1, S_F_HAT2, S_D_HAT1, S_D_HAT2 = _S["f_hat1"], _S["f_hat2"], _S["d_hat1"], _S["d_hat2"]


@compiled
def robust_part(q1, q2, dq1, dq2, qd1, qd2, dqd1, dqd2, ddqd1, ddqd2, p):
    """Y (pi0 + u) and sigma (eq. 4, 5, 36, 37), with u of docs/paper.md §4 in the chosen form.

    Returns (Y(pi0 + u)_1, Y(pi0 + u)_2, sigma1, sigma2, e1, e2).
    """
    e1 = q1 - qd1
    e2 = q2 - qd2
    de1 = dq1 - dqd1
    de2 = dq2 - dqd2
    l1 = p[P_LAMBDA]
    l2 = p[P_LAMBDA + 1]
    v1 = dqd1 - l1 * e1          # qr'
    v2 = dqd2 - l2 * e2
    a1 = ddqd1 - l1 * de1        # qr''
    a2 = ddqd2 - l2 * de2
    s1 = dq1 - v1                # sigma = e' + Lambda e
    s2 = dq2 - v2
    y11, y12, y13, y14, y16, y22, y23 = regressor_entries(q1, q2, dq1, dq2, v1, v2, a1, a2,
                                                          p[P_G])
    # w = Y^T sigma (y21 = y24 = y25 = 0, y15 = y14, y26 = y16)
    w1 = y11 * s1
    w2 = y12 * s1 + y22 * s2
    w3 = y13 * s1 + y23 * s2
    w4 = y14 * s1
    w5 = w4
    w6 = y16 * s1 + y16 * s2
    u1, u2, u3, u4, u5, u6 = robust_term(w1, w2, w3, w4, w5, w6, p)
    th1 = p[P_PI0] + u1
    th2 = p[P_PI0 + 1] + u2
    th3 = p[P_PI0 + 2] + u3
    th4 = p[P_PI0 + 3] + u4
    th5 = p[P_PI0 + 4] + u5
    th6 = p[P_PI0 + 5] + u6
    yth1 = y11 * th1 + y12 * th2 + y13 * th3 + y14 * th4 + y14 * th5 + y16 * th6
    yth2 = y22 * th2 + y23 * th3 + y16 * th6
    return yth1, yth2, s1, s2, e1, e2


@compiled
def robust_term(w1, w2, w3, w4, w5, w6, p):
    """u of eq. 37 for w = Y^T sigma: norm form -||rho|| w / max(||w||, eps_p), or element-wise."""
    if p[P_ELEMENTWISE] != 0.0:
        return (saturate(w1, p[P_RHO], p[P_EPS_P]),
                saturate(w2, p[P_RHO + 1], p[P_EPS_P + 1]),
                saturate(w3, p[P_RHO + 2], p[P_EPS_P + 2]),
                saturate(w4, p[P_RHO + 3], p[P_EPS_P + 3]),
                saturate(w5, p[P_RHO + 4], p[P_EPS_P + 4]),
                saturate(w6, p[P_RHO + 5], p[P_EPS_P + 5]))
    nw = math.sqrt(w1 * w1 + w2 * w2 + w3 * w3 + w4 * w4 + w5 * w5 + w6 * w6)
    r = -p[P_RHO_NORM] / max(nw, p[P_EPS_P])
    return r * w1, r * w2, r * w3, r * w4, r * w5, r * w6


@compiled(inline=False)
def saturate(w, rho, eps):
    """-rho sgn(w) outside the boundary layer |w| <= eps, -rho w / eps inside (eq. 37)."""
    if w > eps:
        return -rho
    if w < -eps:
        return rho
    return -rho * w / eps


@compiled
def adaptive_terms(q1, q2, dq1, dq2, qd1, qd2, dqd1, dqd2, ddqd1, ddqd2,
                   x0, x1, x2, alpha, beta, lam, b1, p, sig):
    """The proposed law in continuous time (eq. 8, 13, 14; docs/paper.md §5).

    x = (integral sigma1, integral sigma2, omega_hat). Returns (tau1, tau2, dx0, dx1, dx2) and
    fills sig.
    """
    yth1, yth2, s1, s2, e1, e2 = robust_part(q1, q2, dq1, dq2, qd1, qd2, dqd1, dqd2,
                                             ddqd1, ddqd2, p)
    if p[P_GAIN_SQUARED] != 0.0:
        gain_f = beta * beta * alpha * alpha   # eq. 21-22 (docs/paper.md §A3 option)
    else:
        gain_f = beta * beta * alpha           # eq. 13 (default)
    z1 = alpha * x0
    z2 = alpha * x1
    den1 = z1 * z1 + 1.0
    den2 = z2 * z2 + 1.0
    fh1 = gain_f * math.atan(z1) / den1
    fh2 = gain_f * math.atan(z2) / den2
    dh1 = lam / den1
    dh2 = lam / den2
    ns = math.sqrt(s1 * s1 + s2 * s2)
    r = -x2 / max(ns, p[P_EPS_D])            # eq. 14: u_d = -omega_hat sigma / max(||sigma||, eps_d)
    ud1 = r * s1
    ud2 = r * s2
    tau1 = yth1 - fh1 + dh1 + ud1 - p[P_K] * s1
    tau2 = yth2 - fh2 + dh2 + ud2 - p[P_K + 1] * s2
    sig[S_QD1] = qd1
    sig[S_QD2] = qd2
    sig[S_E1] = e1
    sig[S_E2] = e2
    sig[S_ALPHA] = alpha
    sig[S_BETA] = beta
    sig[S_LAMBDA] = lam
    sig[S_B1] = b1
    sig[S_OMEGA_HAT] = x2
    sig[S_F_HAT1] = fh1
    sig[S_F_HAT2] = fh2
    sig[S_D_HAT1] = dh1
    sig[S_D_HAT2] = dh2
    return tau1, tau2, s1, s2, b1 * ns


@compiled
def adaptive_step(q1, q2, dq1, dq2, qd1, qd2, dqd1, dqd2, ddqd1, ddqd2, alpha, beta, lam, b1,
                  p, state, sig):
    """One control period with these gains: the torque from the state x_k, then
    x_{k+1} = x_k + T dx/dt (forward Euler; docs/paper.md §5)."""
    tau1, tau2, d0, d1, d2 = adaptive_terms(
        q1, q2, dq1, dq2, qd1, qd2, dqd1, dqd2, ddqd1, ddqd2, state[X0], state[X1], state[OMEGA_HAT],
        alpha, beta, lam, b1, p, sig)
    h = p[P_PERIOD]
    state[X0] += h * d0
    state[X1] += h * d1
    state[OMEGA_HAT] += h * d2
    return tau1, tau2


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
    """Checks and lays out the parameters of docs/paper.md §3-§4 common to every law, and runs
    the law's step, written once as its module's `@compiled` function `kernel`:

        kernel(k, t, q1, q2, dq1, dq2, qd1, qd2, dqd1, dqd2, ddqd1, ddqd2, p, state, sig)
            -> (tau1, tau2)

    for step k at time t, the measured joint state, the desired one, the law's numbers p, its
    state (updated to x_{k+1}) and its signals (filled, e1 and e2 always). Python runs it as
    written; the compiled master compiles it into its loop (controller.cosim.compiled).

    A law is made from its configuration (`Config`, whose fields and defaults are the law's
    keys of a scenario's [controller] table), given whole as `config` or field by field as
    keyword arguments: ``RobustLaw(trajectory, 1e-4, eps_p=0.02)``. `g` is the gravity of the
    regressor (the plant's, m/s^2).
    """

    Config: ClassVar[type[KernelConfig]]
    kernel: ClassVar = None

    def __init__(self, trajectory: Trajectory, period: float, config: KernelConfig | None = None,
                 *, g: float = 9.81, **params):
        if config is None:
            config = validated(self.Config, params, type(self).__name__)
        elif params:
            raise TypeError(f"{type(self).__name__}: give a config or keyword parameters, not both")
        elif not isinstance(config, self.Config):
            raise TypeError(f"{type(self).__name__}: config must be a {self.Config.__name__}, got {config!r}")
        if not callable(getattr(trajectory, "at", None)):
            raise ValueError(f"trajectory must offer at(t), got {trajectory!r}")
        self.config = config
        self.trajectory = trajectory
        self.period = positive("period", period)
        self.form = config.form
        self._g = finite("g", g)
        self._scratch = np.full(len(SIGNAL_NAMES), np.nan)  # continuous() leaves signals() alone
        self._set_numbers()
        self.reset()

    def _set_numbers(self) -> None:
        self._p = np.concatenate((self._common_numbers(), np.asarray(self.numbers(), dtype=float)))
        self._pt = tuple(self._p.tolist())  # p for Python, which indexes floats faster

    def _common_numbers(self) -> np.ndarray:
        c = self.config
        p = np.zeros(P_END)
        p[P_LAMBDA:P_LAMBDA + 2] = c.Lambda
        p[P_K:P_K + 2] = c.K
        p[P_PI0:P_PI0 + 6] = PI0 if c.pi0 is None else c.pi0
        rho = RHO if c.rho is None else np.array(c.rho)
        p[P_RHO:P_RHO + 6] = rho
        p[P_RHO_NORM] = float(np.linalg.norm(rho))
        p[P_EPS_P:P_EPS_P + 6] = c.eps_p
        p[P_EPS_D] = getattr(c, "eps_d", 0.01)
        p[P_G] = self._g
        p[P_PERIOD] = self.period
        p[P_ELEMENTWISE] = 1.0 if c.form == "elementwise" else 0.0
        p[P_GAIN_SQUARED] = 1.0 if getattr(c, "friction_gain", "eq13") == "eq21" else 0.0
        return p

    def numbers(self) -> list[float]:
        """The law's own numbers, after the common ones in p (none here)."""
        return []

    @property
    def n_states(self) -> int:
        return 0

    def initial_state(self) -> np.ndarray:
        return np.zeros(self.n_states)

    def reset(self) -> None:
        self._k = 0
        self._state = [0.0] * STATE_SIZE
        self._sig = [math.nan] * len(SIGNAL_NAMES)

    def step(self, t, q1, q2, dq1, dq2):
        (qd1, qd2), (dqd1, dqd2), (ddqd1, ddqd2) = self.trajectory.at(t)
        tau = type(self).kernel(self._k, t, q1, q2, dq1, dq2, qd1, qd2, dqd1, dqd2, ddqd1, ddqd2,
                                self._pt, self._state, self._sig)
        self._k += 1
        return tau

    def step_errors(self, t, q1, q2, dq1, dq2):
        tau1, tau2 = self.step(t, q1, q2, dq1, dq2)
        return tau1, tau2, self._sig[S_E1], self._sig[S_E2]

    def signals(self) -> LawSignals:
        return LawSignals(self._sig)

    def compiled_step(self) -> CompiledStep | None:
        desired = getattr(type(self.trajectory), "desired", None)
        if type(self).kernel is None or desired is None:
            return None
        return CompiledStep(type(self).kernel, desired, self._p, self.trajectory.numbers(),
                            np.array(self._state), np.array(self._sig), self._k)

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

    @property
    def n_states(self) -> int:
        return 3

    def initial_state(self) -> np.ndarray:
        """[integral sigma1, integral sigma2, omega_hat] at t = 0: all zero (eq. 13)."""
        return np.zeros(3)

    @property
    def state(self) -> np.ndarray:
        """A copy of the sampled state x_k the next step starts from."""
        return np.array(self._state[:3])

    def _continuous(self, t, q, dq, x, gains):
        """Torque and dx/dt of the law in continuous time, with these gains."""
        qd = self._desired(t)
        tau1, tau2, d0, d1, d2 = adaptive_terms(
            float(q[0]), float(q[1]), float(dq[0]), float(dq[1]), *qd,
            float(x[0]), float(x[1]), float(x[2]), *gains, self._pt, self._scratch)
        return (tau1, tau2), np.array([d0, d1, d2])
