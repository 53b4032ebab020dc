"""The run figures against the formulas written again here, on hand-made series."""

import math

import numpy as np
import pandas as pd
import pytest

from controller.analysis.metrics import max_deviation, run_figures


def _frame(t, e1, e2, tau1, tau2):
    return pd.DataFrame({"t": t, "e1": e1, "e2": e2, "tau1": tau1, "tau2": tau2})


def test_figures_of_a_sine_match_its_closed_form():
    # e1 = A sin(2 pi t) over whole periods: max |e1| = A, RMS = A / sqrt(2).
    t = np.linspace(0.0, 4.0, 40_001)[:-1]
    a = 3e-3
    frame = _frame(t, a * np.sin(2 * np.pi * t), -2 * a * np.cos(2 * np.pi * t),
                   np.full_like(t, -7.0), 5 * np.sin(t))
    figures = run_figures(frame, settling_time=2.0)
    assert figures["max_abs_e1"] == pytest.approx(a, rel=1e-6)
    assert figures["rms_e1"] == pytest.approx(a / math.sqrt(2), rel=1e-6)
    assert figures["max_abs_e2"] == pytest.approx(2 * a, rel=1e-12)
    assert figures["rms_e2"] == pytest.approx(2 * a / math.sqrt(2), rel=1e-6)
    assert figures["max_abs_tau1"] == 7.0
    assert figures["max_abs_tau2"] == pytest.approx(5 * math.sin(math.pi / 2), rel=1e-6)


def test_steady_state_error_ignores_the_transient_before_the_settling_time():
    t = np.arange(0.0, 3.0, 0.5)                 # 0, 0.5, ..., 2.5
    e1 = np.array([0.9, -0.5, 0.1, 0.2, -0.03, 0.01])
    frame = _frame(t, e1, -e1, e1, e1)
    figures = run_figures(frame, settling_time=2.0)
    assert figures["ss_max_abs_e1"] == 0.03      # rows t = 2.0, 2.5
    assert figures["ss_max_abs_e2"] == 0.03
    assert figures["max_abs_e1"] == 0.9
    assert figures["rms_e1"] == pytest.approx(math.sqrt(sum(x * x for x in e1) / 6))


def test_deviation_from_a_reference_interpolates_onto_the_run_times():
    reference = pd.DataFrame({"t": [0.0, 1.0, 2.0], "e1": [0.0, 1.0, 0.0], "e2": [0.0, 0.0, 0.0]})
    frame = pd.DataFrame({"t": [0.5, 1.5], "e1": [0.5, 0.8], "e2": [0.0, -0.1]})
    # reference at 0.5 and 1.5 is 0.5 and 0.5: deviations 0, 0.3 (e1) and 0, 0.1 (e2)
    assert max_deviation(frame, reference) == pytest.approx(0.3)


def test_reported_table_divides_ours_by_the_papers_and_flags_beyond_a_factor_two():
    from controller.analysis.comparison import reported_table

    fig9 = {"max_abs_e1": 9.2e-3, "max_abs_e2": 5.7e-3, "ss_max_abs_e1": 2e-4, "ss_max_abs_e2": 4e-4}
    fig11 = {"max_abs_e1": 1e-3, "max_abs_e2": 2e-3}
    table = reported_table({9: fig9, 11: fig11}).set_index("quantity")
    row = table.loc["max tracking error, joint 1 (transient)"]
    assert row["ours / paper"] == pytest.approx(9.2e-3 / 4.6e-3) and not row["beyond 2x"]  # exactly 2
    row = table.loc["tracking error in steady state"]
    assert row["ours (rad)"] == 4e-4 and row["ours / paper"] == pytest.approx(0.4) and row["beyond 2x"]
    row = table.loc["max tracking error"]
    assert row["ours (rad)"] == 2e-3 and not row["beyond 2x"]
