"""Scenario files: the TOML schema, its documented defaults, and validation.

A scenario is checked completely before anything runs. Every problem is reported as one line
``"<file>: <dotted key>: <problem>"`` (the ``str()`` of `ScenarioError`), so that the command
line can print it and exit 2 without a traceback.

Layout (docs/formats.md; every key but ``controller.law`` has a default)::

    description = "Fig. 19: ..."      # free text, names the figure
    [run]
    duration = 10.0        # s, > 0                               (docs/paper.md §A7)
    period = 1e-4          # s, control period = communication step, > 0, divides duration
    log_every = 1          # log one row every N control steps, >= 1
    settling_time = 2.0    # s, >= 0: ss_max_abs_e* are taken over t >= settling_time
    error_bound = 1.0      # rad, > 0: |e1| or |e2| beyond it = diverged
    fmi = 2                # 2 or 3: which FMU the run uses
    [plant]                # FMU parameter overrides, contract names (docs/fmu-variables.md)
    [trajectory]           # one table per kind (controller.trajectories.KINDS), by `kind`
    kind = "cosine"        # qd_i = amplitude_i cos(frequency_i t) + offset_i (the default kind)
    amplitude = [1.5, 1.5]
    frequency = [1.0, 1.0]
    offset = [-1.5, -1.5]
    # kind = "quintic": rest-to-rest move, then hold; end = [..], duration = [..] (s, > 0)
    # required, start = [0.0, 0.0]
    [controller]           # one table per law (controller.laws.registry), by `law`
    law = "robust" | "adaptive" | "fuzzy"   (or a plug-in's name, docs/extending.md)
    Lambda = [30.0, 30.0]  # > 0 (docs/paper.md §A6)
    K = [60.0, 60.0]       # > 0
    form = "norm"          # or "elementwise" (docs/paper.md §4)
    eps_p = 0.01           # > 0 (docs/paper.md §A5); or 6 numbers with form = "elementwise"
    pi0 = [...]            # 6 numbers, default controller.dynamics.PI0 (docs/paper.md §A2)
    rho = [...]            # 6 numbers >= 0, default controller.dynamics.RHO
    eps_d = 0.01           # > 0, adaptive and fuzzy only
    friction_gain = "eq13" # or "eq21", adaptive and fuzzy only (docs/paper.md §A3)
    alpha = 100.0; beta = 10.0; lambda = -40.0; b1 = 120.0   # adaptive only, all required
    schedule_period = 1e-3 # s, fuzzy only: re-evaluate the fuzzy gains this often
                           # (default: every control step); a multiple of run.period

The keys and defaults of [controller] are each law's `Config` (controller.laws.robust,
.adaptive, .fuzzy_adaptive), those of [trajectory] each kind's class: this list is a summary.
A key that the chosen law or kind does not use is an error ("not used by law 'robust'").
"""

from __future__ import annotations

import tomllib
from collections.abc import Callable
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import Field, ValidationError, create_model, field_validator

from controller.errors import InputError
from controller.laws.registry import controller_config, laws
from controller.schema import (NonNegative, Positive, Section, dotted, first_error, problem, table_keys,
                               unknown_key)
from controller.trajectories import KINDS, CosineTrajectory, TrajectoryConfig
from fmu_src import variables as plant_variables

__all__ = [
    "ENGINES",
    "LAW_KEYS",
    "PLANT_DEFAULTS",
    "Scenario",
    "ScenarioError",
    "load_scenario",
    "override",
    "scenario_from_dict",
]


# A bad scenario (or bad command-line input): one line, file, dotted key, problem.
ScenarioError = InputError

_Section = Section


# What each engine other than our master does, as the run keys that must say so (docs/ssp.md);
# run-scenario --engine NAME sets them.
ENGINES: dict[str, tuple[tuple[str, object, str], ...]] = {
    "libcosim": (("fmi", 2, "libcosim runs FMI 2 FMUs only"),
                 ("exchange", "jacobi", "libcosim exchanges values after every FMU has stepped"),
                 ("clock", "nanoseconds", "libcosim counts time in whole nanoseconds")),
    "ecos": (("exchange", "jacobi", "ecos exchanges values after every FMU has stepped"),
             ("clock", "summed", "ecos counts time as a running sum of its steps")),
}


