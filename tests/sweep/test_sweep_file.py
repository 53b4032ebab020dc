"""Sweep files: what they generate, and how bad ones are refused (one line, exit 2, no output)."""

from __future__ import annotations

import itertools
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from controller.sweep.cli import main
from controller.sweep.points import resolve_points, scenario_hash
from controller.sweep.spec import load_sweep_file

BASE = """\
description = "a base scenario for sweep tests"
[run]
duration = 1.0
period = 1e-3
log_every = 1
[plant]
d_c1 = 10.0
[controller]
law = "adaptive"
alpha = 100.0
beta = 10.0
lambda = -40.0
b1 = 120.0
"""


@pytest.fixture()
def write_sweep(tmp_path):
    (tmp_path / "base.toml").write_text(BASE)

    def write(body: str, name: str = "sweep.toml"):
        path = tmp_path / name
        path.write_text(textwrap.dedent(body))
        return path
    return write


def test_grid_is_the_product_of_the_axes_in_file_order(write_sweep):
    path = write_sweep("""
        base = "base.toml"
        [grid]
        "controller.alpha" = [10.0, 20.0, 30.0]
        controller.beta = { start = -5.0, stop = 5.0, num = 3 }
        "run.log_every" = { start = 1, stop = 7, step = 3 }
    """)
    points = resolve_points(load_sweep_file(path))
    expected = list(itertools.product([10.0, 20.0, 30.0], np.linspace(-5, 5, 3), [1, 4, 7]))
    got = [(p.values["controller.alpha"], p.values["controller.beta"], p.values["run.log_every"])
           for p in points]
    assert got == expected
    assert [p.index for p in points] == list(range(len(expected)))
    # values reach the resolved scenario, with the base type (log_every stays an integer)
    assert all(p.scenario["run"]["log_every"] == v[2] and isinstance(p.scenario["run"]["log_every"], int)
               for p, v in zip(points, expected))
    assert all(p.scenario["controller"]["beta"] == v[1] for p, v in zip(points, expected))
    assert all(p.scenario["plant"]["d_c1"] == 10.0 for p in points)  # the base is kept


def test_range_with_num_ends_exactly_on_stop(write_sweep):
    path = write_sweep("""
        base = "base.toml"
        [grid]
        "controller.alpha" = { start = 0.0, stop = 250.0, num = 21 }
    """)
    values = [p.values["controller.alpha"] for p in resolve_points(load_sweep_file(path))]
    assert values == [12.5 * i for i in range(21)]


def test_random_points_repeat_with_their_seed_and_stay_in_range(write_sweep):
    body = """
        base = "base.toml"
        [random]
        n = 50
        seed = {seed}
        ranges = {{ "controller.alpha" = [0.0, 250.0], "controller.b1" = [10.0, 20.0] }}
    """
    a = resolve_points(load_sweep_file(write_sweep(body.format(seed=7), "a.toml")))
    b = resolve_points(load_sweep_file(write_sweep(body.format(seed=7), "b.toml")))
    c = resolve_points(load_sweep_file(write_sweep(body.format(seed=8), "c.toml")))
    assert len(a) == 50 and [p.values for p in a] == [p.values for p in b]
    assert [p.values for p in a] != [p.values for p in c]
    assert all(0.0 <= p.values["controller.alpha"] <= 250.0 for p in a)
    assert all(10.0 <= p.values["controller.b1"] <= 20.0 for p in a)
    rng = np.random.default_rng(7)  # the documented draw: uniform per key, keys in file order
    alphas, b1s = rng.uniform(0.0, 250.0, 50), rng.uniform(10.0, 20.0, 50)
    assert [p.values["controller.alpha"] for p in a] == list(alphas)
    assert [p.values["controller.b1"] for p in a] == list(b1s)


