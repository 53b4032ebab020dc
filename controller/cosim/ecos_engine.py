"""A scenario run in ecos (ecospy): its exported SSP, stepped by ecos, seen by the master's loop
as a law and a plant.

ecos steps every FMU and then exchanges values (Jacobi) on a clock that sums its steps
(t_{k+1} = t_k + h), so the loop's rows are those of our master with ``run.exchange = "jacobi"``
and ``run.clock = "summed"`` (docs/ssp.md). After each of its steps ecos sets the new inputs and
reads every output again, so the controller FMU's outputs it holds are already the response to
the plant's outputs at t_k: row k holds those outputs (torque and signals), the plant's outputs
at t_k and its friction and disturbance at t_k. The plant's step does ecos's step. ecos runs FMI
2 and FMI 3 FMUs; it applies an SSD parameter set only when named, and the SSP names the one set
of both components after the scenario (controller.cosim.ssp.parameter_set_name).
"""

from __future__ import annotations

import ctypes
import os
from contextlib import contextmanager
from pathlib import Path

from fmpy.fmi1 import FMICallException

from controller.cosim.engines import CONTROLLER_OUTPUTS, ControllerOutputs
from controller.cosim.plant import MEASURED_OUTPUTS, OUTPUTS


@contextmanager
def _stdout_to_devnull():
    """ecos's FMI loader (fmi4c) prints to the C stdout while it loads and instantiates FMUs
    ("Loading FMI version 3...", and a harmless complaint about fmi3GetVersion: docs/ssp.md);
    run-scenario's stdout is for its own summary line."""
    libc = ctypes.CDLL(None)
    libc.fflush(None)
    saved = os.dup(1)
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 1)
        yield
    finally:
        libc.fflush(None)
        os.dup2(saved, 1)
        os.close(saved)
        os.close(devnull)


class EcosLoop(ControllerOutputs):
    """ecos's execution of one SSP, as the (law, step_plant) pair `simulate` drives."""

    def __init__(self, ssp_path: Path, period: float, parameter_set: str, measured: bool = False):
        from ecospy import EcosLib, EcosSimulation

        EcosLib.set_log_level("warn")
        with _stdout_to_devnull():
            self._sim = EcosSimulation(step_size=period, ssp_path=str(ssp_path))
            if not self._sim.init(0.0, parameter_set):
                raise RuntimeError(f"ecos could not initialise {ssp_path}: {EcosLib.get_last_error()}")
        get = self._sim.get_real
        # the plant's outputs as FmuPlant reads them: the measured ones too where the plant measures
        self._plant = [(get, f"arm::{n}") for n in OUTPUTS + (MEASURED_OUTPUTS if measured else ())]
        self._controller = [f"controller::{n}" for n in CONTROLLER_OUTPUTS]

    # --- the law: the controller FMU's outputs ecos holds, the response to y_k ---------------

    def step_errors(self, t, q1, q2, dq1, dq2):
        get = self._sim.get_real
        return self.answer([get(n) for n in self._controller])

    # --- the plant: one ecos step of every FMU, and the plant's outputs it reached ---------

    def step_plant(self, t, h, tau1, tau2):
        try:
            self._sim.step(1)
            return [get(n) for get, n in self._plant]
        except Exception as exc:  # ecospy reports a failed call as a bare Exception
            error = FMICallException("ecos step", 3)
            error.fmu_message = str(exc)
            raise error from None
