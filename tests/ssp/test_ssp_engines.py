"""The closed loop in other engines: libcosim (run-scenario --engine libcosim) and FMPy's SSP
runner, against our master in the same exchange order; and that order itself."""

import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from lxml import etree

from controller.cosim import run_scenario
from engine_runs import REALISM, assert_same_run
from controller.cosim.master import jacobi, nanosecond_clock
from controller.cosim.plant import FmuPlant
from controller.cosim.scenario import ScenarioError, load_scenario, override
from controller.cosim.ssp import export_ssp, fmpy_parameter_set
from controller.laws.registry import build_law

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"
RUN = [sys.executable, "-m", "controller.cosim.cli"]
NS = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
      "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues"}


def _run(tmp_path, name, *args):
    out = tmp_path / name
    done = subprocess.run([*RUN, str(SCENARIOS / f"{name.split('-')[0]}.toml"), "--out", str(out), "--quiet",
                           "--set", "run.duration=2.0", *args], capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    return out


# tuned/fig19_tuned: a scheduler file of its own, whose 292 numbers the SSP binds on the controller
@pytest.mark.parametrize("name", ["fig11", "fig19", "tuned/fig19_tuned"])
def test_libcosim_runs_the_ssp_exactly_as_our_master_in_its_order_and_on_its_clock(name, tmp_path):
    ours = _run(tmp_path, f"{name}-jacobi", "--set", "run.exchange=jacobi", "--set", "run.clock=nanoseconds")
    theirs = _run(tmp_path, f"{name}-libcosim", "--engine", "libcosim")
    assert_same_run(ours, theirs, "libcosim")


def test_libcosim_runs_a_measuring_saturated_plant_exactly_as_our_master(tmp_path):
    """Noise (a function of seed and step), quantisation, a delay and saturation live in the plant FMU, so
    libcosim's run is our master's in its order and clock again; the logged errors are the true ones in both."""
    args = (*REALISM, "--set", "run.duration=0.3")
    ours = _run(tmp_path, "fig11-jacobi", "--set", "run.exchange=jacobi", "--set", "run.clock=nanoseconds", *args)
    theirs = _run(tmp_path, "fig11-libcosim", "--engine", "libcosim", *args)
    assert_same_run(ours, theirs, "libcosim")
    rows = pd.read_csv(theirs / "timeseries.csv")
    assert np.array_equal(rows.e1, rows.q1 - rows.qd1) and np.array_equal(rows.e2, rows.q2 - rows.qd2)
    assert rows.tau1.abs().max() > 150.0  # the law asks for more than the arm gets


def test_the_jacobi_order_applies_each_torque_one_control_period_late(plant_fmus, tmp_path):
    scenario = override(load_scenario(SCENARIOS / "fig11.toml"),
                        {"run.duration": 0.05, "run.log_every": 1, "run.exchange": "jacobi"})
    run_scenario(scenario, tmp_path / "run", fmu_path=plant_fmus[2])
    logged = np.loadtxt(tmp_path / "run" / "timeseries.csv", delimiter=",", skiprows=1)
    # the same loop written again: the law at t_k on y_k, the plant over step k with tau_{k-1}
    law = build_law(scenario)
    law.reset()
    with FmuPlant(plant_fmus[2], scenario.plant.overrides(), stop_time=1.0, fmi=2) as plant:
        step, y, previous, h = plant.stepper(), plant.read_outputs(), None, scenario.run.period
        for k in range(scenario.run.steps):
            tau = law.step(k * h, *y[:4])
            assert list(logged[k, 1:5]) == list(y[:4]) and tuple(logged[k, 9:11]) == tau
            y = step(k * h, h, *(tau if previous is None else previous))
            previous = tau


def test_the_nanosecond_clock_steps_the_plant_between_whole_nanoseconds():
    calls = []
    step = nanosecond_clock(lambda t, h, a, b: calls.append((t, h)), 1e-4)
    for k in range(4):
        step(k * 1e-4, 1e-4, 0.0, 0.0)
    assert calls == [((k * 100_000) / 1e9, ((k + 1) * 100_000) / 1e9 - (k * 100_000) / 1e9) for k in range(4)]
    assert calls[3][0] != 3 * 1e-4  # 0.0003 against 0.00030000000000000003: not the float clock
    held = []
    delayed = jacobi(lambda t, h, a, b: held.append((a, b)))
    for tau in ((1.0, 2.0), (3.0, 4.0), (5.0, 6.0)):
        delayed(0.0, 1e-4, *tau)
    assert held == [(1.0, 2.0), (1.0, 2.0), (3.0, 4.0)]


BAD = [({"run.engine": "libcosim", "run.exchange": "jacobi", "run.clock": "nanoseconds", "run.fmi": 3},
        "run.fmi", "libcosim runs FMI 2 FMUs only"),
       ({"run.engine": "libcosim", "run.clock": "nanoseconds", "run.exchange": "gauss-seidel"},
        "run.exchange", "must be 'jacobi'"),
       ({"run.clock": "nanoseconds", "run.period": 1.5e-10, "run.duration": 3e-10},
        "run.period", "not a whole number of nanoseconds"),
       ({"run.exchange": "parallel"}, "run.exchange", "'gauss-seidel' or 'jacobi'")]


@pytest.mark.parametrize("changes, key, problem", BAD, ids=[b[1] for b in BAD])
def test_an_engine_that_cannot_run_the_scenario_is_refused_naming_the_key(changes, key, problem):
    with pytest.raises(ScenarioError) as err:
        override(load_scenario(SCENARIOS / "fig19.toml"), changes)
    assert err.value.key == key and problem in err.value.problem, str(err.value)


def test_fmpy_s_ssp_runner_runs_the_exported_ssp_close_to_our_jacobi_master(plant_fmus, controller_fmus, tmp_path):
    """FMPy's runner (FMI 2, Jacobi) ignores the SSD's parameter bindings and cannot set strings: it
    gets the SSP's own real parameters as a parameter set (ssp.fmpy_parameter_set; Fig. 19's strings
    are the FMU's defaults). Its connectors start at 0 (no torque over the first step) and it sums its time, so
    it agrees with our master only in the figures: the transient's peaks move by up to 10 % with
    that first torque (Fig. 19, 1 s: 2.83e-5 / 2.52e-5 against 2.87e-5 / 2.77e-5 rad), the RMS
    errors by about 1 %."""
    from fmpy.ssp.simulation import simulate_ssp

    scenario = override(load_scenario(SCENARIOS / "fig19.toml"), {"run.duration": 1.0, "run.exchange": "jacobi"})
    ssp = export_ssp(scenario, tmp_path, plant_fmus[2], controller_fmus[2])
    parameter_set = fmpy_parameter_set(ssp)
    # what it hands FMPy is the SSD's every number, read here with lxml (not FMPy's reader)
    with zipfile.ZipFile(ssp) as zf:
        root = etree.fromstring(zf.read("SystemStructure.ssd"))
    assert [(p.name, float(p.value)) for p in parameter_set.parameters] == [
        (f"{c.get('name')}.{p.get('name')}", float(p[0].get("value")))
        for c in root.findall(".//ssd:Component", NS) for p in c.findall(".//ssv:Parameter", NS)
        if etree.QName(p[0]).localname == "Real"]
    rows = simulate_ssp(str(ssp), stop_time=1.0, step_size=scenario.run.period, parameter_set=parameter_set)
    ours = run_scenario(scenario, tmp_path / "ours", fmu_path=plant_fmus[2], logs=False)
    e = np.stack([rows["controller.e1"], rows["controller.e2"]])
    assert np.isfinite(e).all()
    for j in (0, 1):
        assert np.abs(e[j]).max() == pytest.approx(ours[f"max_abs_e{j + 1}"], rel=0.15)
        assert np.sqrt(np.mean(e[j] ** 2)) == pytest.approx(ours[f"rms_e{j + 1}"], rel=0.03)


def test_a_string_fmpy_s_runner_cannot_set_is_named_when_it_is_not_the_fmu_s_own(plant_fmus, controller_fmus, tmp_path):
    scenario = override(load_scenario(SCENARIOS / "fig19.toml"), {"controller.law": "robust"})
    ssp = export_ssp(scenario, tmp_path, plant_fmus[2], controller_fmus[2])
    with pytest.raises(ValueError, match="controller.controller.law = 'robust'.*cannot set strings.*'fuzzy'"):
        fmpy_parameter_set(ssp)
