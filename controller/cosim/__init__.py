"""Co-simulation: scenario files, the FMPy master that closes the loop around the plant FMU,
and the MCAP / CSV / summary logs of a run (docs/formats.md)."""

from controller.cosim.master import RunInterrupted, build_law, run_scenario
from controller.cosim.scenario import Scenario, ScenarioError, load_scenario, override, scenario_from_dict

__all__ = [
    "RunInterrupted",
    "Scenario",
    "ScenarioError",
    "build_law",
    "load_scenario",
    "override",
    "run_scenario",
    "scenario_from_dict",
]
