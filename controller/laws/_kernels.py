"""Compiled (Numba) kernels of the three laws: one call per control step.

Plain-float code: on vectors of length 2 and 6 a NumPy operation costs about a microsecond,
more than the arithmetic itself, so every quantity is a scalar here. The parameters of a law
travel in one float64 array `p` (layout below, filled by controller.laws._common). The step
kernels are inlined into their compiled callers (inline="always"; the compiled master's loop):
a call between compiled functions passes every array as seven values and costs more than most
of the arithmetic it calls.

Numba caches the compiled code beside the sources (cache=True), checked against this file's
timestamp only: after editing controller.dynamics.regressor_entries or controller.fuzzy.fast,
touch this file (or delete its __pycache__) so that the kernels are compiled again.

For the same reason the packed trajectories are laid out here, beside the compiled code that
reads them, and nowhere else (TRAJECTORY_LAYOUTS; docs/extending.md): a trajectory names its
numbers (`Trajectory.packed`) and `pack_trajectory` orders them by this table. A layout kept in
another file could change while a kernel cached from this one still read the old order; here
any change of a layout is an edit of this file, which Numba's cache sees.
"""

from __future__ import annotations

import math
import zlib

import numpy as np
from numba import njit
from numba.core.dispatcher import Dispatcher

from controller.dynamics import regressor_entries
from controller.fuzzy.fast import fuzzy_gains
from controller.signals import TABLE

# Layout of the parameter array p.
P_LAMBDA = 0      # Lambda1, Lambda2
P_K = 2           # K1, K2
P_PI0 = 4         # pi0, 6 entries
P_RHO = 10        # rho, 6 entries
P_RHO_NORM = 16   # ||rho||
P_EPS_P = 17      # eps_p per element (the norm form uses the first)
P_EPS_D = 23
P_G = 24
P_PERIOD = 25
P_ELEMENTWISE = 26  # 1.0: element-wise robust term, 0.0: norm form
P_GAIN_SQUARED = 27  # 1.0: friction gain beta^2 alpha^2 (eq. 21), 0.0: beta^2 alpha (eq. 13)
P_TRAJ = 28       # the packed trajectory, to the end of p: its kind's code, then its numbers
P_SIZE = 28       # the law's own parameters (p[:P_SIZE])

# Packed trajectories: kind -> (code at p[P_TRAJ], its numbers in order, with their lengths),
# read by the evaluator of that kind below. Code 0 is a trajectory without a packed form.
TRAJECTORY_LAYOUTS: dict[str, tuple[int, tuple[tuple[str, int], ...]]] = {
    "cosine": (1, (("amplitude", 2), ("frequency", 2), ("offset", 2))),
    "quintic": (2, (("start", 2), ("end", 2), ("duration", 2))),
}
KIND_COSINE = TRAJECTORY_LAYOUTS["cosine"][0]
KIND_QUINTIC = TRAJECTORY_LAYOUTS["quintic"][0]

# Indices into the signals array `sig`, by name from the table of controller/signals.py.
_S = TABLE.law_index
S_QD1, S_QD2, S_E1, S_E2 = _S["qd1"], _S["qd2"], _S["e1"], _S["e2"]
S_ALPHA, S_BETA, S_LAMBDA, S_B1 = _S["alpha"], _S["beta"], _S["lambda"], _S["b1"]
S_OMEGA_HAT = _S["omega_hat"]
S_F_HAT1, S_F_HAT2, S_D_HAT1, S_D_HAT2 = _S["f_hat1"], _S["f_hat2"], _S["d_hat1"], _S["d_hat2"]


def pack_trajectory(packed) -> np.ndarray:
    """The numbers that follow p[:P_SIZE] for `Trajectory.packed()`'s (kind, {name: numbers}),
    or for None (no packed form: the law evaluates `at(t)` in Python)."""
    if packed is None:
        return np.zeros(1)
    kind, numbers = packed
    code, layout = TRAJECTORY_LAYOUTS[kind]
    out = [float(code)]
    for name, n in layout:
        values = [float(v) for v in numbers[name]]
        if len(values) != n:
            raise ValueError(f"trajectory {kind!r}: {name} must be {n} numbers, got {values!r}")
        out.extend(values)
    return np.array(out)


@njit(cache=True, inline="always")
def desired(t, p):
    """(qd1, qd2, qd1', qd2', qd1'', qd2'') of the trajectory packed at P_TRAJ."""
    if p[P_TRAJ] == KIND_QUINTIC:
        return quintic_desired(t, p)
    return cosine_desired(t, p)


