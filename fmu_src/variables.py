"""The plant's variables, once: name, causality, C field, unit, start value, bound, description.

Everything else is generated from this table by ``python -m fmu_src.generate``: the C value
references and variable, start-value and parameter-check tables (``variables.h``,
``variable_table.h``), both model descriptions, ``documentation/index.html`` and
``docs/fmu-variables.md``. The scenario schema's ``[plant]`` section
(``controller.cosim.scenario``) and the Python defaults of ``controller.dynamics`` and
``controller.analysis.plant`` read it. A variable's value reference is its position in the
table: append new variables at the end.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass


class Bound(enum.Enum):
    """What a parameter must be; the FMU refuses anything else at initialisation, and so does the
    scenario schema. Every bound also requires a finite number."""

    FINITE = "finite"
    POSITIVE = "> 0"
    NON_NEGATIVE = ">= 0"

    @property
    def minimum(self) -> float | None:
        """The lower bound (FMI ``min``, inclusive there: for POSITIVE the FMU refuses 0 as well)."""
        return None if self is Bound.FINITE else 0.0


@dataclass(frozen=True)
class Variable:
    name: str
    causality: str          # "independent", "input", "output" or "parameter"
    field: str              # member of the C struct Model (fmu_src/model.h)
    unit: str
    description: str
    start: float | None = None      # inputs and parameters: the FMU's default
    bound: Bound = Bound.FINITE     # parameters: checked at initialisation
    # outputs: the inputs, states and time ("time") it depends on directly, as FMI's ModelStructure counts
    # them; a state does not list itself (FMI 3.0 §2.4.8: the self-dependency is implicit)
    depends_on: tuple[str, ...] = ()
    constant_in: tuple[str, ...] = ()  # entries of depends_on that enter with a constant factor (FMI "constant")
    derivative_of: str | None = None   # Model Exchange: the state whose time derivative this variable is
    type: str = "Real"                 # "Real" (FMI 2 Real, FMI 3 Float64) or "Integer" (FMI 2 Integer, FMI 3 Int32)
    maximum: float | None = None       # parameters: the largest value allowed (FMI ``max``, inclusive)

    @property
    def variability(self) -> str:
        return "fixed" if self.causality == "parameter" else "continuous"

    @property
    def is_integer(self) -> bool:
        return self.type == "Integer"


# Base-unit exponents of every unit the table uses (FMI UnitDefinitions).
UNITS: dict[str, dict[str, int]] = {
    "rad": {"rad": 1},
    "rad/s": {"rad": 1, "s": -1},
    "rad/s2": {"rad": 1, "s": -2},
    "N.m": {"kg": 1, "m": 2, "s": -2},
    "N.m.s/rad": {"kg": 1, "m": 2, "s": -1, "rad": -1},
    "kg": {"kg": 1},
    "m": {"m": 1},
    "kg.m2": {"kg": 1, "m": 2},
    "m/s2": {"m": 1, "s": -2},
    "s": {"s": 1},
}

_ALL_INPUTS = ("tau1", "tau2", "d_ext1", "d_ext2")
# The largest measurement_delay, in communication steps: the length of the FMU's ring buffer less one
# (model.h's MAX_MEASUREMENT_DELAY, generated from here).
MAX_MEASUREMENT_DELAY = 100
# The largest noise_seed: FMI 2's Integer and FMI 3's Int32 are 32-bit signed.
MAX_NOISE_SEED = 2**31 - 1
_ALL_STATES = ("q1", "q2", "dq1", "dq2")


def _joint_pair(name, field, unit, description, start=0.0, bound=Bound.FINITE, causality="parameter", **kw):
    """The two rows of a per-joint variable: ``{name}`` with ``{i}`` replaced by 1 and 2."""
    return tuple(Variable(name.format(i=i), causality, field.format(j=i - 1), unit, description.format(i=i),
                          start, bound, **{k: tuple(x.format(i=i) for x in v) if isinstance(v, tuple)
                                           else v.format(i=i) if isinstance(v, str) else v
                                           for k, v in kw.items()})
                 for i in (1, 2))


def _output_pair(name, field, unit, description, **kw):
    return _joint_pair(name, field, unit, description, start=None, causality="output", **kw)


def _disturbance(i):
    j = i - 1
    return (
        Variable(f"d_c{i}", "parameter", f"d_c[{j}]", "N.m", f"constant disturbance torque on joint {i}", 0.0),
        Variable(f"d_a{i}", "parameter", f"d_a[{j}]", "N.m", f"amplitude of the first disturbance sine on joint {i}", 0.0),
        Variable(f"d_w{i}", "parameter", f"d_w[{j}]", "rad/s", f"frequency of the first disturbance sine on joint {i}", 0.0),
        Variable(f"d_b{i}", "parameter", f"d_b[{j}]", "N.m", f"amplitude of the second disturbance sine on joint {i}", 0.0),
        Variable(f"d_v{i}", "parameter", f"d_v[{j}]", "rad/s", f"frequency of the second disturbance sine on joint {i}", 0.0),
    )


_P, _POS, _NONNEG = "parameter", Bound.POSITIVE, Bound.NON_NEGATIVE

VARIABLES: tuple[Variable, ...] = (
    Variable("time", "independent", "time", "s", "simulation time"),
    *_joint_pair("tau{i}", "tau[{j}]", "N.m", "actuator torque of joint {i}, held over a communication step",
                 causality="input"),
    *_joint_pair("d_ext{i}", "d_ext[{j}]", "N.m", "external disturbance torque on joint {i}, added to the built-in one",
                 causality="input"),
    # The continuous state is (q1, q2, dq1, dq2): dq is the derivative of q, ddq that of dq (Model Exchange).
    # q and dq are the state at the end of the step, and tau_f depends on dq only: no input reaches them
    # before the next step. ddq is recomputed from the current inputs (M^-1 couples both joints), and
    # tau_d_i adds d_ext_i with coefficient 1; both see the time through the disturbance sines.
    Variable("q1", "output", "q[0]", "rad", "angle of joint 1, from the horizontal"),
    Variable("q2", "output", "q[1]", "rad", "angle of joint 2, relative to link 1"),
    *_output_pair("dq{i}", "dq[{j}]", "rad/s", "velocity of joint {i}", derivative_of="q{i}"),
    *_output_pair("ddq{i}", "ddq[{j}]", "rad/s2", "acceleration of joint {i}: eq. (1) at the current state, inputs "
                  "and time (Co-Simulation: at the end of the step)",
                  depends_on=_ALL_INPUTS + _ALL_STATES + ("time",), derivative_of="dq{i}"),
    *_output_pair("tau_f{i}", "tau_f[{j}]", "N.m", "friction torque applied at joint {i}", depends_on=("dq{i}",)),
    *_output_pair("tau_d{i}", "tau_d[{j}]", "N.m", "disturbance torque applied at joint {i} (built-in plus d_ext{i})",
                  depends_on=("d_ext{i}", "time"), constant_in=("d_ext{i}",)),
    # the arm, Table II of the paper (docs/paper.md §1)
    Variable("m1", _P, "m1", "kg", "mass of link 1 (Table II)", 10.0, _POS),
    Variable("m2", _P, "m2", "kg", "mass of link 2 without payload (Table II)", 5.0, _POS),
    Variable("l1", _P, "l1", "m", "length of link 1", 1.0, _POS),
    Variable("l2", _P, "l2", "m", "length of link 2", 1.0, _POS),
    # A centre of mass on the joint (lc = 0, a balanced link) is physical. An inertia about the centre
    # of mass of 0 is not (a point mass), and with lc1 = I1 = I2 = 0 the mass matrix is singular at
    # q2 = 0; with I1, I2 > 0, det M >= I1 I2 > 0 for every q.
    Variable("lc1", _P, "lc1", "m", "distance of the centre of mass of link 1 from joint 1", 0.5, _NONNEG),
    Variable("lc2", _P, "lc2", "m", "distance of the centre of mass of link 2 from joint 2", 0.5, _NONNEG),
    Variable("I1", _P, "I1", "kg.m2", "moment of inertia of link 1 about its centre of mass", 10.0 / 12.0, _POS),
    Variable("I2", _P, "I2", "kg.m2", "moment of inertia of link 2 about its centre of mass", 5.0 / 12.0, _POS),
    Variable("g", _P, "g", "m/s2", "gravitational acceleration (arm in a vertical plane)", 9.81),
    Variable("m_load", _P, "m_load", "kg", "point payload at the tip of link 2, folded into link 2", 0.0, _NONNEG),
    *_joint_pair("fv{i}", "fv[{j}]", "N.m.s/rad", "viscous friction coefficient of joint {i}", bound=_NONNEG),
    *_joint_pair("fc{i}", "fc[{j}]", "N.m", "Coulomb friction torque of joint {i}", bound=_NONNEG),
    *_joint_pair("fs{i}", "fs[{j}]", "N.m", "static (breakaway) friction torque of joint {i}, the Stribeck peak",
                 bound=_NONNEG),
    Variable("v_s", _P, "v_s", "rad/s", "Stribeck velocity", 0.01, _POS),
    Variable("v_t", _P, "v_t", "rad/s", "velocity scale of the smoothed sign tanh(dq/v_t)", 1e-3, _POS),
    *_disturbance(1),
    *_disturbance(2),
    *_joint_pair("q{i}_start", "q_start[{j}]", "rad", "initial angle of joint {i}"),
    *_joint_pair("dq{i}_start", "dq_start[{j}]", "rad/s", "initial velocity of joint {i}"),
    Variable("h_max", _P, "h_max", "s", "largest internal RK4 sub-step", 1e-4, _POS),
    # What a real loop has (docs/fmu.md#the-measurement): the controller reads the measured outputs, made at each
    # Co-Simulation communication point from the true state (noise, then quantisation, then delay); the torque the
    # arm feels is clipped. All off by default: the measured outputs are then the state itself, bit for bit.
    *_output_pair("q{i}_measured", "q_measured[{j}]", "rad", "angle of joint {i} as the controller measures it "
                  "(Co-Simulation: noise, quantisation and delay applied at each communication point; Model "
                  "Exchange: q{i})", depends_on=("q{i}",)),
    *_output_pair("dq{i}_measured", "dq_measured[{j}]", "rad/s", "velocity of joint {i} as the controller measures "
                  "it (as q{i}_measured)", depends_on=("dq{i}",)),
    Variable("q_noise_std", _P, "q_noise_std", "rad", "standard deviation of the Gaussian noise on each measured "
             "angle (0: none)", 0.0, _NONNEG),
    Variable("dq_noise_std", _P, "dq_noise_std", "rad/s", "standard deviation of the Gaussian noise on each "
             "measured velocity (0: none)", 0.0, _NONNEG),
    Variable("q_resolution", _P, "q_resolution", "rad", "quantisation step of the measured angles, e.g. 2 pi / N "
             "for an encoder of N counts per turn (0: none)", 0.0, _NONNEG),
    Variable("dq_resolution", _P, "dq_resolution", "rad/s", "quantisation step of the measured velocities "
             "(0: none)", 0.0, _NONNEG),
    Variable("noise_seed", _P, "noise_seed", "", "seed of the measurement noise: the noise is a function of "
             "(seed, communication step) only", 0, _NONNEG, type="Integer", maximum=MAX_NOISE_SEED),
    Variable("measurement_delay", _P, "measurement_delay", "", "delay of the measured outputs, in communication "
             "steps: at step k they are those made at step k - d (before step 0: those of step 0)", 0, _NONNEG,
             type="Integer", maximum=MAX_MEASUREMENT_DELAY),
    *_joint_pair("tau_max{i}", "tau_max[{j}]", "N.m", "actuator limit of joint {i}: the arm feels "
                 "clip(tau{i}, -tau_max{i}, tau_max{i}) (0: no limit)", bound=_NONNEG),
)

VALUE_REFERENCE: dict[str, int] = {v.name: vr for vr, v in enumerate(VARIABLES)}
PARAMETERS: tuple[Variable, ...] = tuple(v for v in VARIABLES if v.causality == "parameter")
INPUTS: tuple[Variable, ...] = tuple(v for v in VARIABLES if v.causality == "input")
OUTPUTS: tuple[Variable, ...] = tuple(v for v in VARIABLES if v.causality == "output")
# Model Exchange: the continuous states in the order of the state vector (that of the model descriptions'
# derivatives), and the variable holding each one's derivative.
STATES: tuple[Variable, ...] = tuple(v for v in VARIABLES if any(d.derivative_of == v.name for d in VARIABLES))
DERIVATIVES: tuple[Variable, ...] = tuple(next(d for d in VARIABLES if d.derivative_of == s.name) for s in STATES)
# The friction's sign is a tanh, so no right-hand side switches: Model Exchange needs no event indicator.
NUMBER_OF_EVENT_INDICATORS = 0
# The FMU's parameter defaults, by name (an int for an Integer parameter).
DEFAULTS: dict[str, float | int] = {v.name: v.start for v in PARAMETERS}
# The realism parameters (docs/fmu.md#the-measurement); the measured outputs, by the state they measure.
MEASUREMENT_PARAMETERS: tuple[str, ...] = ("q_noise_std", "dq_noise_std", "q_resolution", "dq_resolution",
                                           "measurement_delay")
MEASURED: dict[str, str] = {"q1": "q1_measured", "q2": "q2_measured", "dq1": "dq1_measured", "dq2": "dq2_measured"}
