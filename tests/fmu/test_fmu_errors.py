"""Bad parameters and a diverging state end with an error status and a message naming the cause,
never a crash of the importer."""

import math

import pytest
from fmpy.fmi1 import FMICallException

from fmu_arm import Arm

ERROR = 3  # fmi2Error == fmi3Error

BAD_PARAMETERS = [
    ("m1", 0.0, "must be > 0"),
    ("m2", -1.0, "must be > 0"),
    ("l1", -0.5, "must be > 0"),
    ("l2", 0.0, "must be > 0"),
    ("lc2", math.nan, "finite"),
    ("I1", math.inf, "finite"),
    ("I2", 0.0, "must be > 0"),
    ("g", math.nan, "finite"),
    ("m_load", -2.0, "must be >= 0"),
    ("fc1", -1.0, "must be >= 0"),
    ("v_s", 0.0, "must be > 0"),
    ("v_t", -1e-3, "must be > 0"),
    ("h_max", 0.0, "must be > 0"),
    ("d_a2", math.nan, "finite"),
    ("q1_start", math.inf, "finite"),
]


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("name,value,reason", BAD_PARAMETERS, ids=[f"{n}={v}" for n, v, _ in BAD_PARAMETERS])
def test_bad_parameter_is_refused_at_initialisation_naming_the_variable(fmu2_path, fmu3_path, version, name, value, reason):
    arm = Arm(fmu2_path if version == 2 else fmu3_path, version, initialize=False, **{name: value})
    try:
        with pytest.raises(FMICallException) as raised:
            arm.initialize()
        assert raised.value.status == ERROR
        assert len(arm.messages) == 1
        status, message = arm.messages[0]
        assert status == ERROR
        assert f"parameter {name} = " in message and reason in message
        # the instance is still usable: reset, good parameters, initialise, step
        arm.fmu.reset()
        arm.time = 0.0
        arm.initialize()
        arm.step(1e-3)
    finally:
        arm.close()


# Inputs that drive the state to a non-finite value within the step.
BAD_INPUTS = [
    dict(tau1=1e308, tau2=-1e308),  # finite, but the velocities overflow within a few sub-steps
    dict(tau1=math.nan),
    dict(tau2=math.inf),
    dict(d_ext1=math.nan),
    dict(d_ext2=-math.inf),
]


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("inputs", BAD_INPUTS, ids=[",".join(f"{k}={v}" for k, v in i.items()) for i in BAD_INPUTS])
def test_non_finite_state_ends_the_step_with_an_error_and_a_message(fmu2_path, fmu3_path, version, inputs):
    with Arm(fmu2_path if version == 2 else fmu3_path, version) as arm:
        arm.step(1e-3)
        arm.set(**inputs)
        with pytest.raises(FMICallException) as raised:
            arm.step(1e-3)
        assert raised.value.status == ERROR
        status, message = arm.messages[-1]
        assert status == ERROR and "non-finite" in message
        # the state is left at the last finite values, and doStep is refused from now on
        values = arm.get("q1", "q2", "dq1", "dq2")
        assert all(math.isfinite(v) for v in values)
        with pytest.raises(FMICallException):
            arm.step(1e-3)


