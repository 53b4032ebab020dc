"""Run a scenario, or reuse its results when its folder already holds a complete run of
exactly the same scenario (its scenario.toml resolves to the same dict). The folder is named
as run-scenario names it (docs/results.md): `results/<stem>/` for the file as it is,
`results/<stem>-<tag>/` with overrides."""

from __future__ import annotations

import os
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import pandas as pd

from controller.analysis import paths
from controller.analysis.loading import load_summary, load_timeseries
from controller.analysis.metrics import run_figures

RESULT_FILES = ("timeseries.csv", "run.mcap", "summary.json", "scenario.toml")


@dataclass
class Run:
    """One scenario's results folder."""

    folder: Path
    scenario: object          # controller.cosim.scenario.Scenario
    summary: dict
    reused: bool              # True when loaded from an earlier identical run

    @cached_property
    def frame(self) -> pd.DataFrame:
        return load_timeseries(self.folder, "csv")

    @property
    def figures(self) -> dict[str, float]:
        """max, RMS, steady-state max error and peak torque computed from the time series."""
        return run_figures(self.frame, self.scenario.run.settling_time)


def scenario_path(name: str | Path) -> Path:
    """`fig9` -> <project>/scenarios/fig9.toml; a path is returned as is."""
    candidate = Path(name)
    if candidate.suffix == ".toml":
        return candidate
    return paths.scenarios_dir() / f"{name}.toml"


def load_with_overrides(name: str | Path, overrides: dict | None = None):
    """The scenario `name` with dotted keys replaced (`{"run.period": 1e-5}`), validated by
    the co-simulation's own schema (controller.cosim.scenario)."""
    from controller.cosim.scenario import load_scenario, override

    scenario = load_scenario(scenario_path(name))
    return override(scenario, overrides) if overrides else scenario


def _matches(folder: Path, scenario) -> bool:
    from controller.cosim.scenario import ScenarioError, load_scenario

    if not all((folder / name).is_file() for name in RESULT_FILES):
        return False
    try:
        return load_scenario(folder / "scenario.toml").to_dict() == scenario.to_dict()
    except (ScenarioError, OSError, ValueError):
        return False


def run(
    name: str | Path,
    overrides: dict | None = None,
    *,
    stem: str | None = None,
    results: Path | None = None,
    fmu: Path | None = None,
    force: bool = False,
) -> Run:
    """Results of scenario `name` with `overrides`, in `<results>/<stem>/`: loaded when that
    folder holds a complete run of the same scenario, else run now (run_scenario writes the
    folder aside and swaps it in complete, so an interrupted run never leaves a mixed one)."""
    from controller.cosim import run_scenario

    from controller.cosim.results import default_folder

    scenario = load_with_overrides(name, overrides)
    results = Path(results) if results is not None else paths.results_dir()
    chosen = fmu or os.environ.get(paths.FMU_ENV)  # an FMU of the user's own is part of the name
    folder = results / (stem or default_folder(scenario, chosen).name)
    if not force and _matches(folder, scenario):
        return Run(folder, scenario, load_summary(folder), reused=True)
    fmu = fmu or paths.fmu_path(scenario.run.fmi)
    summary = run_scenario(scenario, folder, fmu_path=fmu, index=True)
    return Run(folder, scenario, summary, reused=False)