@njit(cache=True, inline="always")
def cosine_desired(t, p):
    """The CosineTrajectory packed at P_TRAJ: the same expressions as CosineTrajectory.at, so
    the same doubles."""
    a1 = p[P_TRAJ + 1]
    a2 = p[P_TRAJ + 2]
    w1 = p[P_TRAJ + 3]
    w2 = p[P_TRAJ + 4]
    c1 = p[P_TRAJ + 5]
    c2 = p[P_TRAJ + 6]
    cos1 = math.cos(w1 * t)
    sin1 = math.sin(w1 * t)
    if w2 == w1 and w1 != 0.0:  # one frequency for both joints (every paper figure): the same doubles
        cos2 = cos1
        sin2 = sin1
    else:
        cos2 = math.cos(w2 * t)
        sin2 = math.sin(w2 * t)
    return (a1 * cos1 + c1, a2 * cos2 + c2,
            -a1 * w1 * sin1, -a2 * w2 * sin2,
            -a1 * w1 * w1 * cos1, -a2 * w2 * w2 * cos2)


@njit(cache=True, inline="always")
def quintic_desired(t, p):
    """The QuinticTrajectory packed at P_TRAJ, joint by joint as QuinticTrajectory.at."""
    qd1, dqd1, ddqd1 = quintic_joint(t, p[P_TRAJ + 1], p[P_TRAJ + 3], p[P_TRAJ + 5])
    qd2, dqd2, ddqd2 = quintic_joint(t, p[P_TRAJ + 2], p[P_TRAJ + 4], p[P_TRAJ + 6])
    return qd1, qd2, dqd1, dqd2, ddqd1, ddqd2


@njit(cache=True, inline="always")
def quintic_joint(t, q0, q1, T):
    """One joint of controller.trajectories.quintic.QuinticTrajectory.at, the same expressions."""
    if t <= 0.0:
        return q0, 0.0, 0.0
    if t >= T:
        return q1, 0.0, 0.0
    s = t / T
    d = q1 - q0
    return (q0 + d * (s * s * s) * (10.0 + s * (-15.0 + s * 6.0)),
            d / T * (s * s) * (30.0 + s * (-60.0 + s * 30.0)),
            d / (T * T) * s * (60.0 + s * (-180.0 + s * 120.0)))


@njit(cache=True, inline="always")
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


@njit(cache=True, inline="always")
def robust_term(w1, w2, w3, w4, w5, w6, p):
    """u of eq. 37 for w = Y^T sigma: norm form -||rho|| w / max(||w||, eps_p), or element-wise."""
    if p[P_ELEMENTWISE] != 0.0:
        return (_saturate(w1, p[P_RHO], p[P_EPS_P]),
                _saturate(w2, p[P_RHO + 1], p[P_EPS_P + 1]),
                _saturate(w3, p[P_RHO + 2], p[P_EPS_P + 2]),
                _saturate(w4, p[P_RHO + 3], p[P_EPS_P + 3]),
                _saturate(w5, p[P_RHO + 4], p[P_EPS_P + 4]),
                _saturate(w6, p[P_RHO + 5], p[P_EPS_P + 5]))
    nw = math.sqrt(w1 * w1 + w2 * w2 + w3 * w3 + w4 * w4 + w5 * w5 + w6 * w6)
    r = -p[P_RHO_NORM] / max(nw, p[P_EPS_P])
    return r * w1, r * w2, r * w3, r * w4, r * w5, r * w6


@njit(cache=True, inline="always")
def _saturate(w, rho, eps):
    """-rho sgn(w) outside the boundary layer |w| <= eps, -rho w / eps inside (eq. 37)."""
    if w > eps:
        return -rho
    if w < -eps:
        return rho
    return -rho * w / eps


@njit(cache=True, inline="always")
def robust_step(q1, q2, dq1, dq2, qd1, qd2, dqd1, dqd2, ddqd1, ddqd2, p, sig):
    """tau = Y (pi0 + u) - K sigma (eq. 36)."""
    yth1, yth2, s1, s2, e1, e2 = robust_part(q1, q2, dq1, dq2, qd1, qd2, dqd1, dqd2,
                                             ddqd1, ddqd2, p)
    sig[S_QD1] = qd1
    sig[S_QD2] = qd2
    sig[S_E1] = e1
    sig[S_E2] = e2
    return yth1 - p[P_K] * s1, yth2 - p[P_K + 1] * s2


