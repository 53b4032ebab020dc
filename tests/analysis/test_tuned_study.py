"""The study of docs/tuning.md: its committed files give the numbers the notebook and the docs
quote. A run is deterministic (the same scenario, FMU and code give the same floats), so the
committed figures must come back exactly: the only tolerance is none."""

import json
import tomllib

import numpy as np
import pandas as pd
import pytest

from controller.analysis import tuned_study as study
from controller.cosim import run_scenario
from controller.cosim.scenario import load_scenario, override


@pytest.fixture(scope="module")
def committed():
    return study.read_evaluation()


def controllers(committed) -> tuple[str, ...]:
    return tuple(c for c in study.CONTROLLERS if c in set(committed["controller"]))


def test_the_evaluation_table_lists_every_case_of_the_study_once_per_controller(committed):
    expected = [(r.case, r.group, r.controller) for r in study.study_runs(controllers(committed))]
    assert list(zip(committed["case"], committed["group"], committed["controller"])) == expected
    assert len(study.held_back_cases()) >= 8


def test_the_committed_study_runs_give_the_committed_numbers_bit_for_bit(committed, fmu2_path):
    rows = committed.set_index(["case", "controller"])
    for run in study.study_runs(controllers(committed)):
        row = rows.loc[(run.case, run.controller)]
        # the table says which file ran, with which keys set
        assert row["scenario"] == run.scenario.relative_to(study.project_root()).as_posix()
        assert json.loads(row["set"]).keys() == run.set.keys()
        summary = run_scenario(run.load(), None, logs=False, fmu_path=fmu2_path)
        assert summary["status"] == row["status"], (run.case, run.controller)
        assert (summary["max_abs_e1"], summary["max_abs_e2"]) == (row["max_abs_e1"], row["max_abs_e2"]), \
            (run.case, run.controller)
        assert row["max_abs_e"] == (max(row["max_abs_e1"], row["max_abs_e2"]) if row["status"] == "ok" else np.inf)


def test_the_held_back_cases_are_not_what_the_tuner_tunes_on():
    with open(study.tuning_file(), "rb") as f:
        tuned_on = [(study.tuning_file().parent / s["file"]).resolve() for s in tomllib.load(f)["scenarios"]]
    assert sorted(p.stem for p in tuned_on) == sorted(study.TUNING_CASES)
    tuning = [load_scenario(p).to_dict() for p in tuned_on]
    for name, path in study.held_back_cases().items():
        held = load_scenario(path).to_dict()
        held.pop("description")
        for t in tuning:
            assert held != {k: v for k, v in t.items() if k != "description"}, name


def test_the_tuned_scenarios_use_the_committed_scheduler_and_otherwise_their_figure():
    for case in study.TUNING_CASES:
        tuned = load_scenario(study.tuning_case_file(case, "tuned")).to_dict()
        figure = load_scenario(study.tuning_case_file(case, "Table 1")).to_dict()
        assert (study.tuned_dir() / tuned["controller"].pop("scheduler")).resolve() == study.scheduler_file()
        assert {k: v for k, v in tuned.items() if k != "description"} == \
               {k: v for k, v in figure.items() if k != "description"}


def test_the_best_fixed_set_is_the_best_of_the_committed_sweep_scores(committed):
    scores = pd.read_parquet(study.tuned_dir() / "fixed_gains.parquet")
    assert study.best_of(scores) == study.fixed_best_gains()
    # the sweep's figures of that set are those of its committed scenario files
    best = scores.iloc[int(np.argmin(scores["score"].to_numpy()))]
    rows = committed.set_index(["case", "controller"])
    for case in study.TUNING_CASES:
        assert best[case] == rows.loc[(case, "best fixed"), "max_abs_e"]
    # and the score combines them as the tuning file says: the geometric mean of the two
    assert best["score"] == pytest.approx(np.sqrt(best["fig13"] * best["fig19"]), rel=1e-15)


def test_beta_enters_the_law_only_as_its_square_so_the_sweeps_need_no_negative_beta(fmu2_path):
    # the fixed-gain sweeps cover beta >= 0 only; the tuner's beta universe is [-500, 500]
    base = load_scenario(study.tuning_case_file("fig19", "best fixed"))
    runs = [run_scenario(override(base, {"controller.beta": b, "run.duration": 0.5}), None, logs=False,
                         fmu_path=fmu2_path) for b in (104.0, -104.0)]
    assert [(r["max_abs_e1"], r["max_abs_e2"], r["max_abs_tau1"]) for r in runs[:1]] == \
           [(r["max_abs_e1"], r["max_abs_e2"], r["max_abs_tau1"]) for r in runs[1:]]
