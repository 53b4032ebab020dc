"""The tuning file of ``tune-fuzzy`` (docs/formats.md, "Tuning files"): the scenarios to tune
on, the objective, what may change and within which bounds, the start, the optimiser and the
budget. Its shape is checked here (pydantic); each scenario is loaded, checked for the fuzzy
law and resolved with its ``set`` overrides, so a bad file stops before anything runs.
"""

from __future__ import annotations

import hashlib
import json
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import Field, ValidationError, field_validator, model_validator

from controller.errors import InputError
from controller.fuzzy.rules import INPUTS, OUTPUTS
from controller.schema import Positive, Real, Section, dotted, first_error, problem, table_keys

METRICS = ("max_abs_e", "ss_max_abs_e", "ise")
COMBINES = ("geometric_mean", "worst")


class ScenarioEntry(Section):
    file: str                                    # relative to the tuning file
    name: str | None = None                      # default: the file's stem
    weight: Positive = 1.0
    set: dict[str, Any] = Field(default_factory=dict)  # dotted scenario key -> value


class Objective(Section):
    metric: Literal[METRICS] = "max_abs_e"
    combine: Literal[COMBINES] = "geometric_mean"
    # the score of a run that diverged or failed: worse than any run inside its error bound
    divergence_score: Positive = 1000.0


class Start(Section):
    scheduler: str = "table1"                    # "table1" or a scheduler file


Input = Literal[INPUTS]     # the scheduler's own names
Output = Literal[OUTPUTS]
Bounds = Annotated[list[Real], Field(min_length=2, max_length=2)]
PositiveBounds = Annotated[list[Positive], Field(min_length=2, max_length=2)]


def _increasing(bounds: dict[str, list[float]]) -> dict[str, list[float]]:
    for name, (lo, hi) in bounds.items():
        if not lo < hi:
            raise ValueError(f"{name}: the lower bound must be below the upper, got [{lo:g}, {hi:g}]")
    return bounds


class Vary(Section):
    # scale of each input's universe, relative to the start's (searched on a log scale)
    input_scale: dict[Input, PositiveBounds] = Field(default_factory=dict)
    # [lo, hi] within which each output's 8 centres stay (strictly increasing)
    centres: dict[Output, Bounds] = Field(default_factory=dict)
    # outputs whose 64 rule consequents (set numbers 1..8) may change
    consequents: list[Output] = Field(default_factory=list)

    _check_scale = field_validator("input_scale")(_increasing)
    _check_centres = field_validator("centres")(_increasing)

    @field_validator("consequents")
    @classmethod
    def _distinct(cls, names: list[str]) -> list[str]:
        if len(set(names)) != len(names):
            raise ValueError("an output is named twice")
        return names

    @model_validator(mode="after")
    def _something_varies(self) -> "Vary":
        if not (self.input_scale or self.centres or self.consequents):
            raise ValueError("nothing may change: give input_scale, centres or consequents")
        return self


class Optimiser(Section):
    name: Literal["cma"] = "cma"
    seed: Annotated[int, Field(strict=True, ge=1)] = 1
    sigma0: Annotated[float, Field(strict=True, gt=0, le=1)] = 0.25  # in units of each coordinate's range


class Budget(Section):
    evaluations: Annotated[int, Field(strict=True, ge=2)]
    batch: Annotated[int, Field(strict=True, ge=2)] | None = None     # default: CMA-ES's own


class TuningFile(Section):
    description: str = ""
    scenarios: Annotated[list[ScenarioEntry], Field(min_length=1)]
    objective: Objective = Field(default_factory=Objective)
    start: Start = Field(default_factory=Start)
    vary: Vary
    optimiser: Optimiser = Field(default_factory=Optimiser)
    budget: Budget


@dataclass(frozen=True)
class TuningScenario:
    name: str
    weight: float
    scenario: dict        # resolved (Scenario.to_dict()), without controller.scheduler
    source: str           # the scenario file, for the paths it names


