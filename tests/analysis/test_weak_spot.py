"""The regressor rows along a run against the entries of Y written again here, and the weak
spot of Fig. 5 in a real co-simulation (real FMU through FMPy)."""

import math

import numpy as np
import pandas as pd
import pytest

from controller.analysis import runs
from controller.analysis.weak_spot import regressor_rows, weak_spot
from controller.trajectory import CosineTrajectory

TRAJECTORY = CosineTrajectory(amplitude=(1.5, 1.5), frequency=(1.0, 1.0), offset=(-1.5, -1.5))


def test_row_two_loses_its_gravity_entry_where_link_two_hangs_straight_down():
    """At q1 + q2 = -pi/2, ||Y row 2|| = sqrt((a1 + a2)^2 + (c2 a1 + s2 q1' v1)^2): y26 = g c12 = 0."""
    t, q1, q2, dq1, dq2 = 0.7, -0.4, -math.pi / 2 + 0.4, 0.3, -0.2
    frame = pd.DataFrame({"t": [t], "q1": [q1], "q2": [q2], "dq1": [dq1], "dq2": [dq2]})
    rows = regressor_rows(frame, TRAJECTORY, (30.0, 30.0))
    # qd = 1.5 cos t - 1.5, qd' = -1.5 sin t, qd'' = -1.5 cos t; qr' = qd' - 30 e, qr'' = qd'' - 30 e'
    qd, dqd, ddqd = 1.5 * math.cos(t) - 1.5, -1.5 * math.sin(t), -1.5 * math.cos(t)
    v1 = dqd - 30 * (q1 - qd)
    a1, a2 = ddqd - 30 * (dq1 - dqd), ddqd - 30 * (dq2 - dqd)
    expected = math.hypot(a1 + a2, math.cos(q2) * a1 + math.sin(q2) * dq1 * v1)
    assert rows["q1+q2"].iloc[0] == pytest.approx(-math.pi / 2)
    assert rows["|Y row 2|"].iloc[0] == pytest.approx(expected, rel=1e-12)


def test_weak_spot_is_the_time_of_the_largest_e2():
    t = np.linspace(0.0, 1.0, 11)
    e2 = np.zeros_like(t)
    e2[7] = -3e-3
    frame = pd.DataFrame({"t": t, "q1": -0.2 * t, "q2": -0.1 * t, "dq1": -0.2, "dq2": -0.1, "e2": e2})
    spot = weak_spot(frame, TRAJECTORY, (30.0, 30.0))
    assert spot["t"] == pytest.approx(0.7) and spot["e2"] == -3e-3
    assert spot["q1+q2"] == pytest.approx(-0.3 * 0.7)


def test_fig5_peaks_where_q1_plus_q2_is_minus_half_pi_and_row_two_is_small(tmp_path, fmu2_path):
    """Fig. 5 (pure robust law, with f + d) over 5.5 s: joint 2's largest error falls near
    t = 5.23 s, where link 2 hangs down and ||Y row 2|| is well below its median."""
    run = runs.run("fig5", {"run.duration": 5.5, "run.settling_time": 2.0}, results=tmp_path, fmu=fmu2_path)
    spot = weak_spot(run.frame, TRAJECTORY, (30.0, 30.0))
    assert 5.1 < spot["t"] < 5.35
    assert abs(spot["q1+q2"] + math.pi / 2) < 0.1
    assert spot["|Y row 2|"] < 0.5 * spot["median |Y row 2|"]
