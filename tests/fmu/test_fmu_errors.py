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


@pytest.mark.parametrize("version", [2, 3])
def test_non_finite_state_ends_the_step_with_an_error_and_a_message(fmu2_path, fmu3_path, version):
    with Arm(fmu2_path if version == 2 else fmu3_path, version) as arm:
        arm.step(1e-3)
        arm.set(tau1=1e308, tau2=-1e308)  # the velocities overflow within a few sub-steps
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


@pytest.mark.parametrize("version", [2, 3])
def test_nan_torque_input_ends_the_step_with_an_error(fmu2_path, fmu3_path, version):
    with Arm(fmu2_path if version == 2 else fmu3_path, version) as arm:
        arm.set(tau1=math.nan)
        with pytest.raises(FMICallException):
            arm.step(1e-3)
        assert "non-finite" in arm.messages[-1][1]


@pytest.mark.parametrize("version", [2, 3])
def test_parameters_are_fixed_after_initialisation(fmu2_path, fmu3_path, version):
    with Arm(fmu2_path if version == 2 else fmu3_path, version) as arm:
        with pytest.raises(FMICallException):
            arm.set(m1=3.0)
        assert "parameter m1 is fixed after initialisation" in arm.messages[-1][1]
        assert arm.get("m1") == [10.0]
        arm.set(tau1=1.0)  # inputs still may change


@pytest.mark.parametrize("version", [2, 3])
def test_a_step_from_the_wrong_communication_point_is_refused(fmu2_path, fmu3_path, version):
    with Arm(fmu2_path if version == 2 else fmu3_path, version) as arm:
        with pytest.raises(FMICallException):
            arm.fmu.doStep(0.5, 1e-3)
        assert "differs from the FMU's time" in arm.messages[-1][1]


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
