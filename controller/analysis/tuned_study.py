"""The study of docs/tuning.md: Table 1, the tuned scheduler and the best fixed gain set, on
the two cases the scheduler was tuned on and on cases the tuner never saw.

One table says what runs (`study_runs`): each case is a committed scenario file, each
controller a way of running it. The tuning cases have a committed file per controller; a
held-back case is run with the controller's keys set on it (`CONTROLLER_KEYS`).
`scenarios/tuned/evaluation.csv` holds the numbers of every such run; the notebook and
docs/tuning.md quote it, and tests/analysis/test_tuned_study.py runs the files again.
"""

from __future__ import annotations

import json
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from controller.analysis.paths import project_root

CONTROLLERS = ("Table 1", "tuned", "best fixed")
GAINS = ("alpha", "beta", "lambda", "b1")
TUNING_CASES = ("fig13", "fig19")
EVALUATION_COLUMNS = ("case", "group", "controller", "scenario", "set", "status",
                      "max_abs_e1", "max_abs_e2", "max_abs_e")


def tuned_dir() -> Path:
    return project_root() / "scenarios" / "tuned"


def tuning_file() -> Path:
    return tuned_dir() / "fig13_fig19.tune.toml"


def scheduler_file() -> Path:
    """The tuned scheduler (written by tune-fuzzy as best_scheduler.toml, committed here)."""
    return tuned_dir() / "fig13_fig19.scheduler.toml"


def history_file() -> Path:
    """Every evaluation of the tuning run (tune-fuzzy's history.parquet, committed here)."""
    return tuned_dir() / "fig13_fig19.history.parquet"


def evaluation_file() -> Path:
    return tuned_dir() / "evaluation.csv"


def held_back_cases() -> dict[str, Path]:
    """{case name: scenario file} of scenarios/tuned/heldback/, in name order."""
    return {p.stem: p for p in sorted((tuned_dir() / "heldback").glob("*.toml"))}


def fixed_best_gains() -> dict[str, float]:
    """The best fixed set, as fixed_best_fig13.toml gives it (fixed_best_fig19.toml the same)."""
    sets = []
    for case in TUNING_CASES:
        with open(tuned_dir() / f"fixed_best_{case}.toml", "rb") as f:
            controller = tomllib.load(f)["controller"]
        sets.append({name: float(controller[name]) for name in GAINS})
    if any(s != sets[0] for s in sets):
        raise ValueError(f"the fixed_best files of {', '.join(TUNING_CASES)} give different gains: {sets}")
    return sets[0]


def controller_keys(controller: str) -> dict:
    """The scenario keys that make a Table 1 scenario run `controller`."""
    if controller == "Table 1":
        return {}
    if controller == "tuned":
        return {"controller.scheduler": str(scheduler_file())}
    if controller == "best fixed":
        return {"controller.law": "adaptive", **{f"controller.{k}": v for k, v in fixed_best_gains().items()}}
    raise ValueError(f"unknown controller {controller!r} (expected one of {', '.join(CONTROLLERS)})")


def tuning_case_file(case: str, controller: str) -> Path:
    """The committed scenario file of a tuning case for a controller."""
    if controller == "Table 1":
        return project_root() / "scenarios" / f"{case}.toml"
    return tuned_dir() / (f"{case}_tuned.toml" if controller == "tuned" else f"fixed_best_{case}.toml")


@dataclass(frozen=True)
class StudyRun:
    case: str
    group: str                      # "tuning" or "held back"
    controller: str
    scenario: Path
    set: dict = field(default_factory=dict)   # dotted scenario keys set on the file

    def load(self, extra: dict | None = None):
        from controller.cosim.scenario import load_scenario, override

        scenario = load_scenario(self.scenario)
        changes = {**self.set, **(extra or {})}
        return override(scenario, changes) if changes else scenario


def study_runs(controllers=CONTROLLERS) -> list[StudyRun]:
    """Every (case, controller) of the study: the tuning cases first, then the held-back ones."""
    runs = [StudyRun(case, "tuning", c, tuning_case_file(case, c)) for case in TUNING_CASES for c in controllers]
    runs += [StudyRun(case, "held back", c, path, controller_keys(c))
             for case, path in held_back_cases().items() for c in controllers]
    return runs


def max_abs_e(status: str, summary: dict) -> float:
    """The tuning objective's figure of one run: the larger max |e| of the two joints, inf when
    it diverged (the tuner scores a divergence with a large constant instead)."""
    if status != "ok":
        return float("inf")
    return max(summary["max_abs_e1"], summary["max_abs_e2"])


def evaluate(runs: list[StudyRun] | None = None, *, extra: dict | None = None, fmu_path=None) -> pd.DataFrame:
    """Run each of `runs` (default all of study_runs()) without logs; one row per run.
    `extra`: keys set on every run (e.g. a shorter run.duration for a quick look)."""
    from controller.cosim import run_scenario

    rows = []
    for run in study_runs() if runs is None else runs:
        summary = run_scenario(run.load(extra), None, logs=False, fmu_path=fmu_path)
        rows.append({"case": run.case, "group": run.group, "controller": run.controller,
                     "scenario": run.scenario.relative_to(project_root()).as_posix(),
                     "set": json.dumps({k: _relative(v) for k, v in run.set.items()}, sort_keys=True),
                     "status": summary["status"], "max_abs_e1": summary["max_abs_e1"],
                     "max_abs_e2": summary["max_abs_e2"],
                     "max_abs_e": max_abs_e(summary["status"], summary)})
    return pd.DataFrame(rows, columns=list(EVALUATION_COLUMNS))


