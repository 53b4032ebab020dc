"""The closed loop of a scenario as one Co-Simulation FMU: fmu-manipulation-toolbox's container
around the plant and the controller FMUs, every parameter bound as a start value, stepped in our
master's order (docs/ssp.md#the-closed-loop-as-one-fmu).

The container steps its FMUs one after the other in the order they were added, and hands each
one's outputs to the next before that one steps ("sequential"): the controller first, then the
plant, which is our master's Gauss-Seidel order. Its plant outputs at t_k are therefore our
master's row k bit for bit; the controller's outputs it reports at t_k are the response to
q(t_k - h), the measurement of the last internal step (one internal step late).

FMPy's own container (``fmpy.container_fmu``) was measured too and is not used: it steps every
FMU before it exchanges values (Jacobi: a period of delay) and reads the controller's torque
during initialisation, where our controller FMU reports NaN (docs/ssp.md).
"""

from __future__ import annotations

import logging
import re
import shutil
import tempfile
from pathlib import Path

from controller.cosim.ssp import PLANT, WIRES
from controller.written import write_file

PLANT_FILE, CONTROLLER_FILE = "TwoLinkArm.fmu", "ArmController.fmu"
# in stepping order: the law first, then the plant (our master's order)
MEMBERS = {"controller": CONTROLLER_FILE, PLANT: PLANT_FILE}
# the plant's inputs the loop leaves free: inputs of the container, 0 unless an importer sets them
FREE_INPUTS = ("d_ext1", "d_ext2")


def model_identifier(scenario) -> str:
    """The container's modelIdentifier (the name of its binary): the scenario's name as a C name."""
    name = re.sub(r"\W", "_", scenario.name)
    return name if not name[:1].isdigit() else f"_{name}"


def _start(value) -> str:
    if isinstance(value, int) and not isinstance(value, bool):  # an Integer parameter
        return str(value)
    return value if isinstance(value, str) else repr(float(value))


def build_container(scenario, plant_fmu: Path, controller_fmu: Path, folder: Path) -> Path:
    """Build the container in `folder` (a scratch folder it may fill) and return its path."""
    from fmu_manipulation_toolbox.container import FMUContainer

    from controller.controller_fmu import parameter_values

    shutil.copyfile(plant_fmu, folder / PLANT_FILE)
    shutil.copyfile(controller_fmu, folder / CONTROLLER_FILE)
    container = FMUContainer(model_identifier(scenario), folder, fmi_version=scenario.run.fmi)
    for member in MEMBERS.values():
        if container.get_fmu(member).is_me:  # the toolbox would integrate it with a solver of its own
            raise RuntimeError(f"fmu-manipulation-toolbox embeds {member} as Model Exchange, not Co-Simulation")
    file_of = {"controller": CONTROLLER_FILE, PLANT: PLANT_FILE}
    for a, b, c, d in WIRES:
        container.add_link(file_of[a], b, file_of[c], d)
    names = set()
    for member in MEMBERS.values():  # every output of both, under its own name (the CSV's)
        for port in container.get_fmu(member).ports.values():
            if port.causality == "output":
                if port.name in names:
                    raise RuntimeError(f"both FMUs have an output {port.name}")
                names.add(port.name)
                container.add_output(member, port.name, port.name)
    for name in FREE_INPUTS:
        container.add_input(name, PLANT_FILE, name)
    for name, value in scenario.plant.resolved().items():
        container.add_start_value(PLANT_FILE, name, _start(value))
    for name, value in parameter_values(scenario).items():
        container.add_start_value(CONTROLLER_FILE, name, _start(value))
    container.start_time, container.stop_time = 0.0, scenario.run.duration
    container.make_fmu("loop.fmu", step_size=scenario.run.period, sequential=True)
    return folder / "loop.fmu"


def export_container(scenario, out_dir: Path | str, plant_fmu: Path, controller_fmu: Path) -> Path:
    """Write ``out_dir/<scenario stem>.fmu`` (only over one that export-ssp wrote:
    controller.written); return its path."""
    toolbox_log = logging.getLogger("fmu_manipulation_toolbox")
    level = toolbox_log.level
    toolbox_log.setLevel(logging.ERROR)  # its INFO and "output not connected" lines are not ours
    try:
        with tempfile.TemporaryDirectory(prefix="twolink-container-") as scratch:
            built = build_container(scenario, plant_fmu, controller_fmu, Path(scratch))
            return write_file(Path(out_dir) / f"{scenario.name}.fmu",
                              lambda aside: shutil.copyfile(built, aside), "export-ssp", "--out")
    finally:
        toolbox_log.setLevel(level)
