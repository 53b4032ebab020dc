"""What the controller FMU refuses because it cannot compute it: non-finite measurements, outputs
and law states that would not be finite, parameters beyond the ranges that keep the law finite,
and string values without C code; each with an Error status, a message naming the variable, the
law's state unchanged, and the run ended until a saved state is restored (docs/controller-fmu.md)."""

import math
import shutil
import struct
import subprocess
from typing import Literal

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException
from pydantic import BaseModel

from controller.controller_fmu import FMU_BOUNDS, variables
from fmu_src.build import CFLAGS, fmi_headers_dir, instantiation_token

from fmu_loop import CONTROLLER_OUT
from test_controller_fmu_interface import MEASUREMENTS, Controller, controller  # noqa: F401 (a fixture)

ERROR = 3  # fmi2Error == fmi3Error
T = 1e-4


@pytest.fixture(params=[2, 3])
def pair(request, controller_fmus):
    """Two controllers of one FMI version: one to misuse, one untouched to compare with. FMPy may route
    both instances' messages to the last logger given: they share one list."""
    a, b = Controller(controller_fmus[request.param], request.param), Controller(controller_fmus[request.param],
                                                                                  request.param)
    b.messages = a.messages
    yield a, b
    a.close()
    b.close()


def _measurement(k):
    return (1e-3 * math.sin(0.1 * k), -2e-3 * math.cos(0.1 * k), 0.05, -0.02)


def _run(c, first, n):
    """The outputs of steps first ... first + n - 1, as bytes (bit for bit, NaN where the law has none)."""
    out = []
    for k in range(first, first + n):
        c.measure(_measurement(k))
        out.append(struct.pack("15d", *c.outputs()))
        c.fmu.doStep(currentCommunicationPoint=k * T, communicationStepSize=T)
    return out


def _save(c):
    return (c.fmu.getFMUstate if c.version == 2 else c.fmu.getFMUState)()


def _restore(c, state):
    (c.fmu.setFMUstate if c.version == 2 else c.fmu.setFMUState)(state)


def _refused(call):
    with pytest.raises(FMICallException) as raised:
        call()
    assert raised.value.status == ERROR


def _the_run_is_over_until_restored(c, untouched, saved, k):
    """After the error: no more steps nor inputs, and the saved state continues exactly as `untouched`."""
    _refused(lambda: c.fmu.doStep(currentCommunicationPoint=k * T, communicationStepSize=T))
    _refused(lambda: c.measure(_measurement(k)))
    _restore(c, saved)
    assert _run(c, k, 5) == _run(untouched, k, 5)


@pytest.mark.parametrize("name", MEASUREMENTS)
@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_a_measurement_that_is_not_finite_is_refused_when_set_naming_it_and_not_stored(pair, name, value):
    c, untouched = pair
    for x in pair:
        x.initialise()
        _run(x, 0, 10)
    saved = _save(c)
    before = c.get_real([c.vr[name]])
    _refused(lambda: c.set_real([c.vr[name]], [value]))
    assert any(f"input {name} = " in m and "finite" in m for m in c.messages), c.messages
    assert c.get_real([c.vr[name]]) == before
    _the_run_is_over_until_restored(c, untouched, saved, 10)


def test_a_step_whose_next_law_state_would_not_be_finite_is_refused_and_changes_nothing(pair):
    """The issue's case: q1 = 1e300 rad gives a finite 1.8e303 N.m, then omega_hat = inf."""
    c, untouched = pair
    for x in pair:
        x.initialise()
    saved = _save(c)
    c.measure((1e300, 0.0, 0.0, 0.0))
    tau1 = c.get_real([c.vr["tau1"]])[0]
    assert math.isfinite(tau1) and abs(tau1) > 1e303
    _refused(lambda: c.fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=T))
    assert "omega_hat" in c.messages[-1] and "not be finite" in c.messages[-1], c.messages
    _the_run_is_over_until_restored(c, untouched, saved, 0)


@pytest.mark.parametrize("law", ["robust", "adaptive", "fuzzy"])
def test_outputs_that_would_not_be_finite_are_refused_when_read_naming_the_first(pair, law):
    c, untouched = pair
    for x in pair:
        x.initialise(**{"controller.law": law})
        _run(x, 0, 3)
    saved = _save(c)
    c.measure((0.0, 0.0, 1e308, 0.0))          # K sigma = 60 * 1e308 = inf
    _refused(c.outputs)
    assert "tau1 = " in c.messages[-1] and "not finite" in c.messages[-1], c.messages
    _the_run_is_over_until_restored(c, untouched, saved, 3)


