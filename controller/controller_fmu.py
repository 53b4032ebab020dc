"""The controller FMU's variables, derived from the scenario schema and the logged signals.

Every parameter is a scenario key under its dotted name (``controller.alpha``, ``trajectory.
amplitude[1]``, ``run.period``, ``plant.g``), with the Python law's default, so that a scenario
binds to the FMU by name (``parameter_values``); the inputs are the measured joint state and the
outputs the torque and the law's logged signals under their CSV names.
"""

from __future__ import annotations

from dataclasses import dataclass

from controller.dynamics import PI0, RHO

INPUTS = (("q1", "rad", "angle of joint 1"), ("q2", "rad", "angle of joint 2"),
          ("dq1", "rad/s", "velocity of joint 1"), ("dq2", "rad/s", "velocity of joint 2"))


@dataclass(frozen=True)
class FmuVariable:
    name: str
    causality: str               # independent, input, output, parameter
    field: str                   # the C Model member (model.h)
    description: str
    unit: str | None = None
    start: float | str | None = None
    rule: str | None = None      # finite, positive, non_negative (real parameters)
    choices: tuple[str, ...] = ()  # string parameters
    depends_on: tuple[str, ...] = ()  # outputs: the inputs they feed through from

    @property
    def type(self) -> str:
        return "String" if self.choices else "Real"


def _outputs() -> list[FmuVariable]:
    q = ("q1", "q2")
    everything = ("q1", "q2", "dq1", "dq2")
    rows = [
        ("tau1", "out.tau[0]", "N.m", "torque of joint 1 to hold over the control period", everything),
        ("tau2", "out.tau[1]", "N.m", "torque of joint 2 to hold over the control period", everything),
        ("qd1", "out.qd[0]", "rad", "desired angle of joint 1", ()),
        ("qd2", "out.qd[1]", "rad", "desired angle of joint 2", ()),
        ("e1", "out.e[0]", "rad", "tracking error q1 - qd1", ("q1",)),
        ("e2", "out.e[1]", "rad", "tracking error q2 - qd2", ("q2",)),
        ("alpha", "out.gains[0]", None, "gain alpha in use (NaN for the robust law)", q),
        ("beta", "out.gains[1]", None, "gain beta in use", q),
        ("lambda", "out.gains[2]", None, "gain lambda in use", q),
        ("b1", "out.gains[3]", None, "gain b1 in use", q),
        ("omega_hat", "out.omega_hat", "N.m", "estimated disturbance bound omega_hat (eq. 13)", ()),
        ("f_hat1", "out.f_hat[0]", "N.m", "estimated friction of joint 1 (eq. 13)", ()),
        ("f_hat2", "out.f_hat[1]", "N.m", "estimated friction of joint 2 (eq. 13)", ()),
        ("d_hat1", "out.d_hat[0]", "N.m", "estimated disturbance of joint 1 (eq. 13)", ()),
        ("d_hat2", "out.d_hat[1]", "N.m", "estimated disturbance of joint 2 (eq. 13)", ()),
    ]
    return [FmuVariable(n, "output", f, d, unit=u, depends_on=dep) for n, f, u, d, dep in rows]


def _pair(key, field, unit, start, rule, what):
    return [FmuVariable(f"{key}[{i + 1}]", "parameter", f"{field}[{i}]", f"{what}, joint {i + 1}",
                        unit=unit, start=float(start[i]), rule=rule) for i in range(len(start))]


