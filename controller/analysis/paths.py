"""Where the analysis reads and writes: the project root, the results folder, the FMU.

Environment variables let tests and CI redirect everything into a temporary folder, so that
executing a notebook never writes into the repository's `results/` or `build/`.
"""

from __future__ import annotations

import os
from pathlib import Path

from controller.cosim.results import RESULTS_ENV

FMU_ENV = "ARM_FMU_PATH"
QUICK_ENV = "ARM_QUICK"


def project_root(start: Path | None = None) -> Path:
    """The nearest folder at or above `start` (default: cwd) holding pyproject.toml and
    scenarios/, else the folder holding this package's source tree, else cwd.

    Notebooks run with their own folder as cwd; walking up finds the project either way.
    """
    here = Path.cwd() if start is None else Path(start)
    for folder in (here.resolve(), *here.resolve().parents):
        if (folder / "pyproject.toml").is_file() and (folder / "scenarios").is_dir():
            return folder
    source_tree = Path(__file__).resolve().parents[2]
    if (source_tree / "pyproject.toml").is_file():
        return source_tree
    return here.resolve()


def results_dir() -> Path:
    """$ARM_RESULTS_DIR if set, else `<project>/results` (run-notebooks sets it to
    `results/` of its own current directory, where run-scenario writes)."""
    value = os.environ.get(RESULTS_ENV)
    return Path(value) if value else project_root() / "results"


def scenarios_dir() -> Path:
    return project_root() / "scenarios"


def reports_dir() -> Path:
    return results_dir() / "reports"


def is_quick() -> bool:
    return os.environ.get(QUICK_ENV) == "1"


def fmu_path(version: int = 2) -> Path:
    """$ARM_FMU_PATH if set, else the FMU run-scenario uses, built when missing or stale
    (fmu_src.build.ensure_fmu: the checkout's build/, or a per-user cache for an installed copy)."""
    value = os.environ.get(FMU_ENV)
    if value:
        return Path(value)
    from fmu_src.build import ensure_fmu

    return ensure_fmu(version)
