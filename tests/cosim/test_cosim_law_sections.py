"""The [controller] and [trajectory] tables: one model per law and per kind, chosen by `law` and
`kind`; every bad input is one line naming the key; a change of law or kind by override()
drops the keys the new one does not use and says so."""

from __future__ import annotations

import pytest

from controller.cosim.scenario import LAW_KEYS, ScenarioError, load_scenario, override, scenario_from_dict
from cosim_helpers import SCENARIOS

GAINS = {"alpha": 100.0, "beta": 10.0, "lambda": -40.0, "b1": 120.0}

# [controller] table -> (key named, the problem as the message says it)
CONTROLLER_ERRORS = [
    ({}, "controller.law", "required key is missing"),
    ({"law": "pid"}, "controller.law", "unknown law 'pid': expected 'robust', 'adaptive' or 'fuzzy'"),
    ({"law": 3}, "controller.law", "unknown law 3"),
    ({"law": "robust", "alpha": 1.0}, "controller.alpha", "not used by law 'robust'"),
    ({"law": "robust", "eps_d": 0.01}, "controller.eps_d", "not used by law 'robust'"),
    ({"law": "robust", "schedule_period": 1e-3}, "controller.schedule_period", "not used by law 'robust'"),
    ({"law": "fuzzy", "lambda": -40.0}, "controller.lambda", "not used by law 'fuzzy'"),
    ({"law": "adaptive", "schedule_period": 1e-3, **GAINS}, "controller.schedule_period",
     "not used by law 'adaptive'"),
    ({"law": "robust", "gamma": 1.0}, "controller.gamma", "unknown key"),
    ({"law": "adaptive", **{k: v for k, v in GAINS.items() if k != "alpha"}}, "controller.alpha",
     "required for law 'adaptive'"),
    ({"law": "adaptive", **{k: v for k, v in GAINS.items() if k != "lambda"}}, "controller.lambda",
     "required for law 'adaptive'"),
    ({"law": "adaptive", **GAINS, "b1": -1.0}, "controller.b1", "greater than or equal to 0"),
    ({"law": "adaptive", **GAINS, "beta": "ten"}, "controller.beta", "valid number"),
    ({"law": "robust", "Lambda": [30.0, -1.0]}, "controller.Lambda[1]", "greater than 0"),
    ({"law": "robust", "K": [60.0]}, "controller.K", "at least 2 items"),
    ({"law": "robust", "form": "max"}, "controller.form", "'norm' or 'elementwise'"),
    ({"law": "robust", "eps_p": [0.01] * 6}, "controller.eps_p", "one number in the norm form"),
    ({"law": "robust", "form": "elementwise", "eps_p": [0.01] * 5}, "controller.eps_p", "at least 6 items"),
    ({"law": "robust", "form": "elementwise", "eps_p": [0.01, 0.01, 0.0, 0.01, 0.01, 0.01]},
     "controller.eps_p", "item [2]: Input should be greater than 0"),
    ({"law": "robust", "rho": [5.0, 7.29, 6.25, -1.0, 5.0, 6.25]}, "controller.rho[3]", "greater than or equal to 0"),
    ({"law": "fuzzy", "friction_gain": "eq22"}, "controller.friction_gain", "'eq13' or 'eq21'"),
    ({"law": "fuzzy", "schedule_period": 1.5e-4}, "controller.schedule_period",
     "0.00015 s is not a whole number of run.period = 0.0001 s"),
    ({"law": "fuzzy", "schedule_period": -1e-3}, "controller.schedule_period", "greater than 0"),
]

# [trajectory] table -> (key named, problem)
TRAJECTORY_ERRORS = [
    ({"kind": "spline"}, "trajectory.kind", "unknown kind 'spline': expected 'cosine' or 'quintic'"),
    ({"amplitude": [1.5, 1.5, 1.5]}, "trajectory.amplitude", "at most 2 items"),
    ({"kind": "cosine", "end": [1.0, 1.0]}, "trajectory.end", "not used by kind 'cosine'"),
    ({"kind": "cosine", "phase": 1.0}, "trajectory.phase", "unknown key"),
    ({"kind": "quintic", "duration": [1.0, 1.0]}, "trajectory.end", "required for kind 'quintic'"),
    ({"kind": "quintic", "end": [1.0, 1.0]}, "trajectory.duration", "required for kind 'quintic'"),
    ({"kind": "quintic", "end": [1.0, 1.0], "duration": [1.0, 0.0]}, "trajectory.duration[1]", "greater than 0"),
    ({"kind": "quintic", "end": [1.0, 1.0], "duration": [1.0, 1.0], "amplitude": [1.0, 1.0]},
     "trajectory.amplitude", "not used by kind 'quintic'"),
    ({"kind": "quintic", "end": [1.0, float("nan")], "duration": [1.0, 1.0]}, "trajectory.end[1]", "finite"),
]


def _refusal(raw: dict) -> ScenarioError:
    with pytest.raises(ScenarioError) as err:
        scenario_from_dict(raw, "case.toml")
    return err.value


@pytest.mark.parametrize("table, key, problem", CONTROLLER_ERRORS, ids=[str(r[0]) for r in CONTROLLER_ERRORS])
def test_a_bad_controller_table_is_one_line_naming_the_key(table, key, problem):
    err = _refusal({"run": {"duration": 1.0, "period": 1e-4}, "controller": table})
    assert (err.source, err.key) == ("case.toml", key) and problem in err.problem
    assert "\n" not in str(err) and str(err).startswith(f"case.toml: {key}: ")


