"""The closed loop in ecos: run-scenario --engine ecos and ecos's own command on the exported SSP,
against our master in ecos's exchange order and on its clock (FMI 2 and 3)."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from controller.cosim import run_scenario
from engine_runs import REALISM, assert_same_run
from controller.cosim.master import summed_clock
from controller.cosim.scenario import ScenarioError, load_scenario, override
from controller.cosim.ssp import export_ssp

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"
RUN = [sys.executable, "-m", "controller.cosim.cli"]
ECOS_ORDER = {"run.exchange": "jacobi", "run.clock": "summed"}


def _run(tmp_path, name, fmi, *args):
    out = tmp_path / f"{name}-{fmi}-{len(args)}"
    done = subprocess.run([*RUN, str(SCENARIOS / f"{name}.toml"), "--out", str(out), "--quiet", "--fmi", str(fmi),
                           "--set", "run.duration=1.0", *args], capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    assert done.stdout == ""  # ecos's loader prints while it loads FMUs: not on our stdout
    return out


# tuned/fig19_tuned: a scheduler file of its own, whose 292 numbers the SSP binds on the controller
@pytest.mark.parametrize("name, fmi", [("fig19", 2), ("fig19", 3), ("tuned/fig19_tuned", 3)])
def test_ecos_runs_the_ssp_exactly_as_our_master_in_its_order_and_on_its_clock(name, fmi, tmp_path):
    ours = _run(tmp_path, name, fmi, "--set", "run.exchange=jacobi", "--set", "run.clock=summed")
    theirs = _run(tmp_path, name, fmi, "--engine", "ecos")
    assert_same_run(ours, theirs, "ecos")


@pytest.mark.parametrize("fmi", [2, 3])
def test_ecos_runs_a_measuring_saturated_plant_exactly_as_our_master(fmi, tmp_path):
    """The Integer parameters (noise_seed, measurement_delay) reach ecos's FMI 3 Int32 as its FMI 2 Integer."""
    args = (*REALISM, "--set", "run.duration=0.3")
    ours = _run(tmp_path, "fig19", fmi, "--set", "run.exchange=jacobi", "--set", "run.clock=summed", *args)
    theirs = _run(tmp_path, "fig19", fmi, "--engine", "ecos", *args)
    assert_same_run(ours, theirs, "ecos")
    rows = pd.read_csv(theirs / "timeseries.csv")
    assert np.array_equal(rows.e1, rows.q1 - rows.qd1) and np.array_equal(rows.e2, rows.q2 - rows.qd2)


def test_the_summed_clock_steps_the_plant_from_the_running_sum_of_its_steps():
    calls = []
    step = summed_clock(lambda t, h, a, b: calls.append((t, h)))
    for k in range(10):
        step(k * 0.1, 0.1, 0.0, 0.0)
    starts, t = [], 0.0
    for _ in range(10):
        starts.append(t)
        t += 0.1
    assert calls == [(s, 0.1) for s in starts]
    assert calls[8][0] == 0.7999999999999999 and 8 * 0.1 == 0.8  # not the float clock


@pytest.mark.parametrize("changes, key, problem", [
    ({"run.engine": "ecos", "run.clock": "summed"}, "run.exchange", "must be 'jacobi' with run.engine = 'ecos'"),
    ({"run.engine": "ecos", "run.exchange": "jacobi", "run.clock": "nanoseconds"}, "run.clock", "must be 'summed'"),
], ids=["exchange", "clock"])
def test_an_ecos_run_in_another_order_or_clock_is_refused_naming_the_key(changes, key, problem):
    with pytest.raises(ScenarioError) as err:
        override(load_scenario(SCENARIOS / "fig19.toml"), changes)
    assert err.value.key == key and problem in err.value.problem, str(err.value)


CSV_CONFIG = """<?xml version="1.0" encoding="utf-8"?>
<ecos:CsvConfig xmlns:ecos="http://github.com/Ecos-platform/libecos/resources/schema/CsvConfig">
  <ecos:components>
    <ecos:component name="arm"><ecos:variable name="q1"/><ecos:variable name="q2"/></ecos:component>
    <ecos:component name="controller"><ecos:variable name="qd1"/><ecos:variable name="qd2"/>
      <ecos:variable name="e1"/><ecos:variable name="e2"/></ecos:component>
  </ecos:components>
</ecos:CsvConfig>
"""


