"""The Table 1 scheduler: the rule data against the paper, the fast evaluator against
scikit-fuzzy's ControlSystemSimulation and against centroids computed by hand."""

import re

import numpy as np
import pytest

from controller.fuzzy import TABLE1_FILE, paper_scheduler, paper_simulation, read_rules, reference_gains
from controller.fuzzy.rules import INPUT_UNIVERSE, OUTPUT_UNIVERSES, OUTPUTS

# Table 1 as the paper prints it (a row per e2 set, two lines each: the (alpha, beta) then the
# (lambda, b1) sets for e11..e18), typed in from the paper, so that the rule data
# (controller/fuzzy/table1.toml) is checked against another source than itself.
TABLE_1 = """
e21 a1 be1 a2 be3 a6 be1 a5 be5 a7 be4 a8 be7 a1 be1 a2 be2
 te1 b11 te3 b15 te2 b15 te5 b18 te4 b18 te3 b14 te1 b13 te4 b15
e22 a1 be2 a3 be4 a3 be4 a5 be3 a8 be7 a8 be7 a2 be2 a4 be4
 te2 b13 te4 b16 te2 b18 te5 b14 te5 b13 te1 b13 te2 b14 te2 b17
e23 a2 be3 a4 be5 a6 be6 a8 be6 a7 be6 a5 be5 a3 be3 a6 be2
 te3 b14 te5 b18 te4 b15 te6 b18 te4 b13 te4 b16 te3 b15 te4 b15
e24 a3 be4 a1 be3 a2 be5 a1 be5 a1 be2 a4 be6 a4 be4 a8 be8
 te4 b15 te3 b16 te5 b16 te7 b16 te2 b18 te5 b18 te4 b16 te8 b17
e25 a2 be5 a7 be4 a1 be2 a8 be5 a2 be7 a4 be6 a5 be5 a7 be7
 te1 b16 te4 b15 te3 b17 te1 b13 te8 b11 te5 b16 te5 b17 te7 b18
e26 a5 be6 a7 be6 a1 be3 a1 be7 a8 be5 a4 be7 a8 be4 a4 be4
 te6 b17 te6 b18 te3 b12 te4 b15 te5 b14 te3 b14 te3 b18 te3 b15
e27 a6 be4 a7 be2 a8 be8 a5 be7 a4 be4 a4 be7 a2 be5 a6 be6
 te4 b18 te4 b13 te8 b18 te5 b17 te4 b17 te3 b18 te1 b13 te4 b16
e28 a8 be8 a4 be4 a5 be5 a8 be5 a8 be8 a8 be7 a8 be1 a6 be3
 te8 b15 te4 b14 te5 b11 te4 b18 te6 b18 te7 b17 te6 b18 te8 b18
"""
# scikit-fuzzy 0.5.0 calls np.maximum with a positional out argument (deprecated in NumPy 2);
# recording that warning at every compute() would cost more than the comparison itself.
pytestmark = pytest.mark.filterwarnings("ignore:Passing more than 2 positional:DeprecationWarning")

RANGES = np.array([OUTPUT_UNIVERSES[n][1] - OUTPUT_UNIVERSES[n][0] for n in OUTPUTS])
COARSE = 7 * 100 + 1  # 2000-point comparison on a 701-point output universe: ~14 ms per compute()


def paper_table():
    """Table 1 as printed: a row per e2 set, two lines each, (alpha, beta) then (lambda, b1)
    pairs for e11..e18."""
    lines = TABLE_1.strip().splitlines()
    table = {}
    for j in range(8):
        first = lines[2 * j].split()
        second = lines[2 * j + 1].split()
        assert first[0] == f"e2{j + 1}"
        ab, lb = first[1:17], second[:16]
        for i in range(8):
            alpha = re.fullmatch(r"a(\d)", ab[2 * i]).group(1)
            beta = re.fullmatch(r"be(\d)", ab[2 * i + 1]).group(1)
            lam = re.fullmatch(r"te(\d)", lb[2 * i]).group(1)
            b1 = re.fullmatch(r"b1(\d)", lb[2 * i + 1]).group(1)
            table[(i, j)] = [int(v) - 1 for v in (alpha, beta, lam, b1)]
    return table


