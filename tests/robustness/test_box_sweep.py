"""Sweep files of kind [box]: samples x cases, the same samples for every case by
construction, each point the scenario Box.scenario makes, and bad files in one line."""

import textwrap
from pathlib import Path

import pytest

from controller.robustness.box import load_box
from controller.sweep.cli import main
from controller.sweep.points import resolve_points, scenario_hash
from controller.sweep.spec import load_sweep_file

ROOT = Path(__file__).resolve().parents[2]
BOX = ROOT / "scenarios" / "robustness" / "box.toml"
STUDY = ROOT / "scenarios" / "robustness" / "study.sweep.toml"


def _sweep(tmp_path, body, name="s.sweep.toml"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(body))
    return path


def test_every_case_runs_on_every_sample_and_each_point_is_its_box_scenario(tmp_path):
    path = _sweep(tmp_path, f"""
        [box]
        file = "{BOX}"
        n = 4
        seed = 3
        method = "saltelli"
        cases = ["table1", "robust"]
        [fixed]
        "run.duration" = 0.1
    """)
    spec = load_sweep_file(path)
    points = resolve_points(spec)
    box = load_box(BOX).with_fixed({"run.duration": 0.1})
    unit = box.sample(4, 3, "saltelli")
    assert len(points) == len(unit) * 2 == 4 * (box.dimension + 2) * 2
    assert spec.varied_keys == ["case", "sample", *box.names]
    for point in points:
        sample, case = point.values["sample"], point.values["case"]
        assert point.index == 2 * sample + ["table1", "robust"].index(case)
        assert point.values == {"case": case, "sample": sample, **box.values(unit[sample])}
        expected = box.scenario(unit[sample], case).to_dict()
        assert point.scenario == expected and point.hash == scenario_hash(expected)
        assert point.scenario["run"]["duration"] == 0.1
    # the same samples in both cases: their plants are equal row for row
    by_case = {c: [p.scenario["plant"] for p in points if p.values["case"] == c] for c in ("table1", "robust")}
    assert by_case["table1"] == by_case["robust"]


def test_the_committed_study_has_at_least_ten_thousand_samples_in_saltellis_design():
    spec = load_sweep_file(STUDY)
    assert spec.mode == "box" and spec.box_method == "saltelli"
    assert spec.box_n * (spec.box.dimension + 2) >= 10_000
    assert list(spec.box_cases) == ["robust", "adaptive", "table1", "best_fixed", "tuned"]


BAD = [
    ('[box]\nfile = "{box}"\nn = 4\nseed = 1\nmethod = "halton"\n', "box.method: must be one of 'sobol', 'saltelli'"),
    ('[box]\nfile = "{box}"\nn = 0\nseed = 1\n', "box.n: must be a positive integer"),
    ('[box]\nfile = "{box}"\nn = 4\n', "box.seed: must be a non-negative integer"),
    ('[box]\nfile = "{box}"\nn = 4\nseed = 1\ncases = ["tabel1"]\n', "box.cases[0]: no case 'tabel1' in the box (did you mean"),
    ('[box]\nfile = "{box}"\nn = 4\nseed = 1\nsed = 2\n', "box.sed: unknown key (did you mean box.seed?)"),
    ('[box]\nfile = "nowhere.toml"\nn = 4\nseed = 1\n', "box.file: bad box file: "),
    ('base = "../fig19.toml"\n[box]\nfile = "{box}"\nn = 4\nseed = 1\n', "base: a box sweep takes its base"),
    ('[box]\nfile = "{box}"\nn = 4\nseed = 1\n[fixed]\n"plant.m2" = 5.0\n', "fixed.plant.m2: is also varied in [box]"),
    ('[box]\nfile = "{box}"\nn = 4\nseed = 1\n[fixed]\n"run.duration" = -1.0\n', "fixed: refused by the scenario: run.duration"),
]


@pytest.mark.parametrize("body, line", BAD)
def test_a_bad_box_sweep_is_one_line_and_writes_nothing(tmp_path, capsys, body, line):
    path = _sweep(tmp_path, body.format(box=BOX))
    out = tmp_path / "out"
    assert main([str(path), "--out", str(out), "--no-progress"]) == 2
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"{path}: {line}"), captured.err
    assert not out.exists()