def test_explicit_points_and_fixed_keys(write_sweep):
    path = write_sweep("""
        base = "base.toml"
        [fixed]
        "run.duration" = 0.5
        [[points]]
        "controller.alpha" = 10.0
        [[points]]
        "controller.alpha" = 20.0
        "plant.m_load" = 1.0
        [logs]
        points = [1]
    """)
    spec = load_sweep_file(path)
    points = resolve_points(spec)
    assert spec.varied_keys == ["controller.alpha", "plant.m_load"]
    assert [p.scenario["run"]["duration"] for p in points] == [0.5, 0.5]
    assert points[1].scenario["plant"] == {"d_c1": 10.0, "m_load": 1.0}
    assert [p.logs for p in points] == [False, True]


def test_hash_is_of_the_resolved_scenario(write_sweep):
    # 100 written as an integer resolves to the same scenario as 100.0: the same point
    spec_int = load_sweep_file(write_sweep('base = "base.toml"\n[grid]\n"controller.alpha" = [100, 50]\n', "i.toml"))
    spec_flt = load_sweep_file(write_sweep('base = "base.toml"\n[grid]\n"controller.alpha" = [100.0]\n', "f.toml"))
    p_int, p_flt = resolve_points(spec_int), resolve_points(spec_flt)
    assert p_int[0].hash == p_flt[0].hash
    assert p_int[0].hash != p_int[1].hash
    reordered = {k: p_int[0].scenario[k] for k in reversed(list(p_int[0].scenario))}
    assert scenario_hash(reordered) == p_int[0].hash


BAD = [
    # (test id, sweep body (None: no file), how the line goes on after "<sweep file>: ")
    ("unknown_top_level_key", 'base = "base.toml"\n[grdi]\n"controller.alpha" = [1.0]\n',
     "grdi: unknown key (did you mean grid?)"),
    ("mistyped_base", 'bsae = "base.toml"\n[grid]\n"controller.alpha" = [1.0]\n',
     "bsae: unknown key (did you mean base?)"),
    ("unknown_range_key", 'base = "base.toml"\n[grid]\n"controller.alpha" = {start = 0.0, stop = 1.0, nmu = 3}\n',
     "grid.controller.alpha.nmu: unknown key (did you mean grid.controller.alpha.num?)"),
    ("empty_grid", 'base = "base.toml"\n[grid]\n', "grid"),
    ("empty_value_list", 'base = "base.toml"\n[grid]\n"controller.alpha" = []\n', "grid.controller.alpha"),
    ("key_not_in_base", 'base = "base.toml"\n[grid]\n"controller.alfa" = [1.0]\n',
     "grid.controller.alfa: the base scenario base.toml has no key controller.alfa (did you mean controller.alpha?)"),
    ("mistyped_key_of_the_logs", 'base = "base.toml"\n[grid]\n"controller.alpha" = [1.0]\n[logs]\npoint = [0]\n',
     "logs.point: unknown key (did you mean logs.points?)"),
    ("mistyped_key_of_random", 'base = "base.toml"\n[random]\nn = 2\nsed = 1\n'
     'ranges = {"controller.alpha" = [0.0, 1.0]}\n', "random.sed: unknown key (did you mean random.seed?)"),
    ("key_of_another_law", 'base = "base.toml"\n[grid]\n"controller.schedule_period" = [1e-3]\n',
     "grid.controller.schedule_period"),
    ("string_for_a_number", 'base = "base.toml"\n[grid]\n"controller.alpha" = ["ten"]\n', "grid.controller.alpha"),
    ("fraction_for_an_integer", 'base = "base.toml"\n[grid]\n"run.log_every" = [1.5]\n', "grid.run.log_every"),
    ("value_the_scenario_refuses", 'base = "base.toml"\n[grid]\n"controller.alpha" = [-1.0]\n',
     "grid.controller.alpha"),
    ("missing_base_file", 'base = "nowhere.toml"\n[grid]\n"controller.alpha" = [1.0]\n', "base"),
    ("no_base_key", '[grid]\n"controller.alpha" = [1.0]\n', "base"),
    ("two_modes", 'base = "base.toml"\n[grid]\n"controller.alpha" = [1.0]\n[random]\nn = 2\nseed = 1\n', "(file)"),
    ("random_without_seed", 'base = "base.toml"\n[random]\nn = 2\nranges = {"controller.alpha" = [0.0, 1.0]}\n',
     "random.seed"),
    ("same_point_twice", 'base = "base.toml"\n[[points]]\n"controller.alpha" = 1.0\n[[points]]\n"controller.alpha" = 1\n',
     "point 1"),
    ("logs_index_beyond_the_points", 'base = "base.toml"\n[grid]\n"controller.alpha" = [1.0]\n[logs]\npoints = [3]\n',
     "logs.points"),
    ("toml_syntax", 'base = "base.toml"\n[grid\n', "(toml)"),
    ("no_sweep_file", None, "(file): no such file"),
    ("bad_base_scenario", 'base = "broken.toml"\n[grid]\n"controller.beta" = [1.0]\n',
     "base: bad base scenario: {tmp}/broken.toml: controller."),
    ("two_fmi_versions_for_one_fmu", 'base = "base.toml"\n[grid]\n"run.fmi" = [2, 3]\n',
     "--fmu: gives one FMU but the points use FMI versions [2, 3]"),
]
# A base scenario that its own validator refuses (the adaptive law needs beta, lambda, b1).
BROKEN_BASE = '[controller]\nlaw = "adaptive"\nalpha = 1.0\n'


