"""One table of the plant's variables (fmu_src/variables.py): the generated files are up to date, the
built FMUs declare its defaults, bounds and output dependencies, and the FMU's C checks refuse exactly
the values the scenario schema refuses."""

import math

import numpy as np
import pytest
from fmpy import read_model_description

from controller.analysis.plant import PlantModel
from controller.cosim.scenario import PLANT_DEFAULTS, PlantSection, ScenarioError, scenario_from_dict
from controller.dynamics import ArmParameters, mass_matrix
from fmu_arm import Arm, ModelExchangeArm
from fmu_src import generate
from fmu_src.variables import PARAMETERS

ERROR = 3  # fmi2Error == fmi3Error
PARAMETER_NAMES = [v.name for v in PARAMETERS]


@pytest.fixture
def fmu_of(fmu2_path, fmu3_path):
    return {2: fmu2_path, 3: fmu3_path}


def test_generated_files_are_up_to_date_with_the_table():
    assert generate.stale() == [], "run python -m fmu_src.generate"


# --- Python defaults and bounds against the built FMU's model description ----------------------

def _schema_bounds():
    """{name: (minimum, exclusive)} of the scenario schema's [plant] section, from its JSON schema."""
    bounds = {}
    for name, prop in PlantSection.model_json_schema()["properties"].items():
        (number,) = [s for s in prop["anyOf"] if s.get("type") in ("number", "integer")]
        if "exclusiveMinimum" in number:
            bounds[name] = (number["exclusiveMinimum"], True)
        elif "minimum" in number:
            bounds[name] = (number["minimum"], False)
        else:
            bounds[name] = (None, False)
    return bounds


@pytest.mark.parametrize("version", [2, 3])
def test_scenario_defaults_and_bounds_are_those_of_the_model_description(fmu_of, version):
    md = read_model_description(str(fmu_of[version]))
    parameters = {v.name: v for v in md.modelVariables if v.causality == "parameter"}
    assert set(parameters) == set(PLANT_DEFAULTS) == set(_schema_bounds())
    for name, (minimum, _) in _schema_bounds().items():
        declared = parameters[name]
        assert float(declared.start) == PLANT_DEFAULTS[name], name
        assert (None if declared.min is None else float(declared.min)) == minimum, name
        schema = PlantSection.model_json_schema()["properties"][name]["anyOf"][0]
        assert (None if declared.max is None else float(declared.max)) == schema.get("maximum"), name
        # an integer parameter is an integer everywhere: FMI 2 Integer, FMI 3 Int32, the schema's integer
        assert (declared.type in ("Integer", "Int32")) == (schema["type"] == "integer"), name
    assert {n for n, v in parameters.items() if v.type in ("Integer", "Int32")} == set(INTEGER_MAXIMUM)
    assert {n: int(parameters[n].max) for n in INTEGER_MAXIMUM} == INTEGER_MAXIMUM


@pytest.mark.parametrize("version", [2, 3])
def test_python_models_of_the_arm_default_to_the_model_description(fmu_of, version):
    start = {v.name: float(v.start) for v in read_model_description(str(fmu_of[version])).modelVariables
             if v.causality == "parameter"}
    arm = ArmParameters()
    assert {k: getattr(arm, k) for k in ("m1", "m2", "l1", "l2", "lc1", "lc2", "I1", "I2", "g", "m_load")} == \
           {k: start[k] for k in ("m1", "m2", "l1", "l2", "lc1", "lc2", "I1", "I2", "g", "m_load")}
    plant = PlantModel()
    for name in ("fv", "fc", "fs", "d_c", "d_a", "d_w", "d_b", "d_v"):
        assert getattr(plant, name) == (start[f"{name}1"], start[f"{name}2"]), name
    assert plant.q_start == (start["q1_start"], start["q2_start"])
    assert plant.dq_start == (start["dq1_start"], start["dq2_start"])
    assert (plant.v_s, plant.v_t) == (start["v_s"], start["v_t"])


# --- the C checks refuse exactly what the schema refuses ----------------------------------------

def _schema_accepts(name, value):
    try:
        scenario_from_dict({"controller": {"law": "robust"}, "plant": {name: value}}, "s.toml")
    except ScenarioError as error:
        assert str(error).startswith(f"s.toml: plant.{name}: "), str(error)
        return False
    return True


def _fmu_accepts(arm, name, value):
    """Initialise with one parameter changed; reset the instance for the next probe."""
    arm.messages.clear()
    arm.set(**{name: value})
    try:
        arm.initialize()
        accepted = True
    except Exception:
        status, message = arm.messages[-1]
        assert status == ERROR and message.startswith(f"parameter {name} = "), message
        accepted = False
    arm.fmu.reset()
    return accepted


