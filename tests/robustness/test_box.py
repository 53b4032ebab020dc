"""The box file and its samples: one-line errors, deterministic samples, the unit cube's
mapping onto scenario keys, and the cases as the scenarios they name."""

import textwrap
from pathlib import Path

import numpy as np
import pytest

from controller.cosim.scenario import load_scenario
from controller.robustness.box import BoxError, Factor, load_box

ROOT = Path(__file__).resolve().parents[2]
BOX = ROOT / "scenarios" / "robustness" / "box.toml"
FIG19 = ROOT / "scenarios" / "fig19.toml"

GOOD = f"""
base = "{FIG19}"
[fixed]
"run.duration" = 0.5
[factors.m2]
key = "plant.m2"
low = 5.0
high = 15.0
[factors.fd]
scale = ["plant.d_c1", "plant.d_a2"]
low = 0.0
high = 3.0
[factors.n]
key = "run.log_every"
low = 1
high = 3
integer = true
[cases.fixed_gains]
"controller.law" = "adaptive"
"controller.alpha" = 100.0
"controller.beta" = 10.0
"controller.lambda" = -40.0
"controller.b1" = 120.0
[cases.table1]
"""


def _box(tmp_path, text):
    path = tmp_path / "b.toml"
    path.write_text(textwrap.dedent(text))
    return path


def test_a_point_of_the_cube_sets_each_factor_and_a_scale_multiplies_its_keys_base_values(tmp_path):
    box = load_box(_box(tmp_path, GOOD))
    keys = box.keys([0.25, 0.5, 0.7])
    # fig19.toml: d_c1 = 10 and d_a2 = 10; the scale at 0.5 of [0, 3] is 1.5
    assert keys == {"run.duration": 0.5, "plant.m2": 5.0 + 0.25 * 10.0,
                    "plant.d_c1": 15.0, "plant.d_a2": 15.0, "run.log_every": 3}
    assert box.keys([0.0, 0.0, 0.0])["run.log_every"] == 1
    assert box.keys([0.0, 0.0, 0.3333])["run.log_every"] == 1
    assert box.keys([0.0, 0.0, 0.3334])["run.log_every"] == 2
    assert box.keys([1.0, 1.0, 1.0]) == {"run.duration": 0.5, "plant.m2": 15.0, "plant.d_c1": 30.0,
                                         "plant.d_a2": 30.0, "run.log_every": 3}


def test_a_log_uniform_factor_spends_equal_coordinates_on_equal_ratios():
    factor = Factor("res", 1e-6, 1e-3, False, ("plant.m2",), log=True)
    assert factor.value(0.0) == pytest.approx(1e-6)
    assert factor.value(1 / 3) == pytest.approx(1e-5)
    assert factor.value(1.0) == pytest.approx(1e-3)


def test_samples_are_a_pure_function_of_n_seed_and_method(tmp_path):
    box = load_box(_box(tmp_path, GOOD))
    first = box.sample(64, 7)
    assert first.shape == (64, 3) and first.min() >= 0.0 and first.max() < 1.0
    assert np.array_equal(first, box.sample(64, 7))
    assert not np.array_equal(first, box.sample(64, 8))
    saltelli = box.sample(16, 7, "saltelli")
    assert saltelli.shape == (16 * (3 + 2), 3)
    assert np.array_equal(saltelli, box.sample(16, 7, "saltelli"))
    # Saltelli's layout, per base row: A, then A with column i taken from B (i = 1..D), then B
    blocks = saltelli.reshape(16, 5, 3)
    a, b = blocks[:, 0], blocks[:, 4]
    for i in range(3):
        expected = a.copy()
        expected[:, i] = b[:, i]
        assert np.array_equal(blocks[:, 1 + i], expected)


def test_a_sobol_sample_fills_the_cube_evenly(tmp_path):
    # 2^10 scrambled Sobol points: each coordinate's 1/8 strata hold 128 points each exactly
    box = load_box(_box(tmp_path, GOOD))
    unit = box.sample(1024, 3)
    for column in unit.T:
        assert np.array_equal(np.bincount((column * 8).astype(int), minlength=8), [128] * 8)


def test_every_case_is_the_base_with_the_same_sample_and_its_own_law(tmp_path):
    box = load_box(_box(tmp_path, GOOD))
    unit = box.sample(4, 1)[2]
    fixed_gains, table1 = box.scenario(unit, "fixed_gains"), box.scenario(unit, "table1")
    assert fixed_gains.plant == table1.plant and fixed_gains.run == table1.run
    assert fixed_gains.plant.m2 == box.keys(unit)["plant.m2"]
    assert fixed_gains.controller.law == "adaptive" and fixed_gains.controller.beta == 10.0
    assert table1.controller == load_scenario(FIG19).controller


