"""A log writer that fails (here: the disk is full at the second block of rows) makes the run
"interrupted", beside any earlier result, with the rows written until then still readable;
with the writer in its own process and in the master's."""

from __future__ import annotations

import errno

import pytest

from cosim_helpers import read_csv, read_mcap, read_summary


@pytest.mark.parametrize("log_process", [True, False], ids=["writer-process", "in-process"])
def test_a_full_disk_makes_the_run_interrupted_and_keeps_the_rows_written_before(log_process, monkeypatch,
                                                                                 scenario_copy, fmu2_path,
                                                                                 tmp_path):
    from controller.cosim import logs, run_scenario
    from controller.cosim.master import STAT_BLOCK
    from controller.cosim.scenario import ScenarioError

    real_write, blocks = logs.CsvLog.write_rows, []

    def full_at_the_second_block(self, block):
        blocks.append(len(block))  # in the writer process: its own copy of the list
        if len(blocks) == 2:
            raise OSError(errno.ENOSPC, "No space left on device")
        real_write(self, block)

    monkeypatch.setattr(logs.CsvLog, "write_rows", full_at_the_second_block)
    # 3 blocks of STAT_BLOCK steps, every step logged: the compiled loop hands over one block each
    path = scenario_copy("fig11", {"run.duration": 3 * STAT_BLOCK * 1e-4, "run.log_every": 1})
    out = tmp_path / "results" / "fig11"
    with pytest.raises(ScenarioError, match=r"\(No space left on device\); the rows written before are in .*fig11.interrupted"):
        run_scenario(path, out, fmu_path=fmu2_path, log_process=log_process)
    assert not out.exists()
    done = out.with_name("fig11.interrupted")
    summary = read_summary(done)
    assert summary["status"] == "interrupted"
    assert "log writer failed" in summary["reason"] or "No space left on device" in summary["reason"]
    frame = read_csv(done)
    assert len(frame) == STAT_BLOCK and frame["t"].iloc[-1] == pytest.approx((STAT_BLOCK - 1) * 1e-4)
    messages = read_mcap(done / "run.mcap")  # make_reader: the file was finished all the same
    assert {len(rows) for rows in messages.values()} == {STAT_BLOCK}
