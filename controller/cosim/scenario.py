"""Scenario files: the TOML schema, its documented defaults, and validation.

A scenario is checked completely before anything runs. Every problem is reported as one line
``"<file>: <dotted key>: <problem>"`` (the ``str()`` of `ScenarioError`), so that the command
line can print it and exit 2 without a traceback.

Layout (contracts.md §3; every key but ``controller.law`` has a default)::

    description = "Fig. 19: ..."      # free text, names the figure
    [run]
    duration = 10.0        # s, > 0                               (reading.md §A7)
    period = 1e-4          # s, control period = communication step, > 0, divides duration
    log_every = 1          # log one row every N control steps, >= 1
    settling_time = 2.0    # s, >= 0: ss_max_abs_e* are taken over t >= settling_time
    error_bound = 1.0      # rad, > 0: |e1| or |e2| beyond it = diverged
    fmi = 2                # 2 or 3: which FMU the run uses
    [plant]                # FMU parameter overrides, contract names (contracts.md §1)
    [trajectory]
    kind = "cosine"        # qd_i = amplitude_i cos(frequency_i t) + offset_i
    amplitude = [1.5, 1.5]
    frequency = [1.0, 1.0]
    offset = [-1.5, -1.5]
    [controller]
    law = "robust" | "adaptive" | "fuzzy"
    Lambda = [30.0, 30.0]  # > 0 (reading.md §A6)
    K = [60.0, 60.0]       # > 0
    eps_p = 0.01           # > 0 (reading.md §A5)
    eps_d = 0.01           # > 0, adaptive and fuzzy only
    form = "norm"          # or "elementwise" (reading.md §4)
    pi0 = [...]            # 6 numbers, default controller.dynamics.PI0 (reading.md §A2)
    rho = [...]            # 6 numbers >= 0, default controller.dynamics.RHO
    alpha = 100.0; beta = 10.0; lambda = -40.0; b1 = 120.0   # adaptive only, all required
    friction_gain = "eq13" # or "eq21", adaptive and fuzzy only (reading.md §A3)
    schedule_period = 1e-3 # s, fuzzy only: re-evaluate the fuzzy gains this often
                           # (default: every control step); a multiple of run.period
"""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, create_model

from controller.errors import InputError
from fmu_src import variables as plant_variables

__all__ = [
    "PLANT_DEFAULTS",
    "Scenario",
    "ScenarioError",
    "load_scenario",
    "override",
    "scenario_from_dict",
]


# A bad scenario (or bad command-line input): one line, file, dotted key, problem.
ScenarioError = InputError


# --- field types -------------------------------------------------------------------------

def _real(**bounds) -> Any:
    """A finite real number (an integer is accepted, a string or a bool is not)."""
    return Annotated[float, Field(strict=True, allow_inf_nan=False, **bounds)]


Real = _real()
Positive = _real(gt=0)
NonNegative = _real(ge=0)
Pair = Annotated[list[Real], Field(min_length=2, max_length=2)]
PositivePair = Annotated[list[Positive], Field(min_length=2, max_length=2)]
Six = Annotated[list[Real], Field(min_length=6, max_length=6)]
NonNegativeSix = Annotated[list[NonNegative], Field(min_length=6, max_length=6)]


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid", populate_by_name=True)


class RunSection(_Section):
    duration: Positive = 10.0
    period: Positive = 1e-4
    log_every: Annotated[int, Field(strict=True, ge=1)] = 1
    settling_time: NonNegative = 2.0
    error_bound: Positive = 1.0
    fmi: Literal[2, 3] = 2

    @property
    def steps(self) -> int:
        """Number of control steps, duration / period (checked to be an integer)."""
        return round(self.duration / self.period)


# The FMU's parameters, their defaults and bounds: the plant's variable table (fmu_src/variables.py,
# docs/fmu-variables.md), which also generates the FMU's checks, so both refuse the same values.
# Only keys a scenario sets are sent to the FMU.
PLANT_DEFAULTS: dict[str, float] = dict(plant_variables.DEFAULTS)

_PLANT_BOUND = {
    plant_variables.Bound.FINITE: Real,
    plant_variables.Bound.POSITIVE: Positive,
    plant_variables.Bound.NON_NEGATIVE: NonNegative,
}


