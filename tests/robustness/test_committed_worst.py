"""Every committed worst case (scenarios/robustness/worst/, written by
controller.robustness.worst_table from search-worst-case's folders) runs again through
run_scenario, as `run-scenario FILE` would, to the numbers of its table row, exactly: a run is
deterministic (noise included: a function of the seed and the step)."""

from __future__ import annotations

import math
from pathlib import Path

import pandas as pd
import pytest

from controller.cosim import run_scenario

WORST = Path(__file__).resolve().parents[2] / "scenarios" / "robustness" / "worst"
ROWS = pd.read_csv(WORST / "worst_cases.csv").to_dict("records") if (WORST / "worst_cases.csv").exists() else []


def test_there_is_a_worst_case_of_every_controller_of_the_box():
    from controller.robustness.box import load_box

    cases = set(load_box(WORST.parent / "box.toml").cases)
    found = {row["case"] for row in ROWS if row["metric"] == "max_abs_e"}
    assert {"robust", "adaptive", "table1", "best_fixed", "tuned"} <= found <= cases


@pytest.mark.parametrize("row", ROWS, ids=[row["file"] for row in ROWS])
def test_a_committed_worst_case_reruns_to_its_numbers(row, fmu2_path):
    summary = run_scenario(WORST / row["file"], None, fmu_path=fmu2_path, logs=False)
    assert summary["status"] == row["status"]
    for key in ("t_end", "max_abs_e1", "max_abs_e2", "ss_max_abs_e1", "ss_max_abs_e2"):
        expected = row[key]
        if isinstance(expected, float) and math.isnan(expected):
            assert summary[key] is None
        else:
            assert summary[key] == expected, key