def test_the_committed_box_runs_the_named_controllers_on_fig19():
    box = load_box(BOX)
    assert box.base.resolve() == FIG19
    assert list(box.cases) == ["robust", "adaptive", "table1", "best_fixed", "tuned", "box_tuned", "box_fixed"]
    unit = np.full(box.dimension, 0.5)
    controllers = {case: box.scenario(unit, case).controller for case in box.cases}
    tuned_dir = ROOT / "scenarios" / "tuned"
    # the same controller tables as the scenarios they come from, on another trajectory or not
    assert controllers["robust"] == load_scenario(ROOT / "scenarios" / "fig5.toml").controller
    assert controllers["adaptive"] == load_scenario(ROOT / "scenarios" / "fig11.toml").controller
    assert controllers["table1"] == load_scenario(FIG19).controller
    assert controllers["best_fixed"] == load_scenario(tuned_dir / "fixed_best_fig19.toml").controller
    tuned = load_scenario(tuned_dir / "fig19_tuned.toml").controller
    assert (controllers["tuned"].resolve_scheduler(str(FIG19))
            == tuned.resolve_scheduler(str(tuned_dir / "fig19_tuned.toml")))
    # Spong's box of link 2 (docs/paper.md §A2): its centre is Table II's link 2 plus rho
    factors = {f.name: f for f in box.factors}
    assert (factors["m2"].low, factors["m2"].high) == (5.0, 15.0)
    assert (factors["lc2"].low, factors["lc2"].high) == (0.5, 1.0)
    assert (factors["I2"].low, factors["I2"].high) == pytest.approx((5 / 12, 15 / 12))
    # the initial errors are the start angles: the base trajectory starts at qd(0) = 0
    base = load_scenario(FIG19).trajectory
    assert [a * np.cos(0.0) + o for a, o in zip(base.amplitude, base.offset)] == [0.0, 0.0]


@pytest.mark.parametrize("change, where, problem", [
    (("[factors.m2]", "[factors.m2]\nkeyy = 1"), "factors.m2.keyy", "unknown key"),
    (('key = "plant.m2"', 'key = "plant.m22"'), "factors.m2.key", "has no key plant.m22 (did you mean plant.m2?)"),
    (("high = 15.0", "high = 5.0"), "factors.m2.high", "must be above low = 5.0"),
    (("high = 3\n", "high = 3.5\n"), "factors.n", "whole numbers"),
    (('scale = ["plant.d_c1", "plant.d_a2"]', "scale = []"), "factors.fd.scale", "non-empty list"),
    (('"controller.alpha" = 100.0', '"controller.alpha" = -1.0'), "cases.fixed_gains",
     "controller.alpha: Input should be greater than or equal to 0"),
    (('"controller.alpha" = 100.0', '"plant.m2" = 1.0'), "cases.fixed_gains.plant.m2", "is set by factor m2"),
    (("[fixed]", "[fixed]\n\"plant.m2\" = 1.0"), "factors.m2", "plant.m2 is also in [fixed]"),
    ((f'base = "{FIG19}"', 'base = "nowhere.toml"'), "base", "no such file"),
    (("low = 5.0", "low = nan"), "factors.m2.low", "must be a finite number"),
])
def test_a_bad_box_file_is_one_line_naming_the_key(tmp_path, change, where, problem):
    old, new = change
    assert old in GOOD
    path = _box(tmp_path, GOOD.replace(old, new, 1))
    with pytest.raises(BoxError) as raised:
        load_box(path)
    message = str(raised.value)
    assert "\n" not in message
    assert message.startswith(f"{path}: {where}: ")
    assert problem in message


def test_a_missing_or_broken_box_file_is_one_line(tmp_path):
    with pytest.raises(BoxError, match=r"nowhere\.toml: \(file\): no such file"):
        load_box(tmp_path / "nowhere.toml")
    with pytest.raises(BoxError, match=r"b\.toml: \(TOML syntax\): "):
        load_box(_box(tmp_path, "base = "))
    with pytest.raises(BoxError, match=r"b\.toml: factorz: unknown key \(did you mean factors\?\)"):
        load_box(_box(tmp_path, GOOD + "\n[factorz]\n"))
