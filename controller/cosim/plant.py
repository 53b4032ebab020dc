"""A narrow wrapper around the plant FMU (contracts.md §1), on FMPy's FMU2Slave / FMU3Slave.

The master needs only: set the parameters once, then per communication step set the two
torques, do the step, read the outputs. Any Co-Simulation FMU with the contract's variable
names fits. The value references and the ctypes buffers are made once, and each step is one
set call, one doStep and one get call on the FMU's C functions (shared/pitfalls.md: FMPy's
convenience methods build new ctypes arrays on every call). A status above Warning raises
FMPy's `FMICallException`, as FMPy itself does, with the FMU's last log message kept in
`FmuPlant.messages`.
"""

from __future__ import annotations

import ctypes
import hashlib
import shutil
from pathlib import Path

from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException

INPUTS: tuple[str, ...] = ("tau1", "tau2")
OUTPUTS: tuple[str, ...] = (
    "q1", "q2", "dq1", "dq2", "ddq1", "ddq2", "tau_f1", "tau_f2", "tau_d1", "tau_d2",
)
_WARNING = 1


class PlantError(Exception):
    """The FMU does not fit the contract, or refused its parameters: (key, problem)."""

    def __init__(self, key: str, problem: str):
        self.key = key
        self.problem = problem
        super().__init__(f"{key}: {problem}")


def sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def _holding_the_gil(function):
    """The same C function, called without releasing the GIL (ctypes.PYFUNCTYPE).

    ctypes releases and retakes the GIL around every call of a CDLL function, FMPy's kind. At
    three calls per step of a few microseconds each, that cost ~5 % of a Fig. 11 run here
    (the bare FMU loop of benchmarks/bench_scenario.py went from 2.95 to 2.64 us per step); in
    a thread beside an event loop (a Dask worker) every release also lets the loop cut in, and
    the run waits for the GIL back. The calls are short and do not block, so holding the GIL
    is what a C extension would do; the FMU's logger callback still works (ctypes callbacks
    re-enter a thread that holds the GIL)."""
    prototype = ctypes.PYFUNCTYPE(function.restype, *function.argtypes)
    return prototype(ctypes.cast(function, ctypes.c_void_p).value)