def _relative(value):
    """A path inside the project as a repository-relative one (the table names no absolute path)."""
    if isinstance(value, str) and value.startswith(str(project_root())):
        return Path(value).relative_to(project_root()).as_posix()
    return value


def read_evaluation(path: Path | None = None) -> pd.DataFrame:
    """The committed table (pandas reads the shortest repr of a float back to the same float)."""
    return pd.read_csv(path or evaluation_file(), keep_default_na=False,
                       dtype={"set": str, "status": str})


def write_evaluation(table: pd.DataFrame, path: Path | None = None) -> None:
    path = Path(path or evaluation_file())
    tmp = path.with_suffix(".tmp")
    table.to_csv(tmp, index=False, float_format=None)
    tmp.replace(path)


def comparison(table: pd.DataFrame) -> pd.DataFrame:
    """Per case: each controller's max |e| (the larger of the two joints) and the ratios that
    decide the Goal: best fixed / tuned (>= 2 wanted on the tuning cases, >= 1 on the others)
    and Table 1 / tuned."""
    wide = table.pivot(index=["group", "case"], columns="controller", values="max_abs_e")
    wide = wide[[c for c in CONTROLLERS if c in wide.columns]]
    if "tuned" in wide:
        if "best fixed" in wide:
            wide["best fixed / tuned"] = wide["best fixed"] / wide["tuned"]
        if "Table 1" in wide:
            wide["Table 1 / tuned"] = wide["Table 1"] / wide["tuned"]
    if {"Table 1", "best fixed"} <= set(wide.columns):
        wide["Table 1 / best fixed"] = wide["Table 1"] / wide["best fixed"]
    order = {"tuning": 0, "held back": 1}
    return wide.sort_index(key=lambda index: index.map(order) if index.name == "group" else index)


def goal_reached(table: pd.DataFrame) -> dict[str, bool]:
    """The two halves of the Goal (docs/tuning.md): at least 2x better than the best fixed set
    on both tuning cases, and no worse than it on any held-back case."""
    wide = comparison(table)
    ratio = wide["best fixed / tuned"]
    return {"2x on the tuning cases": bool((ratio.loc["tuning"] >= 2.0).all()),
            "no worse on the held-back cases": bool((ratio.loc["held back"] >= 1.0).all())}


# --- the fixed-gain sweeps --------------------------------------------------------------------

SWEEP_KEYS = tuple(f"controller.{k}" for k in GAINS)


def fixed_gain_scores(tables: dict[str, pd.DataFrame], objective=None, weights=None) -> pd.DataFrame:
    """One row per gain set of the sweeps (`tables`: tuning case -> its sweep tables), with
    each case's figure and the tuning file's combined score, best first. The figures and their
    combination are the tuner's own (controller.tuning.objective), read from the tuning file."""
    from controller.tuning.objective import combine, scenario_score
    from controller.tuning.spec import load_tuning_file

    if objective is None or weights is None:
        spec = load_tuning_file(tuning_file())
        objective = spec.file.objective
        weights = {s.name: s.weight for s in spec.scenarios}
    merged = None
    for case, table in tables.items():
        # a set on both the coarse and the fine grid ran twice, with the same numbers
        table = table.drop_duplicates(list(SWEEP_KEYS), ignore_index=True)
        part = table[list(SWEEP_KEYS)].copy()
        part[case] = [scenario_score(objective, status, row) for status, row
                      in zip(table["status"], table.to_dict("records"))]
        merged = part if merged is None else merged.merge(part, on=list(SWEEP_KEYS), how="inner")
    cases = list(tables)
    merged["score"] = [combine(objective, dict(zip(cases, values)), weights)
                       for values in merged[cases].itertuples(index=False)]
    merged.columns = [c.removeprefix("controller.") for c in merged.columns]
    return merged.sort_values("score", kind="stable", ignore_index=True)


def best_of(scores: pd.DataFrame) -> dict[str, float]:
    row = scores.iloc[int(np.argmin(scores["score"].to_numpy()))]
    return {k: float(row[k]) for k in GAINS}


SWEEP_STEMS = ("fixed_gains_{case}", "fixed_gains_{case}_fine")   # scenarios/sweeps/<stem>.toml


def sweep_tables(results: Path | None = None) -> dict[str, pd.DataFrame]:
    """{tuning case: its coarse and fine sweep tables together}, from the folders run-sweep wrote
    (`results/<stem>/sweep.parquet`; docs/tuning.md gives the commands)."""
    from controller.analysis.paths import results_dir

    results = Path(results) if results is not None else results_dir()
    return {case: pd.concat([pd.read_parquet(results / stem.format(case=case) / "sweep.parquet")
                             for stem in SWEEP_STEMS], ignore_index=True)
            for case in TUNING_CASES}