class RunSection(_Section):
    duration: Positive = 10.0
    period: Positive = 1e-4
    log_every: Annotated[int, Field(strict=True, ge=1)] = 1
    settling_time: NonNegative = 2.0
    error_bound: Positive = 1.0
    fmi: Literal[2, 3] = 2
    # The master's order (docs/ssp.md): the law first, then the plant (gauss-seidel), or both
    # stepped before the torque is exchanged (jacobi: applied one period late, as libcosim does).
    exchange: Literal["gauss-seidel", "jacobi"] = "gauss-seidel"
    # The plant's communication points: k h (float), a clock of whole nanoseconds
    # (t_k = k n / 1e9 s for a period of n ns, steps t_{k+1} - t_k), as libcosim counts time,
    # or a running sum (t_{k+1} = t_k + h, steps h), as ecos counts it.
    clock: Literal["float", "nanoseconds", "summed"] = "float"
    # Who runs the loop: our master with the Python law, or an engine with the scenario's SSP
    # of both FMUs in that engine's order and clock (ENGINES).
    engine: Literal["master", "libcosim", "ecos"] = "master"

    @property
    def steps(self) -> int:
        """Number of control steps, duration / period (checked to be an integer)."""
        return round(self.duration / self.period)


# The FMU's parameters, their defaults and bounds: the plant's variable table (fmu_src/variables.py,
# docs/fmu-variables.md), which also generates the FMU's checks, so both refuse the same values.
# Only keys a scenario sets are sent to the FMU.
PLANT_DEFAULTS: dict[str, float] = dict(plant_variables.DEFAULTS)

_PLANT_BOUND = {plant_variables.Bound.FINITE: {}, plant_variables.Bound.POSITIVE: {"gt": 0},
                plant_variables.Bound.NON_NEGATIVE: {"ge": 0}}


def _plant_type(v: plant_variables.Variable):
    """A parameter's field type: a finite real, or an integer (TOML's, not 1.0 nor a bool), within its bounds."""
    bounds = dict(_PLANT_BOUND[v.bound])
    if v.maximum is not None:
        bounds["le"] = v.maximum
    if v.is_integer:
        return Annotated[int, Field(strict=True, **bounds)]
    return Annotated[float, Field(strict=True, allow_inf_nan=False, **bounds)]


_INTEGER_PARAMETERS = frozenset(v.name for v in plant_variables.PARAMETERS if v.is_integer)


class _PlantParameters(_Section):
    def overrides(self) -> dict[str, float | int]:
        """The parameters this scenario sets (the rest keep the FMU's defaults); an Integer one as an int."""
        return {k: int(v) if k in _INTEGER_PARAMETERS else float(v)
                for k, v in self.model_dump(exclude_none=True).items()}

    def measures(self) -> bool:
        """The plant's measured outputs differ from its state (noise, quantisation or delay set)."""
        return any(self.resolved()[k] != 0 for k in plant_variables.MEASUREMENT_PARAMETERS)

    def resolved(self) -> dict[str, float]:
        return {**PLANT_DEFAULTS, **self.overrides()}


PlantSection = create_model(
    "PlantSection", __base__=_PlantParameters, __module__=__name__,
    __doc__="[plant]: FMU parameter overrides, each optional, bounded as the FMU bounds it.",
    **{v.name: (_plant_type(v) | None, None) for v in plant_variables.PARAMETERS},
)


def _keys(model) -> set[str]:
    """The keys of a table (a field's alias where it has one, as in `lambda`)."""
    return {f.alias or name for name, f in model.model_fields.items()}


