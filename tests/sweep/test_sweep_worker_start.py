"""A sweep's worker unzips the FMU once for all its runs (controller.cosim.plant.UnzippedFmu):
the runs give the same summaries as run_scenario's own unzipping, and leave the folder be; the
worker removes it when it ends."""

from __future__ import annotations

import hashlib
from pathlib import Path

import pytest

from controller.cosim import load_scenario, override, run_scenario
from controller.cosim.plant import UnzippedFmu

FIG11 = Path(__file__).resolve().parents[2] / "scenarios" / "fig11.toml"
TIMINGS = {"wall_time_s", "us_per_step"}


@pytest.mark.parametrize("fmi", [2, 3])
def test_runs_from_one_unzipped_fmu_have_the_summaries_of_runs_that_unzip_their_own(fmi, fmu2_path, fmu3_path):
    fmu = {2: fmu2_path, 3: fmu3_path}[fmi]
    base = load_scenario(FIG11)
    scenarios = [override(base, {"run.duration": 0.5, "run.fmi": fmi, "controller.alpha": 100.0}),
                 override(base, {"run.duration": 0.5, "run.fmi": fmi, "controller.beta": 5000.0}),
                 override(base, {"run.duration": 0.5, "run.fmi": fmi, "controller.alpha": 150.0,
                                 "controller.beta": -500.0})]  # diverges at its 9th step
    unzipped = UnzippedFmu.of(fmu)
    try:
        assert unzipped.sha256 == hashlib.sha256(fmu.read_bytes()).hexdigest()
        for scenario in scenarios * 2:  # the folder serves run after run
            own = run_scenario(scenario, None, fmu_path=fmu, logs=False)
            shared = run_scenario(scenario, None, unzipped=unzipped, logs=False)
            assert {k: v for k, v in shared.items() if k not in TIMINGS} == \
                   {k: v for k, v in own.items() if k not in TIMINGS}
            assert Path(unzipped.directory, "modelDescription.xml").is_file()
        assert [run_scenario(s, None, unzipped=unzipped, logs=False)["status"] for s in scenarios][::2] == ["ok", "diverged"]
    finally:
        unzipped.remove()
    assert not Path(unzipped.directory).exists()


def test_a_worker_removes_its_unzipped_fmu_when_it_ends(tmp_path, fmu2_path, alpha_sweep):
    import os
    import tempfile
    import time

    from controller.cosim.plant import _UNZIP_PREFIX, _alive
    from controller.sweep.cluster import sweep_client
    from controller.sweep.runner import run_sweep

    with sweep_client(workers=1) as client:
        (pid, scratch), = client.run(lambda: (os.getpid(), tempfile.gettempdir())).values()
        outcome = run_sweep(alpha_sweep(2, 0.05), tmp_path / "out", client=client, fmu_path=fmu2_path,
                            progress=False)
        assert outcome.counts == {"ok": 2}
        assert list(Path(scratch).glob(f"{_UNZIP_PREFIX}{pid}-*"))  # unzipped, while the worker lives
    deadline = time.monotonic() + 30
    while _alive(pid) and time.monotonic() < deadline:  # the nanny waits for it only so long
        time.sleep(0.05)
    assert not _alive(pid)
    assert not list(Path(scratch).glob(f"{_UNZIP_PREFIX}{pid}-*"))
