"""Where the robust term of Spong's law is weakest: the rows of the regressor along a run.

Joint 2's torque from the robust term Y u (eq. 36-37, docs/paper.md §4) is at most
||rho|| ||Y row 2||. Row 2 is [0, a1 + a2, c2 a1 + s2 q1' v1, 0, 0, g cos(q1 + q2)]
(docs/paper.md §2): its gravity entry vanishes where q1 + q2 = -pi/2 (link 2 hanging straight
down), and with it most of joint 2's robust authority.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from controller.dynamics import regressor


def regressor_rows(frame: pd.DataFrame, trajectory, Lambda, g: float = 9.81) -> pd.DataFrame:
    """Per row of a run's time series: q1 + q2 and the norms of Y(q, q', qr', qr'')'s rows,
    with qr' = qd' - Lambda e and qr'' = qd'' - Lambda e' (eq. 5), qd from `trajectory`."""
    lam = np.asarray(Lambda, dtype=float)
    rows = []
    for t, q1, q2, dq1, dq2 in frame[["t", "q1", "q2", "dq1", "dq2"]].to_numpy():
        qd, dqd, ddqd = (np.asarray(v, dtype=float) for v in trajectory.at(t))
        q, dq = np.array([q1, q2]), np.array([dq1, dq2])
        y = regressor(q, dq, dqd - lam * (q - qd), ddqd - lam * (dq - dqd), g)
        rows.append((t, q1 + q2, np.linalg.norm(y[0]), np.linalg.norm(y[1])))
    return pd.DataFrame(rows, columns=["t", "q1+q2", "|Y row 1|", "|Y row 2|"])


def weak_spot(frame: pd.DataFrame, trajectory, Lambda, g: float = 9.81) -> dict[str, float]:
    """The time of joint 2's largest |e2| and what the regressor looks like there: q1 + q2,
    ||Y row 2|| and its median over the run."""
    rows = regressor_rows(frame, trajectory, Lambda, g)
    peak = int(np.argmax(np.abs(frame["e2"].to_numpy())))
    return {"t": float(frame["t"].iloc[peak]), "e2": float(frame["e2"].iloc[peak]),
            "q1+q2": float(rows["q1+q2"].iloc[peak]),
            "|Y row 2|": float(rows["|Y row 2|"].iloc[peak]),
            "median |Y row 2|": float(rows["|Y row 2|"].median())}