@dataclass(frozen=True)
class TuningSpec:
    source: Path
    text: str                      # the file as read
    file: TuningFile
    scenarios: tuple[TuningScenario, ...]
    start_path: Path | None        # None: Table 1

    @property
    def stem(self) -> str:
        return self.source.name.removesuffix(".toml").removesuffix(".tune")

    @property
    def problem_sha256(self) -> str:
        """What the results of a journal depend on: the tuning file and its resolved scenarios,
        except the number of evaluations (a larger one goes on where a finished run stopped)."""
        blob = json.dumps({"tuning": self.file.model_dump(mode="json", exclude={"budget": {"evaluations"}}),
                           "scenarios": [[s.name, s.weight, s.scenario] for s in self.scenarios],
                           "start": self.start_path and self.start_path.read_text()},
                          sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(blob.encode()).hexdigest()


def load_tuning_file(path: str | Path) -> TuningSpec:
    """Read, check and resolve a tuning file; raise InputError (one line) on any problem."""
    path = Path(path)
    try:
        text = path.read_bytes().decode("utf-8")
        raw = tomllib.loads(text)
    except FileNotFoundError:
        raise InputError(path, "(file)", "no such file") from None
    except IsADirectoryError:
        raise InputError(path, "(file)", "is a directory, not a tuning file") from None
    except UnicodeDecodeError as exc:
        raise InputError(path, "(file)", f"not UTF-8 text ({exc.reason} at byte {exc.start})") from None
    except tomllib.TOMLDecodeError as exc:
        raise InputError(path, "(file)", f"not valid TOML: {exc}") from None
    except OSError as exc:
        raise InputError(path, "(file)", exc.strerror or str(exc)) from None
    try:
        file = TuningFile.model_validate(raw)
    except ValidationError as exc:
        errors = [{**e, "loc": tuple(p for p in e["loc"] if p not in ("function-after", "[key]"))}
                  for e in exc.errors()]
        error, match = first_error(errors, lambda loc: table_keys(TuningFile, loc))
        raise InputError(path, dotted(error["loc"]), problem(error, match)) from None
    scenarios = tuple(_resolve(path, i, entry, file.objective.metric)
                      for i, entry in enumerate(file.scenarios))
    names = [s.name for s in scenarios]
    for i, name in enumerate(names):
        if name in names[:i]:
            raise InputError(path, f"scenarios[{i}].name", f"{name!r} names two scenarios (give each a name)")
    start = None
    if file.start.scheduler != "table1":
        start = (path.parent / file.start.scheduler)
        from controller.fuzzy.scheduler_file import load_scheduler
        try:
            load_scheduler(start)
        except InputError as err:
            raise InputError(path, "start.scheduler", str(err)) from None
    return TuningSpec(path, text, file, scenarios, start)


def _resolve(path: Path, i: int, entry: ScenarioEntry, metric: str) -> TuningScenario:
    from controller.cosim.scenario import load_scenario, override

    key = f"scenarios[{i}]"
    file = path.parent / entry.file
    try:
        scenario = load_scenario(file)
    except InputError as err:
        raise InputError(path, f"{key}.file", str(err)) from None
    for dotted_key, value in entry.set.items():
        try:
            scenario = override(scenario, {dotted_key: value})
        except (InputError, KeyError, TypeError, ValueError) as err:
            raise InputError(path, f"{key}.set.{dotted_key}", str(err)) from None
    raw = scenario.to_dict()
    law = raw.get("controller", {}).get("law")
    if law != "fuzzy":
        raise InputError(path, f"{key}.file", f"{file}: law {law!r} has no fuzzy scheduler to tune "
                                              "(controller.law must be 'fuzzy')")
    raw["controller"].pop("scheduler", None)  # the tuner sets it for every candidate
    run = raw["run"]
    if metric == "ss_max_abs_e" and not run["duration"] > run["settling_time"]:
        raise InputError(path, "objective.metric", f"ss_max_abs_e needs run.duration > run.settling_time "
                                                   f"in every scenario ({entry.file}: {run['duration']:g} s "
                                                   f"<= {run['settling_time']:g} s)")
    name = entry.name or Path(entry.file).stem
    return TuningScenario(name, float(entry.weight), raw, str(file))