# The sections that are one model per kind, chosen by one key: section -> (key, kind -> model).
# Their kinds and keys come from the registries (controller.laws.registry,
# controller.trajectories.KINDS); nothing here lists a law or a trajectory kind.
_CHOSEN_BY = {
    "controller": ("law", {name: cls.Config for name, cls in laws().items()}),
    "trajectory": ("kind", dict(KINDS)),
}
# Keys of [controller] that each law understands (anything else is an error).
LAW_KEYS: dict[str, set[str]] = {name: _keys(m) for name, m in _CHOSEN_BY["controller"][1].items()}
MAX_STEPS = 50_000_000  # about 2 GB of per-step statistics; a period below that is a typo


class Scenario(_Section):
    """A validated scenario. `source` is the file it came from (for messages and names)."""

    description: Annotated[str, Field(strict=True)] = ""
    run: RunSection = RunSection()
    plant: PlantSection = PlantSection()
    trajectory: TrajectoryConfig = CosineTrajectory()
    controller: controller_config()
    source: Annotated[str, Field(exclude=True)] = "<scenario>"

    @field_validator("trajectory", mode="before")
    @classmethod
    def _cosine_by_default(cls, value):
        # A [trajectory] table without `kind` is the paper's cosine (the schema's default).
        if isinstance(value, dict) and "kind" not in value:
            return {"kind": "cosine", **value}
        return value

    @property
    def name(self) -> str:
        """The file stem (results go to results/<name>/ by default)."""
        return Path(self.source).stem

    def to_dict(self) -> dict:
        """The scenario fully resolved, defaults filled, as a TOML-serialisable plain dict.

        [plant] lists only what the scenario sets (the FMU's defaults are PLANT_DEFAULTS);
        [controller] lists the keys of its law; a key whose default is "none" (pi0, rho,
        schedule_period) appears only when set.
        """
        return {
            "description": self.description,
            "run": self.run.model_dump(),
            "plant": self.plant.overrides(),
            "trajectory": self.trajectory.model_dump(by_alias=True, exclude_none=True),
            "controller": self.controller.model_dump(by_alias=True, exclude_none=True),
        }


# --- validation --------------------------------------------------------------------------

def _table_keys(loc: tuple) -> set[str] | None:
    """The keys a scenario's table at pydantic location ``loc`` may have."""
    keys = table_keys(Scenario, loc)
    return keys - {"source"} if keys is not None and not loc else keys  # a field, not a key


def _error(source: str, error: dict, match: str | None = None) -> ScenarioError:
    """One pydantic error as one line; in a section chosen by a key (law, kind) it names the
    key as the file spells it and says which law or kind refuses it. ``match``: the valid key
    an unknown key most likely means (:func:`controller.schema.first_error`)."""
    loc, kind = error["loc"], error["type"]
    if not loc or loc[0] not in _CHOSEN_BY:
        return ScenarioError(source, dotted(loc), problem(error, match))
    section = loc[0]
    by, models = _CHOSEN_BY[section]
    if kind == "union_tag_not_found":
        return ScenarioError(source, f"{section}.{by}", "required key is missing")
    if kind == "union_tag_invalid":
        names = [repr(n) for n in models]
        known = ", ".join(names[:-1]) + " or " + names[-1] if len(names) > 1 else names[0]
        given = error["input"].get(by) if isinstance(error.get("input"), dict) else error["ctx"]["tag"]
        return ScenarioError(source, f"{section}.{by}", f"unknown {by} {given!r}: expected {known}")
    if len(loc) < 2 or loc[1] not in models:  # the section itself is not a table
        return ScenarioError(source, dotted(loc), problem(error))
    chosen, key = loc[1], dotted((section, *loc[2:]))
    field = loc[2] if len(loc) > 2 else None
    if kind == "extra_forbidden" and any(field in _keys(m) for m in models.values()):
        return ScenarioError(source, key, f"not used by {by} {chosen!r}")
    if kind == "extra_forbidden":
        return ScenarioError(source, key, unknown_key(key, match))
    if kind == "missing":
        return ScenarioError(source, key, f"required for {by} {chosen!r}")
    return ScenarioError(source, key, problem(error))