@pytest.mark.parametrize("table, key, problem", TRAJECTORY_ERRORS, ids=[str(r[0]) for r in TRAJECTORY_ERRORS])
def test_a_bad_trajectory_table_is_one_line_naming_the_key(table, key, problem):
    err = _refusal({"trajectory": table, "controller": {"law": "robust"}})
    assert (err.source, err.key) == ("case.toml", key) and problem in err.problem
    assert "\n" not in str(err)


def test_a_controller_that_is_not_a_table_is_named():
    err = _refusal({"controller": 3})
    assert err.key == "controller" and "\n" not in str(err)


def test_law_keys_are_the_fields_of_each_law_s_configuration():
    common = {"law", "Lambda", "K", "eps_p", "form", "pi0", "rho"}
    assert LAW_KEYS == {"robust": common,
                        "adaptive": common | {"eps_d", "friction_gain", "alpha", "beta", "lambda", "b1"},
                        "fuzzy": common | {"eps_d", "friction_gain", "schedule_period", "scheduler"}}


def test_a_trajectory_table_without_kind_is_the_paper_s_cosine():
    s = scenario_from_dict({"trajectory": {"amplitude": [2.0, 2.0]}, "controller": {"law": "robust"}})
    assert s.trajectory.kind == "cosine" and s.to_dict()["trajectory"]["offset"] == [-1.5, -1.5]


def test_a_quintic_scenario_resolves_with_its_start_default_and_round_trips():
    s = scenario_from_dict({"trajectory": {"kind": "quintic", "end": [1, -1], "duration": [2.0, 2.0]},
                            "controller": {"law": "robust"}})
    d = s.to_dict()
    assert d["trajectory"] == {"kind": "quintic", "start": [0.0, 0.0], "end": [1.0, -1.0], "duration": [2.0, 2.0]}
    assert scenario_from_dict(d).to_dict() == d


# --- override(): a change of law or kind --------------------------------------------------

def _override(name, changes):
    notes = []
    s = override(load_scenario(SCENARIOS / f"{name}.toml"), changes, note=notes.append)
    return s, notes


def test_switching_an_adaptive_scenario_to_robust_drops_the_adaptive_keys_in_one_note():
    s, notes = _override("fig9", {"controller.law": "robust"})
    assert s.to_dict()["controller"] == {"law": "robust", "Lambda": [30.0, 30.0], "K": [60.0, 60.0],
                                         "form": "norm", "eps_p": 0.01}
    assert notes == [f"{SCENARIOS / 'fig9.toml'}: controller.law: law 'robust' does not use controller.eps_d, "
                     "controller.friction_gain, controller.alpha, controller.beta, controller.lambda, "
                     "controller.b1: dropped"]


def test_switching_keeps_the_keys_both_laws_use_with_their_values():
    s, notes = _override("fig9", {"controller.law": "fuzzy", "controller.eps_p": 0.02})
    c = s.to_dict()["controller"]
    assert c["law"] == "fuzzy" and c["eps_p"] == 0.02 and c["friction_gain"] == "eq13"
    assert notes == [f"{SCENARIOS / 'fig9.toml'}: controller.law: law 'fuzzy' does not use controller.alpha, "
                     "controller.beta, controller.lambda, controller.b1: dropped"]


def test_switching_with_a_key_the_new_law_does_not_use_is_refused_naming_it():
    with pytest.raises(ScenarioError) as err:
        _override("fig9", {"controller.law": "robust", "controller.alpha": 5.0})
    assert (err.value.key, err.value.problem) == ("controller.alpha", "not used by law 'robust'")


def test_switching_a_robust_scenario_to_adaptive_asks_for_the_gains():
    with pytest.raises(ScenarioError) as err:
        _override("fig4", {"controller.law": "adaptive"})
    assert (err.value.key, err.value.problem) == ("controller.alpha", "required for law 'adaptive'")
    s, notes = _override("fig4", {"controller.law": "adaptive", **{f"controller.{k}": v for k, v in GAINS.items()}})
    assert s.controller.law == "adaptive" and s.controller.lam == -40.0 and notes == []


def test_switching_to_an_unknown_law_names_the_law():
    with pytest.raises(ScenarioError) as err:
        _override("fig9", {"controller.law": "pid"})
    assert err.value.key == "controller.law" and "unknown law 'pid'" in err.value.problem


def test_switching_the_trajectory_kind_drops_the_cosine_keys():
    s, notes = _override("fig5", {"trajectory.kind": "quintic", "trajectory.end": [-1.0, 0.5],
                                  "trajectory.duration": [1.0, 1.0]})
    assert s.trajectory.kind == "quintic" and s.trajectory.end == [-1.0, 0.5]
    assert notes == [f"{SCENARIOS / 'fig5.toml'}: trajectory.kind: kind 'quintic' does not use "
                     "trajectory.amplitude, trajectory.frequency, trajectory.offset: dropped"]


def test_an_override_that_keeps_the_law_drops_nothing_and_says_nothing():
    s, notes = _override("fig9", {"controller.law": "adaptive", "controller.alpha": 50.0})
    assert s.controller.alpha == 50.0 and s.controller.beta == 100.0 and notes == []
