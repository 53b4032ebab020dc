"""The law's states kept outside the ODE, as "persistent" variables of the ODE function.

A MATLAB script written the obvious way integrates only the arm, y = (q, q'), with ode45 and
keeps the integral of sigma and omega_hat (docs/paper.md §5) as persistent variables of its
ODE function, advanced at every call by (t - t_prev) times their rate. The solver calls that
function at the stages of each step, out of time order and again after a rejected step, so
the states pick up increments the step never keeps. The fidelity study (docs/paper.md) found
it the one variant of the printed equations that gives the paper's order of Figs. 9 and 11 and
errors of its size; here it is on scipy's RK45 (ode45's Dormand-Prince pair), for
`paper_comparison.ipynb` to measure.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from scipy.integrate import solve_ivp

from controller.analysis.plant import PlantModel
from controller.analysis.reference import ReferenceFailed

# ode45's default tolerances.
ODE45_RTOL, ODE45_ATOL = 1e-3, 1e-6
TORQUE_FROM = ("advanced", "previous")


def simulate_persistent(
    plant: PlantModel,
    law,
    duration: float = 10.0,
    *,
    t_eval=None,
    rtol: float = ODE45_RTOL,
    atol: float = ODE45_ATOL,
    method: str = "RK45",
    max_step: float = np.inf,
    torque_from: str = "advanced",
) -> pd.DataFrame:
    """Arm (q, q') by solve_ivp, the law's states x advanced at every call of the ODE function
    by (t - t_prev) * dx/dt(t, y); the torque from the advanced x (`torque_from="advanced"`:
    update, then control) or from x as the call found it (`"previous"`: control, then update).

    Rows at `t_eval` (default every 1 ms; the solver's own interpolant, as ode45's Refine):
    t, q, dq, qd, e. `attrs`: the number of calls, the calls that went back in time, and the
    final x.
    """
    if torque_from not in TORQUE_FROM:
        raise ValueError(f"torque_from must be one of {TORQUE_FROM}, got {torque_from!r}")
    if t_eval is None:
        t_eval = np.linspace(0.0, duration, int(round(duration / 1e-3)) + 1)
    x = np.asarray(law.initial_state(), dtype=float).copy()
    memory = {"t": 0.0, "calls": 0, "backwards": 0}

    def rhs(t, y):
        q, dq = y[0:2], y[2:4]
        tau, rate = law.continuous(t, q, dq, x)     # dx/dt does not depend on x itself
        step = t - memory["t"]
        memory["backwards"] += step < 0.0
        memory["calls"] += 1
        memory["t"] = t
        x[:] += step * np.asarray(rate, dtype=float)
        if torque_from == "advanced":
            tau, _ = law.continuous(t, q, dq, x)
        ddq = plant.acceleration(t, q, dq, np.asarray(tau, dtype=float))
        return np.concatenate((dq, ddq))

    y0 = np.concatenate((plant.q_start, plant.dq_start))
    solution = solve_ivp(rhs, (0.0, float(duration)), y0, method=method, t_eval=t_eval,
                         rtol=rtol, atol=atol, max_step=max_step)
    if not solution.success:
        raise ReferenceFailed(solution.message)
    qd = np.array([law.trajectory.at(t)[0] for t in solution.t])
    frame = pd.DataFrame({"t": solution.t, "q1": solution.y[0], "q2": solution.y[1],
                          "dq1": solution.y[2], "dq2": solution.y[3],
                          "qd1": qd[:, 0], "qd2": qd[:, 1],
                          "e1": solution.y[0] - qd[:, 0], "e2": solution.y[1] - qd[:, 1]})
    frame.attrs.update(calls=memory["calls"], backwards=memory["backwards"], x_end=x.copy())
    return frame
