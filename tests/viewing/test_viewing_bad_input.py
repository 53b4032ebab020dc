"""Bad input to plot-run and compare-runs: one line `path: key: problem`, exit 2, no traceback,
nothing written."""

from __future__ import annotations

import shutil

import pytest

from controller.viewing.cli import compare_main, plot_main
from viewing_helpers import run_command

MAINS = {"plot-run": plot_main, "compare-runs": compare_main}


def _make(tmp_path, runs, case):
    """The arguments of one bad case, built in tmp_path; returns (command, args, named path)."""
    good = tmp_path / "good"
    shutil.copytree(runs["fig4"], good)
    if case == "missing folder":
        return "plot-run", [tmp_path / "nope"], tmp_path / "nope"
    if case == "a file as the result folder":
        f = tmp_path / "file.txt"
        f.write_text("x")
        return "compare-runs", [f], f
    if case == "a folder that is not a result":
        (tmp_path / "empty").mkdir()
        return "plot-run", [tmp_path / "empty"], tmp_path / "empty"
    if case == "missing timeseries.csv":
        (good / "timeseries.csv").unlink()
        return "compare-runs", [good], good / "timeseries.csv"
    if case == "a CSV without e1":
        csv = good / "timeseries.csv"
        csv.write_text(csv.read_text().replace("e1,", "x1,", 1))
        return "plot-run", [good], csv
    if case == "summary.json not JSON":
        (good / "summary.json").write_text("{")
        return "compare-runs", [good], good / "summary.json"
    if case == "unknown --out suffix":
        return "plot-run", [good, "--out", tmp_path / "fig.jpg"], tmp_path / "fig.jpg"
    if case == "--out in a folder that is a file":
        (tmp_path / "afile").write_text("x")
        return "plot-run", [good, "--out", tmp_path / "afile" / "fig.png"], tmp_path / "afile" / "fig.png"
    if case == "--out is a folder":
        (tmp_path / "outdir.png").mkdir()
        return "plot-run", [good, "--out", tmp_path / "outdir.png"], tmp_path / "outdir.png"
    if case == "--csv in a folder that is a file":
        (tmp_path / "afile").write_text("x")
        return "compare-runs", [good, "--csv", tmp_path / "afile" / "t.csv"], tmp_path / "afile" / "t.csv"
    if case == "--markdown into a file's folder, --csv fine":
        (tmp_path / "afile").write_text("x")
        md = tmp_path / "afile" / "t.md"
        return "compare-runs", [good, "--csv", tmp_path / "t.csv", "--markdown", md], md
    if case == "a good run then a bad one":
        return "plot-run", [good, tmp_path / "nope"], tmp_path / "nope"
    raise AssertionError(case)


CASES = ["missing folder", "a file as the result folder", "a folder that is not a result",
         "missing timeseries.csv", "a CSV without e1", "summary.json not JSON",
         "unknown --out suffix", "--out in a folder that is a file", "--out is a folder",
         "--csv in a folder that is a file", "--markdown into a file's folder, --csv fine",
         "a good run then a bad one"]


def _check(tmp_path, before, code, stderr, path):
    assert code == 2, stderr
    assert "Traceback" not in stderr
    lines = stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"{path}: "), lines
    assert sorted(tmp_path.rglob("*")) == before  # nothing written, no plot.png


@pytest.mark.parametrize("case", CASES)
def test_bad_input_is_one_line_naming_the_path_and_exit_2(runs, tmp_path, capsys, case):
    """In this process, through the function the console script calls."""
    name, args, path = _make(tmp_path, runs, case)
    before = sorted(tmp_path.rglob("*"))
    code = MAINS[name]([str(a) for a in args])
    _check(tmp_path, before, code, capsys.readouterr().err, path)


@pytest.mark.parametrize("name, case", [("plot-run", "a CSV without e1"),
                                        ("compare-runs", "missing timeseries.csv"),
                                        ("plot-run", "unknown --out suffix")])
def test_the_console_scripts_report_bad_input_the_same_way(runs, tmp_path, name, case):
    made_name, args, path = _make(tmp_path, runs, case)
    before = sorted(tmp_path.rglob("*"))
    done = run_command(name, *args)
    _check(tmp_path, before, done.returncode, done.stderr, path)


@pytest.mark.parametrize("name", ["plot-run", "compare-runs"])
def test_both_commands_answer_version_and_list_their_exit_codes(name):
    from controller import __version__

    done = run_command(name, "--version")
    assert done.returncode == 0 and done.stdout.strip() == f"{name} {__version__}"
    done = run_command(name, "--help")
    assert done.returncode == 0
    assert "exit status:" in done.stdout and "2    bad input" in done.stdout
    assert "may be repeated" in done.stdout
