"""The controller FMU as an importer meets it: its model description, its refusals, its state,
and the direct feedthrough of its outputs."""

import math
import shutil
import subprocess
import sys
import zipfile

import pytest
from fmpy import extract, instantiate_fmu, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.validation import validate_fmu

from controller.controller_fmu import NOT_IN_FMU
from fmu_src.controller_sources import CONTROLLER_DIR, variables_h, variables_markdown

from fmu_loop import CONTROLLER_OUT

MEASUREMENTS = ("q1", "q2", "dq1", "dq2")
REPO = CONTROLLER_DIR.parents[1]


class Controller:
    """An instantiated ArmController, not yet initialised; errors logged into `messages`."""

    def __init__(self, path, version):
        self.md = read_model_description(str(path))
        self.version = version
        self.unzip = extract(str(path))
        self.messages = []
        self.fmu = instantiate_fmu(self.unzip, self.md, fmi_type="CoSimulation",
                                   logger=lambda *args: self.messages.append(args[-1].decode()
                                                                             if isinstance(args[-1], bytes) else str(args[-1])))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.set_real = self.fmu.setReal if version == 2 else self.fmu.setFloat64
        self.get_real = self.fmu.getReal if version == 2 else self.fmu.getFloat64

    def initialise(self, **parameters):
        if self.version == 2:
            self.fmu.setupExperiment(startTime=0.0)
            self.fmu.enterInitializationMode()
        else:
            self.fmu.enterInitializationMode(startTime=0.0)
        for name, value in parameters.items():
            if isinstance(value, str):
                self.fmu.setString([self.vr[name]], [value])
            else:
                self.set_real([self.vr[name]], [value])
        self.fmu.exitInitializationMode()

    def measure(self, values):
        self.set_real([self.vr[n] for n in MEASUREMENTS], list(values))

    def outputs(self):
        return self.get_real([self.vr[n] for n in CONTROLLER_OUT])

    def close(self):
        try:
            self.fmu.freeInstance()
        finally:
            shutil.rmtree(self.unzip, ignore_errors=True)


@pytest.fixture(params=[2, 3])
def controller(request, controller_fmus):
    c = Controller(controller_fmus[request.param], request.param)
    yield c
    c.close()


def test_the_committed_variable_table_is_the_one_generated_from_the_python_tables():
    assert (CONTROLLER_DIR / "variables.h").read_text() == variables_h()


def test_the_committed_page_of_variables_is_the_one_generated_and_lists_the_model_description(controller_fmus):
    page = REPO / "docs" / "controller-fmu-variables.md"
    assert page.read_text() == variables_markdown(), "run python -m fmu_src.controller_sources"
    rows = [line.split(" | ") for line in page.read_text().splitlines() if line.startswith("| `")]
    listed = [(name.strip("| `"), int(vr), causality, kind) for name, vr, causality, kind, *_ in rows]
    for version in (2, 3):
        md = read_model_description(str(controller_fmus[version]))
        declared = [(v.name, v.valueReference, v.causality, "String" if v.type == "String" else "Real")
                    for v in md.modelVariables]
        assert listed == declared, version


@pytest.mark.parametrize("version", [2, 3])
def test_the_model_description_validates_and_declares_which_outputs_feed_through(version, controller_fmus):
    path = controller_fmus[version]
    assert validate_fmu(str(path)) == []
    md = read_model_description(str(path))
    names = {v.name for v in md.modelVariables}
    assert set(MEASUREMENTS) <= names and set(CONTROLLER_OUT) <= names
    deps = {o.variable.name: sorted(d.name for d in o.dependencies) for o in md.outputs}
    assert deps["tau1"] == deps["tau2"] == sorted(MEASUREMENTS)
    assert deps["e1"] == ["q1"] and deps["e2"] == ["q2"]
    assert deps["qd1"] == deps["omega_hat"] == deps["f_hat1"] == []


def test_every_key_of_every_law_and_trajectory_kind_is_a_parameter_with_the_python_default(controller_fmus):
    from controller.dynamics import PI0, RHO
    from controller.laws.registry import SHIPPED, law_name
    from controller.trajectories import KINDS

    md = read_model_description(str(controller_fmus[2]))
    start = {v.name: v.start for v in md.modelVariables if v.causality == "parameter"}
    assert start["controller.law"] in [law_name(c) for c in SHIPPED]
    assert start["trajectory.kind"] in KINDS
    none_means = {"pi0": list(PI0), "rho": list(RHO), "schedule_period": 0.0}
    tables = [("controller", c.Config) for c in SHIPPED] + [("trajectory", c) for c in KINDS.values()]
    for section, model in tables:
        for name, field in model.model_fields.items():
            key = f"{section}.{field.alias or name}"
            if key in NOT_IN_FMU:  # a file's name: its numbers are controller.scheduler.*
                assert key not in start, key
                continue
            if field.is_required() or name in ("law", "kind"):
                assert any(n == key or n.startswith(key + "[") for n in start), key
                continue
            default = none_means.get(name) if field.default is None else field.default
            if isinstance(default, str):
                assert start[key] == default, key
            elif isinstance(default, (list, tuple)):
                assert [float(start[f"{key}[{i + 1}]"]) for i in range(len(default))] == [float(x) for x in default], key
            elif key == "controller.eps_p":  # one number: all six elements of the FMU's
                assert {float(start[f"{key}[{i}]"]) for i in range(1, 7)} == {float(default)}
            else:
                assert float(start[key]) == float(default), key