def _parameters() -> list[FmuVariable]:
    P = "parameter"
    rows = [
        FmuVariable("controller.law", P, "law", "the control law", start="fuzzy",
                    choices=("robust", "adaptive", "fuzzy")),
        FmuVariable("controller.form", P, "form", "form of the robust term (eq. 37)", start="norm",
                    choices=("norm", "elementwise")),
        FmuVariable("controller.friction_gain", P, "friction_gain",
                    "friction gain beta^2 alpha (eq13) or beta^2 alpha^2 (eq21)", start="eq13",
                    choices=("eq13", "eq21")),
        FmuVariable("trajectory.kind", P, "trajectory_kind", "kind of desired trajectory",
                    start="cosine", choices=("cosine",)),
        FmuVariable("run.period", P, "period", "control period = communication step", unit="s",
                    start=1e-4, rule="positive"),
        FmuVariable("plant.g", P, "g", "gravity the law's model assumes", unit="m/s2", start=9.81,
                    rule="finite"),
    ]
    rows += _pair("controller.Lambda", "Lambda", "1/s", (30.0, 30.0), "positive", "Lambda")
    rows += _pair("controller.K", "K", "N.m.s/rad", (60.0, 60.0), "positive", "K")
    rows += [
        FmuVariable("controller.eps_p", P, "eps_p", "boundary layer of the robust term", start=0.01,
                    rule="positive"),
        FmuVariable("controller.eps_d", P, "eps_d", "boundary layer of u_d", start=0.01,
                    rule="positive"),
    ]
    rows += [FmuVariable(f"controller.pi0[{i + 1}]", P, f"pi0[{i}]", f"nominal parameter pi0_{i + 1}",
                         start=float(PI0[i]), rule="finite") for i in range(6)]
    rows += [FmuVariable(f"controller.rho[{i + 1}]", P, f"rho[{i}]", f"uncertainty bound rho_{i + 1}",
                         start=float(RHO[i]), rule="non_negative") for i in range(6)]
    rows += [
        FmuVariable("controller.alpha", P, "alpha", "fixed gain alpha (law adaptive)", start=100.0,
                    rule="non_negative"),
        FmuVariable("controller.beta", P, "beta", "fixed gain beta (law adaptive)", start=10.0,
                    rule="finite"),
        FmuVariable("controller.lambda", P, "lambda", "fixed gain lambda (law adaptive)", start=-40.0,
                    rule="finite"),
        FmuVariable("controller.b1", P, "b1", "fixed gain b1 (law adaptive)", start=120.0,
                    rule="non_negative"),
        FmuVariable("controller.schedule_period", P, "schedule_period",
                    "re-evaluate the fuzzy gains this often; 0: every control step", unit="s",
                    start=0.0, rule="non_negative"),
    ]
    rows += _pair("trajectory.amplitude", "amplitude", "rad", (1.5, 1.5), "finite", "amplitude")
    rows += _pair("trajectory.frequency", "frequency", "rad/s", (1.0, 1.0), "finite", "frequency")
    rows += _pair("trajectory.offset", "offset", "rad", (-1.5, -1.5), "finite", "offset")
    return rows


def variables() -> tuple[FmuVariable, ...]:
    """Every variable in value-reference order: time, inputs, outputs, parameters."""
    return tuple([FmuVariable("time", "independent", "time", "simulation time", unit="s")]
                 + [FmuVariable(n, "input", f"{n[:-1]}[{int(n[-1]) - 1}]", d, unit=u, start=0.0,
                                rule="finite") for n, u, d in INPUTS]
                 + _outputs() + _parameters())


def parameter_values(scenario) -> dict[str, float | str]:
    """The FMU parameters that carry a scenario's [controller], [trajectory], run.period and g."""
    c, tr = scenario.controller, scenario.trajectory
    values: dict[str, float | str] = {
        "controller.law": c.law, "controller.form": c.form, "trajectory.kind": tr.kind,
        "run.period": scenario.run.period, "plant.g": scenario.plant.resolved()["g"],
        "controller.eps_p": c.eps_p,
    }
    if c.law != "robust":
        values.update({"controller.eps_d": c.eps_d, "controller.friction_gain": c.friction_gain})
    if c.law == "adaptive":
        values.update({"controller.alpha": c.alpha, "controller.beta": c.beta,
                       "controller.lambda": c.lam, "controller.b1": c.b1})
    if c.law == "fuzzy" and c.schedule_period is not None:
        values["controller.schedule_period"] = c.schedule_period
    for key, pair in (("controller.Lambda", c.Lambda), ("controller.K", c.K),
                      ("trajectory.amplitude", tr.amplitude), ("trajectory.frequency", tr.frequency),
                      ("trajectory.offset", tr.offset)):
        values.update({f"{key}[{i + 1}]": float(v) for i, v in enumerate(pair)})
    for key, six in (("controller.pi0", PI0 if c.pi0 is None else c.pi0),
                     ("controller.rho", RHO if c.rho is None else c.rho)):
        values.update({f"{key}[{i + 1}]": float(v) for i, v in enumerate(six)})
    return values