def scenario_from_dict(raw: dict, source: str | Path = "<scenario>") -> Scenario:
    """Validate a scenario given as a plain dict (as read from TOML); raise ScenarioError."""
    source = str(source)
    if not isinstance(raw, dict):
        raise ScenarioError(source, "(top level)", "a scenario must be a table")
    if not raw:
        raise ScenarioError(source, "(top level)", "the scenario is empty")
    if "source" in raw:  # a field of the model, not of the file
        raise ScenarioError(source, "source", "unknown key")
    try:
        scenario = Scenario.model_validate({**raw, "source": source})
    except ValidationError as exc:
        raise _error(source, *first_error(exc.errors(), _table_keys)) from None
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
    for key, value, why in ENGINES.get(run.engine, ()):
        if getattr(run, key) != value:
            raise ScenarioError(src, f"run.{key}", f"must be {value!r} with run.engine = {run.engine!r} ({why})")
    if run.clock == "nanoseconds" and abs(run.period * 1e9 - round(run.period * 1e9)) > 1e-6:
        raise ScenarioError(src, "run.period", f"{run.period:g} s is not a whole number of nanoseconds "
                            "(run.clock = 'nanoseconds')")
    # A law that reads a file names it relative to the scenario file (the fuzzy scheduler).
    resolve = getattr(c, "resolve_scheduler", None)
    if resolve is not None:
        try:
            resolve(src)
        except InputError as exc:
            raise ScenarioError(src, "controller.scheduler", str(exc)) from None
    # A law whose keys depend on the control period says so (e.g. the fuzzy schedule_period).
    check = getattr(c, "period_problem", None)
    found = check(run.period) if check is not None else None
    if found is not None:
        key, why = found
        raise ScenarioError(src, f"controller.{key}", why)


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


def override(scenario: Scenario, changes: dict[str, Any], *,
             note: Callable[[str], None] | None = None) -> Scenario:
    """A copy of `scenario` with dotted keys replaced, validated again.

    Example: ``override(s, {"run.duration": 1.0, "controller.alpha": 50.0})``. A change of
    ``controller.law`` (or ``trajectory.kind``) drops the keys of the scenario that the new law
    (kind) does not use, unless `changes` sets them too (then they are an error), and tells
    `note` so in one line: ``override(fig9, {"controller.law": "robust"}, note=print)``.
    """
    raw = scenario.to_dict()
    dropped = _drop_unused(raw, changes)
    for dotted_key, value in changes.items():
        *parents, leaf = dotted_key.split(".")
        table = raw
        for part in parents:
            table = table.setdefault(part, {})
            if not isinstance(table, dict):
                raise ScenarioError(scenario.source, dotted_key, f"{part!r} is not a table")
        table[leaf] = value
    result = scenario_from_dict(raw, scenario.source)
    if note is not None:
        for key, (chosen, keys) in dropped.items():
            what = _CHOSEN_BY[key.split(".")[0]][0]
            note(f"{scenario.source}: {key}: {what} {chosen!r} does not use "
                 f"{', '.join(keys)}: dropped")
    return result


def _drop_unused(raw: dict, changes: dict[str, Any]) -> dict[str, tuple[str, list[str]]]:
    """Remove from `raw` the keys a changed law or kind does not use; what was dropped, by the
    changed key ("controller.law" -> (new law, ["controller.alpha", ...]))."""
    dropped = {}
    for section, (by, models) in _CHOSEN_BY.items():
        key = f"{section}.{by}"
        table = raw.get(section)
        new = changes.get(key)
        if key not in changes or not isinstance(table, dict) or table.get(by) == new:
            continue
        model = models.get(new) if isinstance(new, str) else None
        if model is None:  # an unknown law or kind: validation names it
            continue
        used = _keys(model)
        unused = [k for k in table if k not in used and f"{section}.{k}" not in changes]
        for k in unused:
            del table[k]
        if unused:
            dropped[key] = (new, [f"{section}.{k}" for k in unused])
    return dropped
