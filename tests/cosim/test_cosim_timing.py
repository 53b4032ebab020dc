"""summary.json's us_per_step is the loop's own time per step: Numba compiling (or loading) the
loop or the law's kernels at their first call in a process is not in it; wall_time_s is
(docs/formats.md). The first call is made slow on purpose, as a compilation would make it."""

import time

import pytest

from controller.cosim import compiled, master, run_scenario

FIRST_CALL_S = 1.0


def _slow_first_call(function):
    calls = []

    def wrapper(*args, **kwargs):
        if not calls:
            time.sleep(FIRST_CALL_S)
        calls.append(1)
        return function(*args, **kwargs)

    return wrapper


def _law_with_a_slow_first_step(build_law):
    def build(scenario):
        law = build_law(scenario)
        law.step_errors = _slow_first_call(law.step_errors)
        return law

    return build


@pytest.mark.parametrize("loop", ["compiled", "python"])
def test_us_per_step_leaves_out_the_first_call_that_compiles_and_wall_time_keeps_it(
        loop, scenario_copy, fmu2_path, tmp_path, monkeypatch):
    if loop == "compiled":
        monkeypatch.setattr(compiled, "run_block", _slow_first_call(compiled.run_block))
    else:
        monkeypatch.setattr(master, "build_law", _law_with_a_slow_first_step(master.build_law))
    path = scenario_copy("fig11", {"run.duration": 0.2})   # 2,000 steps
    summary = run_scenario(path, tmp_path / "out", fmu_path=fmu2_path, logs=False, master=loop)
    assert summary["steps"] == 2000 and summary["wall_time_s"] > FIRST_CALL_S
    # counted, the sleep alone would make 500 us a step; the steps themselves take 1-10 us (60 us
    # seen for the Python loop on a 2-core machine at load 10)
    assert 0 < summary["us_per_step"] < 0.5 * FIRST_CALL_S / 2000 * 1e6
