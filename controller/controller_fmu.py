"""The controller FMU's variables, derived from the laws' and trajectories' schemas and the table
of logged signals (docs/controller-fmu.md).

Every parameter is a key of a scenario's ``[controller]`` or ``[trajectory]`` table under its
dotted name, vectors element by element from 1 (``controller.Lambda[1]``), plus ``run.period``
and ``plant.g``: the union of the keys of every shipped law (controller.laws.registry.SHIPPED)
and trajectory kind (controller.trajectories.KINDS), read from their JSON schemas with their
defaults and bounds. The inputs are the measured joint state; the outputs the torque and the
law's signals of controller.signals, under their CSV names. The fuzzy law's scheduler is
parameters too, one per number of a scheduler file (docs/formats.md, "Scheduler files"):
``controller.scheduler.inputs.e1[1]`` (lo), ``controller.scheduler.centres.alpha[1]`` ...,
``controller.scheduler.rules.alpha[i,j]`` (the set 1..8 for e1 set i, e2 set j), starting at
Table 1's. `parameter_values` binds a scenario to these names (export-ssp, the tests' FMU loops).
"""

from __future__ import annotations

from dataclasses import dataclass

from controller.dynamics import PI0, RHO
from controller.signals import TABLE

INPUTS = (("q1", "rad", "measured angle of joint 1"), ("q2", "rad", "measured angle of joint 2"),
          ("dq1", "rad/s", "measured velocity of joint 1"), ("dq2", "rad/s", "measured velocity of joint 2"))

# The inputs each output feeds through from (ModelStructure); a test checks them by setting each
# input and watching the outputs. The gains depend on the errors only with the fuzzy scheduler.
FEEDTHROUGH = {"tau1": ("q1", "q2", "dq1", "dq2"), "tau2": ("q1", "q2", "dq1", "dq2"),
               "e1": ("q1",), "e2": ("q2",),
               "alpha": ("q1", "q2"), "beta": ("q1", "q2"), "lambda": ("q1", "q2"), "b1": ("q1", "q2")}

# What a key whose Python default is None (or that a law requires) starts at in the FMU, which
# must have a value for every parameter: None means "the paper's", "every step"; the adaptive
# law's gains start at Fig. 11's and a quintic move at a 1 s move to the cosine's lowest point.
FMU_STARTS = {
    "controller.law": "fuzzy", "trajectory.kind": "cosine",
    "controller.pi0": [float(x) for x in PI0], "controller.rho": [float(x) for x in RHO],
    "controller.schedule_period": 0.0,
    "controller.alpha": 100.0, "controller.beta": 10.0, "controller.lambda": -40.0,
    "controller.b1": 120.0,
    "trajectory.end": [-3.0, -3.0], "trajectory.duration": [1.0, 1.0],
}
# Keys the FMU has no parameter for: the scheduler file's name; its numbers are the parameters
# controller.scheduler.* (scheduler_variables).
NOT_IN_FMU = {"controller.scheduler"}
# 0 is the FMU's "every control step" (None in a scenario).
FMU_RULES = {"controller.schedule_period": "non_negative"}
# In the FMU eps_p is always six numbers; one number (the norm form) is all six.
VECTOR_SIZE = {"controller.eps_p": 6}
# The range every real parameter must lie in at initialisation (inclusive, on top of its rule), one
# row per key, vectors element by element. Physically generous: orders of magnitude beyond this arm
# or any like it. Numerically sufficient: with every factor of the law at most 1e6 and every divisor
# (eps_p, eps_d, a quintic's duration) at least 1e-9, no product of the law's few factors comes near
# the 1.8e308 of a double for measurements of physical size; what an absurd measurement makes
# non-finite, the FMU refuses when it evaluates (docs/controller-fmu.md).
FMU_BOUNDS = {
    "run.period": (1e-9, 1.0), "plant.g": (-1e3, 1e3),
    "controller.Lambda": (0.0, 1e6), "controller.K": (0.0, 1e6),
    "controller.eps_p": (1e-9, 1e6), "controller.pi0": (-1e6, 1e6), "controller.rho": (0.0, 1e6),
    "controller.eps_d": (1e-9, 1e6),
    "controller.alpha": (0.0, 1e6), "controller.beta": (-1e6, 1e6), "controller.lambda": (-1e6, 1e6),
    "controller.b1": (0.0, 1e6), "controller.schedule_period": (0.0, 1e5),
    "trajectory.amplitude": (-1e3, 1e3), "trajectory.frequency": (-1e3, 1e3), "trajectory.offset": (-1e3, 1e3),
    "trajectory.start": (-1e3, 1e3), "trajectory.end": (-1e3, 1e3), "trajectory.duration": (1e-9, 1e6),
}
# The scheduler's numbers: input universes (rad) and output centres within the ranges of the
# inputs' angles and the gains above; rule consequents are set numbers.
SCHEDULER_BOUNDS = {"inputs": (-1e3, 1e3), "centres": (-1e6, 1e6), "rules": (1.0, 8.0)}
UNITS = {"Lambda": "1/s", "K": "N.m.s/rad", "eps_d": "rad/s", "schedule_period": "s",
         "amplitude": "rad", "frequency": "rad/s", "offset": "rad", "start": "rad", "end": "rad",
         "duration": "s"}


