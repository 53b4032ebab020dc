"""compare-runs: its numbers are the runs' summary.json figures, and with every step logged
they equal max |e|, RMS and the rest recomputed here from timeseries.csv with numpy."""

from __future__ import annotations

import io
import json
import tomllib

import numpy as np
import pandas as pd
import pytest

from controller.viewing import compare_runs, open_results
from viewing_helpers import run_command

NAMES = ("fig4", "fig10", "fig19")


def recomputed(folder) -> dict:
    """The figures of one run from its CSV (every control step logged) and scenario.toml."""
    csv = pd.read_csv(folder / "timeseries.csv")
    settling = tomllib.loads((folder / "scenario.toml").read_text())["run"]["settling_time"]
    after = csv["t"].to_numpy() >= settling - 1e-12
    out = {}
    for j in (1, 2):
        e = csv[f"e{j}"].to_numpy()
        out[f"max_abs_e{j}"] = np.max(np.abs(e))
        out[f"rms_e{j}"] = np.sqrt(np.mean(e ** 2))
        out[f"ss_max_abs_e{j}"] = np.max(np.abs(e[after]))
        out[f"max_abs_tau{j}"] = np.max(np.abs(csv[f"tau{j}"].to_numpy()))
    return out


def summary(folder) -> dict:
    return json.loads((folder / "summary.json").read_text())


def test_the_table_has_one_row_per_run_with_the_figures_recomputed_from_the_csv(runs):
    table = compare_runs(open_results([runs[n] for n in NAMES]))
    assert list(table["run"]) == list(NAMES)
    for name, row in zip(NAMES, table.to_dict("records")):
        expected = recomputed(runs[name])
        for key, value in expected.items():
            assert row[key] == pytest.approx(value, rel=1e-12, abs=0), (name, key)
        s = summary(runs[name])
        assert (row["scenario"], row["status"]) == (name, "ok")
        assert row["wall_time_s"] == s["wall_time_s"] and row["t_end"] == s["t_end"]


def test_compare_runs_csv_reads_back_to_the_summaries_exactly(runs, tmp_path):
    out = tmp_path / "table.csv"
    done = run_command("compare-runs", *(runs[n] for n in NAMES), "--csv", out)
    assert done.returncode == 0, done.stderr
    table = pd.read_csv(out)
    for name, row in zip(NAMES, table.to_dict("records")):
        s = summary(runs[name])
        for key in ("max_abs_e1", "max_abs_e2", "rms_e1", "rms_e2", "ss_max_abs_e1", "ss_max_abs_e2",
                    "max_abs_tau1", "max_abs_tau2", "wall_time_s"):
            assert row[key] == s[key], (name, key)


def test_compare_runs_prints_a_table_on_the_terminal_and_markdown_on_stdout(runs):
    done = run_command("compare-runs", runs["fig4"], runs["fig19"])
    assert done.returncode == 0, done.stderr
    lines = done.stdout.strip().splitlines()
    assert len(lines) == 3 and "max|e1| (rad)" in lines[0]
    s = summary(runs["fig19"])
    assert lines[2].split()[:3] == ["fig19", "fig19", "ok"]
    assert f"{s['max_abs_e1']:.4g}" in lines[2]

    done = run_command("compare-runs", runs["fig4"], runs["fig19"], "--markdown", "-")
    assert done.returncode == 0, done.stderr
    rows = done.stdout.strip().splitlines()
    assert len(rows) == 4 and rows[1].startswith("|---|")
    cells = [c.strip() for c in rows[3].strip("|").split(" | ")]
    assert len(cells) == len([c for c in io.StringIO(rows[0]).read().split(" | ")])
    assert cells[:3] == ["fig19", "fig19", "ok"]


def test_runs_of_the_same_scenario_are_told_apart_by_their_folder(runs, tmp_path):
    import shutil

    copy = tmp_path / "fig19_again"
    shutil.copytree(runs["fig19"], copy)
    table = compare_runs(open_results([runs["fig19"], copy]))
    assert list(table["run"]) == ["fig19", "fig19_again"]
    assert list(table["scenario"]) == ["fig19", "fig19"]


def test_python_dash_m_runs_the_same_commands_as_the_console_scripts(runs):
    import subprocess
    import sys

    args = [str(runs["fig4"]), str(runs["fig19"]), "--csv", "-"]
    by_module = subprocess.run([sys.executable, "-m", "controller.viewing.cli", "compare-runs", *args],
                               capture_output=True, text=True, timeout=300)
    by_script = run_command("compare-runs", *args)
    assert by_module.returncode == 0 and by_script.returncode == 0, by_module.stderr
    assert by_module.stdout == by_script.stdout
    assert pd.read_csv(io.StringIO(by_module.stdout))["run"].tolist() == ["fig4", "fig19"]
