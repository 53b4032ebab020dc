"""The worst-case search on a one-factor box whose factor is an integer (the measurement delay,
0 to 4 control periods, on best_fixed at the stability edge, 0.3-s runs): every value of the
factor is also run here through run_scenario and scored by the badness written again; the
search must find the worst of them exactly, and its worst.toml, run by run-scenario, must give
the journal's numbers. Bad input is one line."""

from __future__ import annotations

import json
import textwrap
from pathlib import Path

import pytest

from controller.cosim import run_scenario
from controller.cosim.scenario import load_scenario, override
from controller.robustness.search_cli import main
from controller.robustness.worst_case import WorstCaseSearch, search_worst_case

REPO = Path(__file__).resolve().parents[2]
DURATION = 0.3
DELAYS = range(5)
GAINS = {"controller.law": "adaptive", "controller.alpha": 50.0, "controller.beta": 104.0,
         "controller.lambda": 10.0, "controller.b1": 120.0}


def box_file(folder: Path) -> Path:
    path = folder / "delay.box.toml"
    path.write_text(textwrap.dedent(f"""
        description = "one factor: the measurement delay"
        base = "{REPO / 'scenarios' / 'fig19.toml'}"
        [fixed]
        "run.duration" = {DURATION}
        [factors.delay]
        key = "plant.measurement_delay"
        low = 0
        high = {max(DELAYS)}
        integer = true
        [cases.best_fixed]
        {chr(10).join(f'"{k}" = {json.dumps(v)}' for k, v in GAINS.items())}
    """))
    return path


def badness(summary: dict, error_bound: float = 1.0) -> float:
    """Written again: a finished run's larger max |e|; a diverged one error_bound (2 - t / T)."""
    if summary["status"] == "ok":
        return max(summary["max_abs_e1"], summary["max_abs_e2"])
    return error_bound * (2.0 - summary["t_end"] / DURATION)


@pytest.fixture(scope="module")
def searched(tmp_path_factory, fmu2_path):
    folder = tmp_path_factory.mktemp("worst")
    search = WorstCaseSearch(box_file(folder), "best_fixed", evaluations=13, seed=2, batch=6)
    outcome = search_worst_case(search, folder / "out", workers=1, fmu_path=fmu2_path, progress=False)
    return folder, outcome


@pytest.fixture(scope="module")
def grid(fmu2_path):
    base = load_scenario(REPO / "scenarios" / "fig19.toml")
    return {d: run_scenario(override(base, {"run.duration": DURATION, "plant.measurement_delay": d, **GAINS}),
                            None, fmu_path=fmu2_path, logs=False)
            for d in DELAYS}


def test_the_search_finds_the_worst_delay_of_the_grid_exactly(searched, grid):
    folder, outcome = searched
    summary = json.loads((folder / "out" / "summary.json").read_text())
    assert summary["status"] == "complete" and summary["evaluations"] == outcome.budget == 13
    scores = {d: badness(s) for d, s in grid.items()}
    assert len(set(scores.values())) > 1  # the factor matters: a search has something to find
    worst = max(scores, key=scores.get)
    assert summary["worst"]["badness"] == scores[worst]
    assert summary["worst"]["keys"] == {"plant.measurement_delay": worst}
    assert summary["start"]["keys"] == {"plant.measurement_delay": 2}  # the box's centre


def test_the_worst_scenario_file_reruns_to_the_journals_numbers(searched, fmu2_path):
    folder, _ = searched
    worst = json.loads((folder / "out" / "summary.json").read_text())["worst"]
    again = run_scenario(folder / "out" / "worst.toml", None, fmu_path=fmu2_path, logs=False)
    assert again["status"] == worst["status"]
    for key in ("t_end", "max_abs_e1", "max_abs_e2"):
        assert again[key] == worst[key]


def test_the_history_has_every_evaluation_with_its_point_and_figures(searched):
    import pandas as pd

    folder, _ = searched
    history = pd.read_parquet(folder / "out" / "history.parquet")
    assert list(history["evaluation"]) == list(range(13))
    assert history["plant.measurement_delay"].isin(DELAYS).all()
    assert ((history["unit.delay"] >= 0) & (history["unit.delay"] <= 1)).all()
    assert (history["badness"] <= json.loads((folder / "out" / "summary.json").read_text())["worst"]["badness"]).all()


def test_a_search_goes_on_from_its_journal_and_refuses_another_problem(searched, tmp_path, fmu2_path):
    import shutil

    from controller.errors import InputError

    folder, _ = searched
    out = tmp_path / "out"
    shutil.copytree(folder / "out", out)
    again = search_worst_case(WorstCaseSearch(box_file(folder), "best_fixed", evaluations=13, seed=2, batch=6),
                              out, workers=1, fmu_path=fmu2_path, progress=False)
    assert again.ran == 0 and again.evaluations == 13
    with pytest.raises(InputError, match="another search"):
        search_worst_case(WorstCaseSearch(box_file(folder), "best_fixed", evaluations=13, seed=3, batch=6),
                          out, workers=1, fmu_path=fmu2_path, progress=False)


@pytest.mark.parametrize("argv, key, words", [
    (["--case", "nobody"], "--case", "no case 'nobody'"),
    (["--case", "best_fixed", "--sigma0", "2"], "--sigma0", "(0, 1]"),
])
def test_bad_input_is_one_line_and_exit_2(tmp_path, capsys, argv, key, words):
    box = box_file(tmp_path)
    assert main([str(box), *argv, "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f": {key}: " in err and words in err, err
    assert not (tmp_path / "out").exists()


def test_a_bad_box_is_its_own_one_line(tmp_path, capsys):
    box = tmp_path / "bad.box.toml"
    box.write_text('base = "nowhere.toml"\n')
    assert main([str(box), "--case", "x"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"{box}: base: "), err


def test_a_folder_of_the_users_is_refused(tmp_path, capsys):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    assert main([str(box_file(tmp_path)), "--case", "best_fixed", "--out", str(out)]) == 2
    assert "did not write" in capsys.readouterr().err
    assert sorted(p.name for p in out.iterdir()) == ["notes.txt"]
