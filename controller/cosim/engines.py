"""The engines that run a scenario's SSP outside our master, and the FMUs they run: the plant and
the controller of one FMI version, found or built in the same place as run-scenario's plant
(fmu_src.build.ensure_fmu)."""

from __future__ import annotations

from pathlib import Path

from controller.cosim.scenario import ScenarioError
from controller.laws.base import SIGNAL_NAMES
from controller.signals import TABLE, LawSignals

# The controller FMU's outputs an engine's loop reads each step: the torque, then the signals.
CONTROLLER_OUTPUTS = TABLE.torque + SIGNAL_NAMES
_E1, _E2 = 2 + SIGNAL_NAMES.index("e1"), 2 + SIGNAL_NAMES.index("e2")


class ControllerOutputs:
    """The law side of an engine's loop: what the controller FMU answered, in CONTROLLER_OUTPUTS
    order, as `step_errors` and `signals` give a law's answer."""

    _signals = None

    def reset(self) -> None:
        pass

    def answer(self, out: list[float]) -> tuple[float, float, float, float]:
        """(tau1, tau2, e1, e2) of the controller's outputs `out`, whose signals `signals` gives."""
        self._signals = out[2:]
        return out[0], out[1], out[_E1], out[_E2]

    def signals(self):
        return LawSignals(self._signals)


def fmu_pair(fmi: int, source: str) -> tuple[Path, Path]:
    """(TwoLinkArm.fmu, ArmController.fmu) of FMI version `fmi`, built when missing or stale."""
    from fmu_src.build import BuildError, ensure_fmu

    try:
        return ensure_fmu(fmi), ensure_fmu(fmi, model="ArmController")
    except (BuildError, OSError) as exc:
        raise ScenarioError(source, "--fmu", f"building the FMI {fmi} FMUs failed: {exc}") from None


def _import(engine: str, module: str, source: str):
    """The engine's module, or a ScenarioError naming the extra that installs it."""
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError as exc:
        raise ScenarioError(source, "run.engine", f"{engine} needs the [engines] extra: pip install "
                            f"'twolink-robust-fuzzy[engines]' ({type(exc).__name__}: {exc})") from None


def _libcosim(ssp: Path, scenario):
    _import("libcosim", "libcosimpy", scenario.source)
    from controller.cosim.libcosim_engine import LibcosimLoop

    return LibcosimLoop(ssp, scenario.plant.measures())


def _ecos(ssp: Path, scenario):
    _import("ecos", "ecospy", scenario.source)
    from controller.cosim.ecos_engine import EcosLoop
    from controller.cosim.ssp import parameter_set_name

    return EcosLoop(ssp, scenario.run.period, parameter_set_name(scenario), scenario.plant.measures())


# run.engine -> the loop of that engine over an exported SSP (its run keys: scenario.ENGINES)
LOOPS = {"libcosim": _libcosim, "ecos": _ecos}