# The absurd values (NaN torque on the first step), and others of the same kind.
ABSURD = [("plant.g", 1e300), ("controller.eps_p[1]", 1e300), ("controller.rho[2]", 1e300),
          ("trajectory.amplitude[1]", -1e300), ("controller.Lambda[1]", 1e300), ("controller.K[2]", 1e300),
          ("trajectory.frequency[2]", 1e200), ("run.period", 1e300), ("controller.alpha", 1e300),
          ("controller.eps_d", 1e-320), ("controller.schedule_period", 1e300)]


@pytest.mark.parametrize("name, value", ABSURD, ids=[f"{n}={v}" for n, v in ABSURD])
def test_absurd_finite_parameters_are_refused_at_initialisation_naming_the_range(controller, name, value):
    with pytest.raises(FMICallException):
        controller.initialise(**{name: value})
    assert any(f"parameter {name} = " in m and "must be in [" in m for m in controller.messages), controller.messages


def _law_using(key):
    """A configuration that computes with `key` (the fuzzy law ignores the adaptive law's gains, the
    cosine the quintic's keys, the norm form all but eps_p[1])."""
    if key in ("controller.alpha", "controller.beta", "controller.lambda", "controller.b1"):
        return {"controller.law": "adaptive", "controller.friction_gain": "eq21"}
    if key == "controller.eps_p":
        return {"controller.form": "elementwise"}
    if key.startswith("trajectory.") and key.split(".")[1] in ("start", "end", "duration"):
        return {"trajectory.kind": "quintic"}
    return {}


ELEMENTS = {}
for _v in variables():
    if _v.bounds is not None:
        ELEMENTS.setdefault(_v.name.split("[")[0], _v)


@pytest.mark.parametrize("key", sorted(FMU_BOUNDS))
def test_each_parameter_is_refused_just_beyond_its_range_and_keeps_the_law_finite_at_its_ends(controller_fmus, key):
    """Beyond either end: refused at initialisation, naming it. At either end, with every other
    parameter at its default and measurements of physical size: 200 steps of finite outputs."""
    v = ELEMENTS[key]
    lo, hi = v.bounds
    if v.rule == "positive" and lo == 0.0:
        lo = 5e-324  # 0 itself is refused by the rule
    rng = np.random.default_rng(23)
    for version in (2, 3):
        for value, accepted in ((lo, True), (hi, True), (math.nextafter(v.bounds[0], -math.inf), False),
                                (math.nextafter(hi, math.inf), False)):
            c = Controller(controller_fmus[version], version)
            try:
                if not accepted:
                    with pytest.raises(FMICallException):
                        c.initialise(**{v.name: value, **_law_using(key)})
                    assert any(f"parameter {v.name} = " in m for m in c.messages), (value, c.messages)
                    continue
                c.initialise(**{v.name: value, **_law_using(key)})
                law = _law_using(key).get("controller.law", "fuzzy")
                for k in range(200):
                    c.measure(list(rng.uniform(-math.pi, math.pi, 2)) + list(rng.uniform(-10, 10, 2)))
                    out = c.outputs()
                    computed = out[:6] if law == "robust" else out
                    assert all(math.isfinite(x) for x in computed), (v.name, value, k, out)
                    c.fmu.doStep(currentCommunicationPoint=k * (value if key == "run.period" else T),
                                 communicationStepSize=value if key == "run.period" else T)
            finally:
                c.close()


def _choices():
    """Each string parameter's values as the Python side names them: the law registry, the trajectory
    kinds, and the enums of the adaptive law's configuration."""
    from controller.laws.registry import SHIPPED, law_name
    from controller.trajectories import KINDS

    schema = next(c for c in SHIPPED if law_name(c) == "adaptive").Config.model_json_schema(by_alias=True)
    enum = lambda key: tuple(schema["properties"][key]["enum"])  # noqa: E731
    return {"controller.law": tuple(law_name(c) for c in SHIPPED), "trajectory.kind": tuple(KINDS),
            "controller.form": enum("form"), "controller.friction_gain": enum("friction_gain")}


