"""Every scenario file, run by a plain FMPy loop of the plant and controller FMUs, against
run-scenario (the Python law in our master): the same doubles in every logged row, and the same
largest errors over every step. The runs are cut to their first 2 s, or 50 000 steps where the
period is 10 us (the transient, every law state and the scheduler in action), to keep the suite
short; the full 10 s agree as well."""

import csv
import json
from pathlib import Path

import pytest

from controller.controller_fmu import parameter_values
from controller.cosim import run_scenario
from controller.cosim.scenario import load_scenario, override, scenario_from_dict

from fmu_loop import closed_loop, same

SCENARIOS = sorted((Path(__file__).resolve().parents[2] / "scenarios").glob("fig*.toml"),
                   key=lambda p: int(p.stem[3:]))
# The other trajectory kind, under each law: a quintic move instead of the cosine.
QUINTIC = {"trajectory": {"kind": "quintic", "start": [0.0, 0.0], "end": [-1.0, 0.5], "duration": [1.5, 0.8]}}


# The scenarios of a scheduler file of their own (tune-fuzzy's), whose numbers parameter_values gives.
TUNED = sorted((SCENARIOS[0].parent / "tuned").glob("fig*_tuned.toml"))


CASES = [(p, None) for p in SCENARIOS + TUNED] + [(SCENARIOS[i], QUINTIC) for i in (0, 6, 12)]


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("path, changes", CASES,
                         ids=[p.stem + ("-quintic" if c else "") for p, c in CASES])
def test_the_two_fmus_in_a_plain_fmpy_loop_reproduce_run_scenario_bit_for_bit(
        path, changes, version, plant_fmus, controller_fmus, tmp_path):
    scenario = load_scenario(path)
    scenario = override(scenario, {"run.duration": min(2.0, 50_000 * scenario.run.period)})
    if changes:
        raw = scenario.to_dict()
        raw.update(changes)
        scenario = scenario_from_dict(raw, scenario.source)
    summary = run_scenario(scenario, tmp_path / "run", fmu_path=plant_fmus[version], fmi=version)
    assert summary["status"] == "ok"
    with open(tmp_path / "run" / "timeseries.csv", newline="") as f:
        expected = [{k: float(v) for k, v in row.items()} for row in csv.DictReader(f)]

    rows, max_e1, max_e2 = closed_loop(
        plant_fmus[version], controller_fmus[version], scenario.plant.overrides(),
        parameter_values(scenario), scenario.run.period, scenario.run.steps, scenario.run.log_every)

    assert len(rows) == len(expected)
    for k, (mine, theirs) in enumerate(zip(rows, expected)):
        differing = [c for c in theirs if not same(mine[c], theirs[c])]
        assert not differing, f"row {k}: {[(c, mine[c], theirs[c]) for c in differing]}"
    recorded = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert (max_e1, max_e2) == (recorded["max_abs_e1"], recorded["max_abs_e2"])