@njit(cache=True, inline="always")
def adaptive_core(q1, q2, dq1, dq2, qd1, qd2, dqd1, dqd2, ddqd1, ddqd2,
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


@njit(cache=True, inline="always")
def adaptive_step(q1, q2, dq1, dq2, qd1, qd2, dqd1, dqd2, ddqd1, ddqd2,
                  alpha, beta, lam, b1, p, x, sig):
    """One control period: torque from the state x_k, then x_{k+1} = x_k + T dx/dt."""
    tau1, tau2, d0, d1, d2 = adaptive_core(q1, q2, dq1, dq2, qd1, qd2, dqd1, dqd2, ddqd1, ddqd2,
                                           x[0], x[1], x[2], alpha, beta, lam, b1, p, sig)
    h = p[P_PERIOD]
    x[0] += h * d0
    x[1] += h * d1
    x[2] += h * d2
    return tau1, tau2


@njit(cache=True, inline="always")
def fuzzy_step(q1, q2, dq1, dq2, qd1, qd2, dqd1, dqd2, ddqd1, ddqd2, evaluate, gains,
               p, x, sig, table, scale, cells):
    """adaptive_step with the gains of Table 1, re-evaluated from e when `evaluate`."""
    if evaluate:
        g0, g1, g2, g3 = fuzzy_gains(q1 - qd1, q2 - qd2, table, scale, cells)
        gains[0] = g0
        gains[1] = g1
        gains[2] = g2
        gains[3] = g3
    return adaptive_step(q1, q2, dq1, dq2, qd1, qd2, dqd1, dqd2, ddqd1, ddqd2,
                         gains[0], gains[1], gains[2], gains[3], p, x, sig)


# The laws on a packed trajectory: qd(t) evaluated here rather than in Python (about a third of
# a step's time), and (tau1, tau2, e1, e2) returned, so that the master needs no signals() per step.

@njit(cache=True, inline="always")
def robust_step_packed(t, q1, q2, dq1, dq2, p, sig):
    qd1, qd2, dqd1, dqd2, ddqd1, ddqd2 = desired(t, p)
    tau1, tau2 = robust_step(q1, q2, dq1, dq2, qd1, qd2, dqd1, dqd2, ddqd1, ddqd2, p, sig)
    return tau1, tau2, sig[S_E1], sig[S_E2]


@njit(cache=True, inline="always")
def adaptive_step_packed(t, q1, q2, dq1, dq2, alpha, beta, lam, b1, p, x, sig):
    qd1, qd2, dqd1, dqd2, ddqd1, ddqd2 = desired(t, p)
    tau1, tau2 = adaptive_step(q1, q2, dq1, dq2, qd1, qd2, dqd1, dqd2, ddqd1, ddqd2,
                               alpha, beta, lam, b1, p, x, sig)
    return tau1, tau2, sig[S_E1], sig[S_E2]


@njit(cache=True, inline="always")
def fuzzy_step_packed(t, q1, q2, dq1, dq2, evaluate, gains, p, x, sig, table, scale, cells):
    qd1, qd2, dqd1, dqd2, ddqd1, ddqd2 = desired(t, p)
    tau1, tau2 = fuzzy_step(q1, q2, dq1, dq2, qd1, qd2, dqd1, dqd2, ddqd1, ddqd2, evaluate,
                            gains, p, x, sig, table, scale, cells)
    return tau1, tau2, sig[S_E1], sig[S_E2]


# Numba's cache is checked against this file's timestamp only, not against the indices above,
# which come from another file: a changed table would leave kernels compiled with the old
# indices. _layout_when_cached() returns the layout frozen into its own cache entry, written with
# the kernels'; when it is not today's, every kernel of this file is compiled afresh (`recompile`
# also empties its cache). Automatic, unlike a hand-kept copy of the indices here, and free,
# unlike cache=False (seconds of compilation per process). Called when a law is made rather than
# at import: loading compiled code starts LLVM, which importing the laws need not.
_LAYOUT = zlib.crc32(" ".join(TABLE.law).encode())
_layout_checked = False


@njit(cache=True)
def _layout_when_cached():
    return _LAYOUT


def recompile_if_the_table_changed() -> None:
    """Once per process, before the first kernel call: see above."""
    global _layout_checked
    if not _layout_checked:
        _layout_checked = True
        if _layout_when_cached() != _LAYOUT:
            for kernel in list(globals().values()):
                if isinstance(kernel, Dispatcher) and kernel.py_func.__module__ == __name__:
                    kernel.recompile()