class FmuPlant:
    """One instance of the plant FMU for one run, from t = 0.

    `parameters` are set before initialisation (names of contracts.md §1). `fmi` (2 or 3)
    checks that the file is of that version. Use as a context manager, or call `close()`.
    """

    def __init__(self, fmu_path: str | Path, parameters: dict[str, float], stop_time: float, fmi: int | None = None):
        self.path = Path(fmu_path)
        self.messages: list[str] = []
        self._unzip_dir = None
        self._fmu = None
        self._instantiated = False
        try:
            md = read_model_description(str(self.path))
        except Exception as exc:  # a zip that is not an FMU, a broken XML, ...
            raise PlantError("fmu", f"{self.path} is not a readable FMU ({exc})") from None
        self.fmi_version = int(md.fmiVersion.split(".")[0])
        if fmi is not None and fmi != self.fmi_version:
            raise PlantError("fmi", f"{self.path} is an FMI {md.fmiVersion} FMU, not FMI {fmi}")
        if md.coSimulation is None:
            raise PlantError("fmu", f"{self.path} has no Co-Simulation interface")
        refs = {v.name: v.valueReference for v in md.modelVariables}
        for name in INPUTS + OUTPUTS:
            if name not in refs:
                raise PlantError("fmu", f"{self.path} has no variable {name!r} (contracts.md §1)")
        for name in parameters:
            if name not in refs:
                raise PlantError(f"plant.{name}", f"the FMU has no parameter {name!r}")

        n_in, n_out = len(INPUTS), len(OUTPUTS)
        self._vr_in = (ctypes.c_uint32 * n_in)(*[refs[n] for n in INPUTS])
        self._vr_out = (ctypes.c_uint32 * n_out)(*[refs[n] for n in OUTPUTS])
        self._in = (ctypes.c_double * n_in)()
        self._out = (ctypes.c_double * n_out)()
        self._unzip_dir = extract(str(self.path))
        args = dict(guid=md.guid, unzipDirectory=self._unzip_dir,
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName="arm")
        try:
            if self.fmi_version == 2:
                self._open_fmi2(args, refs, parameters, stop_time)
            else:
                self._open_fmi3(args, refs, parameters, stop_time)
            self.read_outputs()
        except FMICallException as exc:
            self.close()
            raise PlantError("plant", f"the FMU refused its set-up ({exc}; {self.last_message})") from None
        except Exception as exc:  # e.g. FMPy's "Failed to instantiate model"
            self.close()
            raise PlantError("fmu", f"{self.path} could not be started ({exc}; {self.last_message})") from None
        except BaseException:
            self.close()
            raise

    # --- set-up, per FMI version -----------------------------------------------------------

    def _log(self, status: int, category: bytes | None, message: bytes | None) -> None:
        text = (message or b"").decode("utf-8", "replace")
        if self.fmi_version == 2:  # a printf format: our FMU passes it formatted, '%' doubled
            text = text.replace("%%", "%")
        self.messages.append(text)
        del self.messages[:-50]

    def _open_fmi2(self, args, refs, parameters, stop_time):
        from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                               fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)
        from fmpy import calloc, free

        # Our own Python logger, without FMPy's native proxy (fmpy.logging.addLoggerProxy): the
        # proxy formats the variadic arguments but keeps ONE logger for the whole process, so it
        # would send every FMU's messages to the last plant made, and to a freed callback once
        # that plant is gone (a crash, tests/cosim/test_cosim_plant_logging.py). ctypes cannot
        # read the variadic arguments: the message is the format as the FMU passed it.
        self._callbacks = fmi2CallbackFunctions()
        self._callbacks.logger = fmi2CallbackLoggerTYPE(
            lambda env, instance, status, category, message: self._log(status, category, message))
        self._callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self._callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)

        fmu = self._fmu = FMU2Slave(**args)
        fmu.instantiate(callbacks=self._callbacks, loggingOn=False)
        self._instantiated = True
        if parameters:
            fmu.setReal([refs[n] for n in parameters], list(parameters.values()))
        fmu.setupExperiment(startTime=0.0, stopTime=stop_time)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        comp = fmu.component
        f_set, f_do, f_get = (_holding_the_gil(fmu._functions[n])
                              for n in ("fmi2SetReal", "fmi2DoStep", "fmi2GetReal"))
        vr_in, vin, n_in = self._vr_in, self._in, len(self._in)
        vr_out, out, n_out = self._vr_out, self._out, len(self._out)
        self._set = lambda: f_set(comp, vr_in, n_in, vin)
        self._do = lambda t, h: f_do(comp, t, h, 1)
        self._get = lambda: f_get(comp, vr_out, n_out, out)
        self._names = ("fmi2SetReal", "fmi2DoStep", "fmi2GetReal")
        self._raw = (f_set, f_do, f_get, comp, None)

    def _open_fmi3(self, args, refs, parameters, stop_time):
        from fmpy.fmi3 import FMU3Slave, fmi3Boolean, fmi3Float64

        fmu = self._fmu = FMU3Slave(**args)
        fmu.instantiate(loggingOn=False,
                        logMessage=lambda env, status, category, message: self._log(status, category, message))
        self._instantiated = True
        if parameters:
            fmu.setFloat64([refs[n] for n in parameters], list(parameters.values()))
        fmu.enterInitializationMode(startTime=0.0, stopTime=stop_time)
        fmu.exitInitializationMode()
        inst = fmu.component
        f_set, f_do, f_get = (_holding_the_gil(fmu._functions[n])
                              for n in ("fmi3SetFloat64", "fmi3DoStep", "fmi3GetFloat64"))
        event, terminate, early = fmi3Boolean(), fmi3Boolean(), fmi3Boolean()
        last = fmi3Float64()
        flags = (ctypes.byref(event), ctypes.byref(terminate), ctypes.byref(early), ctypes.byref(last))
        vr_in, vin, n_in = self._vr_in, self._in, len(self._in)
        vr_out, out, n_out = self._vr_out, self._out, len(self._out)
        self._set = lambda: f_set(inst, vr_in, n_in, vin, n_in)
        self._do = lambda t, h: f_do(inst, t, h, True, *flags)
        self._get = lambda: f_get(inst, vr_out, n_out, out, n_out)
        self._names = ("fmi3SetFloat64", "fmi3DoStep", "fmi3GetFloat64")
        self._raw = (f_set, f_do, f_get, inst, flags)

    # --- stepping --------------------------------------------------------------------------

    @property
    def last_message(self) -> str:
        return self.messages[-1] if self.messages else "the FMU logged no message"

    def _failure(self, function: str, status: int) -> FMICallException:
        """FMPy's exception for a failed call, with the FMU's last log message as `fmu_message`."""
        exc = FMICallException(function, status)
        exc.fmu_message = self.last_message
        return exc

    def read_outputs(self) -> list[float]:
        """The outputs (OUTPUTS order) at the current communication point."""
        status = self._get()
        if status > _WARNING:
            raise self._failure(self._names[2], status)
        return self._out[:]

    def stepper(self):
        """A function step(t, h, tau1, tau2) -> outputs at t + h (OUTPUTS order).

        It holds (tau1, tau2) over [t, t + h]: one set call, one doStep, one get call, with
        everything bound locally for the master's hot loop.
        """
        vin, out, vr_in, vr_out = self._in, self._out, self._vr_in, self._vr_out
        n_in, n_out = len(vin), len(out)
        f_set, f_do, f_get, c, flags = self._raw
        set_name, do_name, get_name = self._names
        fail = self._failure

        if flags is None:  # FMI 2: fmi2SetReal(c, vr, nvr, value), fmi2DoStep(c, t, h, noSetPrior)
            def step(t: float, h: float, tau1: float, tau2: float) -> list[float]:
                vin[0] = tau1
                vin[1] = tau2
                s = f_set(c, vr_in, n_in, vin)
                if s > _WARNING:
                    raise fail(set_name, s)
                s = f_do(c, t, h, 1)
                if s > _WARNING:
                    raise fail(do_name, s)
                s = f_get(c, vr_out, n_out, out)
                if s > _WARNING:
                    raise fail(get_name, s)
                return out[:]
        else:  # FMI 3: value counts after the arrays, and doStep's four output flags
            event, terminate, early, last = flags

            def step(t: float, h: float, tau1: float, tau2: float) -> list[float]:
                vin[0] = tau1
                vin[1] = tau2
                s = f_set(c, vr_in, n_in, vin, n_in)
                if s > _WARNING:
                    raise fail(set_name, s)
                s = f_do(c, t, h, True, event, terminate, early, last)
                if s > _WARNING:
                    raise fail(do_name, s)
                s = f_get(c, vr_out, n_out, out, n_out)
                if s > _WARNING:
                    raise fail(get_name, s)
                return out[:]

        return step

    # --- end -------------------------------------------------------------------------------

    def close(self) -> None:
        fmu, self._fmu = self._fmu, None
        if fmu is not None:
            if self._instantiated:
                try:
                    fmu.terminate()
                except Exception:  # after an error the FMU may refuse to terminate; free anyway
                    pass
                try:
                    fmu.freeInstance()
                except Exception:
                    pass
            else:
                try:
                    fmu.freeLibrary()
                except Exception:
                    pass
        if self._unzip_dir is not None:
            shutil.rmtree(self._unzip_dir, ignore_errors=True)
            self._unzip_dir = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
