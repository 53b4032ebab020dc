"""The continuous-time reference: plant and control law as one ODE, solved by
scipy.integrate.solve_ivp at tight tolerance.

State y = (q1, q2, dq1, dq2, x), x the law's own states (for the proposed law: the integral
of sigma per joint and omega_hat, docs/paper.md §5). The law is evaluated through its
`continuous(t, q, dq, x)`, so the torque is not held over a control period: this is the
limit the sampled co-simulation should converge to as the period goes to zero.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from scipy.integrate import solve_ivp

from controller.analysis.plant import PlantModel


class ReferenceFailed(RuntimeError):
    """solve_ivp gave up (its message is the exception's)."""


def simulate_reference(
    plant: PlantModel,
    law=None,
    duration: float = 10.0,
    *,
    t_eval=None,
    trajectory=None,
    method: str = "LSODA",
    rtol: float = 1e-9,
    atol: float = 1e-11,
    max_step: float = 1e-3,
) -> pd.DataFrame:
    """Solve plant + law over [0, duration]; rows at `t_eval` (default every 1 ms).

    `law=None` is the passive arm (tau = 0). `trajectory` (default `law.trajectory`) gives
    qd and e = q - qd (eq. 4). LSODA switches to a stiff method where the boundary layers of
    u_p and u_d (eq. 14) make the law stiff; `max_step` keeps it from stepping over the
    disturbance's sines. Columns as in timeseries.csv (t, q, dq, qd, e, tau, tau_f, tau_d).
    """
    if t_eval is None:
        t_eval = np.linspace(0.0, duration, int(round(duration / 1e-3)) + 1)
    t_eval = np.asarray(t_eval, dtype=float)
    if trajectory is None and law is not None:
        trajectory = getattr(law, "trajectory", None)
    n_x = 0 if law is None else law.n_states
    x0 = np.zeros(0) if law is None else np.asarray(law.initial_state(), dtype=float)

    def torque(t, y):
        if law is None:
            return np.zeros(2), np.zeros(0)
        tau, dxdt = law.continuous(t, y[0:2], y[2:4], y[4:])
        return np.asarray(tau, dtype=float), np.asarray(dxdt, dtype=float)

    def rhs(t, y):
        tau, dxdt = torque(t, y)
        ddq = plant.acceleration(t, y[0:2], y[2:4], tau)
        return np.concatenate((y[2:4], ddq, dxdt))

    y0 = np.concatenate((plant.q_start, plant.dq_start, x0))
    solution = solve_ivp(rhs, (0.0, float(duration)), y0, method=method, t_eval=t_eval,
                         rtol=rtol, atol=atol, max_step=max_step)
    if not solution.success:
        raise ReferenceFailed(solution.message)

    rows = []
    for k, t in enumerate(solution.t):
        y = solution.y[:, k]
        tau, _ = torque(t, y)
        row = {"t": t, "q1": y[0], "q2": y[1], "dq1": y[2], "dq2": y[3]}
        if trajectory is not None:
            qd, _dqd, _ddqd = trajectory.at(t)
            row.update(qd1=qd[0], qd2=qd[1], e1=y[0] - qd[0], e2=y[1] - qd[1])
        f, d = plant.friction(y[2:4]), plant.disturbance(t)
        row.update(tau1=tau[0], tau2=tau[1], tau_f1=f[0], tau_f2=f[1], tau_d1=d[0], tau_d2=d[1])
        for i in range(n_x):
            row[f"x{i + 1}"] = y[4 + i]
        rows.append(row)
    frame = pd.DataFrame(rows)
    frame.attrs["nfev"] = int(solution.nfev)
    return frame


def reference_for_scenario(scenario, *, t_eval=None, **solver) -> pd.DataFrame:
    """The reference of a co-simulation scenario: its plant parameters and its law (built as
    the master builds it, controller.cosim.build_law), over its duration."""
    from controller.cosim import build_law

    law = build_law(scenario)
    plant = PlantModel.from_parameters(scenario.plant.overrides())
    return simulate_reference(plant, law, scenario.run.duration, t_eval=t_eval, **solver)
