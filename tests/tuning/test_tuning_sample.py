"""Tuning files that take a training sample of a box ([sample]) or vary scenario keys
([vary.keys]): what they resolve to, checked against the box's own scenarios; the committed
training sample is deterministic and disjoint from the study's held-back one; bad keys are one
line; the median objective; a tiny run that tunes two gains of a fixed law."""

from __future__ import annotations

import json
import statistics
import sys
import textwrap
import tomllib
from pathlib import Path

import numpy as np
import pytest

from controller.cosim import run_scenario
from controller.cosim.scenario import load_scenario, override
from controller.robustness.box import load_box
from controller.tuning.cli import main
from controller.tuning.objective import combine
from controller.tuning.spec import Objective, load_tuning_file

REPO = Path(__file__).resolve().parents[2]
ROBUSTNESS = REPO / "scenarios" / "robustness"
BOX = ROBUSTNESS / "box.toml"


def test_a_sample_resolves_to_the_boxs_scenarios_at_its_points(tmp_path):
    path = tmp_path / "s.tune.toml"
    path.write_text(textwrap.dedent(f"""
        [sample]
        box = "{BOX}"
        n = 5
        seed = 11
        case = "tuned"
        set = {{ "run.duration" = 0.5 }}
        [vary]
        consequents = ["alpha"]
        [budget]
        evaluations = 5
    """))
    spec = load_tuning_file(path)
    box = load_box(BOX)
    units = box.sample(5, 11)
    assert [s.name for s in spec.scenarios] == [f"tuned-{i}" for i in range(5)]
    for s, unit in zip(spec.scenarios, units):
        expected = override(box.scenario(unit, "tuned"), {"run.duration": 0.5}).to_dict()
        expected["controller"].pop("scheduler")  # the tuner sets each candidate's
        assert s.scenario == expected and s.weight == 1.0
        assert s.scenario["plant"]["q1_start"] == box.keys(unit)["plant.q1_start"]


def _training(name: str):
    return load_tuning_file(ROBUSTNESS / f"{name}.tune.toml")


def test_the_committed_training_sample_is_deterministic_and_the_same_for_both_controllers():
    a, b = _training("box_tuned"), _training("box_tuned")
    assert a.problem_sha256 == b.problem_sha256
    assert [s.scenario for s in a.scenarios] == [s.scenario for s in b.scenarios]
    fixed = _training("box_fixed")
    assert len(a.scenarios) == len(fixed.scenarios) == a.file.sample.n
    for s, f in zip(a.scenarios, fixed.scenarios):
        assert s.scenario["plant"] == f.scenario["plant"] and s.scenario["run"] == f.scenario["run"]
        assert s.scenario["controller"]["law"] == "fuzzy" and f.scenario["controller"]["law"] == "adaptive"


def test_the_training_sample_is_disjoint_from_the_studys_held_back_sample():
    study = tomllib.loads((ROBUSTNESS / "study.sweep.toml").read_text())["box"]
    box = load_box(BOX)
    held_back = box.sample(study["n"], study["seed"], study.get("method", "sobol"))
    sample = _training("box_tuned").file.sample
    training = box.sample(sample.n, sample.seed)
    assert sample.box == "box.toml" and sample.seed != study["seed"]
    # no training point is a held-back one, nor near one: the closest pair, coordinate-wise
    distance = np.abs(training[:, None, :] - held_back[None, :, :]).max(axis=2)
    assert distance.min() > 1e-3, distance.min()


def test_tuned_keys_start_from_the_scenarios_own_values():
    fixed = _training("box_fixed")
    case = load_box(BOX).cases["best_fixed"]
    assert fixed.start_keys == {k: float(case[k]) for k in fixed.file.vary.keys}


