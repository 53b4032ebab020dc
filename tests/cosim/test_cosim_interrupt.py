"""A run killed midway by SIGTERM or SIGINT (Ctrl-C) still finishes its MCAP, flushes its CSV
and writes its summary with status "interrupted", beside the previous complete result, which
it leaves alone. Every message that was in the file before the signal is in the final file."""

from __future__ import annotations

import os
import signal
import subprocess
import time

import pytest

from cosim_helpers import (EARLIER_SUMMARY, RUN_SCENARIO, read_csv, read_mcap, read_mcap_unfinished, read_summary,
                           write_earlier_result)



@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGINT], ids=["SIGTERM", "SIGINT"])
def test_killed_run_keeps_every_message_and_the_previous_result(signum, scenario_copy, fmu2_path, tmp_path):
    # Fig. 8 at 100 kHz for 100 s: ten million steps (about 4 s with the compiled loop and its
    # logs), long enough to be killed midway and not just after the run, in the process's exit.
    path = scenario_copy("fig8", {"run.log_every": 10, "run.duration": 100.0})
    out = tmp_path / "results" / "fig8"
    write_earlier_result(out)
    proc = subprocess.Popen([*RUN_SCENARIO, str(path), "--out", str(out), "--fmu", str(fmu2_path)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    partial = out.with_name(f"fig8.partial-{proc.pid}") / "run.mcap"
    before = {}
    deadline = time.monotonic() + 300
    try:
        while time.monotonic() < deadline and proc.poll() is None:
            if partial.exists():
                before = read_mcap_unfinished(partial)
                if sum(len(v) for v in before.values()) >= 600:
                    break
            time.sleep(0.1)
        assert proc.poll() is None, "the run ended before it could be interrupted"
        assert before, "nothing was written before the signal"
        proc.send_signal(signum)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 128 + signum
    assert "interrupted" in err and "Traceback" not in err

    # The previous complete result is untouched; the interrupted one is beside it.
    assert (out / "summary.json").read_text() == EARLIER_SUMMARY
    done = out.with_name("fig8.interrupted")
    assert sorted(p.name for p in out.parent.iterdir()) == ["fig8", "fig8.interrupted"]
    summary = read_summary(done)
    assert summary["status"] == "interrupted" and signal.Signals(signum).name in summary["reason"]
    assert 0 < summary["steps"] < 10_000_000

    after = read_mcap(done / "run.mcap")  # make_reader: the file was finished
    df = read_csv(done)
    assert len(df) == summary["logged_rows"]
    for topic, rows in after.items():
        assert len(rows) == len(df), topic
    for topic, rows in before.items():
        assert rows == after[topic][: len(rows)], topic  # nothing written before the kill is lost
    assert df["t"].iloc[-1] <= summary["t_end"]


def test_hard_killed_master_still_leaves_a_finished_mcap(scenario_copy, fmu2_path, tmp_path):
    # SIGKILL cannot be handled: the writer process sees the pipe close and finishes the files
    # it has (the rows still in the master's memory are lost; no summary is written).
    from mcap.reader import make_reader

    path = scenario_copy("fig8", {"run.log_every": 10, "run.duration": 100.0})  # as above
    out = tmp_path / "results" / "fig8"
    private_tmp = tmp_path / "tmp"  # the killed master cannot remove its unzipped FMU
    private_tmp.mkdir()
    proc = subprocess.Popen([*RUN_SCENARIO, str(path), "--out", str(out), "--fmu", str(fmu2_path)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            env={**os.environ, "TMPDIR": str(private_tmp)})
    partial = out.with_name(f"fig8.partial-{proc.pid}")
    before = {}
    deadline = time.monotonic() + 300
    try:
        while time.monotonic() < deadline and proc.poll() is None:
            if (partial / "run.mcap").exists():
                before = read_mcap_unfinished(partial / "run.mcap")
                if sum(len(v) for v in before.values()) >= 600:
                    break
            time.sleep(0.1)
        assert proc.poll() is None and before
    finally:
        proc.kill()
        proc.wait(timeout=60)
    after = None
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:  # the orphaned writer finishes on its own
        try:
            with open(partial / "run.mcap", "rb") as f:
                make_reader(f).get_summary()
            after = read_mcap(partial / "run.mcap")
            break
        except Exception:
            time.sleep(0.2)
    assert after is not None, "the MCAP was never finished"
    df = read_csv(partial)
    assert all(len(rows) == len(df) for rows in after.values())
    for topic, rows in before.items():
        assert rows == after[topic][: len(rows)], topic
    assert not out.exists() and not (partial / "summary.json").exists()


class _LawThatFailsAt:
    """The scenario's own law, raising after `fail_at` steps: a bug in a user's law."""

    def __init__(self, law, fail_at: int):
        self._law, self._left = law, fail_at

    def __getattr__(self, name):
        return getattr(self._law, name)

    def step_errors(self, *args):
        self._left -= 1
        if self._left < 0:
            raise RuntimeError("law bug for the test")
        return self._law.step_errors(*args)


def test_exception_in_the_loop_still_finishes_every_file_as_interrupted(monkeypatch, scenario_copy,
                                                                         fmu2_path, tmp_path):
    from controller.cosim import load_scenario, master, run_scenario

    real_build_law = master.build_law
    monkeypatch.setattr(master, "build_law", lambda s: _LawThatFailsAt(real_build_law(s), 2500))
    scenario = load_scenario(scenario_copy("fig5", {"run.duration": 1.0, "run.log_every": 10}))
    out = tmp_path / "results" / "fig5"
    with pytest.raises(RuntimeError, match="law bug for the test"):
        run_scenario(scenario, out, fmu_path=fmu2_path, logs=True, quiet=True)

    assert not out.exists()  # no complete result was ever made
    done = out.with_name("fig5.interrupted")
    summary = read_summary(done)
    assert summary["status"] == "interrupted" and "law bug for the test" in summary["reason"]
    assert summary["steps"] == 2500
    df = read_csv(done)
    assert len(df) == summary["logged_rows"] == 250  # steps 0, 10, ..., 2490
    after = read_mcap(done / "run.mcap")  # make_reader: the file was finished
    assert all(len(rows) == len(df) for rows in after.values())
    assert df["t"].iloc[-1] == pytest.approx(2490 * 1e-4)
