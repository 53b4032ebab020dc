"""Our master around a plant that measures (docs/fmu.md#the-measurement): the law is fed the measured outputs,
the logs and the summary hold the true error, both loops give the same numbers, and a plant that measures
nothing gives the numbers of before bit for bit."""

from pathlib import Path

import numpy as np
import pytest

from controller.cosim import run_scenario
from controller.cosim.plant import MEASURED_AT, FmuPlant
from controller.cosim.scenario import load_scenario, override
from controller.laws.registry import build_law
from cosim_helpers import read_csv, read_summary

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"
REALISM = {"plant.q_noise_std": 1e-4, "plant.dq_noise_std": 1e-3, "plant.q_resolution": 2 * np.pi / 2**16,
           "plant.dq_resolution": 1e-4, "plant.measurement_delay": 2, "plant.noise_seed": 5,
           "plant.tau_max1": 150.0, "plant.tau_max2": 40.0}


def _scenario(name="fig11", **changes):
    return override(load_scenario(SCENARIOS / f"{name}.toml"),
                    {"run.duration": 0.2, "run.log_every": 1, **REALISM, **changes})


@pytest.fixture(scope="module")
def runs(tmp_path_factory, fmu2_path):
    """fig11 with every part of the measurement on, in both loops: {master: result folder}."""
    folder = tmp_path_factory.mktemp("measured")
    out = {}
    for master in ("compiled", "python"):
        out[master] = folder / master
        run_scenario(_scenario(), out[master], fmu_path=fmu2_path, master=master)
    return out


def test_both_loops_give_the_same_numbers_with_a_measuring_plant(runs):
    a, b = (read_csv(runs[m]) for m in ("compiled", "python"))
    assert np.array_equal(a.to_numpy(), b.to_numpy(), equal_nan=True)
    sa, sb = (read_summary(runs[m]) for m in ("compiled", "python"))
    for key in ("max_abs_e1", "max_abs_e2", "rms_e1", "rms_e2", "max_abs_tau1", "max_abs_tau2", "steps"):
        assert sa[key] == sb[key], key


def test_the_logged_and_summed_errors_are_the_true_ones(runs):
    rows, summary = read_csv(runs["compiled"]), read_summary(runs["compiled"])
    e1, e2 = rows.q1 - rows.qd1, rows.q2 - rows.qd2
    assert np.array_equal(rows.e1, e1) and np.array_equal(rows.e2, e2)
    # every step is logged (log_every = 1): the summary's figures are those of the true error
    assert summary["max_abs_e1"] == np.abs(e1).max() and summary["max_abs_e2"] == np.abs(e2).max()
    assert summary["rms_e1"] == pytest.approx(np.sqrt(np.mean(e1 ** 2)), rel=1e-12)


def test_the_law_is_fed_the_measured_outputs(runs, fmu2_path):
    """The loop written again: the law at t_k on the plant's measured outputs at t_k."""
    scenario = _scenario()
    logged = read_csv(runs["python"])
    law = build_law(scenario)
    law.reset()
    h, measured_error = scenario.run.period, 0.0
    with FmuPlant(fmu2_path, scenario.plant.overrides(), stop_time=1.0, fmi=2) as plant:
        step, y = plant.stepper(), plant.read_outputs()
        for k in range(scenario.run.steps):
            tau = law.step(k * h, *y[MEASURED_AT:MEASURED_AT + 4])
            assert (logged.tau1[k], logged.tau2[k]) == tau and logged.q1[k] == y[0]
            measured_error = max(measured_error, abs(law.signals()["e1"] - logged.e1[k]))
            y = step(k * h, h, *tau)
    assert measured_error > 0  # what the law saw is not the truth


def test_a_plant_that_measures_nothing_gives_the_numbers_of_a_plain_run(tmp_path, fmu2_path):
    """Zero noise, resolution and delay and no torque limit are the defaults, set or not: the same bits."""
    plain = load_scenario(SCENARIOS / "fig5.toml")
    plain = override(plain, {"run.duration": 0.2})
    zeros = override(plain, {k: 0 if k.endswith(("delay", "seed")) else 0.0 for k in REALISM})
    for master in ("compiled", "python"):
        run_scenario(plain, tmp_path / f"plain-{master}", fmu_path=fmu2_path, master=master)
        run_scenario(zeros, tmp_path / f"zeros-{master}", fmu_path=fmu2_path, master=master)
        assert (tmp_path / f"plain-{master}" / "timeseries.csv").read_bytes() == \
               (tmp_path / f"zeros-{master}" / "timeseries.csv").read_bytes()

