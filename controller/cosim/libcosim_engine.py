"""A scenario run in libcosim (libcosimpy): its exported SSP, stepped by libcosim, seen by the
master's loop as a law and a plant.

libcosim steps every FMU and then exchanges values (Jacobi) on a clock of whole nanoseconds, so
the loop's rows are those of our master with ``run.exchange = "jacobi"`` and ``run.clock =
"nanoseconds"`` (docs/ssp.md): row k holds the plant's outputs at t_k, the controller FMU's
response to them (torque and signals) and the plant's friction and disturbance at t_k. The
controller's step does libcosim's step; the plant's step then hands over the outputs libcosim
reached. libcosim runs FMI 2 FMUs only (docs/dependencies.md).
"""

from __future__ import annotations

from pathlib import Path

from fmpy.fmi1 import FMICallException

from controller.cosim.engines import CONTROLLER_OUTPUTS, ControllerOutputs
from controller.cosim.plant import MEASURED_OUTPUTS, OUTPUTS


def _text(value) -> str:
    return value.decode() if isinstance(value, bytes) else str(value)


class LibcosimLoop(ControllerOutputs):
    """libcosim's execution of one SSP, as the (law, step_plant) pair `simulate` drives."""

    def __init__(self, ssp_path: Path, measured: bool = False):
        from libcosimpy.CosimExecution import CosimExecution
        from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
        from libcosimpy.CosimObserver import CosimObserver

        # FATAL: FMI Library reports the `time` variable's missing start (which FMI forbids an
        # independent variable to have) as an error, on stdout, for every FMU it reads
        log_output_level(CosimLogLevel.FATAL)
        self._execution = CosimExecution.from_ssp_file(str(ssp_path))
        index = {_text(info.name): info.index for info in self._execution.slave_infos()}
        self._plant, self._controller = index["arm"], index["controller"]
        plant_vr, controller_vr = (
            {_text(v.name): v.reference for v in self._execution.slave_variables(i)}
            for i in (self._plant, self._controller))
        # the plant's outputs as FmuPlant reads them: the measured ones too where the plant measures
        self._y_refs = [plant_vr[n] for n in OUTPUTS + (MEASURED_OUTPUTS if measured else ())]
        self._out_refs = [controller_vr[n] for n in CONTROLLER_OUTPUTS]
        self._observer = CosimObserver.create_last_value()
        self._execution.add_observer(observer=self._observer)
        self._failed = False

    # --- the law: one libcosim step of every FMU, and the controller's outputs of it -------

    def step_errors(self, t, q1, q2, dq1, dq2):
        if not self._execution.step():
            self._failed = True
        return self.answer(self._observer.last_real_values(self._controller, self._out_refs))

    # --- the plant: the outputs libcosim's step reached ------------------------------------

    def step_plant(self, t, h, tau1, tau2):
        if self._failed:
            exc = FMICallException("libcosim step", 3)
            exc.fmu_message = "libcosim reported a failed step (an FMU returned an error)"
            raise exc
        return self._observer.last_real_values(self._plant, self._y_refs)