@dataclass(frozen=True)
class FmuVariable:
    name: str
    causality: str                  # independent, input, output, parameter
    field: str                      # the C Model member (fmu_src/arm_controller/model.h)
    description: str
    unit: str | None = None
    start: float | str | None = None
    rule: str | None = None         # finite, positive, non_negative, set (real parameters)
    choices: tuple[str, ...] = ()   # string parameters
    depends_on: tuple[str, ...] = ()  # outputs
    bounds: tuple[float, float] | None = None  # real parameters: FMU_BOUNDS

    @property
    def type(self) -> str:
        return "String" if self.choices else "Real"


@dataclass(frozen=True)
class Key:
    """One key of a scenario table as the FMU holds it: its dotted name, its C member, and its
    size (0: a scalar), its start value(s), rule or choices."""

    name: str
    size: int
    start: object
    rule: str | None = None
    choices: tuple[str, ...] = ()
    description: str = ""

    @property
    def member(self) -> str:
        return self.name.replace(".", "_")


def _rule(schema: dict) -> str:
    if schema.get("exclusiveMinimum") == 0:
        return "positive"
    if schema.get("minimum") == 0:
        return "non_negative"
    return "finite"


def _key(section: str, name: str, schema: dict, names_of_kinds: tuple[str, ...]) -> Key:
    dotted = f"{section}.{name}"
    if "anyOf" in schema:  # X | None
        schema = {**next(s for s in schema["anyOf"] if s.get("type") != "null"), "default": schema.get("default")}
    start = schema.get("default") if schema.get("default") is not None else FMU_STARTS.get(dotted)
    if "const" in schema:  # the law or the kind: one of the registry's names
        return Key(dotted, 0, FMU_STARTS[dotted], choices=names_of_kinds)
    if "enum" in schema:
        return Key(dotted, 0, start, choices=tuple(schema["enum"]))
    if dotted in VECTOR_SIZE:
        return Key(dotted, VECTOR_SIZE[dotted], [float(start)] * VECTOR_SIZE[dotted], "positive")
    if schema.get("type") == "array":
        return Key(dotted, schema["maxItems"], [float(x) for x in start], _rule(schema["items"]))
    if start is None:
        raise ValueError(f"{dotted}: no default and no start value for the FMU (FMU_STARTS)")
    return Key(dotted, 0, float(start), FMU_RULES.get(dotted, _rule(schema)))