@pytest.mark.parametrize("name", ["controller.law", "controller.form", "controller.friction_gain", "trajectory.kind"])
@pytest.mark.parametrize("value", ["pid", "", "FUZZY", "norm "])
def test_an_unknown_choice_is_refused_when_set_naming_it_and_the_valid_ones(controller, name, value):
    valid = _choices()[name]
    assert value not in valid
    _refused(lambda: controller.fmu.setString([controller.vr[name]], [value]))
    assert f"{name} = '{value}': must be one of {'|'.join(valid)}" in controller.messages[-1], controller.messages


# What the C code computes: the laws, forms and kinds whose FMU runs the closed-loop tests compare bit
# for bit with run-scenario (test_controller_fmu_closed_loop.py; the norm form and eq13 there).
C_FORMS = {"controller.law": {"robust", "adaptive", "fuzzy"}, "trajectory.kind": {"cosine", "quintic"},
           "controller.form": {"norm", "elementwise"}, "controller.friction_gain": {"eq13", "eq21"}}


class _Pid:
    """A law added to the registry without C code."""

    class Config(BaseModel):
        law: Literal["pid"] = "pid"


class _Line(BaseModel):
    """A trajectory kind added without C code."""

    kind: Literal["line"] = "line"


def test_a_registry_name_is_accepted_exactly_when_the_c_code_has_its_form(monkeypatch, tmp_path):
    """The string choices are generated from the Python registries; a law or kind registered there
    without C code must be refused by the FMU built from them, never run as another."""
    from fmpy.fmi2 import FMU2Slave

    from controller.laws import registry
    from controller.trajectories import KINDS
    from fmu_src.controller_build import source_files
    from fmu_src.controller_sources import CONTROLLER_DIR, variables_h

    monkeypatch.setattr(registry, "SHIPPED", registry.SHIPPED + (_Pid,))
    monkeypatch.setitem(KINDS, "line", _Line)
    choices = _choices()
    assert "pid" in choices["controller.law"] and "line" in choices["trajectory.kind"]
    header = variables_h()
    assert '"robust|adaptive|fuzzy|pid"' in header and '"cosine|quintic|line"' in header

    src = tmp_path / "sources"
    src.mkdir()
    for name, path in source_files(2).items():
        shutil.copyfile(path, src / name)
    (src / "variables.h").write_text(header)
    unzipped = tmp_path / "fmu"
    (unzipped / "binaries" / "linux64").mkdir(parents=True)
    command = ["gcc", *CFLAGS, f"-I{src}", f"-I{fmi_headers_dir()}", *(str(p) for p in sorted(src.glob("*.c"))),
               "-o", str(unzipped / "binaries" / "linux64" / "ArmController.so"), "-lm"]
    done = subprocess.run(command, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr

    vr = {v.name: i for i, v in enumerate(variables())}
    for name, values in choices.items():
        for value in values:
            messages = []
            fmu = FMU2Slave(guid=instantiation_token(CONTROLLER_DIR / "config.h"), unzipDirectory=str(unzipped),
                            modelIdentifier="ArmController", instanceName="registry")
            from fmpy.fmi1 import calloc, free
            from fmpy.fmi2 import (fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                                   fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)
            callbacks = fmi2CallbackFunctions()
            callbacks.logger = fmi2CallbackLoggerTYPE(lambda env, n, status, cat, msg: messages.append(msg.decode()))
            callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
            callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
            fmu.instantiate(callbacks=callbacks)
            try:
                fmu.setupExperiment(startTime=0.0)
                fmu.enterInitializationMode()
                if value in C_FORMS[name]:
                    fmu.setString([vr[name]], [value])
                    fmu.exitInitializationMode()
                    fmu.setReal([vr[m] for m in MEASUREMENTS], [1e-3, -1e-3, 0.0, 0.0])
                    assert all(math.isfinite(x) for x in fmu.getReal([vr["tau1"], vr["tau2"]]))
                    fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=T)
                else:
                    with pytest.raises(FMICallException):
                        fmu.setString([vr[name]], [value])
                    assert f"{name} = '{value}'" in messages[-1] and "no C code" in messages[-1], messages
            finally:
                fmu.freeInstance()
    assert set(CONTROLLER_OUT) <= set(vr)


STRING_PARAMETERS = ("controller.law", "controller.form", "controller.friction_gain", "trajectory.kind")