# By hand, from the physics (docs/fmu-variables.md): what each kind of parameter admits.
POSITIVE = {"m1", "m2", "l1", "l2", "I1", "I2", "v_s", "v_t", "h_max"}
NON_NEGATIVE = {"lc1", "lc2", "m_load", "fv1", "fv2", "fc1", "fc2", "fs1", "fs2",
                "q_noise_std", "dq_noise_std", "q_resolution", "dq_resolution", "tau_max1", "tau_max2"}
# The integer ones and their largest values: a seed of FMI's 32-bit integers, a delay of at most 100 steps
# (the ring buffer, docs/fmu.md#the-measurement).
INTEGER_MAXIMUM = {"noise_seed": 2**31 - 1, "measurement_delay": 100}
PROBES = (-1.0, -1e-300, -0.0, 0.0, 5e-324, 1e-300, 1.0, 1e300, math.inf, -math.inf, math.nan)
INTEGER_PROBES = (-(2**31), -1, 0, 1, 2, 99, 100, 101, 2**31 - 1)


def _expected(name, value):
    if name in INTEGER_MAXIMUM:
        return 0 <= value <= INTEGER_MAXIMUM[name]
    if not math.isfinite(value):
        return False
    if name in POSITIVE:
        return value > 0
    if name in NON_NEGATIVE:
        return value >= 0
    return True


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("name", PARAMETER_NAMES)
def test_the_fmu_refuses_exactly_the_parameter_values_the_scenario_schema_refuses(fmu_of, version, name):
    with Arm(fmu_of[version], version, initialize=False) as arm:
        for value in INTEGER_PROBES if name in INTEGER_MAXIMUM else PROBES:
            expected = _expected(name, value)
            assert _schema_accepts(name, value) == expected, (name, value)
            assert _fmu_accepts(arm, name, value) == expected, (name, value)


# The drift that was: the schema required lc1, I1 > 0, model.c accepted 0 for both.
EDGE_CASES = [
    ("lc1", 0.0, True),   # a link balanced on its joint
    ("lc2", 0.0, True),
    ("I1", 0.0, False),   # with lc1 = I1 = I2 = 0, M is singular at q2 = 0
    ("I2", 0.0, False),
    ("I1", 1e-12, True),
]


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("name,value,accepted", EDGE_CASES, ids=[f"{n}={v}" for n, v, _ in EDGE_CASES])
def test_centre_of_mass_on_the_joint_is_allowed_and_a_zero_inertia_is_not(fmu_of, version, name, value, accepted):
    assert _schema_accepts(name, value) == accepted
    with Arm(fmu_of[version], version, initialize=False) as arm:
        assert _fmu_accepts(arm, name, value) == accepted


def test_zero_inertias_can_make_the_mass_matrix_singular_and_positive_ones_cannot():
    """Why I1, I2 > 0 and lc1 >= 0: det M = (m1 lc1^2 + I1) pi2 + m2 l1^2 I2 + pi3^2 sin^2 q2 >= I1 I2."""
    singular = ArmParameters(lc1=0.0, I1=0.0, I2=0.0)
    assert abs(np.linalg.det(mass_matrix(singular.pi(), (0.7, 0.0)))) < 1e-12
    rng = np.random.default_rng(1)
    for _ in range(200):
        arm = ArmParameters(m1=rng.uniform(0.1, 10), m2=rng.uniform(0.1, 10), l1=rng.uniform(0.1, 2),
                            lc1=rng.uniform(0, 1), lc2=rng.uniform(0, 1), I1=rng.uniform(1e-3, 1), I2=rng.uniform(1e-3, 1))
        q = rng.uniform(-np.pi, np.pi, 2)
        assert np.linalg.det(mass_matrix(arm.pi(), q)) >= arm.I1 * arm.I2 * (1 - 1e-9)


@pytest.mark.parametrize("version", [2, 3])
def test_an_arm_balanced_on_both_joints_accelerates_as_the_python_plant_says(fmu_of, version):
    """lc1 = lc2 = 0 at q2 = 0 (stretched out): M is regular (det M >= I1 I2) and ddq is eq. (1)'s."""
    plant = PlantModel(arm=ArmParameters(lc1=0.0, lc2=0.0), q_start=(0.3, 0.0))
    tau = (4.0, -1.0)
    with Arm(fmu_of[version], version, lc1=0.0, lc2=0.0, q1_start=0.3) as arm:
        arm.set(tau1=tau[0], tau2=tau[1])
        ddq = arm.get("ddq1", "ddq2")
    np.testing.assert_allclose(ddq, plant.acceleration(0.0, plant.q_start, (0.0, 0.0), tau), rtol=1e-12)


# --- output dependencies -------------------------------------------------------------------------