def _one_line_and_nothing_written(captured, out, start: str) -> str:
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1, captured.err
    assert lines[0].startswith(start), lines[0]
    assert captured.out == ""
    assert not out.exists()
    return lines[0]


@pytest.mark.parametrize("body, line", [b[1:] for b in BAD], ids=[b[0] for b in BAD])
def test_bad_sweep_file_is_refused_in_one_line_and_nothing_is_written(write_sweep, tmp_path, capsys, fmu2_path,
                                                                      body, line):
    (tmp_path / "broken.toml").write_text(BROKEN_BASE)
    path = write_sweep(body) if body is not None else tmp_path / "sweep.toml"
    out = tmp_path / "out"
    assert main([str(path), "--out", str(out), "--no-progress", "--fmu", str(fmu2_path)]) == 2
    _one_line_and_nothing_written(capsys.readouterr(), out, f"{path}: {line.format(tmp=tmp_path)}")


def _not_a_zip(tmp_path):
    (tmp_path / "text.fmu").write_text("not an FMU")
    return tmp_path / "text.fmu"


BAD_FMU = [
    # (test id, the --fmu given, what the one line says after "<sweep>: --fmu: ")
    ("no_such_file", lambda tmp, fmus: tmp / "none.fmu", lambda tmp, fmus: f"{tmp / 'none.fmu'}: no such file"),
    ("a_folder", lambda tmp, fmus: tmp, lambda tmp, fmus: f"{tmp}: not a file"),
    ("not_a_zip", lambda tmp, fmus: _not_a_zip(tmp),
     lambda tmp, fmus: f"{tmp / 'text.fmu'} is not a readable FMU (File is not a zip file)"),
    ("another_fmi_version", lambda tmp, fmus: fmus[3],
     lambda tmp, fmus: f"{fmus[3]} is an FMI 3.0 FMU, not FMI 2"),
]


@pytest.mark.parametrize("given, problem", [b[1:] for b in BAD_FMU], ids=[b[0] for b in BAD_FMU])
def test_an_fmu_that_does_not_start_is_refused_in_one_line_before_any_point(write_sweep, tmp_path, capsys,
                                                                            fmu3_path, given, problem):
    path = write_sweep('base = "base.toml"\n[grid]\n"controller.alpha" = [1.0, 2.0, 3.0]\n')
    out, fmus = tmp_path / "out", {3: fmu3_path}
    assert main([str(path), "--out", str(out), "--no-progress", "--fmu", str(given(tmp_path, fmus))]) == 2
    line = _one_line_and_nothing_written(capsys.readouterr(), out, f"{path}: --fmu: ")
    assert line == f"{path}: --fmu: {problem(tmp_path, fmus)}"