@pytest.mark.parametrize("name", STRING_PARAMETERS)
def test_a_choice_given_as_a_number_is_refused_by_every_setter_naming_it_and_its_value(controller, name):
    """Codes an importer might guess (0, 1, 2 ... one past the last name, -1), as numeric strings, as
    reals and as integers: each refused with Error where it is set, the parameter keeps its value,
    and initialisation then runs the value it had."""
    valid = _choices()[name]
    vr = controller.vr[name]
    before = controller.fmu.getString([vr])
    codes = [-1, *range(len(valid) + 1)]
    for code in codes:
        _refused(lambda: controller.fmu.setString([vr], [str(code)]))
        assert f"{name} = '{code}': must be one of {'|'.join(valid)}" in controller.messages[-1], controller.messages
        assert controller.fmu.getString([vr]) == before
        controller.fmu.reset()
        _refused(lambda: controller.set_real([vr], [float(code)]))
        assert f"{name} = {code:g}: a String parameter" in controller.messages[-1], controller.messages
        assert controller.fmu.getString([vr]) == before
        controller.fmu.reset()
        set_integer = controller.fmu.setInteger if controller.version == 2 else controller.fmu.setInt32
        _refused(lambda: set_integer([vr], [code]))
        assert "has no variables of this type" in controller.messages[-1], controller.messages
        assert controller.fmu.getString([vr]) == before   # the getters still answer after the error
        controller.fmu.reset()
    controller.initialise()
    assert controller.fmu.getString([vr]) == before
    controller.measure((1e-3, -1e-3, 0.0, 0.0))
    assert all(math.isfinite(x) for x in controller.outputs()[:2])


# Scheduler numbers a hostile caller may set: each refused at initialisation, naming it.
BAD_SCHEDULER = [
    ("controller.scheduler.inputs.e1[1]", math.nan, "controller.scheduler.inputs.e1[1] = nan", "finite"),
    ("controller.scheduler.inputs.e2[2]", -math.inf, "controller.scheduler.inputs.e2[2] = -inf", "finite"),
    ("controller.scheduler.inputs.e1[2]", -0.05, "controller.scheduler.inputs.e1 = [-0.05", "lo < hi"),
    ("controller.scheduler.inputs.e2[1]", 0.07, "controller.scheduler.inputs.e2 = [0.07", "lo < hi"),
    ("controller.scheduler.inputs.e1[1]", -1e300, "controller.scheduler.inputs.e1[1] = ", "must be in ["),
    ("controller.scheduler.centres.alpha[4]", math.inf, "controller.scheduler.centres.alpha[4] = inf", "finite"),
    ("controller.scheduler.centres.beta[1]", 1e300, "controller.scheduler.centres.beta[1] = ", "must be in ["),
    ("controller.scheduler.centres.lambda[5]", -28.571428571428584, "controller.scheduler.centres.lambda[5] = ",
     "strictly increasing"),
    ("controller.scheduler.centres.b1[8]", 0.0, "controller.scheduler.centres.b1[8] = 0", "strictly increasing"),
    ("controller.scheduler.rules.alpha[1,1]", 0.0, "controller.scheduler.rules.alpha[1,1] = 0", "set number"),
    ("controller.scheduler.rules.beta[8,8]", 9.0, "controller.scheduler.rules.beta[8,8] = 9", "set number"),
    ("controller.scheduler.rules.lambda[3,5]", 2.5, "controller.scheduler.rules.lambda[3,5] = 2.5", "set number"),
    ("controller.scheduler.rules.b1[2,7]", -1.0, "controller.scheduler.rules.b1[2,7] = -1", "set number"),
    ("controller.scheduler.rules.b1[7,2]", math.nan, "controller.scheduler.rules.b1[7,2] = nan", "finite"),
    ("controller.scheduler.rules.alpha[4,4]", 1e300, "controller.scheduler.rules.alpha[4,4] = ", "set number"),
]


@pytest.mark.parametrize("name, value, named, problem", BAD_SCHEDULER, ids=[f"{n}={v}" for n, v, _, _ in BAD_SCHEDULER])
def test_bad_scheduler_numbers_are_refused_at_initialisation_naming_them(pair, name, value, named, problem):
    """A universe with lo >= hi (Table 1's is [-0.05, 0.05]), centres that do not increase (Table 1's
    lambda[4] = -28.571428571428584), sets outside 1..8 or not whole: Error when initialisation ends,
    one message naming the number; the FMU is then reset and runs Table 1 as an untouched one does."""
    c, untouched = pair
    _refused(lambda: c.initialise(**{name: value}))
    assert any(named in m and problem in m for m in c.messages), c.messages
    _refused(lambda: c.fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=T))
    c.fmu.reset()
    c.initialise()
    untouched.initialise()
    assert _run(c, 0, 20) == _run(untouched, 0, 20)