# doStep arguments that are refused before anything changes, after one step of 1 ms:
# (currentCommunicationPoint, communicationStepSize, message)
BAD_STEPS = [
    (0.5, 1e-3, "differs from the FMU's time"),
    (math.nan, 1e-3, "differs from the FMU's time"),
    (1e-3, -1e-3, "communicationStepSize = -0.001 must be > 0"),
    (1e-3, 0.0, "communicationStepSize = 0 must be > 0"),  # FMI 2 and 3: "must be > 0.0"
    (1e-3, math.nan, "must be > 0"),
    (1e-3, math.inf, "must be > 0"),
    (1e-3, 1e300, "needs more than 1000000000 sub-steps"),  # would loop for ever
    (1e-3, 1e6, "needs more than 1000000000 sub-steps"),    # 1e10 sub-steps: hours
]


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("t,h,message", BAD_STEPS, ids=[f"t={t},h={h}" for t, h, _ in BAD_STEPS])
def test_a_bad_step_is_refused_leaving_the_state_as_it_was_and_ends_the_run_until_restored(
        fmu2_path, fmu3_path, version, t, h, message):
    """FMI 2 (2.1.3) and FMI 3 (2.2.3): after an Error status only the calls of the error state are
    allowed (getters, reset, free, the FMU state functions); a state saved before continues the run."""
    path = fmu2_path if version == 2 else fmu3_path
    with Arm(path, version, q1_start=0.2) as arm, Arm(path, version, q1_start=0.2) as untouched:
        for a in (arm, untouched):
            a.set(tau1=3.0)
            a.step(1e-3)
        saved = arm.save()
        with pytest.raises(FMICallException) as raised:
            arm.fmu.doStep(t, h)
        assert raised.value.status == ERROR
        assert message in arm.messages[-1][1]
        assert arm.get("q1", "q2", "dq1", "dq2") == untouched.get("q1", "q2", "dq1", "dq2")
        for refused in (lambda: arm.step(1e-3), lambda: arm.set(tau1=1.0), arm.fmu.terminate):
            with pytest.raises(FMICallException):
                refused()
        arm.restore(saved, 1e-3)
        arm.free_state(saved)
        arm.step(1e-3)
        untouched.step(1e-3)
        assert arm.get("q1", "q2", "dq1", "dq2") == untouched.get("q1", "q2", "dq1", "dq2")


# Writes the FMU refuses: (value reference or name, initialised first?, message)
BAD_WRITES = [
    ("m1", True, "parameter m1 is fixed after initialisation"),
    ("h_max", True, "parameter h_max is fixed after initialisation"),
    ("q1", False, "value reference 5 is not an input or a parameter"),
    ("tau_d2", True, "value reference 14 is not an input or a parameter"),
    ("time", False, "value reference 0 is not an input or a parameter"),
    (999, False, "value reference 999 is not an input or a parameter"),
]


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("target,initialised,message", BAD_WRITES, ids=[f"{t}" for t, _, _ in BAD_WRITES])
def test_a_write_to_what_may_not_be_written_is_refused_naming_it(fmu2_path, fmu3_path, version, target, initialised,
                                                                  message):
    with Arm(fmu2_path if version == 2 else fmu3_path, version, initialize=initialised) as arm:
        vr = arm.vr[target] if isinstance(target, str) else target
        write = arm.fmu.setReal if version == 2 else arm.fmu.setFloat64
        with pytest.raises(FMICallException):
            write([vr], [3.0])
        assert message in arm.messages[-1][1]
        if isinstance(target, str) and target in ("m1", "h_max"):
            assert arm.get(target) == [{"m1": 10.0, "h_max": 1e-4}[target]]
        with pytest.raises(FMICallException):  # the error ends the run: not even an input may change now
            arm.set(tau1=1.0)
        arm.fmu.reset()                        # until the instance is reset
        arm.set(tau1=1.0)


@pytest.mark.parametrize("version", [2, 3])
def test_wrong_instantiation_token_is_refused(fmu2_path, fmu3_path, version, tmp_path):
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
    from fmpy.fmi3 import FMU3Slave

    from fmpy.fmi1 import calloc, free
    from fmpy.fmi2 import (fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                           fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)

    path = fmu2_path if version == 2 else fmu3_path
    cls = FMU2Slave if version == 2 else FMU3Slave
    wrong = "{00000000-0000-0000-0000-000000000000}"
    fmu = cls(guid=wrong, unzipDirectory=extract(path, unzipdir=tmp_path / "unzipped"),
              modelIdentifier=read_model_description(path).coSimulation.modelIdentifier)
    messages = []
    # Our own logger, to read the message back (FMPy's default one prints it). The crash once
    # seen here with FMPy's defaults was FmuPlant taking over FMPy's process-wide logger proxy
    # and freeing it (fixed; tests/cosim/test_cosim_plant_logging.py).
    if version == 2:
        callbacks = fmi2CallbackFunctions()
        callbacks.logger = fmi2CallbackLoggerTYPE(lambda env, name, status, cat, msg: messages.append(msg.decode()))
        callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        instantiate = lambda: fmu.instantiate(callbacks=callbacks)
    else:
        instantiate = lambda: fmu.instantiate(logMessage=lambda env, status, cat, msg: messages.append(msg.decode()))
    with pytest.raises(Exception, match="nstantiate"):
        instantiate()
    assert any(wrong in m for m in messages), messages
    fmu.freeLibrary()
