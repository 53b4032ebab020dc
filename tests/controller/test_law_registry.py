"""The laws by name (controller.laws.registry): one configuration model per law, whose defaults
are also the law class's, and build_law as a lookup."""

import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

from controller.cosim.scenario import load_scenario, scenario_from_dict
from controller.laws import AdaptiveLaw, FuzzyAdaptiveLaw, RobustLaw, registry
from controller.laws import _common as k
from controller.laws.registry import build_law, law_name, laws
from controller.trajectories import CosineTrajectory

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"
TRAJ = CosineTrajectory()


def test_the_shipped_laws_answer_to_the_names_of_the_scenario_files():
    assert {name: cls for name, cls in laws().items() if cls in registry.SHIPPED} == {
        "robust": RobustLaw, "adaptive": AdaptiveLaw, "fuzzy": FuzzyAdaptiveLaw}
    for name, cls in laws().items():
        assert law_name(cls) == name
        assert cls.Config.model_fields["law"].annotation.__args__ == (name,)  # Literal[name]


@pytest.mark.parametrize("fig, cls", [(4, RobustLaw), (9, AdaptiveLaw), (19, FuzzyAdaptiveLaw)])
def test_build_law_makes_the_scenario_s_law_with_its_keys_period_and_gravity(fig, cls):
    s = load_scenario(SCENARIOS / f"fig{fig}.toml")
    law = build_law(s)
    assert type(law) is cls and law.config == s.controller and law.trajectory == s.trajectory
    assert law.period == s.run.period and law._p[k.P_G] == 9.81


def test_a_law_built_from_a_scenario_equals_one_built_from_keywords_bit_for_bit():
    s = scenario_from_dict({"run": {"period": 1e-4}, "plant": {"g": 9.8},
                            "trajectory": {"amplitude": [2.0, 2.0], "frequency": [2.0, 2.0], "offset": [-2.0, -2.0]},
                            "controller": {"law": "adaptive", "alpha": 100.0, "beta": 10.0, "lambda": -40.0,
                                           "b1": 120.0, "Lambda": [25.0, 30.0], "friction_gain": "eq21"}}, "x.toml")
    a = build_law(s)
    b = AdaptiveLaw(CosineTrajectory(amplitude=(2, 2), frequency=(2, 2), offset=(-2, -2)), 1e-4, g=9.8,
                    alpha=100, beta=10, lam=-40, b1=120, Lambda=(25, 30), friction_gain="eq21")
    np.testing.assert_array_equal(a._p, b._p)
    for i in range(50):
        assert a.step_errors(i * 1e-4, 0.01, -0.02, 0.1, 0.0) == b.step_errors(i * 1e-4, 0.01, -0.02, 0.1, 0.0)


@pytest.mark.parametrize("cls, required", [(RobustLaw, {}), (FuzzyAdaptiveLaw, {}),
                                           (AdaptiveLaw, dict(alpha=1.0, beta=1.0, lam=1.0, b1=1.0))])
def test_a_law_s_constructor_defaults_are_its_scenario_defaults(cls, required):
    # A law made without keywords and the law of a scenario that sets only `law` (and the
    # required gains) are the same law: one set of defaults.
    name = law_name(cls)
    keys = {"lambda" if k == "lam" else k: v for k, v in required.items()}
    s = scenario_from_dict({"controller": {"law": name, **keys}}, "x.toml")
    direct = cls(TRAJ, s.run.period, **required)
    assert direct.config == s.controller
    np.testing.assert_array_equal(direct._p, build_law(s)._p)
    assert direct.config.Lambda == [30.0, 30.0] and direct.config.K == [60.0, 60.0]  # docs/paper.md §A6


@pytest.mark.parametrize("cls, params, message", [
    (RobustLaw, {"form": "max"}, "RobustLaw: form: Input should be 'norm' or 'elementwise'"),
    (RobustLaw, {"K": (60, -1)}, "RobustLaw: K[1]: Input should be greater than 0"),
    (RobustLaw, {"rho": [1, 2, 3]}, "RobustLaw: rho: List should have at least 6 items"),
    (RobustLaw, {"eps_p": [0.1] * 6}, "RobustLaw: eps_p: one number in the norm form"),
    (RobustLaw, {"form": "elementwise", "eps_p": [0.1, 0.1, 0.0, 0.1, 0.1, 0.1]},
     "RobustLaw: eps_p: item [2]: Input should be greater than 0"),
    (RobustLaw, {"alpha": 1.0}, "RobustLaw: alpha: unknown key"),
    (AdaptiveLaw, {"alpah": 1.0, "beta": 1.0, "lam": 1.0, "b1": 1.0},
     "AdaptiveLaw: alpah: unknown key (did you mean alpha?)"),
    (AdaptiveLaw, {"alpha": 1.0, "beta": 1.0, "b1": 1.0}, "AdaptiveLaw: lambda: required key is missing"),
    (AdaptiveLaw, {"alpha": 1.0, "beta": 1.0, "lam": 1.0, "b1": -1.0}, "AdaptiveLaw: b1: Input should be greater than or equal to 0"),
    (FuzzyAdaptiveLaw, {"friction_gain": "eq22"}, "FuzzyAdaptiveLaw: friction_gain: Input should be 'eq13' or 'eq21'"),
    (FuzzyAdaptiveLaw, {"schedule_period": 1.5e-4}, "schedule_period must be a whole multiple"),
])
def test_a_law_s_bad_keyword_is_refused_in_one_line_naming_it(cls, params, message):
    with pytest.raises(ValueError) as err:
        cls(TRAJ, 1e-4, **params)
    assert str(err.value).startswith(message) and "\n" not in str(err.value)


def test_a_config_and_keywords_together_are_refused():
    with pytest.raises(TypeError, match="not both"):
        RobustLaw(TRAJ, 1e-4, RobustLaw.Config(), eps_p=0.02)


def test_a_broken_plug_in_is_left_out_with_a_warning_naming_it(tmp_path, monkeypatch):
    info = tmp_path / "broken_law-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: broken-law\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text("[twolink.laws]\nbroken = no_such_module_here:Law\n")
    monkeypatch.setattr(sys, "path", [str(tmp_path), *sys.path])
    laws.cache_clear()
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            found = laws()
        assert set(found) >= {"robust", "adaptive", "fuzzy"} and "broken" not in found
        assert any("twolink.laws: broken = 'no_such_module_here:Law' not loaded" in str(w.message)
                   for w in caught)
    finally:
        laws.cache_clear()
