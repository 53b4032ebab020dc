"""A plain co-simulation loop of the two FMUs through FMPy, as any importer would write it:
each step, set the controller's inputs from the plant's outputs, read the controller's outputs,
set the plant's torque, step the plant, step the controller."""

from __future__ import annotations

import math
import shutil

from fmpy import extract, instantiate_fmu, read_model_description

PLANT_OUT = ("q1", "q2", "dq1", "dq2", "tau_f1", "tau_f2", "tau_d1", "tau_d2")
CONTROLLER_OUT = ("tau1", "tau2", "qd1", "qd2", "e1", "e2", "alpha", "beta", "lambda", "b1",
                  "omega_hat", "f_hat1", "f_hat2", "d_hat1", "d_hat2")


class Fmu:
    """One instantiated and initialised FMU with its parameters set (reals and strings)."""

    def __init__(self, path, parameters: dict):
        self.md = read_model_description(str(path))
        self.version = int(self.md.fmiVersion[0])
        self.unzip = extract(str(path))
        self.fmu = instantiate_fmu(self.unzip, self.md, fmi_type="CoSimulation")
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.set_real = self.fmu.setReal if self.version == 2 else self.fmu.setFloat64
        self.get_real = self.fmu.getReal if self.version == 2 else self.fmu.getFloat64
        if self.version == 2:
            self.fmu.setupExperiment(startTime=0.0)
            self.fmu.enterInitializationMode()
        else:
            self.fmu.enterInitializationMode(startTime=0.0)
        reals = {k: float(v) for k, v in parameters.items() if not isinstance(v, str)}
        strings = {k: v for k, v in parameters.items() if isinstance(v, str)}
        if reals:
            self.set_real(self.refs(reals), list(reals.values()))
        if strings:
            self.fmu.setString(self.refs(strings), list(strings.values()))
        self.fmu.exitInitializationMode()

    def refs(self, names) -> list[int]:
        return [self.vr[n] for n in names]

    def do_step(self, t: float, h: float) -> None:
        self.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)

    def close(self) -> None:
        try:
            self.fmu.terminate()
            self.fmu.freeInstance()
        finally:
            shutil.rmtree(self.unzip, ignore_errors=True)


def closed_loop(plant_path, controller_path, plant_parameters: dict, controller_parameters: dict,
                period: float, steps: int, log_every: int = 1):
    """(logged rows as {CSV column: value}, max |e1|, max |e2| over every step)."""
    plant = Fmu(plant_path, plant_parameters)
    controller = Fmu(controller_path, controller_parameters)
    try:
        out_refs, in_refs = plant.refs(PLANT_OUT), controller.refs(PLANT_OUT[:4])
        law_refs, tau_refs = controller.refs(CONTROLLER_OUT), plant.refs(("tau1", "tau2"))
        rows, max_e1, max_e2 = [], 0.0, 0.0
        for k in range(steps):
            t = k * period
            y = plant.get_real(out_refs)
            controller.set_real(in_refs, y[:4])
            s = controller.get_real(law_refs)
            max_e1, max_e2 = max(max_e1, abs(s[4])), max(max_e2, abs(s[5]))
            if k % log_every == 0:
                rows.append({"t": t, **dict(zip(PLANT_OUT, y)), **dict(zip(CONTROLLER_OUT, s))})
            plant.set_real(tau_refs, s[:2])
            plant.do_step(t, period)
            controller.do_step(t, period)
        return rows, max_e1, max_e2
    finally:
        plant.close()
        controller.close()


def same(a: float, b: float) -> bool:
    return a == b or (math.isnan(a) and math.isnan(b))
