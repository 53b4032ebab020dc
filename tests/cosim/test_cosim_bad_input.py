"""Bad input: one line "<file>: <key>: <problem>" on stderr, exit 2, no traceback, and a
previous result in the output folder left exactly as it was."""

from __future__ import annotations

import os
import subprocess

import pytest

from controller.cosim.cli import main
from cosim_helpers import RUN_SCENARIO

GOOD = """
description = "a valid scenario"
[run]
duration = 1.0
period = 1e-3
[controller]
law = "robust"
"""

# name -> (file content, dotted key named in the message, a word of the problem)
BAD_FILES = {
    "empty": ("", "(file)", "empty"),
    "blank_lines_only": ("\n\n   \n", "(file)", "empty"),
    "invalid_toml": ("[run\nduration = 1.0\n", "(TOML syntax)", "line 1"),
    "unknown_section": (GOOD + "[runn]\nduration = 1.0\n", "runn", "unknown key"),
    "unknown_key": (GOOD.replace("duration = 1.0", "duration = 1.0\ndurration = 2.0"), "run.durration", "unknown key"),
    "wrong_type_string": (GOOD.replace("period = 1e-3", 'period = "fast"'), "run.period", "number"),
    "wrong_type_bool": (GOOD.replace("duration = 1.0", "duration = true"), "run.duration", "number"),
    "negative_period": (GOOD.replace("period = 1e-3", "period = -1e-3"), "run.period", "greater than 0"),
    "nan_period": (GOOD.replace("period = 1e-3", "period = nan"), "run.period", "finite"),
    "period_does_not_divide_duration": (GOOD.replace("period = 1e-3", "period = 3e-4"), "run.period", "does not divide"),
    "period_longer_than_duration": (GOOD.replace("period = 1e-3", "period = 2.0"), "run.period", "longer"),
    "zero_log_every": (GOOD.replace("period = 1e-3", "period = 1e-3\nlog_every = 0"), "run.log_every", "greater than or equal to 1"),
    "fmi_4": (GOOD.replace("period = 1e-3", "period = 1e-3\nfmi = 4"), "run.fmi", "2 or 3"),
    "missing_law": (GOOD.replace('law = "robust"', 'K = [60.0, 60.0]'), "controller.law", "missing"),
    "unknown_law": (GOOD.replace('"robust"', '"pid"'), "controller.law", "'robust', 'adaptive' or 'fuzzy'"),
    "adaptive_without_alpha": (GOOD.replace('"robust"', '"adaptive"\nbeta = 10.0\nlambda = -40.0\nb1 = 120.0'),
                               "controller.alpha", "required"),
    "gain_of_another_law": (GOOD + "alpha = 100.0\n", "controller.alpha", "not used by law 'robust'"),
    "three_amplitudes": (GOOD + "[trajectory]\namplitude = [1.5, 1.5, 1.5]\n", "trajectory.amplitude", "at most 2"),
    "string_in_list": (GOOD + "[trajectory]\nfrequency = [1.0, \"one\"]\n", "trajectory.frequency[1]", "number"),
    "negative_mass": (GOOD + "[plant]\nm2 = -5.0\n", "plant.m2", "greater than 0"),
    "unknown_plant_parameter": (GOOD + "[plant]\nm3 = 1.0\n", "plant.m3", "unknown key"),
    "schedule_period_not_a_multiple": (
        GOOD.replace('"robust"', '"fuzzy"\nschedule_period = 1.5e-3'), "controller.schedule_period", "whole number"),
}


@pytest.fixture
def previous_result(tmp_path):
    """An output folder holding an earlier complete result; its bytes must survive."""
    out = tmp_path / "results" / "case"
    out.mkdir(parents=True)
    (out / "summary.json").write_text('{"status": "ok", "earlier": true}\n')
    return out


def _assert_one_line_and_untouched(capsys, rc, path, key, word, out):
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert rc == 2
    assert len(lines) == 1, captured.err
    assert lines[0].startswith(f"{path}: {key}: "), lines[0]
    assert word in lines[0]
    assert "Traceback" not in captured.err + captured.out
    assert (out / "summary.json").read_text() == '{"status": "ok", "earlier": true}\n'
    assert sorted(p.name for p in out.parent.iterdir()) == [out.name]  # no partial folder left


