"""The held-back comparison's arithmetic (controller.robustness.heldback), on a table written
here: failure rates, medians that count a diverged run as the worst, the ratios against the
best fixed set and the goal; and the initial-error floor of the committed box, from the
factors' bounds written again."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pandas as pd

from controller.robustness.analysis import Study
from controller.robustness.box import load_box
from controller.robustness.heldback import comparison, initial_error_floor

BOX = Path(__file__).resolve().parents[2] / "scenarios" / "robustness" / "box.toml"


def _study(rows: dict[str, list[tuple[str, float]]], unit=None) -> Study:
    records = [{"case": case, "sample": i, "status": status, "max_abs_e1": e, "max_abs_e2": e / 2,
                "ss_max_abs_e1": e / 100, "ss_max_abs_e2": e / 200}
               for case, runs in rows.items() for i, (status, e) in enumerate(runs)]
    box = load_box(BOX)
    unit = np.full((len(next(iter(rows.values()))), box.dimension), 0.5) if unit is None else unit
    return Study(Path("."), SimpleNamespace(box_cases=tuple(rows)), box, unit, pd.DataFrame(records), 1.0)


def test_medians_count_divergences_as_the_worst_and_the_goal_needs_both_halves():
    study = _study({
        "best_fixed": [("ok", 0.8), ("diverged", 1.0), ("ok", 0.9), ("diverged", 1.0), ("ok", 0.2)],
        "good": [("ok", 0.3), ("ok", 0.4), ("ok", 0.45), ("diverged", 1.0), ("ok", 0.1)],
        "fails_more": [("ok", 0.1), ("diverged", 1.0), ("diverged", 1.0), ("diverged", 1.0), ("ok", 0.1)],
    })
    table = comparison(study).set_index("case")
    # best_fixed sorted: 0.2, 0.8, 0.9, inf, inf -> median 0.9; good: 0.1, 0.3, 0.4, 0.45, inf -> 0.4
    assert table.loc["best_fixed", "median_max_abs_e"] == 0.9
    assert table.loc["good", "median_max_abs_e"] == 0.4
    assert table.loc["good", "median_ss_max_abs_e"] == 0.004
    assert table.loc["good", "failure_rate"] == 0.2 and table.loc["best_fixed", "failure_rate"] == 0.4
    assert table.loc["good", "best_fixed/median_max_abs_e"] == 0.9 / 0.4
    assert table.loc["good", "goal"] == "yes"
    assert np.isinf(table.loc["fails_more", "median_max_abs_e"]) and table.loc["fails_more", "goal"] == "no"


def test_the_floor_is_the_median_initial_error_of_the_samples():
    box = load_box(BOX)
    names = box.names
    unit = np.random.default_rng(4).uniform(size=(7, box.dimension))
    study = _study({"best_fixed": [("ok", 0.5)] * 7}, unit)
    e0 = np.maximum(np.abs(-0.5 + unit[:, names.index("e1_start")]), np.abs(-0.5 + unit[:, names.index("e2_start")]))
    assert initial_error_floor(study) == np.sort(e0)[3]