class _PlantParameters(_Section):
    def overrides(self) -> dict[str, float]:
        """The parameters this scenario sets (the rest keep the FMU's defaults)."""
        return {k: float(v) for k, v in self.model_dump(exclude_none=True).items()}

    def resolved(self) -> dict[str, float]:
        return {**PLANT_DEFAULTS, **self.overrides()}


PlantSection = create_model(
    "PlantSection", __base__=_PlantParameters, __module__=__name__,
    __doc__="[plant]: FMU parameter overrides, each optional, bounded as the FMU bounds it.",
    **{v.name: (_PLANT_BOUND[v.bound] | None, None) for v in plant_variables.PARAMETERS},
)


class TrajectorySection(_Section):
    kind: Literal["cosine"] = "cosine"
    amplitude: Pair = [1.5, 1.5]
    frequency: Pair = [1.0, 1.0]
    offset: Pair = [-1.5, -1.5]


# Keys of [controller] that each law understands (anything else is an error).
_COMMON_KEYS = {"law", "Lambda", "K", "eps_p", "form", "pi0", "rho"}
LAW_KEYS: dict[str, set[str]] = {
    "robust": _COMMON_KEYS,
    "adaptive": _COMMON_KEYS | {"eps_d", "friction_gain", "alpha", "beta", "lambda", "b1"},
    "fuzzy": _COMMON_KEYS | {"eps_d", "friction_gain", "schedule_period"},
}
_ALL_CONTROLLER_KEYS = set().union(*LAW_KEYS.values())
_ADAPTIVE_REQUIRED = ("alpha", "beta", "lambda", "b1")
MAX_STEPS = 50_000_000  # about 2 GB of per-step statistics; a period below that is a typo


class ControllerSection(_Section):
    law: Literal["robust", "adaptive", "fuzzy"]
    Lambda: PositivePair = [30.0, 30.0]
    K: PositivePair = [60.0, 60.0]
    eps_p: Positive = 0.01
    eps_d: Positive = 0.01
    form: Literal["norm", "elementwise"] = "norm"
    pi0: Six | None = None
    rho: NonNegativeSix | None = None
    alpha: NonNegative | None = None
    beta: Real | None = None
    lam: Real | None = Field(default=None, alias="lambda")
    b1: NonNegative | None = None
    friction_gain: Literal["eq13", "eq21"] = "eq13"
    schedule_period: Positive | None = None


class Scenario(_Section):
    """A validated scenario. `source` is the file it came from (for messages and names)."""

    description: Annotated[str, Field(strict=True)] = ""
    run: RunSection = RunSection()
    plant: PlantSection = PlantSection()
    trajectory: TrajectorySection = TrajectorySection()
    controller: ControllerSection
    source: Annotated[str, Field(exclude=True)] = "<scenario>"

    @property
    def name(self) -> str:
        """The file stem (results go to results/<name>/ by default)."""
        return Path(self.source).stem

    def to_dict(self) -> dict:
        """The scenario fully resolved, defaults filled, as a TOML-serialisable plain dict.

        [plant] lists only what the scenario sets (the FMU's defaults are PLANT_DEFAULTS);
        [controller] lists only the keys of its law; pi0/rho appear only when set.
        """
        c = self.controller.model_dump(by_alias=True, exclude_none=True)
        c = {k: v for k, v in c.items() if k in LAW_KEYS[self.controller.law]}
        return {
            "description": self.description,
            "run": self.run.model_dump(),
            "plant": self.plant.overrides(),
            "trajectory": self.trajectory.model_dump(),
            "controller": c,
        }


# --- validation --------------------------------------------------------------------------

def _dotted(loc: tuple) -> str:
    key = ""
    for part in loc:
        if isinstance(part, int):
            key += f"[{part}]"
        else:
            key += ("." if key else "") + str(part)
    return key or "(top level)"


def _problem(error: dict) -> str:
    kind = error["type"]
    if kind == "extra_forbidden":
        return "unknown key"
    if kind == "missing":
        return "required key is missing"
    msg = error["msg"].removeprefix("Value error, ")
    if "input" in error and kind not in ("model_type", "dict_type"):
        msg += f" (got {error['input']!r})"
    return msg