def test_rule_table_in_the_project_equals_table_1_of_the_paper():
    rules = read_rules()
    printed = paper_table()
    assert len(printed) == 64
    for (i, j), sets in printed.items():
        assert rules[i, j].tolist() == sets, f"rule e1{i + 1}, e2{j + 1}"
    assert read_rules(TABLE1_FILE).tolist() == rules.tolist()


def peaks(lo, hi):
    return np.linspace(lo, hi, 8)


def set_centroid(lo, hi, k):
    """Centroid of output set k fully activated: the peak, or D/3 inside for the end sets."""
    d = (hi - lo) / 7
    return lo + d / 3 if k == 0 else hi - d / 3 if k == 7 else lo + k * d


def test_at_the_input_peaks_one_rule_fires_and_gives_its_sets_centroids():
    rules = read_rules()
    scheduler = paper_scheduler()
    p = peaks(*INPUT_UNIVERSE)
    for i in range(8):
        for j in range(8):
            expected = [set_centroid(*OUTPUT_UNIVERSES[n], rules[i, j, o])
                        for o, n in enumerate(OUTPUTS)]
            np.testing.assert_allclose(scheduler(p[i], p[j]), expected,
                                       atol=1e-9 * RANGES.max())


def test_inputs_outside_the_universe_are_clipped_to_it():
    scheduler = paper_scheduler()
    lo, hi = INPUT_UNIVERSE
    assert scheduler(-1.0, 7.0) == scheduler(lo, hi)
    assert scheduler(0.2, 0.01) == scheduler(hi, 0.01)


def random_inputs(n, seed):
    """Uniform over 1.6 times the universe (a fifth of the points outside it), plus its corners."""
    rng = np.random.default_rng(seed)
    e = rng.uniform(-0.08, 0.08, (n, 2))
    lo, hi = INPUT_UNIVERSE
    e[:4] = [(lo, lo), (lo, hi), (hi, lo), (hi, hi)]
    both, one = e[4:36], e[36:68]   # exactly on breakpoints: both errors, or e1 only
    both[:] = peaks(lo, hi)[rng.integers(0, 8, both.shape)]
    one[:, 0] = peaks(lo, hi)[rng.integers(0, 8, len(one))]
    return e


@pytest.fixture(scope="module")
def coarse_simulation():
    return paper_simulation(output_points=COARSE, order_rules_once=True)


@pytest.mark.parametrize("chunk", [0, 1])  # 2 x 1000 points, so that xdist can split them
def test_fast_evaluator_equals_scikit_fuzzy_within_1e_6_of_range_at_2000_points(
        coarse_simulation, chunk):
    scheduler = paper_scheduler(output_points=COARSE)
    worst = np.zeros(4)
    for e1, e2 in random_inputs(1000, seed=chunk):
        ref = np.array(reference_gains(coarse_simulation, e1, e2))
        worst = np.maximum(worst, np.abs(np.array(scheduler(e1, e2)) - ref) / RANGES)
    assert np.all(worst <= 1e-6), worst


def test_fast_evaluator_equals_scikit_fuzzy_at_the_default_resolution():
    simulation = paper_simulation(order_rules_once=True)
    scheduler = paper_scheduler()
    for e1, e2 in random_inputs(50, seed=11):
        np.testing.assert_allclose(scheduler(e1, e2), reference_gains(simulation, e1, e2),
                                   rtol=0, atol=1e-6 * RANGES.min())


def test_ordering_rules_once_leaves_scikit_fuzzy_results_unchanged(coarse_simulation):
    plain = paper_simulation(output_points=COARSE)
    for e1, e2 in random_inputs(5, seed=12):
        assert reference_gains(plain, e1, e2) == reference_gains(coarse_simulation, e1, e2)


def test_default_resolution_is_within_1e_6_of_range_of_the_continuous_centroid():
    sampled, exact = paper_scheduler(), paper_scheduler(output_points=None)
    worst = max(np.max(np.abs(np.array(sampled(*e)) - exact(*e)) / RANGES)
                for e in random_inputs(2000, seed=13))
    assert worst < 1e-6


@pytest.mark.parametrize("points", [700, 7, 0])
def test_universes_without_every_breakpoint_are_refused(points):
    with pytest.raises(ValueError, match="7 m \\+ 1"):
        paper_scheduler(output_points=points)


def test_a_nan_error_gives_nan_gains():
    assert all(np.isnan(paper_scheduler()(float("nan"), 0.0)))