def scenario_keys() -> tuple[Key, ...]:
    """Every key of [controller] and [trajectory] over the shipped laws and kinds, in order."""
    from controller.laws.registry import SHIPPED, law_name
    from controller.trajectories import KINDS

    tables = [("controller", cls.Config, tuple(law_name(c) for c in SHIPPED)) for cls in SHIPPED]
    tables += [("trajectory", cls, tuple(KINDS)) for cls in KINDS.values()]
    keys: dict[str, Key] = {}
    for section, model, names in tables:
        for name, schema in model.model_json_schema(by_alias=True)["properties"].items():
            if f"{section}.{name}" in NOT_IN_FMU:
                continue
            key = _key(section, name, schema, names)
            if keys.setdefault(key.name, key) != key:
                raise ValueError(f"{key.name}: two tables give it different types or defaults")
    return tuple(keys.values())


def _parameters() -> list[FmuVariable]:
    rows = [FmuVariable("run.period", "parameter", "parameters.run_period",
                        "control period = the communication step", "s", 1e-4, "positive",
                        bounds=FMU_BOUNDS["run.period"]),
            FmuVariable("plant.g", "parameter", "parameters.plant_g",
                        "gravity of the law's model of the arm", "m/s2", 9.81, "finite",
                        bounds=FMU_BOUNDS["plant.g"])]
    for key in scenario_keys():
        unit = UNITS.get(key.name.split(".")[1])
        what = f"scenario key {key.name}"
        if key.choices:
            rows.append(FmuVariable(key.name, "parameter", f"parameters.{key.member}",
                                    f"{what}: one of {', '.join(key.choices)}", start=key.start,
                                    choices=key.choices))
        elif key.size:
            rows += [FmuVariable(f"{key.name}[{i + 1}]", "parameter", f"parameters.{key.member}[{i}]",
                                 f"{what}, element {i + 1}", unit, key.start[i], key.rule,
                                 bounds=FMU_BOUNDS[key.name])
                     for i in range(key.size)]
        else:
            rows.append(FmuVariable(key.name, "parameter", f"parameters.{key.member}", what, unit,
                                    key.start, key.rule, bounds=FMU_BOUNDS[key.name]))
    return rows


def scheduler_variables() -> list[FmuVariable]:
    """One parameter per number of a scheduler file, Table 1's as start values: per input its
    universe [lo, hi], per output its 8 centres, per output the 8 x 8 rule consequents (sets
    1..8, as the file numbers them), in the order of controller.fuzzy.rules."""
    from controller.fuzzy.rules import INPUTS, N_SETS, OUTPUTS
    from controller.fuzzy.scheduler_file import SchedulerSpec

    spec = SchedulerSpec.table1()
    base, bounds = "controller.scheduler", SCHEDULER_BOUNDS
    rows = [FmuVariable(f"{base}.inputs.{n}[{k + 1}]", "parameter",
                        f"parameters.controller_scheduler_inputs[{i}][{k}]",
                        f"fuzzy scheduler: universe of input {n}, {('lo', 'hi')[k]}", "rad",
                        spec.inputs[n][k], "finite", bounds=bounds["inputs"])
            for i, n in enumerate(INPUTS) for k in range(2)]
    rows += [FmuVariable(f"{base}.centres.{n}[{k + 1}]", "parameter",
                         f"parameters.controller_scheduler_centres[{o}][{k}]",
                         f"fuzzy scheduler: centre of set {k + 1} of output {n}", None,
                         spec.centres[n][k], "finite", bounds=bounds["centres"])
             for o, n in enumerate(OUTPUTS) for k in range(N_SETS)]
    rows += [FmuVariable(f"{base}.rules.{n}[{i + 1},{j + 1}]", "parameter",
                         f"parameters.controller_scheduler_rules[{o}][{i}][{j}]",
                         f"fuzzy scheduler: set of {n} for e1 set {i + 1}, e2 set {j + 1}", None,
                         float(spec.rules[i, j, o] + 1), "set", bounds=bounds["rules"])
             for o, n in enumerate(OUTPUTS) for i in range(N_SETS) for j in range(N_SETS)]
    return rows