def scenario_from_dict(raw: dict, source: str | Path = "<scenario>") -> Scenario:
    """Validate a scenario given as a plain dict (as read from TOML); raise ScenarioError."""
    source = str(source)
    if not isinstance(raw, dict):
        raise ScenarioError(source, "(top level)", "a scenario must be a table")
    if not raw:
        raise ScenarioError(source, "(top level)", "the scenario is empty")
    if "source" in raw:  # a field of the model, not of the file
        raise ScenarioError(source, "source", "unknown key")
    # Per-law keys first, so that e.g. `alpha` under a robust law is named as the problem.
    ctrl = raw.get("controller")
    if isinstance(ctrl, dict) and ctrl.get("law") in LAW_KEYS:
        for key in ctrl:
            if key not in LAW_KEYS[ctrl["law"]] and key in _ALL_CONTROLLER_KEYS:
                raise ScenarioError(source, f"controller.{key}", f"not used by law {ctrl['law']!r}")
    try:
        scenario = Scenario.model_validate({**raw, "source": source})
    except ValidationError as exc:
        error = exc.errors()[0]
        raise ScenarioError(source, _dotted(error["loc"]), _problem(error)) from None
    _check_consistency(scenario)
    return scenario


def _divides(step: float, total: float) -> bool:
    n = total / step
    return round(n) >= 1 and abs(n - round(n)) <= 1e-9 * max(1.0, n)


def _check_consistency(s: Scenario) -> None:
    """Checks that involve more than one key."""
    src, run, c = s.source, s.run, s.controller
    if run.period > run.duration:
        raise ScenarioError(src, "run.period", f"{run.period:g} s is longer than run.duration = {run.duration:g} s")
    if not _divides(run.period, run.duration):
        raise ScenarioError(
            src, "run.period",
            f"{run.period:g} s does not divide run.duration = {run.duration:g} s "
            f"({run.duration / run.period:.6g} steps)",
        )
    if run.steps > MAX_STEPS:
        raise ScenarioError(src, "run.period", f"{run.steps} control steps is more than {MAX_STEPS}")
    if c.law == "adaptive":
        for key in _ADAPTIVE_REQUIRED:
            if getattr(c, "lam" if key == "lambda" else key) is None:
                raise ScenarioError(src, f"controller.{key}", "required for law 'adaptive'")
    if c.schedule_period is not None and not _divides(run.period, c.schedule_period):
        raise ScenarioError(
            src, "controller.schedule_period",
            f"{c.schedule_period:g} s is not a whole number of run.period = {run.period:g} s",
        )


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario TOML file; raise ScenarioError (one line) on any problem."""
    path = Path(path)
    try:
        text = path.read_bytes().decode("utf-8")
    except FileNotFoundError:
        raise ScenarioError(path, "(file)", "no such file") from None
    except IsADirectoryError:
        raise ScenarioError(path, "(file)", "is a directory, not a scenario file") from None
    except UnicodeDecodeError as exc:
        raise ScenarioError(path, "(file)", f"not UTF-8 text ({exc.reason} at byte {exc.start})") from None
    except OSError as exc:
        raise ScenarioError(path, "(file)", exc.strerror or str(exc)) from None
    if not text.strip():
        raise ScenarioError(path, "(file)", "the file is empty")
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(path, "(TOML syntax)", str(exc)) from None
    return scenario_from_dict(raw, path)


def override(scenario: Scenario, changes: dict[str, Any]) -> Scenario:
    """A copy of `scenario` with dotted keys replaced, validated again.

    Example: ``override(s, {"run.duration": 1.0, "controller.alpha": 50.0})``.
    """
    raw = scenario.to_dict()
    for dotted, value in changes.items():
        *parents, leaf = dotted.split(".")
        table = raw
        for part in parents:
            table = table.setdefault(part, {})
            if not isinstance(table, dict):
                raise ScenarioError(scenario.source, dotted, f"{part!r} is not a table")
        table[leaf] = value
    return scenario_from_dict(raw, scenario.source)
