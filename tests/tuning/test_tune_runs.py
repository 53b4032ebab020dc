"""Tiny tuning runs on a local Dask cluster, on Fig. 13 cut to 0.3 s: the run improves on its
start (whose score is computed again here through run-scenario), its best scheduler file
reproduces its recorded score, and a run killed midway goes on from its journal without
repeating an evaluation, to the same history as a run never stopped."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pandas as pd
import pytest

from controller.cosim import run_scenario
from controller.cosim.scenario import load_scenario, override
from controller.fuzzy.rules import OUTPUTS, read_rules
from controller.tuning.runner import tune

REPO = Path(__file__).resolve().parents[2]
FIG13 = REPO / "scenarios" / "fig13.toml"
DURATION = 0.3


def tuning_file(folder: Path, batches: int, batch: int = 4) -> Path:
    path = folder / "tiny.tune.toml"
    path.write_text(textwrap.dedent(f"""
        description = "tiny: Fig. 13 cut to {DURATION} s"
        [[scenarios]]
        file = "{FIG13}"
        set = {{ "run.duration" = {DURATION} }}
        [objective]
        metric = "max_abs_e"
        [vary]
        consequents = ["alpha", "beta"]
        [vary.input_scale]
        e1 = [1e-2, 1.0]
        e2 = [1e-2, 1.0]
        [vary.centres]
        alpha = [0.0, 250.0]
        [optimiser]
        seed = 3
        sigma0 = 0.3
        [budget]
        evaluations = {1 + batches * batch}
        batch = {batch}
    """))
    return path


def max_abs_e(summary: dict) -> float:
    """The objective written again: the larger max |e| of the two joints."""
    return max(summary["max_abs_e1"], summary["max_abs_e2"])


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory, fmu2_path):
    folder = tmp_path_factory.mktemp("tiny")
    outcome = tune(tuning_file(folder, batches=3), folder / "out", workers=1, fmu_path=fmu2_path,
                   progress=False)
    return folder, outcome


def test_a_tiny_run_improves_on_its_start(tiny_run, fmu2_path):
    folder, outcome = tiny_run
    summary = json.loads((folder / "out" / "summary.json").read_text())
    assert summary["status"] == "complete" and summary["evaluations"] == outcome.budget == 13
    # the start (Table 1) through run-scenario, without the tuner
    start = run_scenario(override(load_scenario(FIG13), {"run.duration": DURATION}), None,
                         fmu_path=fmu2_path, logs=False)
    assert summary["start"]["scores"]["fig13"] == max_abs_e(start)
    assert summary["best"]["score"] < max_abs_e(start)


def test_the_history_has_one_row_per_evaluation_with_its_parameters_and_scores(tiny_run):
    folder, outcome = tiny_run
    history = pd.read_parquet(folder / "out" / "history.parquet")
    assert list(history["evaluation"]) == list(range(13))
    assert list(history["batch"]) == [0] + [1] * 4 + [2] * 4 + [3] * 4
    assert {"input_scale.e1", "centres.alpha.1", "rules.beta.8.8", "score.fig13", "status.fig13",
            "total", "wall_time_s", "worker"} <= set(history.columns)
    assert history.loc[0, "input_scale.e1"] == 1.0                      # the start: Table 1
    assert history.loc[0, "rules.alpha.4.4"] == read_rules()[3, 3, OUTPUTS.index("alpha")] + 1
    assert (history["total"] == history["score.fig13"]).all()   # one scenario: its score
    summary = json.loads((folder / "out" / "summary.json").read_text())
    assert summary["best"]["score"] == history["total"].min()


def test_the_best_scheduler_file_reproduces_its_recorded_score_through_run_scenario(tiny_run, fmu2_path):
    from controller.cosim.cli import main as run_scenario_main

    folder, _ = tiny_run
    summary = json.loads((folder / "out" / "summary.json").read_text())
    scenario = folder / "best.toml"
    text = FIG13.read_text().replace("duration = 10.0", f"duration = {DURATION}")
    text = text.replace('law = "fuzzy"', f'law = "fuzzy"\nscheduler = "{folder / "out" / "best_scheduler.toml"}"')
    scenario.write_text(text)
    out = folder / "best-run"
    assert run_scenario_main([str(scenario), "--out", str(out), "--fmu", str(fmu2_path), "--quiet"]) == 0
    assert max_abs_e(json.loads((out / "summary.json").read_text())) == summary["best"]["scores"]["fig13"]


def _journal_evaluations(out: Path) -> list[int]:
    path = out / "journal.jsonl"
    if not path.exists():
        return []
    lines = path.read_bytes().split(b"\n")[:-1]  # a line cut by the kill has no newline yet
    return [json.loads(line)["evaluation"] for line in lines[1:]]


def _start(tuning: Path, out: Path, fmu: Path) -> subprocess.Popen:
    code = ("import sys; from controller.tuning.cli import main; "
            f"sys.exit(main(sys.argv[1:], fmu_path={str(fmu)!r}))")
    return subprocess.Popen([sys.executable, "-c", code, str(tuning), "--out", str(out), "--workers", "1"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)


def _wait_for(out: Path, proc: subprocess.Popen, evaluations: int, timeout: float = 240.0) -> None:
    deadline = time.monotonic() + timeout
    while len(_journal_evaluations(out)) < evaluations:
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, "the run made too few evaluations in time"
        time.sleep(0.05)


def test_a_killed_run_goes_on_from_its_journal_without_repeating_an_evaluation(tmp_path, fmu2_path):
    tuning = tuning_file(tmp_path, batches=5)
    out = tmp_path / "out"
    proc = _start(tuning, out, fmu2_path)
    _wait_for(out, proc, 7)   # inside the second batch
    os.killpg(proc.pid, signal.SIGKILL)  # the command and its local cluster's workers
    proc.communicate()
    before = _journal_evaluations(out)
    assert 7 <= len(before) < 21
    resumed = tune(tuning, out, workers=1, fmu_path=fmu2_path, progress=False)
    after = _journal_evaluations(out)
    assert after[:len(before)] == before
    assert sorted(after) == list(range(21)) and len(after) == 21      # none run twice
    assert resumed.ran == 21 - len(before)
    # the same search as a run never stopped: same candidates, same scores
    straight = tune(tuning, tmp_path / "straight", workers=1, fmu_path=fmu2_path, progress=False)
    assert straight.ran == 21
    got = pd.read_parquet(out / "history.parquet").drop(columns=["wall_time_s", "worker", "finished_at"])
    want = pd.read_parquet(tmp_path / "straight" / "history.parquet").drop(
        columns=["wall_time_s", "worker", "finished_at"])
    pd.testing.assert_frame_equal(got, want)


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_writes_the_outputs_and_exits_128_plus_its_number(tmp_path, fmu2_path, signum):
    tuning = tuning_file(tmp_path, batches=20)
    out = tmp_path / "out"
    proc = _start(tuning, out, fmu2_path)
    _wait_for(out, proc, 3)
    proc.send_signal(signum)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 128 + signum, err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "interrupted"
    history = pd.read_parquet(out / "history.parquet")
    assert list(history["evaluation"]) == sorted(_journal_evaluations(out))
    assert (out / "best_scheduler.toml").is_file()


def test_a_larger_budget_goes_on_where_a_finished_run_stopped_and_another_problem_is_refused(
        tiny_run, tmp_path, fmu2_path):
    import shutil

    from controller.errors import InputError

    folder, _ = tiny_run
    out = tmp_path / "out"
    shutil.copytree(folder / "out", out)
    before = _journal_evaluations(out)
    longer = tmp_path / "longer"
    longer.mkdir()
    more = tune(tuning_file(longer, batches=4), out, workers=1, fmu_path=fmu2_path, progress=False)
    after = _journal_evaluations(out)
    assert more.ran == 4 and after[:13] == before and sorted(after[13:]) == [13, 14, 15, 16]
    other = tuning_file(longer, batches=4).read_text().replace("seed = 3", "seed = 4")
    (longer / "tiny.tune.toml").write_text(other)
    with pytest.raises(InputError, match="another tuning problem"):
        tune(longer / "tiny.tune.toml", out, workers=1, fmu_path=fmu2_path, progress=False)


def test_ctrl_c_on_a_terminal_gives_the_summary_alone(tmp_path, fmu2_path, terminal):
    # A terminal sends the SIGINT of ^C to the whole foreground group, the local cluster's
    # worker processes included: none may die of it printing its traceback.
    tuning = tuning_file(tmp_path, batches=20)
    out = tmp_path / "out"
    code = ("import sys; from controller.tuning.cli import main; "
            f"sys.exit(main(sys.argv[1:], fmu_path={str(fmu2_path)!r}))")
    term = terminal([sys.executable, "-c", code, str(tuning), "--out", str(out), "--workers", "2"])
    _wait_for(out, term.proc, 2)
    shown_before = term.type_ctrl_c()
    assert term.wait(120) == 130, term.shown()
    done = _journal_evaluations(out)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "interrupted" and summary["evaluations"] == len(done)
    after = term.shown()[shown_before:]
    assert after.startswith("^C"), after  # the terminal's echo, then the summary alone
    (summary,) = term.lines(shown_before + 2)
    assert summary.startswith(f"{out}: {len(done)}/81 evaluations ({len(done)} run now); start "), after
    assert summary.endswith(", interrupted: run again to go on"), after


def test_a_scheduler_that_does_not_answer_is_one_line_exit_2_and_no_folder(tmp_path, fmu2_path):
    import socket

    with socket.socket() as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        address = f"tcp://127.0.0.1:{s.getsockname()[1]}"
    tuning, out = tuning_file(tmp_path, batches=1), tmp_path / "out"
    code = ("import sys; from controller.tuning.cli import main; "
            f"sys.exit(main(sys.argv[1:], fmu_path={str(fmu2_path)!r}))")
    proc = subprocess.run([sys.executable, "-c", code, str(tuning), "--out", str(out), "--scheduler", address],
                          capture_output=True, text=True, timeout=120,
                          env={**os.environ, "DASK_DISTRIBUTED__COMM__TIMEOUTS__CONNECT": "1s"})
    assert proc.returncode == 2
    lines = proc.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"tune-fuzzy: {tuning}: ") and address in lines[0], proc.stderr
    assert not out.exists()
