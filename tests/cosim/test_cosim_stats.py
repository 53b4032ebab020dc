"""Summary figures over blocks of steps equal the figures computed on the whole run at once."""

from __future__ import annotations

import math

import numpy as np
import pytest

from controller.cosim.stats import RunStatistics


@pytest.mark.parametrize("sizes", [[1000], [7, 300, 1, 692], [250] * 4])
def test_block_by_block_figures_equal_whole_run_figures(sizes):
    rng = np.random.default_rng(4)
    n, h, settling = sum(sizes), 1e-3, 0.4321
    data = rng.normal(size=(n, 4)) * [1e-3, 2e-3, 50.0, 20.0]
    stats = RunStatistics(h, settling)
    start = 0
    for size in sizes:
        stats.add([tuple(row) for row in data[start:start + size]])
        start += size
    got = stats.as_dict()
    t = np.arange(n) * h
    for j in (0, 1):
        e, tau = data[:, j], data[:, 2 + j]
        assert got[f"max_abs_e{j + 1}"] == np.abs(e).max()
        assert math.isclose(got[f"rms_e{j + 1}"], math.sqrt(np.mean(e ** 2)), rel_tol=1e-12)
        assert got[f"ss_max_abs_e{j + 1}"] == np.abs(e[t >= settling]).max()
        assert got[f"max_abs_tau{j + 1}"] == np.abs(tau).max()


def test_run_shorter_than_its_settling_time_has_no_steady_state_figure():
    stats = RunStatistics(1e-3, 2.0)
    stats.add([(0.1, -0.2, 3.0, -4.0)] * 10)
    got = stats.as_dict()
    assert math.isnan(got["ss_max_abs_e1"]) and math.isnan(got["ss_max_abs_e2"])
    assert got["max_abs_e2"] == 0.2 and got["max_abs_tau2"] == 4.0


def test_nan_of_a_diverged_last_step_does_not_hide_the_earlier_maximum():
    stats = RunStatistics(1e-3, 0.0)
    stats.add([(0.5, 0.1, 1.0, 1.0), (math.nan, math.nan, 2.0, 2.0)])
    got = stats.as_dict()
    assert got["max_abs_e1"] == 0.5 and got["max_abs_tau1"] == 2.0
    assert got["rms_e1"] == 0.5  # over the finite values
