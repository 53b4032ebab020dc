"""Thin, version-neutral handles on one TwoLinkArm instance through FMPy's low-level API (tests only):
`Arm` for Co-Simulation, with the FMU's log messages collected, and `ModelExchangeArm`."""

from __future__ import annotations

import itertools
import tempfile
from ctypes import c_double

from fmpy import extract, read_model_description
from fmpy.fmi1 import calloc, free  # the libc allocators FMPy itself hands to FMUs
from fmpy.fmi2 import (FMU2Model, FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)
from fmpy.fmi3 import FMU3Model, FMU3Slave

_counter = itertools.count()
_extracted: dict[str, tuple] = {}


def _unpacked(path):
    """Extract each FMU once per process (into a temporary folder, removed when the process
    ends) and read its description."""
    key = str(path)
    if key not in _extracted:
        folder = tempfile.TemporaryDirectory(prefix="twolinkarm-unzip-")
        _extracted[key] = (extract(key, unzipdir=folder.name), read_model_description(key), folder)
    return _extracted[key][:2]


def _set(arm, values: dict) -> None:
    """Set Real (FMI 3 Float64) and Integer (FMI 3 Int32) variables of either handle, each with its own call."""
    reals = {n: float(x) for n, x in values.items() if n not in arm.integers}
    ints = {n: int(x) for n, x in values.items() if n in arm.integers}
    if reals:
        (arm.fmu.setReal if arm.version == 2 else arm.fmu.setFloat64)([arm.vr[n] for n in reals], list(reals.values()))
    if ints:
        (arm.fmu.setInteger if arm.version == 2 else arm.fmu.setInt32)([arm.vr[n] for n in ints], list(ints.values()))


class Arm:
    """One instance, instantiated and (unless ``initialize=False``) initialised with ``parameters``."""

    def __init__(self, path, version: int, start_time: float = 0.0, initialize: bool = True, **parameters):
        self.version = version
        unzipdir, md = _unpacked(path)
        self.model_description = md
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.integers = {v.name for v in md.modelVariables if v.type in ("Integer", "Int32")}
        self.messages: list[tuple[int, str]] = []
        self.time = start_time
        name = f"arm{next(_counter)}"
        if version == 2:
            self.fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir, modelIdentifier="TwoLinkArm", instanceName=name)
            self._callbacks = fmi2CallbackFunctions()
            self._callbacks.logger = fmi2CallbackLoggerTYPE(self._log2)
            self._callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
            self._callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
            self.fmu.instantiate(callbacks=self._callbacks)
        else:
            self.fmu = FMU3Slave(guid=md.guid, unzipDirectory=unzipdir, modelIdentifier="TwoLinkArm", instanceName=name)
            self.fmu.instantiate(logMessage=self._log3)
        if parameters:
            self.set(**parameters)
        if initialize:
            self.initialize()

    def _log2(self, env, instance_name, status, category, message):
        self.messages.append((status, message.decode()))

    def _log3(self, env, status, category, message):
        self.messages.append((status, message.decode()))

    def initialize(self):
        if self.version == 2:
            self.fmu.setupExperiment(startTime=self.time)
            self.fmu.enterInitializationMode()
        else:
            self.fmu.enterInitializationMode(startTime=self.time)
        self.fmu.exitInitializationMode()

    def set(self, **values):
        _set(self, values)

    def get(self, *names) -> list[float]:
        """The values of `names`, in their order (an Integer variable's as a float)."""
        if not self.integers.intersection(names):
            return list((self.fmu.getReal if self.version == 2 else self.fmu.getFloat64)([self.vr[n] for n in names]))
        get_int = self.fmu.getInteger if self.version == 2 else self.fmu.getInt32
        return [float(get_int([self.vr[n]])[0]) if n in self.integers else self.get(n)[0] for n in names]

    def step(self, h: float):
        self.fmu.doStep(self.time, h)
        self.time += h

    def save(self):
        return self.fmu.getFMUstate() if self.version == 2 else self.fmu.getFMUState()

    def restore(self, state, time):
        (self.fmu.setFMUstate if self.version == 2 else self.fmu.setFMUState)(state)
        self.time = time

    def free_state(self, state):
        (self.fmu.freeFMUstate if self.version == 2 else self.fmu.freeFMUState)(state)

    def close(self):
        # freeInstance also unloads the library: one shared object per instance is fine for tests
        self.fmu.freeInstance()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class ModelExchangeArm:
    """One Model Exchange instance through FMPy's low-level API, initialised and in Continuous-Time Mode."""

    def __init__(self, path, version, **parameters):
        unzipdir, md = _unpacked(path)
        self.version, self.vr = version, {v.name: v.valueReference for v in md.modelVariables}
        self.integers = {v.name for v in md.modelVariables if v.type in ("Integer", "Int32")}
        cls = FMU2Model if version == 2 else FMU3Model
        self.fmu = cls(guid=md.guid, unzipDirectory=unzipdir, modelIdentifier="TwoLinkArm",
                       instanceName=f"me{next(_counter)}")
        self.fmu.instantiate()
        if version == 2:
            self.fmu.setupExperiment(startTime=0.0)
        self.set(**parameters)
        if version == 2:
            self.fmu.enterInitializationMode()
        else:
            self.fmu.enterInitializationMode(startTime=0.0)
        self.initial_states = self.states()  # what initialisation will give
        self.fmu.exitInitializationMode()
        if version == 2:
            self.fmu.newDiscreteStates()
        else:
            self.fmu.updateDiscreteStates()
        self.fmu.enterContinuousTimeMode()

    def set(self, **values):
        _set(self, values)

    def get(self, *names):
        return list((self.fmu.getReal if self.version == 2 else self.fmu.getFloat64)([self.vr[n] for n in names]))

    def states(self):
        x = (c_double * 4)()
        self.fmu.getContinuousStates(x, 4)
        return list(x)

    def set_states(self, x):
        self.fmu.setContinuousStates((c_double * 4)(*x), 4)

    def derivatives(self):
        dx = (c_double * 4)()
        (self.fmu.getDerivatives if self.version == 2 else self.fmu.getContinuousStateDerivatives)(dx, 4)
        return list(dx)

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