SAMPLE = f"""
[sample]
box = "{BOX}"
n = 2
seed = 3
case = "table1"
"""
VARY = '\n[vary]\nconsequents = ["alpha"]\n'
BUDGET = "\n[budget]\nevaluations = 5\n"
BAD = [
    (SAMPLE.replace("n = 2", "n = 0") + VARY + BUDGET, "sample.n", "greater than or equal to 1"),
    (SAMPLE.replace("seed = 3", "seed = -1") + VARY + BUDGET, "sample.seed", "greater than or equal to 0"),
    (SAMPLE.replace("seed = 3", 'seed = "3"') + VARY + BUDGET, "sample.seed", "integer"),
    (SAMPLE.replace('case = "table1"', 'case = "nobody"') + VARY + BUDGET, "sample.case", "no case 'nobody'"),
    (SAMPLE.replace('case = "table1"', "") + VARY + BUDGET, "sample.case", "required key is missing"),
    (SAMPLE.replace('case = "table1"', 'case = "robust"') + VARY + BUDGET, "sample.case", "no fuzzy scheduler"),
    (SAMPLE.replace(str(BOX), "nowhere.toml") + VARY + BUDGET, "sample.box", "no such file"),
    (SAMPLE + "sed = 4" + VARY + BUDGET, "sample.sed", "unknown key (did you mean sample.seed?)"),
    (SAMPLE + 'set = { "run.nonsense" = 1 }' + VARY + BUDGET, "sample.set.run.nonsense", "unknown key"),
    (SAMPLE + BUDGET + '[vary.keys]\n"controller.alfa" = [0.0, 1.0]', "vary.keys.controller.alfa", "table1-0"),
    (SAMPLE + BUDGET + '[vary.keys]\n"controller.alpha" = [5.0, 1.0]', "vary.keys", "lower bound must be below"),
    (SAMPLE + BUDGET + '[vary.keys]\n"controller.alpha" = [1.0, 5.0]', "vary.keys.controller.alpha",
     "not used by law 'fuzzy'"),
    (SAMPLE.replace("table1", "best_fixed") + BUDGET + '[vary.keys]\n"controller.alpha" = [-5.0, 1.0]',
     "vary.keys.controller.alpha", "best_fixed-0"),
    ("[vary]\nconsequents = [\"alpha\"]" + BUDGET, "scenarios",
     "required key is missing (give [[scenarios]], a [sample]"),
]


@pytest.mark.parametrize("body, key, words", BAD, ids=[f"{i}-{row[1]}" for i, row in enumerate(BAD)])
def test_a_bad_sample_or_key_is_one_line_and_exit_2(tmp_path, capsys, body, key, words):
    path = tmp_path / "bad.tune.toml"
    path.write_text(body)
    out = tmp_path / "out"
    assert main([str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1, err
    assert err.startswith(f"{path}: {key}: "), err
    assert words in err, err
    assert not out.exists()


@pytest.mark.parametrize("scores", [[3.0, 1.0, 2.0], [4.0, 1.0, 3.0, 2.0], [1000.0, 1000.0, 0.5]])
def test_the_median_objective_is_the_middle_score_and_ignores_weights(scores):
    named = {f"s{i}": s for i, s in enumerate(scores)}
    ordered = sorted(scores)
    middle = len(ordered) // 2
    expected = ordered[middle] if len(ordered) % 2 else (ordered[middle - 1] + ordered[middle]) / 2
    weights = {name: float(i + 1) for i, name in enumerate(named)}
    assert combine(Objective(combine="median"), named, weights) == expected == statistics.median(scores)


FIG11 = REPO / "scenarios" / "fig11.toml"
DURATION = 0.3


@pytest.fixture(scope="module")
def gains_run(tmp_path_factory, fmu2_path):
    from controller.tuning.runner import tune

    folder = tmp_path_factory.mktemp("gains")
    path = folder / "gains.tune.toml"
    path.write_text(textwrap.dedent(f"""
        [[scenarios]]
        file = "{FIG11}"
        set = {{ "run.duration" = {DURATION} }}
        [vary.keys]
        "controller.alpha" = [10.0, 200.0]
        "controller.beta" = [1.0, 60.0]
        [optimiser]
        seed = 2
        [budget]
        evaluations = 9
        batch = 4
    """))
    tune(path, folder / "out", workers=1, fmu_path=fmu2_path, progress=False)
    return folder / "out"


def test_a_fixed_laws_gains_are_tuned_and_the_best_reruns_to_its_score(gains_run, fmu2_path):
    import pandas as pd

    summary = json.loads((gains_run / "summary.json").read_text())
    base = override(load_scenario(FIG11), {"run.duration": DURATION})
    start = run_scenario(base, None, fmu_path=fmu2_path, logs=False)
    assert summary["start"]["score"] == max(start["max_abs_e1"], start["max_abs_e2"])
    best = summary["best"]
    assert set(best["keys"]) == {"controller.alpha", "controller.beta"} and "file" not in best
    again = run_scenario(override(base, best["keys"]), None, fmu_path=fmu2_path, logs=False)
    assert best["score"] == max(again["max_abs_e1"], again["max_abs_e2"]) <= summary["start"]["score"]
    history = pd.read_parquet(gains_run / "history.parquet")
    assert history.loc[0, "keys.controller.alpha"] == 100.0  # fig11's own alpha: the start
    assert history["keys.controller.beta"].between(1.0, 60.0).all()
    assert not (gains_run / "best_scheduler.toml").exists()


def test_a_sample_without_scipy_names_the_study_extra_in_one_line(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "scipy.stats", None)  # as if the [study] extra were not installed
    path = tmp_path / "s.tune.toml"
    path.write_text(SAMPLE + VARY + BUDGET)
    assert main([str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"{path}: sample: ") and "[study] extra" in err, err
