"""The optimiser replays (same seed and scores: same batches, whatever else draws from NumPy's
global generator) and the objective scores and combines as the tuning file says."""

from __future__ import annotations

import math

import numpy as np
import pytest

from controller.tuning.objective import combine, scenario_score
from controller.tuning.optimiser import CmaOptimiser
from controller.tuning.spec import Objective

LOWER = np.r_[np.zeros(3), np.full(4, 0.5)]
UPPER = np.r_[np.ones(3), np.full(4, 8.5)]
X0 = np.r_[np.full(3, 0.5), [1.0, 2.0, 3.0, 4.0]]


def _batches(seed: int, disturb: bool, n: int = 6) -> list[np.ndarray]:
    opt = CmaOptimiser(X0, LOWER, UPPER, [3, 4, 5, 6], 0.3, seed, 6)
    out = []
    for _ in range(n):
        if disturb:
            np.random.seed(99)
            np.random.rand(17)
        xs = opt.ask()
        out.append(np.array(xs))
        opt.tell(xs, [float(np.sum((x - UPPER / 3) ** 2)) for x in xs])
    return out


def test_the_same_seed_and_scores_ask_the_same_batches_whatever_else_draws_from_numpy():
    a, b = _batches(4, False), _batches(4, True)
    assert all((x == y).all() for x, y in zip(a, b))
    c = _batches(5, False)
    assert not (a[0] == c[0]).all()


def test_candidates_stay_in_the_box_and_integer_coordinates_keep_moving():
    batches = _batches(1, False, n=30)
    allx = np.concatenate(batches)
    assert (allx >= LOWER).all() and (allx <= UPPER).all()
    # after 30 batches the consequents still take more than one value (integer handling)
    last = np.rint(np.concatenate(batches[-5:])[:, 3:])
    assert any(len(set(last[:, k])) > 1 for k in range(4))


def test_a_run_that_diverged_or_failed_scores_the_divergence_score():
    objective = Objective(divergence_score=7.0)
    summary = {"max_abs_e1": 1e-6, "max_abs_e2": 3e-6}
    assert scenario_score(objective, "ok", summary) == 3e-6
    assert scenario_score(objective, "diverged", summary) == 7.0
    assert scenario_score(objective, "failed", {}) == 7.0
    assert scenario_score(objective, "ok", {"max_abs_e1": float("nan"), "max_abs_e2": 1.0}) == 7.0
    assert scenario_score(objective, "ok", {"max_abs_e1": None, "max_abs_e2": 1.0}) == 7.0


def test_ise_is_the_mean_square_error_times_the_run_length():
    objective = Objective(metric="ise")
    summary = {"rms_e1": 2e-3, "rms_e2": 1e-3, "t_end": 10.0}
    assert scenario_score(objective, "ok", summary) == pytest.approx((4e-6 + 1e-6) * 10.0, rel=1e-15)


def test_scores_combine_by_weighted_logs_or_by_the_worst():
    scores, weights = {"a": 1e-6, "b": 4e-6}, {"a": 1.0, "b": 3.0}
    expected = (1e-6 ** 1.0 * 4e-6 ** 3.0) ** (1 / 4)
    assert combine(Objective(), scores, weights) == pytest.approx(expected, rel=1e-12)
    assert combine(Objective(combine="worst"), scores, weights) == 12e-6
    # halving one scenario's error lowers the geometric mean by 2^(w / sum w)
    better = combine(Objective(), {"a": 0.5e-6, "b": 4e-6}, weights)
    assert combine(Objective(), scores, weights) / better == pytest.approx(2 ** 0.25, rel=1e-12)
    assert math.isfinite(combine(Objective(), {"a": 0.0, "b": 1.0}, weights))
