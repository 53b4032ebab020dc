"""The laws of docs/paper.md §3-§5 written again in NumPy, straight from the text, for the tests."""

import math

import numpy as np

from controller.dynamics import PI0, RHO, regressor


def errors(traj, t, q, dq, Lambda):
    qd, dqd, ddqd = (np.array(v) for v in traj.at(t))
    L = np.diag(Lambda)
    e, de = q - qd, dq - dqd
    dqr, ddqr = dqd - L @ e, ddqd - L @ de
    return e, dqr, ddqr, dq - dqr


def robust_u(w, eps_p, form, rho=RHO):
    if form == "norm":
        n = np.linalg.norm(w)
        return -np.linalg.norm(rho) * w / (n if n > eps_p else eps_p)
    return np.where(np.abs(w) > eps_p, -rho * np.sign(w), -rho * w / eps_p)


def robust_torque(traj, t, q, dq, Lambda=(30, 30), K=(60, 60), eps_p=0.01, form="norm"):
    e, dqr, ddqr, sigma = errors(traj, t, q, dq, Lambda)
    Y = regressor(q, dq, dqr, ddqr)
    return Y @ (PI0 + robust_u(Y.T @ sigma, eps_p, form)) - np.diag(K) @ sigma


def adaptive_torque(traj, t, q, dq, x, alpha, beta, lam, b1, Lambda=(30, 30), K=(60, 60),
                    eps_p=0.01, eps_d=0.01, form="norm", friction_gain="eq13"):
    """(tau, dx/dt, f_hat, d_hat) of eq. 8, 13, 14."""
    e, dqr, ddqr, sigma = errors(traj, t, q, dq, Lambda)
    Y = regressor(q, dq, dqr, ddqr)
    z = alpha * np.asarray(x[:2])
    gain = beta ** 2 * alpha if friction_gain == "eq13" else beta ** 2 * alpha ** 2
    f_hat = gain * np.arctan(z) / (z ** 2 + 1)
    d_hat = lam / (z ** 2 + 1)
    ns = np.linalg.norm(sigma)
    u_d = -x[2] * sigma / (ns if ns > eps_d else eps_d)
    tau = (Y @ (PI0 + robust_u(Y.T @ sigma, eps_p, form)) - f_hat + d_hat + u_d
           - np.diag(K) @ sigma)
    return tau, np.array([sigma[0], sigma[1], b1 * ns]), f_hat, d_hat


def random_state(rng, scale=0.05):
    t = rng.uniform(0, 10)
    return t, rng.normal(0, 1, 2), rng.normal(0, 1, 2)


def near_trajectory(rng, traj, scale):
    t = rng.uniform(0, 10)
    qd, dqd, _ = (np.array(v) for v in traj.at(t))
    return t, qd + rng.normal(0, scale, 2), dqd + rng.normal(0, 10 * scale, 2)


__all__ = ["adaptive_torque", "errors", "math", "near_trajectory", "robust_torque", "robust_u"]