@pytest.fixture(scope="module")
def ecos_command(tmp_path_factory):
    """ecos's own binary (in ecospy's wheel, which ships it without the execute bit), copied and
    made executable."""
    import ecospy

    folder = tmp_path_factory.mktemp("ecos")
    binary = shutil.copy(Path(ecospy.__file__).parent / "binaries" / "ecos", folder / "ecos")
    os.chmod(binary, 0o755)
    (folder / "csv.xml").write_text(CSV_CONFIG)
    return binary, folder / "csv.xml"


def _ecos(ecos_command, ssp: Path, *args) -> pd.DataFrame:
    binary, csv_config = ecos_command
    done = subprocess.run([binary, "simulate", "--path", str(ssp), "--stopTime", "0.5", "--stepSize", "1e-4",
                           "--csvConfig", str(csv_config), "-l", "warn", *args],
                          cwd=ssp.parent, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stdout + done.stderr
    table = pd.read_csv(ssp.with_suffix(".csv"), skipinitialspace=True)
    return table.rename(columns=lambda c: c.split("::")[-1].removesuffix("[REAL]"))


@pytest.mark.parametrize("fmi", [2, 3])
def test_ecos_s_own_command_applies_every_parameter_of_the_exported_ssp(fmi, ecos_command, plant_fmus,
                                                                        controller_fmus, tmp_path):
    """`ecos simulate --path fig19.ssp --parameterSet fig19` (docs/ssp.md) against our master in
    ecos's order and clock: equal to the 6 decimals ecos writes. Without the set ecos runs the
    FMUs' defaults, another trajectory (which is how the check can fail)."""
    scenario = override(load_scenario(SCENARIOS / "fig19.toml"),
                        {"run.duration": 0.5, "run.log_every": 1, "run.fmi": fmi, **ECOS_ORDER})
    ssp = export_ssp(scenario, tmp_path, plant_fmus[fmi], controller_fmus[fmi])
    run_scenario(scenario, tmp_path / "ours", fmu_path=plant_fmus[fmi])
    ours = pd.read_csv(tmp_path / "ours" / "timeseries.csv")
    theirs = _ecos(ecos_command, ssp, "--parameterSet", "fig19")
    assert len(theirs) == len(ours) + 1  # ecos writes t = 0 ... 0.5, our rows end at 0.5 - h
    for column in ("q1", "q2", "qd1", "qd2", "e1", "e2"):
        assert np.abs(theirs[column].to_numpy()[:-1] - ours[column].to_numpy()).max() <= 5.1e-7, column
    defaults = _ecos(ecos_command, ssp)
    assert np.abs(defaults["qd1"].to_numpy()[:-1] - ours["qd1"].to_numpy()).max() > 0.1


def test_an_engine_whose_extra_is_missing_is_named_in_one_line_with_exit_2(tmp_path):
    refuse = ("import importlib.abc, sys\n"
              "class Refuse(importlib.abc.MetaPathFinder):\n"
              "    def find_spec(self, name, path, target=None):\n"
              "        if name.split('.')[0] == 'ecospy':\n"
              "            raise ModuleNotFoundError(f'No module named {name!r}', name=name)\n"
              "sys.meta_path.insert(0, Refuse())\n"
              "from controller.cosim.cli import main\n"
              "sys.exit(main(sys.argv[1:]))\n")
    out = tmp_path / "run"
    done = subprocess.run([sys.executable, "-c", refuse, str(SCENARIOS / "fig19.toml"), "--engine", "ecos",
                           "--out", str(out), "--set", "run.duration=0.01"], capture_output=True, text=True, timeout=300)
    assert done.returncode == 2 and done.stdout == ""
    assert done.stderr.splitlines() == [
        f"{SCENARIOS / 'fig19.toml'}: run.engine: ecos needs the [engines] extra: pip install "
        "'twolink-robust-fuzzy[engines]' (ModuleNotFoundError: No module named 'ecospy')"]
    assert not out.exists()
