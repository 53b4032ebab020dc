"""Tuning files: what a good one resolves to, and how bad ones are refused (one line
``file: key: problem`` on stderr, exit 2, no output folder)."""

from __future__ import annotations

import textwrap
from pathlib import Path

import pytest

from controller.tuning.cli import main
from controller.tuning.spec import load_tuning_file

REPO = Path(__file__).resolve().parents[2]

SCENARIOS = f"""
[[scenarios]]
file = "{REPO / 'scenarios' / 'fig13.toml'}"
set = {{ "run.duration" = 0.2 }}
"""
GOOD = SCENARIOS + """
[vary]
consequents = ["alpha"]
[vary.input_scale]
e1 = [1e-4, 1.0]
[budget]
evaluations = 5
"""
BUDGET = "\n[budget]\nevaluations = 5\n"
VARY = "\n[vary]\nconsequents = [\"alpha\"]\n"


def test_a_good_file_resolves_its_scenarios_with_their_overrides(tmp_path):
    path = tmp_path / "t.tune.toml"
    path.write_text(GOOD)
    spec = load_tuning_file(path)
    assert spec.stem == "t"
    (s,) = spec.scenarios
    assert s.name == "fig13" and s.weight == 1.0
    assert s.scenario["run"]["duration"] == 0.2
    assert s.scenario["controller"]["law"] == "fuzzy"
    assert spec.file.objective.metric == "max_abs_e" and spec.file.objective.combine == "geometric_mean"
    assert spec.start_path is None


BAD = [
    # (file content, the key the message names, words of the problem)
    ("", "scenarios", "required key is missing"),
    ("scenarios = 3" + VARY + BUDGET, "scenarios", "list"),
    ("scenarios = []" + VARY + BUDGET, "scenarios", "at least 1"),
    ('[[scenarios]]\nfile = "nowhere.toml"' + VARY + BUDGET, "scenarios[0].file", "no such file"),
    ('[[scenarios]]\nfile = "{fig11}"' + VARY + BUDGET, "scenarios[0].file", "no fuzzy scheduler"),
    (SCENARIOS.replace("weight", "w") + "weight = -1.0" + VARY + BUDGET, "scenarios[0].weight",
     "greater than 0"),
    (SCENARIOS.replace('"run.duration" = 0.2', '"run.nonsense" = 1') + VARY + BUDGET,
     "scenarios[0].set.run.nonsense", "unknown key"),
    (SCENARIOS + '[[scenarios]]\nfile = "{fig13}"' + VARY + BUDGET, "scenarios[1].name", "names two scenarios"),
    (SCENARIOS + "color = 1" + VARY + BUDGET, "scenarios[0].color", "unknown key"),
    ("surprise = 1" + SCENARIOS + VARY + BUDGET, "surprise", "unknown key"),
    # a required key missing because it is mistyped: the mistyped key is named
    (SCENARIOS + VARY + "[budgett]\nevaluations = 5", "budgett", "unknown key (did you mean budget?)"),
    (SCENARIOS.replace("file =", "fiel =") + VARY + BUDGET, "scenarios[0].fiel",
     "unknown key (did you mean scenarios[0].file?)"),
    (SCENARIOS + VARY + BUDGET + "[objective]\nmetrc = \"ise\"", "objective.metrc",
     "unknown key (did you mean objective.metric?)"),
    (SCENARIOS.replace('"run.duration" = 0.2', '"run.duratoin" = 0.2') + VARY + BUDGET,
     "scenarios[0].set.run.duratoin", "unknown key (did you mean run.duration?)"),
    (SCENARIOS + BUDGET, "vary", "required key is missing"),
    (SCENARIOS + "[vary]\n" + BUDGET, "vary", "nothing may change"),
    (SCENARIOS + '[vary]\nconsequents = ["gamma"]' + BUDGET, "vary.consequents[0]", "alpha"),
    (SCENARIOS + '[vary]\nconsequents = ["alpha", "alpha"]' + BUDGET, "vary.consequents", "named twice"),
    (SCENARIOS + "[vary.input_scale]\ne3 = [0.1, 1.0]" + BUDGET, "vary.input_scale.e3", "e1"),
    (SCENARIOS + "[vary.input_scale]\ne1 = [0.0, 1.0]" + BUDGET, "vary.input_scale.e1[0]", "greater than 0"),
    (SCENARIOS + "[vary.input_scale]\ne1 = [1.0, 0.1]" + BUDGET, "vary.input_scale", "lower bound must be below"),
    (SCENARIOS + "[vary.centres]\nalpha = [0.0]" + BUDGET, "vary.centres.alpha", "at least 2"),
    (SCENARIOS + "[vary.centres]\nbeta = [5.0, 5.0]" + BUDGET, "vary.centres", "lower bound must be below"),
    (SCENARIOS + VARY, "budget", "required key is missing"),
    (SCENARIOS + VARY + "[budget]\nevaluations = 1", "budget.evaluations", "greater than or equal to 2"),
    (SCENARIOS + VARY + "[budget]\nevaluations = 10.5", "budget.evaluations", "integer"),
    (SCENARIOS + VARY + "[budget]\nevaluations = 10\nbatch = 1", "budget.batch", "greater than or equal to 2"),
    (SCENARIOS + VARY + BUDGET + '[objective]\nmetric = "itae"', "objective.metric", "max_abs_e"),
    (SCENARIOS + VARY + BUDGET + '[objective]\ncombine = "sum"', "objective.combine", "geometric_mean"),
    (SCENARIOS + VARY + BUDGET + '[objective]\nmetric = "ss_max_abs_e"', "objective.metric",
     "run.duration > run.settling_time"),
    (SCENARIOS + VARY + BUDGET + "[objective]\ndivergence_score = 0.0", "objective.divergence_score",
     "greater than 0"),
    (SCENARIOS + VARY + BUDGET + '[optimiser]\nname = "grid"', "optimiser.name", "cma"),
    (SCENARIOS + VARY + BUDGET + "[optimiser]\nseed = 0", "optimiser.seed", "greater than or equal to 1"),
    (SCENARIOS + VARY + BUDGET + "[optimiser]\nsigma0 = 2.0", "optimiser.sigma0", "less than or equal to 1"),
    (SCENARIOS + VARY + BUDGET + '[start]\nscheduler = "missing.toml"', "start.scheduler", "missing.toml"),
    ("this is = not TOML [", "(file)", "not valid TOML"),
]