BAD_OPTIONS = [
    # (test id, options after the sweep file, what argparse's last line says)
    ("zero_workers", ["--workers", "0"], "argument --workers: must be a positive integer"),
    ("logs_not_indexes", ["--logs", "first"], "argument --logs: expected 'all' or point indexes like 0,3,7"),
    ("negative_log_index", ["--logs", "-1"], "argument --logs: point indexes start at 0"),
    ("fmu_given_twice", ["--fmu", "a.fmu", "--fmu", "b.fmu"], "argument --fmu: given twice (it may be given once)"),
    ("out_given_twice", ["--out", "a", "--out", "b"], "argument --out: given twice (it may be given once)"),
    ("unknown_option", ["--colour"], "unrecognized arguments: --colour"),
]


@pytest.mark.parametrize("options, problem", [b[1:] for b in BAD_OPTIONS], ids=[b[0] for b in BAD_OPTIONS])
def test_bad_option_is_refused_in_one_line(write_sweep, tmp_path, capsys, options, problem):
    path = write_sweep('base = "base.toml"\n[grid]\n"controller.alpha" = [1.0]\n')
    with pytest.raises(SystemExit) as exit_:
        main([str(path), *options])
    assert exit_.value.code == 2
    assert capsys.readouterr().err.strip().splitlines()[-1] == f"run-sweep: error: {problem}"
    assert not (tmp_path / "results").exists()


def test_logs_may_be_repeated_and_the_points_add_up():
    from controller.sweep.cli import build_parser

    parse = build_parser().parse_args
    assert parse(["s.toml", "--logs", "3,1", "--logs", "2"]).logs == (1, 2, 3)
    assert parse(["s.toml", "--logs", "3", "--logs", "all"]).logs == "all"
    assert parse(["s.toml"]).logs is None


COMMAND_LINES = [
    # (test id, the sweep's grid, --fmu (None: none given), the one line after "<sweep file>: ")
    ("key_not_in_base", '"controller.alfa" = [1.0]', None,
     "grid.controller.alfa: the base scenario base.toml has no key controller.alfa (did you mean controller.alpha?)"),
    ("fmu_not_an_fmu", '"controller.alpha" = [1.0, 2.0]', "text.fmu",
     "--fmu: {tmp}/text.fmu is not a readable FMU (File is not a zip file)"),
]


@pytest.mark.parametrize("grid, fmu, line", [c[1:] for c in COMMAND_LINES], ids=[c[0] for c in COMMAND_LINES])
def test_command_refuses_bad_input_in_one_line_without_a_traceback(write_sweep, tmp_path, grid, fmu, line):
    path = write_sweep(f'base = "base.toml"\n[grid]\n{grid}\n')
    (tmp_path / "text.fmu").write_text("not an FMU")
    options = ["--fmu", str(tmp_path / fmu)] if fmu else []
    proc = subprocess.run([sys.executable, "-m", "controller.sweep.cli", str(path), "--out", str(tmp_path / "out"),
                           *options], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert proc.stderr.splitlines() == [f"{path}: {line.format(tmp=tmp_path)}"]
    assert proc.stdout == "" and not (tmp_path / "out").exists()


def test_help_lists_every_exit_status_and_version_answers():
    from importlib.metadata import version

    run = [str(Path(sys.executable).parent / "run-sweep")]
    help_text = subprocess.run([*run, "--help"], capture_output=True, text=True, timeout=120, check=True).stdout
    statuses = help_text.split("exit status:")[1]
    # 0 done, 1 failed rows, 2 bad input, 3 a bug, 128 + SIGINT, 128 + SIGTERM
    assert [int(line.split()[0]) for line in statuses.splitlines() if line[:3].strip().isdigit()] == [
        0, 1, 2, 3, 130, 143]
    assert "--retry-failed" in statuses and "SIGTERM" in statuses
    assert "except --logs" in help_text  # which option may be repeated
    answer = subprocess.run([*run, "--version"], capture_output=True, text=True, timeout=120, check=True).stdout
    assert answer.strip() == f"run-sweep {version('twolink-robust-fuzzy')}"
