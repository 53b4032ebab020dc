"""The box's cases box_tuned and box_fixed are what tune-fuzzy found on the training sample
(scenarios/robustness/box_*.tune.toml): the gains and scheduler the box names are the
committed tuning summaries' best, and every training scenario run again with them gives the
score recorded for it, exactly (a run is deterministic), and their combination the total."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from controller.cosim import run_scenario
from controller.cosim.scenario import scenario_from_dict
from controller.robustness.box import load_box
from controller.tuning.spec import load_tuning_file

ROBUSTNESS = Path(__file__).resolve().parents[2] / "scenarios" / "robustness"


def score(summary: dict) -> float:
    """Written again: a run's larger max |e|, 1000 when it did not finish inside its bound."""
    return max(summary["max_abs_e1"], summary["max_abs_e2"]) if summary["status"] == "ok" else 1000.0


def test_the_box_names_the_tuning_results():
    box = load_box(ROBUSTNESS / "box.toml")
    fixed = json.loads((ROBUSTNESS / "box_fixed.summary.json").read_text())["best"]["keys"]
    assert {k: v for k, v in box.cases["box_fixed"].items() if k != "controller.law"} == fixed
    assert box.cases["box_fixed"]["controller.law"] == "adaptive"
    scheduler = (box.base.parent / box.cases["box_tuned"]["controller.scheduler"]).resolve()
    assert scheduler == (ROBUSTNESS / "box_tuned.scheduler.toml").resolve()


@pytest.mark.parametrize("name", ["box_tuned", "box_fixed"])
def test_the_best_reruns_on_the_training_sample_to_its_recorded_scores(name, fmu2_path):
    spec = load_tuning_file(ROBUSTNESS / f"{name}.tune.toml")
    recorded = json.loads((ROBUSTNESS / f"{name}.summary.json").read_text())["best"]
    case = load_box(ROBUSTNESS / "box.toml").cases[name]
    scores = {}
    for s in spec.scenarios:
        raw = json.loads(json.dumps(s.scenario))
        if name == "box_tuned":
            raw["controller"]["scheduler"] = str(ROBUSTNESS / "box_tuned.scheduler.toml")
        else:
            raw["controller"].update({k.removeprefix("controller."): v for k, v in case.items()})
        scores[s.name] = score(run_scenario(scenario_from_dict(raw, s.source), None, fmu_path=fmu2_path, logs=False))
    assert scores == recorded["scores"]
    geometric_mean = math.exp(sum(math.log(v) for v in scores.values()) / len(scores))
    assert geometric_mean == pytest.approx(recorded["score"], rel=1e-12)


def test_a_box_sweep_whose_first_case_names_a_scheduler_runs(tmp_path, fmu2_path):
    # the scheduler is relative to the base scenario (scenarios/), the sweep file elsewhere: the
    # loop compiled before the sweep starts resolves it as the tasks do
    from controller.sweep.runner import run_sweep

    base = ROBUSTNESS.parent / "fig19.toml"
    box = tmp_path / "one.box.toml"
    box.write_text(f'base = "{base}"\n[factors.m2]\nkey = "plant.m2"\nlow = 5.0\nhigh = 15.0\n'
                   '[cases.box_tuned]\n"controller.law" = "fuzzy"\n'
                   '"controller.scheduler" = "robustness/box_tuned.scheduler.toml"\n')
    sweep = tmp_path / "one.sweep.toml"
    sweep.write_text(f'[box]\nfile = "{box}"\nn = 2\nseed = 1\n[fixed]\n"run.duration" = 0.05\n')
    outcome = run_sweep(sweep, tmp_path / "out", workers=1, fmu_path=fmu2_path, progress=False)
    import pandas as pd

    table = pd.read_parquet(tmp_path / "out" / "sweep.parquet")
    assert list(table["status"]) == ["ok", "ok"], outcome
