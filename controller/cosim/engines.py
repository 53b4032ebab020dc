"""The FMUs a closed loop runs with outside our master: the plant and the controller of one FMI
version, found or built in the same place as run-scenario's plant."""

from __future__ import annotations

from pathlib import Path

from controller.cosim.scenario import ScenarioError


def fmu_pair(fmi: int, source: str) -> tuple[Path, Path]:
    """(TwoLinkArm.fmu, ArmController.fmu) of FMI version `fmi`, built when missing or stale."""
    from fmu_src.build import BuildError, ensure_fmu
    from fmu_src.controller_build import build_controller_fmu, fmu_path

    try:
        plant = Path(ensure_fmu(fmi, build_dir=Path("build")))
        controller = fmu_path(fmi, Path("build"))
        if not controller.is_file() or controller.stat().st_mtime < plant.stat().st_mtime:
            build_controller_fmu(fmi, Path("build"))
    except (BuildError, OSError) as exc:
        raise ScenarioError(source, "--fmu", f"building the FMI {fmi} FMUs into build/ failed: {exc}") from None
    return plant, controller
