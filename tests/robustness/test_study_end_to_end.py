"""A tiny robustness study for real: the committed box, every case, a local Dask cluster of
real processes, the compiled plant FMU; its summary from the results folder alone, the same
twice, its figures against the table, and a worst row run again with run-scenario."""

from __future__ import annotations

import json
import math
import shlex
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from controller.robustness.cli import main as analyse

REPO = Path(__file__).resolve().parents[2]
BOX = REPO / "scenarios" / "robustness" / "box.toml"
BIN = Path(sys.executable).parent
TIMEOUT = 600
N = 2            # Saltelli's base samples: N (D + 2) samples per case
DURATION = 0.1   # s, the transient's start only, so that the test stays short


@pytest.fixture(scope="module")
def study(tmp_path_factory, fmu2_path):
    folder = tmp_path_factory.mktemp("study")
    sweep = folder / "tiny.sweep.toml"
    # the study's five cases, pinned as study.sweep.toml pins them (the box has more)
    sweep.write_text(f'[box]\nfile = "{BOX}"\nn = {N}\nseed = 4\nmethod = "saltelli"\n'
                     'cases = ["robust", "adaptive", "table1", "best_fixed", "tuned"]\n'
                     f'[fixed]\n"run.duration" = {DURATION}\n"run.settling_time" = {DURATION / 2}\n'
                     '[logs]\npoints = [0]\n')
    out = folder / "results"
    proc = subprocess.run([str(BIN / "run-sweep"), str(sweep), "--out", str(out), "--workers", "1",
                           "--fmu", str(fmu2_path), "--no-progress"],
                          capture_output=True, text=True, timeout=TIMEOUT)
    assert proc.returncode == 0, proc.stderr
    return out


def test_the_same_command_again_runs_nothing_and_the_kept_logs_are_there(study, fmu2_path):
    sweep = study.parent / "tiny.sweep.toml"
    proc = subprocess.run([str(BIN / "run-sweep"), str(sweep), "--out", str(study), "--workers", "1",
                           "--fmu", str(fmu2_path), "--no-progress"],
                          capture_output=True, text=True, timeout=TIMEOUT)
    assert proc.returncode == 0, proc.stderr
    points = N * 13 * 5
    assert f"{points} points, {points} done before, 0 run now" in proc.stdout
    (kept,) = (study / "points").iterdir()
    assert kept.name.startswith("000000-")
    assert {p.name for p in kept.iterdir()} >= {"timeseries.csv", "run.mcap", "summary.json", "scenario.toml"}


def test_every_case_ran_every_sample_and_the_summary_is_written_from_the_folder(study, tmp_path):
    table = pd.read_parquet(study / "sweep.parquet")
    cases = ["robust", "adaptive", "table1", "best_fixed", "tuned"]
    samples = N * (11 + 2)
    assert len(table) == samples * len(cases)
    assert list(table.columns[2:4]) == ["case", "sample"]
    for case in cases:
        assert sorted(table.loc[table["case"] == case, "sample"]) == list(range(samples))
    # the same factors' values in every case, sample by sample
    factors = ["m2", "lc2", "I2", "m_load", "fd_scale", "e1_start", "e2_start", "q_resolution",
               "q_noise_std", "dq_noise_std", "measurement_delay"]
    first = table[table["case"] == "robust"].set_index("sample")[factors]
    for case in cases[1:]:
        assert table[table["case"] == case].set_index("sample")[factors].equals(first)

    assert analyse([str(study), "--out", str(tmp_path / "a")]) == 0
    assert analyse([str(study), "--out", str(tmp_path / "b")]) == 0
    names = {p.name for p in (tmp_path / "a").iterdir()} - {".twolink-written.json"}
    assert names == {"summary.md", "cases.csv", "worst.csv", "sobol.csv"}
    for name in names:  # a pure function of the folder
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes()

    summary = pd.read_csv(tmp_path / "a" / "cases.csv")
    assert list(summary["case"]) == cases
    for _, row in summary.iterrows():
        rows = table[table["case"] == row["case"]]
        diverged = rows["status"] == "diverged"
        assert row["runs"] == samples and row["diverged"] == diverged.sum()
        # max |e| after the transient, the larger joint, a diverged run as infinite; the
        # quantile is the sample's ceil(q n)-th smallest value
        e = np.sort(np.where(diverged, np.inf, np.maximum(rows["ss_max_abs_e1"], rows["ss_max_abs_e2"])))
        for q in (50, 90, 99):
            assert row[f"ss_max_abs_e_p{q}"] == e[math.ceil(q / 100 * len(e)) - 1]
        ok = rows[~diverged]
        assert row["max_abs_tau1_median"] == pytest.approx(np.median(ok["max_abs_tau1"]), rel=1e-15)
    sobol = pd.read_csv(tmp_path / "a" / "sobol.csv")
    assert len(sobol) == len(cases) * len(factors)
    assert list(sobol.columns) == ["case", "factor", "S1", "S1_conf", "ST", "ST_conf"]


def test_a_worst_row_runs_again_with_run_scenario_and_its_printed_keys_to_the_same_numbers(study, tmp_path,
                                                                                          fmu2_path):
    assert analyse([str(study), "--out", str(tmp_path / "summary")]) == 0
    worst = pd.read_csv(tmp_path / "summary" / "worst.csv")
    table = pd.read_parquet(study / "sweep.parquet")
    for case in ("tuned", "robust"):  # a scheduler file and a law of its own
        row = worst[(worst["case"] == case) & (worst["rank"] == 1)].iloc[0]
        argv = shlex.split(row["command"])
        assert argv[0] == "run-scenario" and argv[-2] == "--out"
        out = tmp_path / f"rerun-{case}"
        proc = subprocess.run([str(BIN / "run-scenario"), str(REPO / argv[1]), *argv[2:-2], "--out", str(out),
                               "--fmu", str(fmu2_path), "--quiet"],
                              capture_output=True, text=True, timeout=TIMEOUT, cwd=tmp_path)
        summary = json.loads((out / "summary.json").read_text())
        assert proc.returncode == (1 if summary["status"] == "diverged" else 0), proc.stderr
        swept = table[(table["case"] == case) & (table["sample"] == row["sample"])].iloc[0]
        for key in ("status", "t_end", "steps", "max_abs_e1", "max_abs_e2", "rms_e1", "rms_e2",
                    "ss_max_abs_e1", "ss_max_abs_e2", "max_abs_tau1", "max_abs_tau2"):
            a, b = summary[key], swept[key]
            assert a == b or (a is None and math.isnan(b)), (case, key, a, b)


@pytest.mark.parametrize("make, problem", [
    (lambda tmp: tmp / "nowhere", "(folder): no such folder"),
    (lambda tmp: tmp, "(folder): not the results of run-sweep"),
])
def test_bad_input_is_one_line_and_exit_2(tmp_path, capsys, make, problem):
    folder = make(tmp_path)
    assert analyse([str(folder)]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"{folder}: {problem}"), lines


def test_an_unfinished_study_is_refused_in_one_line(study, tmp_path, capsys):
    partial = tmp_path / "partial"
    partial.mkdir()
    for name in ("sweep.toml", "box.toml"):
        (partial / name).write_bytes((study / name).read_bytes())
    pd.read_parquet(study / "sweep.parquet").iloc[:-3].to_parquet(partial / "sweep.parquet")
    assert analyse([str(partial)]) == 2
    err = capsys.readouterr().err.strip()
    assert err == (f"{partial}: sweep.parquet: 3 of {N * 13 * 5} points have no result yet: "
                   "run the same run-sweep command again to finish")
