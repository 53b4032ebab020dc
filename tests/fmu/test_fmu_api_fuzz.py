"""An API fuzz test of both FMUs (the plant TwoLinkArm and the controller ArmController), FMI 2 and 3:
seeded random sequences of calls in any order and state, with hostile values (NaN, inf, 1e300 inputs
and parameters; negative, zero, huge steps; unknown strings; saved, restored, serialised and altered
states; reset, free, re-instantiation). Each case runs in a forked child process, so that a crash is
a failing case with its seed, not a dead test run. The properties checked in the child are listed in
fuzz_case.py; here: every child exits normally and reports no violation.

Reproduce a case by hand: python tests/fmu/fuzz_case.py UNZIPPED_FMU_FOLDER SEED CALLS."""

import json
import os
import signal
import time
import zipfile

import pytest

from fuzz_case import Case

SEEDS = range(6)
CALLS = 5000
TIMEOUT = 60.0  # s per case: a hang is a failure too


@pytest.fixture(scope="module")
def unzipped(plant_fmus, controller_fmus, tmp_path_factory):
    folders = {}
    for model, fmus in (("TwoLinkArm", plant_fmus), ("ArmController", controller_fmus)):
        for version, path in fmus.items():
            folder = tmp_path_factory.mktemp(f"{model}{version}")
            with zipfile.ZipFile(path) as zf:
                zf.extractall(folder)
            folders[model, version] = str(folder)
    return folders


def _fork(folder, seed):
    read, write = os.pipe()
    pid = os.fork()
    if pid == 0:  # the child: run the case, report, leave without pytest's clean-up
        code = 0
        try:
            os.close(read)
            report = Case(folder, seed).run(CALLS)
        except BaseException as exc:  # noqa: BLE001 - anything the child meets is the case's result
            report, code = {"exception": f"{type(exc).__name__}: {exc}"}, 1
        os.write(write, json.dumps(report).encode())
        os._exit(code)
    os.close(write)
    return pid, read


def _wait(pid, read, deadline):
    while True:
        done, status = os.waitpid(pid, os.WNOHANG)
        if done:
            break
        if time.monotonic() > deadline:
            os.kill(pid, signal.SIGKILL)
            os.waitpid(pid, 0)
            os.close(read)
            return None, "timeout"
        time.sleep(0.01)
    chunks = []
    while chunk := os.read(read, 65536):
        chunks.append(chunk)
    os.close(read)
    text = b"".join(chunks).decode()
    return (json.loads(text) if text else None), status


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("model", ["TwoLinkArm", "ArmController"])
def test_random_and_hostile_call_sequences_neither_crash_nor_break_the_fmi_state_machine(unzipped, model, version):
    failures, calls, steps, errors = [], 0, 0, 0
    # two children at a time: the CI machine has two cores
    seeds = list(SEEDS)
    for i in range(0, len(seeds), 2):
        children = [(seed, *_fork(unzipped[model, version], seed)) for seed in seeds[i:i + 2]]
        for seed, pid, read in children:
            report, status = _wait(pid, read, time.monotonic() + TIMEOUT)
            if status == "timeout":
                failures.append(f"seed {seed}: no result within {TIMEOUT} s")
            elif os.WIFSIGNALED(status):
                failures.append(f"seed {seed}: the child died of signal {os.WTERMSIG(status)}")
            elif os.WEXITSTATUS(status) != 0 or report is None:
                failures.append(f"seed {seed}: exit status {os.WEXITSTATUS(status)}, {report}")
            elif report["n_violations"]:
                failures.append(f"seed {seed}: {report['n_violations']} violations, first {report['violations'][:3]}")
            else:
                calls, steps, errors = calls + report["calls"], steps + report["ok_steps"], errors + report["errors"]
    assert not failures, "\n".join(failures)
    assert calls >= len(SEEDS) * CALLS
    assert steps > 100 and errors > 100, (steps, errors)  # the sequences reach both the good and the bad paths
