"""Every law of the registry, in every combination of its choices (the robust term's forms, the
friction gains), on every trajectory kind, through both forms of the law: the Python law's
`step(t, q1, q2, dq1, dq2)` and the controller FMU (FMI 2 and 3) through FMPy, along the same
prescribed measurements: the same torques and logged signals, bit for bit.

The cases are derived from controller.laws.registry.laws() and controller.trajectories.KINDS:
a law or kind added there is run here, and one the FMU has no C code for fails as "has no C
form". The fuzzy law runs a scheduler file with uneven centres and a universe of its own per
input, so the C scheduler's uneven-centre arithmetic is compared as well as Table 1's."""

from __future__ import annotations

import itertools
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException
from fmu_loop import CONTROLLER_OUT, same
from test_controller_fmu_interface import Controller

from controller.controller_fmu import parameter_values
from controller.cosim.scenario import scenario_from_dict
from controller.fuzzy.scheduler_file import (
    SchedulerSpec,
    evenly_spaced,
    write_scheduler,
)
from controller.laws.registry import build_law, laws
from controller.trajectories import KINDS

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"
PERIOD, STEPS = 1e-3, 300
# Values for the keys a trajectory kind requires (it has no default for them): a move that ends
# within the run, so both its phases are compared.
REQUIRED_TRAJECTORY_KEYS = {"end": [-1.0, 0.5], "duration": [0.15, 0.25]}


def _choices(model) -> dict[str, list[str]]:
    """The enumerated keys of a configuration (form, friction_gain, ...) and their values."""
    return {k: v["enum"] for k, v in model.model_json_schema(by_alias=True)["properties"].items() if "enum" in v}


def _controller_table(name: str) -> dict:
    """The [controller] table of the first scenario file that runs law `name` (its required gains,
    realistic values), or the law's defaults when no file does."""
    for path in sorted(SCENARIOS.glob("fig*.toml")):
        table = tomllib.loads(path.read_text()).get("controller", {})
        if table.get("law") == name:
            return table
    return {"law": name}


def _trajectory_table(kind: str) -> dict:
    model = KINDS[kind]
    table = {"kind": kind}
    for key, field in model.model_fields.items():
        if field.is_required():
            assert key in REQUIRED_TRAJECTORY_KEYS, f"trajectory kind {kind!r}: give {key!r} a value in this test"
            table[key] = REQUIRED_TRAJECTORY_KEYS[key]
    return table


CASES = []
for _name, _cls in laws().items():
    _options = _choices(_cls.Config)
    for _values in itertools.product(*_options.values()):
        for _kind in KINDS:
            CASES.append((_name, dict(zip(_options, _values)), _kind))


def uneven_scheduler() -> SchedulerSpec:
    """Table 1's layout with other numbers: each output's centres moved unevenly (still strictly
    increasing), a universe of its own for each input, consequents drawn at random."""
    table1 = SchedulerSpec.table1()
    rng = np.random.default_rng(7)
    centres = {}
    for n, c in table1.centres.items():
        c = np.array(c)
        step = c[1] - c[0]
        centres[n] = tuple(c + rng.uniform(-0.3, 0.3, len(c)) * step)
    spec = SchedulerSpec("uneven centres (test_controller_fmu_registry.py)",
                         {"e1": (-0.03, 0.04), "e2": (-0.02, 0.025)}, centres,
                         rng.integers(0, 8, table1.rules.shape))
    assert not any(evenly_spaced(c) for c in spec.centres.values())
    return spec


def _measurement(trajectory, t: float) -> tuple[float, float, float, float]:
    """q = qd + error, dq = qd' + error', the errors sweeping past both ends of every input universe
    (rad): the scheduler visits every segment and its clipped ends."""
    (qd1, qd2), (dqd1, dqd2), _ = trajectory.at(t)
    e1 = 0.05 * math.sin(40.0 * t) + 0.004 * math.sin(400.0 * t)
    e2 = -0.03 * math.cos(30.0 * t) + 0.003 * math.sin(500.0 * t)
    de1 = 2.0 * math.cos(40.0 * t) + 1.6 * math.cos(400.0 * t)
    de2 = 0.9 * math.sin(30.0 * t) + 1.5 * math.cos(500.0 * t)
    return qd1 + e1, qd2 + e2, dqd1 + de1, dqd2 + de2


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("law, choices, kind", CASES,
                         ids=["-".join([n, *c.values(), k]) for n, c, k in CASES])
def test_every_registered_law_and_kind_gives_the_same_doubles_in_python_and_in_the_controller_fmu(
        law, choices, kind, version, controller_fmus, tmp_path):
    controller = {**_controller_table(law), **choices}
    if "scheduler" in laws()[law].Config.model_fields:
        write_scheduler(uneven_scheduler(), tmp_path / "uneven.toml")
        controller["scheduler"] = "uneven.toml"
    scenario = scenario_from_dict({"run": {"duration": STEPS * PERIOD, "period": PERIOD},
                                   "controller": controller, "trajectory": _trajectory_table(kind)},
                                  tmp_path / "scenario.toml")
    python_law = build_law(scenario)
    python_law.reset()

    fmu = Controller(controller_fmus[version], version)
    try:
        parameters = parameter_values(scenario)
        try:
            fmu.initialise(**parameters)
        except FMICallException:  # the FMU's log names the choice it refused
            choices = {n: v for n, v in parameters.items() if isinstance(v, str)}
            pytest.fail(f"{choices} has no C form in fmu_src/arm_controller: {fmu.messages[-1:]}")

        for k in range(STEPS):
            t = k * PERIOD
            y = _measurement(scenario.trajectory, t)
            tau = python_law.step(t, *y)
            signals = python_law.signals()
            expected = [*tau, *(signals[n] for n in CONTROLLER_OUT[2:])]
            fmu.measure(y)
            theirs = fmu.outputs()
            differing = [(n, a, b) for n, a, b in zip(CONTROLLER_OUT, expected, theirs) if not same(a, b)]
            assert not differing, f"step {k}, t = {t}: (signal, Python, FMU) {differing}"
            assert all(math.isfinite(x) for x in theirs[:2])
            fmu.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=PERIOD)
    finally:
        fmu.close()


def test_the_cases_cover_every_registered_law_choice_and_kind():
    """The table above is the registries' product, not a hand-kept list."""
    assert {n for n, _, _ in CASES} == set(laws()) and {k for _, _, k in CASES} == set(KINDS)
    for name, cls in laws().items():
        for key, values in _choices(cls.Config).items():
            assert {c[key] for n, c, _ in CASES if n == name} == set(values), (name, key)
