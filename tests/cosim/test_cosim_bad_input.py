"""Bad input: one line "<file>: <key>: <problem>" on stderr, exit 2, no traceback, and a
previous result in the output folder left exactly as it was."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

import pytest

from controller.cosim.cli import main
from cosim_helpers import EARLIER_SUMMARY, RUN_SCENARIO, write_earlier_result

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
    "unknown_section": (GOOD + "[runn]\nduration = 1.0\n", "runn", "unknown key (did you mean run?)"),
    "unknown_key": (GOOD.replace("duration = 1.0", "duration = 1.0\ndurration = 2.0"), "run.durration",
                    "unknown key (did you mean run.duration?)"),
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
    # a required key missing because it is mistyped: the mistyped key is named
    "adaptive_with_alpha_mistyped": (
        GOOD.replace('"robust"', '"adaptive"\nalpah = 100.0\nbeta = 10.0\nlambda = -40.0\nb1 = 120.0'),
        "controller.alpah", "unknown key (did you mean controller.alpha?)"),
    "mistyped_gain_of_a_law_that_has_it": (
        GOOD.replace('"robust"', '"adaptive"\nalpha = 100.0\nbeta = 10.0\nlambda = -40.0\nb1 = 120.0\nbeat = 1.0'),
        "controller.beat", "unknown key (did you mean controller.beta?)"),
    "mistyped_section_of_a_required_key": (GOOD.replace("[controller]", "[contoller]"), "contoller",
                                           "unknown key (did you mean controller?)"),
    "gain_of_another_law": (GOOD + "alpha = 100.0\n", "controller.alpha", "not used by law 'robust'"),
    "three_amplitudes": (GOOD + "[trajectory]\namplitude = [1.5, 1.5, 1.5]\n", "trajectory.amplitude", "at most 2"),
    "string_in_list": (GOOD + "[trajectory]\nfrequency = [1.0, \"one\"]\n", "trajectory.frequency[1]", "number"),
    "negative_mass": (GOOD + "[plant]\nm2 = -5.0\n", "plant.m2", "greater than 0"),
    "unknown_plant_parameter": (GOOD + "[plant]\nm3 = 1.0\n", "plant.m3", "unknown key"),
    # what a real loop has (docs/fmu.md#the-measurement): bounded as the FMU bounds it
    "negative_noise_std": (GOOD + "[plant]\nq_noise_std = -1e-4\n", "plant.q_noise_std", "greater than or equal to 0"),
    "delay_above_its_bound": (GOOD + "[plant]\nmeasurement_delay = 101\n", "plant.measurement_delay",
                              "less than or equal to 100"),
    "fractional_delay": (GOOD + "[plant]\nmeasurement_delay = 1.5\n", "plant.measurement_delay", "integer"),
    "negative_seed": (GOOD + "[plant]\nnoise_seed = -1\n", "plant.noise_seed", "greater than or equal to 0"),
    "negative_torque_limit": (GOOD + "[plant]\ntau_max1 = -10.0\n", "plant.tau_max1", "greater than or equal to 0"),
    "schedule_period_not_a_multiple": (
        GOOD.replace('"robust"', '"fuzzy"\nschedule_period = 1.5e-3'), "controller.schedule_period", "whole number"),
    "missing_scheduler_file": (
        GOOD.replace('"robust"', '"fuzzy"\nscheduler = "no_such_scheduler.toml"'), "controller.scheduler",
        "no_such_scheduler.toml: file: No such file"),
    "scheduler_file_that_is_a_scenario": (  # a scenario file is no scheduler file: its first key is refused
        GOOD.replace('"robust"', f'"fuzzy"\nscheduler = "{Path(__file__).parents[2] / "scenarios" / "fig19.toml"}"'),
        "controller.scheduler", "fig19.toml: run: unknown key"),
    "scheduler_of_another_law": (GOOD + 'scheduler = "table1.toml"\n', "controller.scheduler",
                                 "not used by law 'robust'"),
}


@pytest.fixture
def previous_result(tmp_path):
    """An output folder holding an earlier complete result; its bytes must survive."""
    return write_earlier_result(tmp_path / "results" / "case")


def _assert_one_line_and_untouched(capsys, rc, path, key, word, out):
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert rc == 2
    assert len(lines) == 1, captured.err
    assert lines[0].startswith(f"{path}: {key}: "), lines[0]
    assert word in lines[0]
    assert "Traceback" not in captured.err + captured.out
    assert (out / "summary.json").read_text() == EARLIER_SUMMARY
    assert sorted(p.name for p in out.parent.iterdir()) == [out.name]  # no partial folder left


@pytest.mark.parametrize("name", sorted(BAD_FILES))
def test_bad_scenario_file_gives_one_line_and_exit_2(name, tmp_path, previous_result, fmu2_path, capsys):
    content, key, word = BAD_FILES[name]
    path = tmp_path / f"{name}.toml"
    path.write_text(content)
    rc = main([str(path), "--out", str(previous_result), "--fmu", str(fmu2_path), "--quiet"])
    _assert_one_line_and_untouched(capsys, rc, path, key, word, previous_result)


# name -> (scenario file content, None for no file; arguments after the scenario, "{tmp}"
# standing for the test's folder, --fmu the FMI 2 FMU unless given; key named; a word of the problem)
BAD_RUNS = {
    "missing_scenario_file": (None, [], "(file)", "no such file"),
    "scenario_not_utf8": (b'description = "d\xe9j\xe0"\n', [], "(file)", "UTF-8"),
    "missing_fmu": (GOOD, ["--fmu", "{tmp}/no/TwoLinkArm.fmu"], "--fmu", "does not exist"),
    "fmu_that_is_a_folder": (GOOD, ["--fmu", "{tmp}"], "--fmu", "is not a file"),
    "file_that_is_not_an_fmu": (GOOD, ["--fmu", "{tmp}/garbage.fmu"], "fmu", "not a readable FMU"),
    "fmi_version_that_is_not_the_fmus": (GOOD, ["--fmi", "3"], "fmi", "not FMI 3"),
    "bad_override": (GOOD, ["--set", "run.period=-1"], "run.period", "greater than 0"),
    "override_without_a_value": (GOOD, ["--set", "run.period"], "--set", "is not KEY=VALUE"),
    "override_of_an_unknown_key": (GOOD, ["--set", "run.durration=1.0"], "run.durration",
                                   "unknown key (did you mean run.duration?)"),
    "override_that_mistypes_a_required_key": (
        GOOD, ["--set", "controller.law=adaptive", "--set", "controller.alpah=100", "--set", "controller.beta=10",
               "--set", "controller.lambda=-40", "--set", "controller.b1=120"],
        "controller.alpah", "unknown key (did you mean controller.alpha?)"),
}


@pytest.mark.parametrize("name", sorted(BAD_RUNS))
def test_bad_command_line_gives_one_line_and_exit_2(name, tmp_path, previous_result, fmu2_path, capsys):
    content, extra, key, word = BAD_RUNS[name]
    path = tmp_path / "case.toml"
    if content is not None:
        path.write_bytes(content.encode() if isinstance(content, str) else content)
    (tmp_path / "garbage.fmu").write_bytes(b"this is not a zip archive")
    extra = [arg.replace("{tmp}", str(tmp_path)) for arg in extra]
    fmu = [] if "--fmu" in extra else ["--fmu", str(fmu2_path)]
    rc = main([str(path), "--out", str(previous_result), *fmu, *extra, "--quiet"])
    _assert_one_line_and_untouched(capsys, rc, path, key, word, previous_result)


def _unwritable(tmp_path: Path) -> Path:
    """A folder no result can be written into: read-only for a user, /sys for root."""
    if os.geteuid() != 0:
        locked = tmp_path / "locked"
        locked.mkdir(mode=0o500)
        return locked / "out"
    out = Path("/sys/twolink-results")
    try:
        out.mkdir()
    except OSError:
        return out
    out.rmdir()
    pytest.skip("/sys is writable here")


# name -> (--out relative to the test's folder, where "taken" is a file; the problem named)
BAD_OUTS = {
    "a_file": ("taken", "{tmp}/taken is a file, not a folder"),
    "below_a_file": ("taken/sub", "{tmp}/taken is a file, not a folder"),
    "below_a_file_deeper": ("taken/sub/deeper", "{tmp}/taken is a file, not a folder"),
    "unwritable": (None, "{out}: cannot write"),
}


@pytest.mark.parametrize("name", sorted(BAD_OUTS))
def test_an_out_that_cannot_be_written_is_named_as_given(name, tmp_path, fmu2_path, capsys):
    relative, problem = BAD_OUTS[name]
    path = tmp_path / "good.toml"
    path.write_text(GOOD)
    (tmp_path / "taken").write_text("a file, not a folder")
    out = tmp_path / relative if relative else _unwritable(tmp_path)
    rc = main([str(path), "--out", str(out), "--fmu", str(fmu2_path)])
    captured = capsys.readouterr()
    err = captured.err.strip().splitlines()
    assert rc == 2 and len(err) == 1, captured.err
    assert err[0].startswith(f"{path}: --out: {problem.format(tmp=tmp_path, out=out)}"), err[0]
    assert ".partial" not in err[0] and "Errno" not in err[0]
    assert (tmp_path / "taken").read_text() == "a file, not a folder"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["good.toml", "taken"] + (["locked"] if "locked" in str(out) else [])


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