@pytest.mark.parametrize("name", sorted(BAD_FILES))
def test_bad_scenario_file_gives_one_line_and_exit_2(name, tmp_path, previous_result, fmu2_path, capsys):
    content, key, word = BAD_FILES[name]
    path = tmp_path / f"{name}.toml"
    path.write_text(content)
    rc = main([str(path), "--out", str(previous_result), "--fmu", str(fmu2_path), "--quiet"])
    _assert_one_line_and_untouched(capsys, rc, path, key, word, previous_result)


def test_missing_scenario_file(tmp_path, previous_result, fmu2_path, capsys):
    path = tmp_path / "nowhere.toml"
    rc = main([str(path), "--out", str(previous_result), "--fmu", str(fmu2_path)])
    _assert_one_line_and_untouched(capsys, rc, path, "(file)", "no such file", previous_result)


def test_scenario_that_is_not_utf8(tmp_path, previous_result, fmu2_path, capsys):
    path = tmp_path / "latin1.toml"
    path.write_bytes(b'description = "d\xe9j\xe0"\n')
    rc = main([str(path), "--out", str(previous_result), "--fmu", str(fmu2_path)])
    _assert_one_line_and_untouched(capsys, rc, path, "(file)", "UTF-8", previous_result)


def test_missing_fmu(tmp_path, previous_result, capsys):
    path = tmp_path / "good.toml"
    path.write_text(GOOD)
    fmu = tmp_path / "no" / "TwoLinkArm.fmu"
    rc = main([str(path), "--out", str(previous_result), "--fmu", str(fmu)])
    _assert_one_line_and_untouched(capsys, rc, path, "--fmu", "does not exist", previous_result)


def test_file_that_is_not_an_fmu(tmp_path, previous_result, capsys):
    path = tmp_path / "good.toml"
    path.write_text(GOOD)
    fmu = tmp_path / "garbage.fmu"
    fmu.write_bytes(b"this is not a zip archive")
    rc = main([str(path), "--out", str(previous_result), "--fmu", str(fmu)])
    _assert_one_line_and_untouched(capsys, rc, path, "fmu", "not a readable FMU", previous_result)


def test_fmi_version_that_is_not_the_fmus(tmp_path, previous_result, fmu2_path, capsys):
    path = tmp_path / "good.toml"
    path.write_text(GOOD)
    rc = main([str(path), "--out", str(previous_result), "--fmu", str(fmu2_path), "--fmi", "3"])
    _assert_one_line_and_untouched(capsys, rc, path, "fmi", "not FMI 3", previous_result)


def test_bad_override_on_the_command_line(tmp_path, previous_result, fmu2_path, capsys):
    path = tmp_path / "good.toml"
    path.write_text(GOOD)
    rc = main([str(path), "--out", str(previous_result), "--fmu", str(fmu2_path), "--set", "run.period=-1"])
    _assert_one_line_and_untouched(capsys, rc, path, "run.period", "greater than 0", previous_result)


def test_out_that_is_a_file(tmp_path, fmu2_path, capsys):
    path = tmp_path / "good.toml"
    path.write_text(GOOD)
    out = tmp_path / "taken"
    out.write_text("a file, not a folder")
    rc = main([str(path), "--out", str(out), "--fmu", str(fmu2_path)])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and err[0].startswith(f"{path}: --out: ")
    assert out.read_text() == "a file, not a folder"


@pytest.mark.parametrize("name", ["empty", "wrong_type_string", "period_does_not_divide_duration"])
def test_console_script_prints_no_traceback(name, tmp_path, fmu2_path):
    content, key, _ = BAD_FILES[name]
    path = tmp_path / f"{name}.toml"
    path.write_text(content)
    proc = subprocess.run([*RUN_SCENARIO, str(path), "--out", str(tmp_path / "out"), "--fmu", str(fmu2_path)],
                          capture_output=True, text=True, timeout=120, env={**os.environ, "PYTHONWARNINGS": "ignore"})
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [proc.stderr.strip()]
    assert proc.stderr.startswith(f"{path}: {key}: ")
    assert "Traceback" not in proc.stderr and proc.stdout == ""
    assert not (tmp_path / "out").exists()
