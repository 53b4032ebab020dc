"""Step the FMI 2.0 TwoLinkArm with libcosim (libcosimpy); run as a separate process by
test_fmu_libcosim.py, because libcosim can take the whole process down.

Usage: python libcosim_run.py FMU_PATH SPEC_JSON RESULT_JSON -> writes {"outputs": [[hex floats]...]}
(to a file: libcosim writes its own log lines to stdout).
SPEC_JSON: {"step_ns": int, "steps": int, "parameters": {vr: value}, "inputs": [[tau1, tau2], ...],
            "outputs": [vr, ...]}
"""

import json
import sys

from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
from libcosimpy.CosimManipulator import CosimManipulator
from libcosimpy.CosimObserver import CosimObserver
from libcosimpy.CosimSlave import CosimLocalSlave


def main(fmu_path, spec):
    log_output_level(CosimLogLevel.ERROR)
    execution = CosimExecution.from_step_size(step_size=spec["step_ns"])  # integer nanoseconds
    index = execution.add_local_slave(local_slave=CosimLocalSlave(fmu_path=fmu_path, instance_name="arm"))
    for vr, value in spec["parameters"].items():
        assert execution.real_initial_value(index, int(vr), float(value))
    override = CosimManipulator.create_override()
    execution.add_manipulator(manipulator=override)
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer=observer)
    rows = []
    for tau in spec["inputs"]:
        assert override.slave_real_values(index, [1, 2], tau)  # tau1, tau2, held over the next step
        assert execution.step()
        rows.append([float(x).hex() for x in observer.last_real_values(index, spec["outputs"])])
    return {"outputs": rows}


if __name__ == "__main__":
    with open(sys.argv[2]) as f:
        result = main(sys.argv[1], json.load(f))
    with open(sys.argv[3], "w") as f:
        json.dump(result, f)