INPUTS = ("tau1", "tau2", "d_ext1", "d_ext2")
DEPENDS_ON = {  # by hand from eq. (1): ddq = M^-1 (tau - C dq - G - f - d), d_i = ... + d_ext_i
    "q1": set(), "q2": set(), "dq1": set(), "dq2": set(), "tau_f1": set(), "tau_f2": set(),
    "ddq1": set(INPUTS), "ddq2": set(INPUTS), "tau_d1": {"d_ext1"}, "tau_d2": {"d_ext2"},
    # a measurement is made from the state at a communication point: no input reaches it before the next step
    "q1_measured": set(), "q2_measured": set(), "dq1_measured": set(), "dq2_measured": set(),
}
STATES = ("q1", "q2", "dq1", "dq2")
# The same for the other knowns of FMI's ModelStructure, the states and the time (the disturbance's sines);
# a state lists itself.
DEPENDS_ON_STATES_AND_TIME = {
    "q1": {"q1"}, "q2": {"q2"}, "dq1": {"dq1"}, "dq2": {"dq2"}, "tau_f1": {"dq1"}, "tau_f2": {"dq2"},
    "ddq1": {*STATES, "time"}, "ddq2": {*STATES, "time"}, "tau_d1": {"time"}, "tau_d2": {"time"},
    # Model Exchange has no communication points: a measured output is its state (docs/fmu.md)
    "q1_measured": {"q1"}, "q2_measured": {"q2"}, "dq1_measured": {"dq1"}, "dq2_measured": {"dq2"},
}


@pytest.mark.parametrize("version", [2, 3])
def test_model_structure_declares_which_inputs_states_and_time_each_output_depends_on(fmu_of, version):
    md = read_model_description(str(fmu_of[version]))
    declared = {o.variable.name: {d.name for d in o.dependencies} for o in md.outputs}
    assert {name: deps & set(INPUTS) for name, deps in declared.items()} == DEPENDS_ON
    assert {name: deps - set(INPUTS) for name, deps in declared.items()} == DEPENDS_ON_STATES_AND_TIME
    kinds = {o.variable.name: dict(zip((d.name for d in o.dependencies), o.dependenciesKind)) for o in md.outputs}
    assert kinds["tau_d1"] == {"d_ext1": "constant", "time": "dependent"}
    assert set(kinds["ddq1"].values()) == {"dependent"}
    # the derivatives (Model Exchange) are outputs too, declared alike
    assert {d.variable.name: {k.name for k in d.dependencies} for d in md.derivatives} == \
           {n: declared[n] for n in ("dq1", "dq2", "ddq1", "ddq2")}


@pytest.mark.parametrize("version", [2, 3])
def test_declared_dependencies_are_the_inputs_that_change_an_output_before_the_next_step(fmu_of, version):
    outputs = list(DEPENDS_ON)
    with Arm(fmu_of[version], version, fv1=0.5, fc2=1.0, fs2=1.5, d_a1=2.0, d_w1=3.0, q1_start=0.3) as arm:
        arm.set(tau1=5.0, tau2=-2.0)
        arm.step(0.05)  # moving, so friction and the Coriolis terms are not zero
        observed = {name: set() for name in outputs}
        for name in INPUTS:
            before = dict(zip(outputs, arm.get(*outputs)))
            arm.set(**{name: arm.get(name)[0] + 1.5})
            after = dict(zip(outputs, arm.get(*outputs)))
            for out in outputs:
                if after[out] != before[out]:
                    observed[out].add(name)
    assert observed == DEPENDS_ON


@pytest.mark.parametrize("version", [2, 3])
def test_declared_state_and_time_dependencies_are_those_that_change_an_output(fmu_of, version):
    """Through Model Exchange, where the importer sets the state and the time."""
    outputs = list(DEPENDS_ON)
    with ModelExchangeArm(fmu_of[version], version, fv1=0.5, fc1=0.3, fc2=1.0, fs2=1.5, fv2=0.2, d_a1=2.0, d_w1=3.0,
                          d_b2=1.0, d_v2=5.0) as arm:
        x = [0.3, -0.2, 0.02, -0.01]  # slow enough for the Stribeck term to matter
        arm.set(tau1=5.0, tau2=-2.0)
        arm.set_states(x)
        arm.fmu.setTime(0.1)
        observed = {name: set() for name in outputs}
        for known in (*STATES, "time"):
            before = dict(zip(outputs, arm.get(*outputs)))
            if known == "time":
                arm.fmu.setTime(0.15)
            else:
                arm.set_states([v + 0.01 if n == known else v for n, v in zip(STATES, x)])
            after = dict(zip(outputs, arm.get(*outputs)))
            for out in outputs:
                if after[out] != before[out]:
                    observed[out].add(known)
            arm.set_states(x)
            arm.fmu.setTime(0.1)
    assert observed == DEPENDS_ON_STATES_AND_TIME
