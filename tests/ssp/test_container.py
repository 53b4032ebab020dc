"""export-ssp --container: the closed loop as one Co-Simulation FMU, run by FMPy with no master of
ours, against our master in the container's order (FMI 2 and 3)."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from fmpy import read_model_description, simulate_fmu

from controller.cosim import run_scenario
from controller.cosim.container import export_container
from controller.cosim.scenario import load_scenario, override

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"
PLANT_OUT = ["q1", "q2", "dq1", "dq2"]
LAW_OUT = ["tau1", "tau2", "e1", "e2", "qd1", "qd2", "alpha", "beta"]


def _quiet(*args):  # the container logs "[ERROR] Solver configure...." with no ME FMU inside: docs/ssp.md
    pass


def _container(scenario, fmi, plant_fmus, controller_fmus, folder):
    return export_container(scenario, folder, plant_fmus[fmi], controller_fmus[fmi])


# What a real loop has (tests/ssp/engine_runs.py's REALISM, as scenario keys)
MEASURING = {f"plant.{k}": v for k, v in (("q_noise_std", 1e-4), ("dq_noise_std", 1e-3), ("q_resolution", 1e-5),
                                          ("dq_resolution", 1e-4), ("measurement_delay", 2), ("noise_seed", 11),
                                          ("tau_max1", 150.0), ("tau_max2", 40.0))}


@pytest.mark.parametrize("fmi, plant", [(2, {}), (3, {}), (2, MEASURING), (3, MEASURING)],
                         ids=["fmi2", "fmi3", "fmi2-measuring", "fmi3-measuring"])
def test_the_container_steps_our_master_s_order_bit_for_bit(fmi, plant, plant_fmus, controller_fmus, tmp_path):
    """Every internal step logged: the plant's outputs are our rows exactly, the law's outputs
    our row k at the container's row k + 1 (the response to the last internal step's q). With a
    measuring, saturated plant too; its controller's e1, e2 are then of what it measured, where our
    CSV's are the true errors, so those two are left out."""
    scenario = override(load_scenario(SCENARIOS / "fig19.toml"),
                        {"run.fmi": fmi, "run.duration": 0.2, "run.log_every": 1, **plant})
    fmu = _container(scenario, fmi, plant_fmus, controller_fmus, tmp_path / "out")
    assert read_model_description(str(fmu)).fmiVersion.startswith(str(fmi))
    h = scenario.run.period
    theirs = simulate_fmu(str(fmu), stop_time=0.2, output_interval=h, output=PLANT_OUT + LAW_OUT, logger=_quiet)
    run_scenario(scenario, tmp_path / "ours", fmu_path=plant_fmus[fmi])
    ours = pd.read_csv(tmp_path / "ours" / "timeseries.csv")
    n = len(ours)
    assert n == 2000 and len(theirs) == n + 1
    np.testing.assert_array_equal(theirs["time"][:n], ours["t"].to_numpy())
    for name in PLANT_OUT:
        np.testing.assert_array_equal(theirs[name][:n], ours[name].to_numpy(), err_msg=name)
    for name in LAW_OUT:
        if plant and name in ("e1", "e2"):
            continue
        np.testing.assert_array_equal(theirs[name][1:], ours[name].to_numpy(), err_msg=name)


@pytest.mark.parametrize("fmi", [2, 3])
def test_the_container_run_by_fmpy_tracks_fig19_with_fig19_s_errors(fmi, plant_fmus, controller_fmus, tmp_path):
    """The whole 10 s of Fig. 19 with the FMU's own default experiment: the tracking errors,
    computed here from the container's q and the trajectory 2 cos 2t - 2 of Figs. 16-19, are
    our master's summary figures (over its 1 kHz rows: the summary's are over every step)."""
    scenario = override(load_scenario(SCENARIOS / "fig19.toml"), {"run.fmi": fmi})
    fmu = _container(scenario, fmi, plant_fmus, controller_fmus, tmp_path / "out")
    theirs = simulate_fmu(str(fmu), output_interval=1e-3, output=PLANT_OUT, logger=_quiet)
    assert theirs["time"][-1] == 10.0
    summary = run_scenario(scenario, tmp_path / "ours", fmu_path=plant_fmus[fmi])
    ours = pd.read_csv(tmp_path / "ours" / "timeseries.csv")
    t = theirs["time"][:len(ours)]
    np.testing.assert_allclose(t, ours["t"].to_numpy(), rtol=0, atol=1e-12)  # i * 1e-3 against k * 1e-4
    for name in PLANT_OUT:
        np.testing.assert_array_equal(theirs[name][:len(ours)], ours[name].to_numpy(), err_msg=name)
    qd = 2.0 * np.cos(2.0 * t) - 2.0
    for j in (1, 2):
        e = theirs[f"q{j}"][:len(ours)] - qd  # e = q - qd (docs/paper.md)
        np.testing.assert_allclose(e, ours[f"e{j}"].to_numpy(), rtol=0, atol=1e-14)
        assert np.abs(e).max() == pytest.approx(summary[f"max_abs_e{j}"], rel=0.05)
        assert np.sqrt(np.mean(e ** 2)) == pytest.approx(summary[f"rms_e{j}"], rel=0.02)
        assert np.abs(e[t >= 2.0]).max() == pytest.approx(summary[f"ss_max_abs_e{j}"], rel=0.05)
        assert np.abs(e).max() < 1e-4  # Fig. 19: the errors stay below 1e-4 rad


def test_export_ssp_container_writes_both_files_and_overwrites_only_its_own(tmp_path):
    cmd = [sys.executable, "-m", "controller.cosim.export_cli", str(SCENARIOS / "fig19.toml"),
           "--out", str(tmp_path), "--container", "--set", "run.duration=0.5"]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert done.stdout.splitlines() == [f"fig19: {tmp_path / 'fig19.ssp'}", f"fig19: {tmp_path / 'fig19.fmu'}"]
    assert done.stderr == ""  # the toolbox's INFO and warnings are not ours
    record = json.loads((tmp_path / ".twolink-written.json").read_text())
    assert record["files"] == {"fig19.ssp": "export-ssp", "fig19.fmu": "export-ssp"}
    md = read_model_description(str(tmp_path / "fig19.fmu"))
    assert md.coSimulation is not None and float(md.defaultExperiment.stopTime) == 0.5
    assert subprocess.run(cmd, capture_output=True, timeout=300).returncode == 0  # its own: replaced

    foreign = tmp_path / "other"
    foreign.mkdir()
    (foreign / "fig19.fmu").write_bytes(b"not ours")
    cmd[cmd.index("--out") + 1] = str(foreign)
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert done.returncode == 2 and len(done.stderr.splitlines()) == 1, done.stderr
    assert "fig19.fmu" in done.stderr and "not written by export-ssp" in done.stderr
    assert (foreign / "fig19.fmu").read_bytes() == b"not ours"
    assert sorted(p.name for p in foreign.iterdir()) == ["fig19.fmu"]  # no SSP either
