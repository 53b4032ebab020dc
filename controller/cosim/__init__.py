"""Co-simulation: scenario files, the FMPy master that closes the loop around the plant FMU,
and the MCAP / CSV / summary logs of a run (docs/formats.md).

The names below are imported on first use, so that importing a submodule (``results``,
``scenario``) does not import the master and its compiled loop."""

from __future__ import annotations

import importlib

_WHERE = {
    "RunInterrupted": "master",
    "build_law": "master",
    "run_scenario": "master",
    "Scenario": "scenario",
    "ScenarioError": "scenario",
    "load_scenario": "scenario",
    "override": "scenario",
    "scenario_from_dict": "scenario",
}

__all__ = sorted(_WHERE)


def __getattr__(name: str):
    if name not in _WHERE:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(f"{__name__}.{_WHERE[name]}"), name)
