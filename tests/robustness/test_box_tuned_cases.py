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
