"""The robustness study as the notebook runs it: the committed sweep file in full, or the same
box on a handful of samples and short runs in quick mode, then its summary
(:mod:`controller.robustness.analysis`) and the distributions behind it."""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np

from controller.analysis.paths import fmu_path, is_quick, project_root, results_dir

# Quick mode: Saltelli's design on QUICK_N base samples, runs of QUICK_DURATION s
QUICK_N = 2
QUICK_DURATION = 0.1


def study_dir() -> Path:
    return project_root() / "scenarios" / "robustness"


def sweep_file() -> Path:
    return study_dir() / "study.sweep.toml"


def summary_dir() -> Path:
    """The committed summary of the full study (analyse-study results/study --out this)."""
    return study_dir() / "summary"


def spec(quick: bool | None = None):
    """The study's sweep: the committed file, or in quick mode the same box, QUICK_N base
    samples and runs of QUICK_DURATION s."""
    from controller.sweep.spec import load_sweep_file, parse_sweep

    quick = is_quick() if quick is None else quick
    if not quick:
        return load_sweep_file(sweep_file())
    raw = tomllib.loads(sweep_file().read_text(encoding="utf-8"))
    raw["description"] = f"quick: {raw.get('description', '')}"
    raw["box"] = {**raw["box"], "n": QUICK_N}
    raw["fixed"] = {**raw.get("fixed", {}), "run.duration": QUICK_DURATION,
                    "run.settling_time": QUICK_DURATION / 2}
    return parse_sweep(raw, sweep_file().with_name("study-quick.sweep.toml"))


def results_folder(quick: bool | None = None) -> Path:
    quick = is_quick() if quick is None else quick
    return results_dir() / ("study-quick" if quick else "study")


def run(quick: bool | None = None, workers: int = 2):
    """Run the study's points without a result yet (all of them the first time), and load it."""
    from controller.robustness.analysis import load_study
    from controller.sweep import run_sweep

    folder = results_folder(quick)
    run_sweep(spec(quick), folder, workers=workers, fmu_path=fmu_path(), progress=False)
    return load_study(folder)


def ecdf(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(sorted values, share of runs at or below each): an empirical distribution function."""
    values = np.sort(np.asarray(values, dtype=float))
    return values, np.arange(1, len(values) + 1) / len(values)
