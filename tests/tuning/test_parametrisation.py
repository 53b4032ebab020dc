"""The tuner's search space: any vector gives a valid scheduler (centres strictly increasing
inside their bounds, consequents 1..8), and a scheduler's vector gives it back."""

from __future__ import annotations

import numpy as np
import pytest

from controller.fuzzy.rules import N_SETS, OUTPUT_UNIVERSES, OUTPUTS
from controller.fuzzy.scheduler_file import SchedulerSpec
from controller.tuning.parametrisation import Parametrisation
from controller.tuning.spec import Vary

VARY = Vary(input_scale={"e1": [1e-5, 1.0], "e2": [1e-3, 10.0]},
            centres={"alpha": [0.0, 250.0], "beta": [-600.0, 400.0]},
            consequents=["beta", "b1"])


@pytest.fixture(scope="module")
def par():
    return Parametrisation(VARY, SchedulerSpec.table1())


def test_the_coordinates_are_named_and_the_consequents_are_integers(par):
    assert par.dimension == 2 + 2 * 9 + 2 * 64
    assert par.names[:3] == ("input_scale.e1", "input_scale.e2", "centres.alpha.gap0")
    assert par.names[-1] == "rules.b1.8.8"
    assert [par.names[k] for k in par.integer] == [n for n in par.names if n.startswith("rules.")]


def test_any_vector_gives_centres_strictly_increasing_inside_their_bounds(par):
    rng = np.random.default_rng(7)
    for _ in range(500):
        # inside the box, and far outside it (clipped)
        x = par.lower + (par.upper - par.lower) * rng.uniform(-0.5, 1.5, par.dimension)
        spec = par.spec(x)
        for name, (lo, hi) in VARY.centres.items():
            c = np.array(spec.centres[name])
            assert len(c) == N_SETS and (np.diff(c) > 0).all() and lo <= c[0] and c[-1] <= hi
        rules = np.asarray(spec.rules)
        assert rules.shape == (N_SETS, N_SETS, len(OUTPUTS))
        assert rules.min() >= 0 and rules.max() <= N_SETS - 1


def test_the_centres_are_the_cumulative_increments_of_their_weights(par):
    rng = np.random.default_rng(3)
    x = rng.uniform(par.lower, par.upper)
    k = par.names.index("centres.beta.gap0")
    u = x[k:k + 9]
    # written again: the end weights 7 u, the inner ones 10^(2u - 1), c = lo + span * cumsum / sum
    w = np.concatenate([[7 * u[0]], 10.0 ** (2 * u[1:8] - 1), [7 * u[8]]])
    expected = -600.0 + 1000.0 * np.cumsum(w)[:8] / w.sum()
    np.testing.assert_allclose(par.spec(x).centres["beta"], expected, rtol=0, atol=1e-12)


def test_input_scales_are_log_uniform_between_their_bounds(par):
    x = (par.lower + par.upper) / 2
    x[0], x[1] = 0.0, 0.75
    spec = par.spec(x)
    np.testing.assert_allclose(spec.inputs["e1"], (-0.05 * 1e-5, 0.05 * 1e-5), rtol=1e-12)
    # 10^(-3 + 0.75 * 4) = 1
    np.testing.assert_allclose(spec.inputs["e2"], (-0.05, 0.05), rtol=1e-12)


def test_a_consequent_coordinate_rounds_to_the_nearest_set(par):
    x = (par.lower + par.upper) / 2
    k = par.names.index("rules.beta.2.5")
    for value, expected in [(0.5, 1), (1.49, 1), (1.51, 2), (7.6, 8), (8.5, 8), (3.0, 3)]:
        x[k] = value
        assert par.spec(x).rules[1, 4, OUTPUTS.index("beta")] == expected - 1


def test_what_is_not_varied_keeps_the_start_exactly(par):
    start = SchedulerSpec.table1()
    rng = np.random.default_rng(1)
    spec = par.spec(rng.uniform(par.lower, par.upper))
    for name in ("lambda", "b1"):
        assert spec.centres[name] == start.centres[name]
    for name in ("alpha", "lambda"):
        o = OUTPUTS.index(name)
        assert (np.asarray(spec.rules)[:, :, o] == np.asarray(start.rules)[:, :, o]).all()


def test_table1_encodes_to_even_gaps_and_decodes_back(par):
    start = SchedulerSpec.table1()
    x = par.vector(start)
    k = par.names.index("centres.alpha.gap0")
    np.testing.assert_allclose(x[k + 1:k + 8], 0.5, atol=1e-12)   # equal inner gaps
    assert x[k] == 0.0 and x[k + 8] == 0.0                          # at both bounds
    assert x[0] == 1.0                                              # scale 1 is e1's upper bound
    back = par.spec(x)
    np.testing.assert_allclose(back.centres["alpha"], np.linspace(*OUTPUT_UNIVERSES["alpha"], N_SETS),
                               rtol=0, atol=1e-10)
    assert (np.asarray(back.rules) == np.asarray(start.rules)).all()
    np.testing.assert_allclose(back.inputs["e1"], start.inputs["e1"], rtol=1e-12)


def test_a_vector_s_scheduler_encodes_to_a_vector_with_the_same_scheduler(par):
    rng = np.random.default_rng(11)
    for _ in range(50):
        spec = par.spec(rng.uniform(par.lower, par.upper))
        again = par.spec(par.vector(spec))
        for name in OUTPUTS:
            np.testing.assert_allclose(again.centres[name], spec.centres[name], rtol=1e-9, atol=1e-9)
        for name in ("e1", "e2"):
            np.testing.assert_allclose(again.inputs[name], spec.inputs[name], rtol=1e-9)
        assert (np.asarray(again.rules) == np.asarray(spec.rules)).all()