def scheduler_values(spec) -> dict[str, float]:
    """The scheduler parameters of a SchedulerSpec, by name (scheduler_variables' order)."""
    from controller.fuzzy.rules import INPUTS, N_SETS, OUTPUTS

    values = {f"controller.scheduler.inputs.{n}[{k + 1}]": spec.inputs[n][k] for n in INPUTS for k in range(2)}
    values.update({f"controller.scheduler.centres.{n}[{k + 1}]": spec.centres[n][k]
                   for n in OUTPUTS for k in range(N_SETS)})
    values.update({f"controller.scheduler.rules.{n}[{i + 1},{j + 1}]": float(spec.rules[i, j, o] + 1)
                   for o, n in enumerate(OUTPUTS) for i in range(N_SETS) for j in range(N_SETS)})
    return values


def variables() -> tuple[FmuVariable, ...]:
    """Every variable in value-reference order: time, inputs, outputs, parameters."""
    inputs = [FmuVariable(n, "input", f"{n[:-1]}[{int(n[-1]) - 1}]", d, u, 0.0, "finite") for n, u, d in INPUTS]
    outputs = [FmuVariable(n, "output", f"out.tau[{i}]", TABLE.by_name[n].description, TABLE.by_name[n].unit,
                           depends_on=FEEDTHROUGH.get(n, ())) for i, n in enumerate(TABLE.torque)]
    outputs += [FmuVariable(n, "output", f"out.signals[SIG_{n}]", TABLE.by_name[n].description,
                            None if TABLE.by_name[n].unit == "-" else TABLE.by_name[n].unit,
                            depends_on=FEEDTHROUGH.get(n, ())) for n in TABLE.law]
    return tuple([FmuVariable("time", "independent", "time", "simulation time", "s")]
                 + inputs + outputs + _parameters() + scheduler_variables())


def parameter_values(scenario) -> dict[str, float | str]:
    """The FMU parameters that carry a scenario: its [controller] and [trajectory] keys (with
    the FMU's start where the scenario leaves one at None), run.period, the plant's g and, for a
    law with a scheduler (the fuzzy law), every number of its scheduler file or Table 1."""
    values: dict[str, float | str] = {"run.period": scenario.run.period,
                                      "plant.g": scenario.plant.resolved()["g"]}
    tables = {"controller": scenario.controller.model_dump(by_alias=True),
              "trajectory": scenario.trajectory.model_dump(by_alias=True)}
    for key in scenario_keys():
        section, name = key.name.split(".")
        if name not in tables[section]:
            continue  # a key of another law or kind: the FMU keeps its start value
        value = tables[section][name]
        if value is None:
            value = FMU_STARTS[key.name]
        if key.choices:
            if value not in key.choices:  # a plug-in law or kind: Python only
                from controller.errors import InputError
                raise InputError(scenario.source, key.name,
                                 f"{value!r} has no C form in the controller FMU (one of {'|'.join(key.choices)}); "
                                 "it runs in run-scenario's own master only")
            values[key.name] = value
        elif key.size:
            items = value if isinstance(value, (list, tuple)) else [value] * key.size
            values.update({f"{key.name}[{i + 1}]": float(v) for i, v in enumerate(items)})
        else:
            values[key.name] = float(value)
    if hasattr(scenario.controller, "scheduler_spec"):
        scheduler = scheduler_values(scenario.controller.scheduler_spec)
        for name, value in scheduler.items():
            lo, hi = SCHEDULER_BOUNDS[name.split(".")[2]]
            if not lo <= value <= hi:
                from controller.errors import InputError
                raise InputError(scenario.source, "controller.scheduler",
                                 f"{name.removeprefix('controller.scheduler.')} = {value:g} is beyond the "
                                 f"controller FMU's range [{lo:g}, {hi:g}]")
        values.update(scheduler)
    return values
