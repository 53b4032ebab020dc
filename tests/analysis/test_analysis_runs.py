"""Loading real runs (real FMU, real FMPy, real MCAP read back), reusing them, and the
continuous-time reference against a fine-period co-simulation."""

import json

import numpy as np
import pandas as pd
import pytest

from controller.analysis import runs
from controller.analysis.loading import load_csv, load_mcap
from controller.analysis.metrics import max_abs, max_deviation
from controller.analysis.period_study import period_overrides, reference_of

SHORT = {"run.duration": 0.2, "run.period": 1e-4, "run.log_every": 1, "run.settling_time": 0.1}


@pytest.fixture(scope="module")
def fig13_run(tmp_path_factory, fmu2_path):
    """Fig. 13 (fuzzy gains, with f + d: every signal column is filled), 0.2 s, every step logged."""
    return runs.run("fig13", SHORT, results=tmp_path_factory.mktemp("results"), fmu=fmu2_path)


def test_csv_and_mcap_give_the_same_frame(fig13_run):
    from_csv, from_mcap = load_csv(fig13_run.folder), load_mcap(fig13_run.folder)
    assert len(from_csv) == 2000 and list(from_csv.columns)[0] == "t"
    pd.testing.assert_frame_equal(from_csv, from_mcap, check_exact=True)
    # the gains are real numbers here (fuzzy law), so the comparison covers them too
    assert from_csv["alpha"].notna().all()


def test_figures_from_the_frame_match_the_formulas_and_summary_json(fig13_run):
    frame = fig13_run.frame
    e1, tau2 = frame["e1"].to_numpy(), frame["tau2"].to_numpy()
    figures = fig13_run.figures
    assert figures["rms_e1"] == pytest.approx(np.sqrt(np.sum(e1 ** 2) / len(e1)), rel=1e-12)
    assert figures["max_abs_tau2"] == max(abs(x) for x in tau2)
    assert figures["ss_max_abs_e1"] == max(abs(x) for t, x in zip(frame["t"], e1) if t >= 0.1)
    # every step is logged, so the master's own statistics over all steps must agree
    summary = json.loads((fig13_run.folder / "summary.json").read_text())
    for key, value in figures.items():
        assert value == pytest.approx(summary[key], rel=1e-9, abs=1e-15), key


def test_an_identical_scenario_is_reused_and_a_changed_one_runs_again(tmp_path, fmu2_path):
    tiny = {"run.duration": 0.01, "run.period": 1e-3}
    first = runs.run("fig5", tiny, stem="probe", results=tmp_path, fmu=fmu2_path)
    again = runs.run("fig5", tiny, stem="probe", results=tmp_path, fmu=fmu2_path)
    assert not first.reused and again.reused
    changed = runs.run("fig5", {**tiny, "controller.eps_p": 0.05}, stem="probe", results=tmp_path, fmu=fmu2_path)
    assert not changed.reused
    stored = (tmp_path / "probe" / "scenario.toml").read_text()
    assert "eps_p = 0.05" in stored


def test_reference_and_fine_period_cosimulation_agree_and_converge(tmp_path, fmu2_path, monkeypatch):
    """Fig. 11 over 0.3 s: at h = 1e-5 s the co-simulation is within 0.1 % of the error's size
    from the solve_ivp reference, and halving h halves the deviation (the zero-order hold is
    a first-order method once h is small enough to follow the boundary layers)."""
    monkeypatch.setenv("ARM_RESULTS_DIR", str(tmp_path))
    monkeypatch.setenv("ARM_FMU_PATH", str(fmu2_path))
    duration, settling = 0.3, 0.1
    reference = reference_of("fig11", duration, settling)
    size = max(max_abs(reference["e1"]), max_abs(reference["e2"]))
    deviation = {}
    for h in (1e-5, 5e-6):
        run = runs.run("fig11", period_overrides(h, duration, settling))
        assert run.summary["status"] == "ok"
        deviation[h] = max_deviation(run.frame, reference)
    assert deviation[1e-5] < 1e-3 * size
    assert 1.5 < deviation[1e-5] / deviation[5e-6] < 3.0


def test_reference_does_not_move_when_the_tolerance_is_tightened(monkeypatch):
    """The reference is converged: rtol 1e-9 -> 1e-11 changes Fig. 7's errors by < 1e-10 rad,
    well below the 1e-9..1e-7 rad deviations the control-period study resolves."""
    default = reference_of("fig7", 0.3, 0.1)
    tighter = reference_of("fig7", 0.3, 0.1, rtol=1e-11, atol=1e-13)
    assert max_deviation(default, tighter) < 1e-10
    assert max_abs(default["e2"]) > 1e-6  # a real, non-trivial error to compare