BAD = [
    ("controller.law", "pid", "must be one of robust|adaptive|fuzzy"),
    ("controller.form", "sign", "must be one of norm|elementwise"),
    ("controller.friction_gain", "eq22", "must be one of eq13|eq21"),
    ("trajectory.kind", "line", "must be one of cosine|quintic"),
    ("run.period", 0.0, "must be > 0"),
    ("run.period", -1e-4, "must be > 0"),
    ("controller.Lambda[2]", 0.0, "must be > 0"),
    ("controller.K[1]", -60.0, "must be > 0"),
    ("controller.eps_p[4]", 0.0, "must be > 0"),
    ("trajectory.duration[2]", 0.0, "must be > 0"),
    ("controller.rho[3]", -1.0, "must be >= 0"),
    ("controller.b1", -1.0, "must be >= 0"),
    ("controller.alpha", math.nan, "must be a finite number"),
    ("trajectory.amplitude[1]", math.inf, "must be a finite number"),
    ("controller.schedule_period", 1.5e-4, "whole multiple of run.period"),
    ("controller.schedule_period", -1e-3, "must be >= 0"),
]


@pytest.mark.parametrize("name, value, problem", BAD, ids=[f"{n}={v}" for n, v, _ in BAD])
def test_bad_parameters_are_refused_at_initialisation_naming_the_variable(controller, name, value, problem):
    with pytest.raises(FMICallException):
        controller.initialise(**{name: value})
    assert any(name in m and problem in m for m in controller.messages), controller.messages


def test_a_string_longer_than_the_fmu_keeps_is_refused_when_set(controller):
    with pytest.raises(FMICallException):
        controller.fmu.setString([controller.vr["controller.law"]], ["x" * 40])
    assert any("longer than" in m for m in controller.messages)


def test_a_step_of_another_length_than_the_control_period_is_refused(controller):
    controller.initialise(**{"run.period": 1e-3})
    with pytest.raises(FMICallException):
        controller.fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=1e-4)
    assert any("differs from run.period" in m for m in controller.messages)


def test_outputs_follow_the_inputs_set_at_the_same_instant_without_advancing_the_law(controller):
    controller.initialise(**{"controller.law": "adaptive"})
    controller.measure((0.01, -0.02, 0.1, 0.2))
    first = controller.outputs()
    controller.measure((0.0, 0.0, 0.0, 0.0))
    controller.measure((0.01, -0.02, 0.1, 0.2))
    assert controller.outputs() == first          # the same instant, the same state: no advance
    controller.measure((0.02, -0.02, 0.1, 0.2))
    assert controller.outputs()[4] == pytest.approx(first[4] + 0.01, abs=1e-15)  # e1 moved with q1


def test_after_a_step_the_outputs_stay_the_response_to_the_last_measurement(controller):
    controller.initialise()
    controller.measure((0.01, -0.02, 0.1, 0.2))
    before = controller.outputs()
    controller.fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=1e-4)
    assert controller.outputs() == before
    controller.measure((0.01, -0.02, 0.1, 0.2))
    assert controller.outputs()[2] != before[2]   # a new measurement: evaluated at t_1


def test_restoring_a_saved_state_reproduces_the_following_steps_bit_for_bit(controller):
    controller.initialise()

    def run(steps):
        out = []
        for k in range(steps):
            controller.measure((1e-3 * math.sin(k), -1e-3 * math.cos(k), 0.1, -0.1))
            out.append(controller.outputs())
            controller.fmu.doStep(currentCommunicationPoint=k * 1e-4,
                                  communicationStepSize=1e-4)
        return out

    getter = controller.fmu.getFMUstate if controller.version == 2 else controller.fmu.getFMUState
    setter = controller.fmu.setFMUstate if controller.version == 2 else controller.fmu.setFMUState
    state = getter()
    first = run(20)
    setter(state)
    assert run(20) == first
    data = (controller.fmu.serializeFMUstate if controller.version == 2 else controller.fmu.serializeFMUState)(state)
    setter((controller.fmu.deSerializeFMUstate if controller.version == 2 else controller.fmu.deserializeFMUState)(data))
    assert run(20) == first
    controller.fmu.reset()
    controller.initialise()
    assert run(20) == first


@pytest.mark.parametrize("version", [2, 3])
def test_fmpy_compile_rebuilds_the_shipped_sources_into_an_fmu_that_gives_the_same_outputs(version, controller_fmus, tmp_path):
    copy = tmp_path / "ArmController.fmu"
    shutil.copyfile(controller_fmus[version], copy)
    with zipfile.ZipFile(copy) as zf:
        assert any(n.startswith("sources/") for n in zf.namelist())
    done = subprocess.run([sys.executable, "-m", "fmpy", "compile", str(copy)], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    results = []
    for path in (controller_fmus[version], copy):
        c = Controller(path, version)
        try:
            c.initialise()
            c.measure((0.003, -0.004, 0.02, 0.01))
            results.append(c.outputs())
        finally:
            c.close()
    assert results[0] == results[1]