@pytest.mark.parametrize("body, key, words", BAD, ids=[f"{i}-{row[1]}" for i, row in enumerate(BAD)])
def test_a_bad_tuning_file_is_one_line_and_exit_2(tmp_path, capsys, body, key, words):
    path = tmp_path / "bad.tune.toml"
    path.write_text(textwrap.dedent(body).replace("{fig11}", str(REPO / "scenarios" / "fig11.toml"))
                    .replace("{fig13}", str(REPO / "scenarios" / "fig13.toml")))
    out = tmp_path / "out"
    assert main([str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1, err
    assert err.startswith(f"{path}: {key}: "), err
    assert words in err, err
    assert not out.exists()


def test_a_missing_tuning_file_is_one_line_and_exit_2(tmp_path, capsys):
    assert main([str(tmp_path / "none.tune.toml")]) == 2
    assert capsys.readouterr().err == f"{tmp_path / 'none.tune.toml'}: (file): no such file\n"


@pytest.mark.parametrize("argv", [["--workers", "0"], ["--workers", "x"], ["--out", "a", "--out", "b"]])
def test_a_bad_option_is_refused_with_exit_2(tmp_path, argv):
    path = tmp_path / "t.tune.toml"
    path.write_text(GOOD)
    with pytest.raises(SystemExit) as stop:
        main([str(path), *argv])
    assert stop.value.code == 2


def test_help_lists_the_exit_codes_and_version_answers(capsys):
    with pytest.raises(SystemExit):
        main(["--help"])
    text = capsys.readouterr().out
    for code in ("0", "1", "2", "3", "130", "143"):
        assert f"\n  {code} " in text
    with pytest.raises(SystemExit):
        main(["--version"])
    assert capsys.readouterr().out.startswith("tune-fuzzy ")


def test_the_committed_tuning_file_tunes_on_figs_13_and_19_as_committed():
    from controller.cosim.scenario import load_scenario

    spec = load_tuning_file(REPO / "scenarios" / "tuned" / "fig13_fig19.tune.toml")
    assert [s.name for s in spec.scenarios] == ["fig13", "fig19"]
    for s in spec.scenarios:
        committed = load_scenario(REPO / "scenarios" / f"{s.name}.toml").to_dict()
        committed["controller"].pop("scheduler", None)  # each candidate's own
        assert s.scenario == committed
        assert s.scenario["run"]["period"] == 1e-4 and s.scenario["run"]["duration"] == 10.0
    assert spec.file.objective.metric == "max_abs_e" and spec.file.objective.combine == "geometric_mean"
    assert set(spec.file.vary.centres) == {"alpha", "beta", "lambda", "b1"}
    assert spec.file.vary.consequents == ["alpha", "beta", "lambda", "b1"]
