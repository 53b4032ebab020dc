"""The tuning file of ``tune-fuzzy`` (docs/formats.md, "Tuning files"): the scenarios to tune
on (listed, or a training sample of a box, controller/robustness/box.py), the objective, what
may change and within which bounds, the start, the optimiser and the budget. Its shape is
checked here (pydantic); each scenario is loaded, checked for the fuzzy law (unless only
scenario keys vary) and resolved with its ``set`` overrides, so a bad file stops before
anything runs.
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
COMBINES = ("geometric_mean", "worst", "median")


class ScenarioEntry(Section):
    file: str                                    # relative to the tuning file
    name: str | None = None                      # default: the file's stem
    weight: Positive = 1.0
    set: dict[str, Any] = Field(default_factory=dict)  # dotted scenario key -> value


class Sample(Section):
    """A training sample of a box: ``n`` scrambled-Sobol points drawn with ``seed``, each the
    box's scenario for ``case`` (Box.sample, Box.scenario)."""

    box: str                                     # relative to the tuning file
    n: Annotated[int, Field(strict=True, ge=1)]
    seed: Annotated[int, Field(strict=True, ge=0)]
    case: str
    set: dict[str, Any] = Field(default_factory=dict)  # dotted keys set on every sample scenario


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
    # dotted scenario keys (e.g. a fixed law's gains, "controller.alpha") searched in [lo, hi]
    keys: dict[str, Bounds] = Field(default_factory=dict)

    _check_scale = field_validator("input_scale")(_increasing)
    _check_centres = field_validator("centres")(_increasing)
    _check_keys = field_validator("keys")(_increasing)

    @property
    def scheduler(self) -> bool:
        """Whether any part of the fuzzy scheduler varies."""
        return bool(self.input_scale or self.centres or self.consequents)

    @field_validator("consequents")
    @classmethod
    def _distinct(cls, names: list[str]) -> list[str]:
        if len(set(names)) != len(names):
            raise ValueError("an output is named twice")
        return names

    @model_validator(mode="after")
    def _something_varies(self) -> "Vary":
        if not (self.scheduler or self.keys):
            raise ValueError("nothing may change: give input_scale, centres, consequents or keys")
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
    scenarios: Annotated[list[ScenarioEntry], Field(min_length=1)] | None = None
    sample: Sample | None = None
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
    start_keys: dict               # the varied keys' values in the scenarios as given (evaluation 0)

    @property
    def stem(self) -> str:
        return self.source.name.removesuffix(".toml").removesuffix(".tune")

    @property
    def problem_sha256(self) -> str:
        """What the results of a journal depend on: the tuning file and its resolved scenarios,
        except the number of evaluations (a larger one goes on where a finished run stopped)."""
        tuning = self.file.model_dump(mode="json", exclude={"budget": {"evaluations"}})
        # keys added later hashed only when used, so earlier files keep their journals
        if tuning["sample"] is None:
            del tuning["sample"]
        if not tuning["vary"]["keys"]:
            del tuning["vary"]["keys"]
        blob = json.dumps({"tuning": tuning,
                           "scenarios": [[s.name, s.weight, s.scenario] for s in self.scenarios],
                           "start": self.start_path and self.start_path.read_text(),
                           **({"start_keys": self.start_keys} if self.start_keys else {})},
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
    if isinstance(raw, dict) and "scenarios" not in raw and "sample" not in raw:
        raise InputError(path, "scenarios", "required key is missing (give [[scenarios]], a [sample] of a box, "
                                            "or both)")
    try:
        file = TuningFile.model_validate(raw)
    except ValidationError as exc:
        errors = [{**e, "loc": tuple(p for p in e["loc"] if p not in ("function-after", "[key]"))}
                  for e in exc.errors()]
        error, match = first_error(errors, lambda loc: table_keys(TuningFile, loc))
        raise InputError(path, dotted(error["loc"]), problem(error, match)) from None
    scenarios = tuple(_resolve(path, i, entry, file) for i, entry in enumerate(file.scenarios or ()))
    if file.sample is not None:
        scenarios += _resolve_sample(path, file)
    names = [s.name for s in scenarios]
    for i, name in enumerate(names):
        if name in names[:i]:
            key = f"scenarios[{i}].name" if i < len(file.scenarios or ()) else "sample"
            raise InputError(path, key, f"{name!r} names two scenarios (give each a name)")
    start_keys = _start_keys(path, file, scenarios)
    start = None
    if file.start.scheduler != "table1":
        start = (path.parent / file.start.scheduler)
        from controller.fuzzy.scheduler_file import load_scheduler
        try:
            load_scheduler(start)
        except InputError as err:
            raise InputError(path, "start.scheduler", str(err)) from None
    return TuningSpec(path, text, file, scenarios, start, start_keys)


def _with_set(path: Path, key: str, scenario, changes: dict):
    from controller.cosim.scenario import override

    for dotted_key, value in changes.items():
        try:
            scenario = override(scenario, {dotted_key: value})
        except (InputError, KeyError, TypeError, ValueError) as err:
            raise InputError(path, f"{key}.set.{dotted_key}", str(err)) from None
    return scenario


def _resolve(path: Path, i: int, entry: ScenarioEntry, tuning: TuningFile) -> TuningScenario:
    from controller.cosim.scenario import load_scenario

    key = f"scenarios[{i}]"
    file = path.parent / entry.file
    try:
        scenario = load_scenario(file)
    except InputError as err:
        raise InputError(path, f"{key}.file", str(err)) from None
    scenario = _with_set(path, key, scenario, entry.set)
    name = entry.name or Path(entry.file).stem
    return _checked(path, f"{key}.file", str(file), name, float(entry.weight), scenario, tuning)


def _checked(path: Path, key: str, label: str, name: str, weight: float, scenario,
             tuning: TuningFile) -> TuningScenario:
    """A resolved tuning scenario: the fuzzy law where its scheduler is tuned (its own
    scheduler dropped: the tuner sets each candidate's), a run longer than its settling time
    where the metric needs one."""
    raw = scenario.to_dict()
    law = raw.get("controller", {}).get("law")
    if tuning.vary.scheduler:
        if law != "fuzzy":
            raise InputError(path, key, f"{label}: law {law!r} has no fuzzy scheduler to tune "
                                        "(controller.law must be 'fuzzy', or vary only keys)")
        raw["controller"].pop("scheduler", None)  # the tuner sets it for every candidate
    run = raw["run"]
    if tuning.objective.metric == "ss_max_abs_e" and not run["duration"] > run["settling_time"]:
        raise InputError(path, "objective.metric", f"ss_max_abs_e needs run.duration > run.settling_time "
                                                   f"in every scenario ({label}: {run['duration']:g} s "
                                                   f"<= {run['settling_time']:g} s)")
    return TuningScenario(name, weight, raw, str(scenario.source))


def _resolve_sample(path: Path, tuning: TuningFile) -> tuple[TuningScenario, ...]:
    """The ``[sample]``'s scenarios, ``<case>-<i>`` for i = 0 .. n - 1, in the sample's order."""
    from controller.robustness.box import load_box

    sample = tuning.sample
    try:
        box = load_box(path.parent / sample.box)
    except InputError as err:
        raise InputError(path, "sample.box", str(err)) from None
    if sample.case not in box.cases:
        raise InputError(path, "sample.case", f"no case {sample.case!r} in {sample.box} (its cases: "
                                              f"{', '.join(box.cases)})")
    try:
        units = box.sample(sample.n, sample.seed)
    except ImportError as err:  # scipy's Sobol sequence: the [study] extra
        raise InputError(path, "sample", f"drawing a box's sample needs the [study] extra: pip install "
                                         f"'twolink-robust-fuzzy[study]' ({err})") from None
    out = []
    for i, unit in enumerate(units):
        label = f"{sample.box} point {i} of seed {sample.seed}"
        try:
            scenario = box.scenario(unit, sample.case)
        except InputError as err:
            raise InputError(path, "sample", f"{label}: {err}") from None
        scenario = _with_set(path, "sample", scenario, sample.set)
        out.append(_checked(path, "sample.case", label, f"{sample.case}-{i}", 1.0, scenario, tuning))
    return tuple(out)


def _start_keys(path: Path, tuning: TuningFile, scenarios) -> dict:
    """The varied keys' values in the first scenario (the start, evaluation 0), each key checked
    on every scenario with both its bounds (one line naming the key when one is refused)."""
    from controller.cosim.scenario import override, scenario_from_dict

    start = {}
    for dotted_key, bounds in tuning.vary.keys.items():
        for s in scenarios:
            for value in bounds:
                try:
                    override(scenario_from_dict(s.scenario, s.source), {dotted_key: value})
                except (InputError, KeyError, TypeError, ValueError) as err:
                    raise InputError(path, f"vary.keys.{dotted_key}", f"{s.name}: {err}") from None
        table = scenarios[0].scenario
        for part in dotted_key.split("."):
            table = table.get(part) if isinstance(table, dict) else None
        if not isinstance(table, (int, float)) or isinstance(table, bool):
            raise InputError(path, f"vary.keys.{dotted_key}", f"{scenarios[0].name} does not set it to a number "
                                                              f"(got {table!r}): set it in the scenario")
        start[dotted_key] = float(table)
    return start

