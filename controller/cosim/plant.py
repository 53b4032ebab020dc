"""A narrow wrapper around the plant FMU (docs/fmu.md), on FMPy's FMU2Slave / FMU3Slave.

The master needs only: set the parameters once, then per communication step set the two
torques, do the step, read the outputs. Any Co-Simulation FMU with the contract's variable
names fits. The value references and the ctypes buffers are made once, and each step is one
set call, one doStep and one get call on the FMU's C functions, because FMPy's convenience
methods build new ctypes arrays on every call (docs/dependencies.md; the cost per step is
measured by benchmarks/bench_fmu.py). A status above Warning raises FMPy's `FMICallException`,
as FMPy itself does, with the FMU's last log message kept in `FmuPlant.messages`.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException

INPUTS: tuple[str, ...] = ("tau1", "tau2")
OUTPUTS: tuple[str, ...] = (
    "q1", "q2", "dq1", "dq2", "ddq1", "ddq2", "tau_f1", "tau_f2", "tau_d1", "tau_d2",
)
# What the controller is fed of a plant that measures (docs/fmu.md#the-measurement): read after OUTPUTS, at
# MEASURED_AT, only by a plant made with measured=True; the logs and the error figures take the true q, dq.
MEASURED_OUTPUTS: tuple[str, ...] = ("q1_measured", "q2_measured", "dq1_measured", "dq2_measured")
MEASURED_AT = len(OUTPUTS)
_WARNING = 1
_UNZIP_PREFIX = "twolinkarm-plant-"  # + pid + "-": the process that unzipped the FMU there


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


# What an FMU holds that running it does not need: its C sources, documentation and the
# references of docs/fmu.md (most of our plant's bytes; 0.8 ms to unzip the rest, 6 ms all).
_NOT_RUN = ("sources/", "documentation/", "extra/")


def _unzip(path: Path) -> str:
    """FMPy's extract of what the FMU needs to run, into a temporary folder named after this
    process. close() removes it; a process killed hard (SIGKILL, a Dask worker lost) cannot,
    so the folders of processes that no longer exist are removed here first."""
    for folder in Path(tempfile.gettempdir()).glob(f"{_UNZIP_PREFIX}*-*"):
        pid = folder.name[len(_UNZIP_PREFIX):].split("-")[0]
        if pid.isdigit() and not _alive(int(pid)):
            shutil.rmtree(folder, ignore_errors=True)
    return extract(str(path), unzipdir=tempfile.mkdtemp(prefix=f"{_UNZIP_PREFIX}{os.getpid()}-"),
                   include=lambda name: not name.startswith(_NOT_RUN))


def _model_description(path: Path):
    # Not checked against the FMI schema here: loading it costs 26 ms of a process's first read
    # (5 ms later ones, 1.5 ms unchecked); `fmpy validate` checks our FMUs (tests/fmu,
    # check-compatibility), and a run looks up every variable it uses by name.
    try:
        return read_model_description(str(path), validate=False)
    except Exception as exc:  # a zip that is not an FMU, a broken XML, ...
        raise PlantError("fmu", f"{path} is not a readable FMU ({exc})") from None


@dataclass(frozen=True)
class UnzippedFmu:
    """An FMU read and unzipped once for many plants of one process (a sweep's worker): a
    plant made with it skips FMPy's reading of the model description and its extraction into
    a folder of its own (a few ms a run), and leaves the folder to :meth:`remove`. FMPy still
    loads the library and instantiates the FMU for each plant, so every run starts afresh."""

    path: Path
    sha256: str
    model_description: Any
    directory: str

    @classmethod
    def of(cls, path: str | Path, digest: str | None = None) -> UnzippedFmu:
        """``path`` unzipped; ``digest``: its SHA-256 when already known."""
        path = Path(path)
        md = _model_description(path)
        return cls(path, digest or sha256(path), md, _unzip(path))

    def remove(self) -> None:
        shutil.rmtree(self.directory, ignore_errors=True)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's process
        return True
    return True


def _holding_the_gil(function):
    """The same C function, called without releasing the GIL (ctypes.PYFUNCTYPE).

    ctypes releases and retakes the GIL around every call of a CDLL function, FMPy's kind: at
    three short calls per step that is a measurable part of a run (benchmarks/bench_scenario.py,
    bare FMU loop), and beside an event loop (a Dask worker) every release lets the loop cut in
    while the run waits for the GIL back. The calls do not block, so holding the GIL is what a
    C extension would do; the FMU's logger callback still works (a ctypes callback re-enters
    the thread that holds the GIL)."""
    prototype = ctypes.PYFUNCTYPE(function.restype, *function.argtypes)
    return prototype(ctypes.cast(function, ctypes.c_void_p).value)


class _Fmi2:
    """FMI 2.0 Co-Simulation: how to start an instance and the C functions of a step."""

    step_functions = ("fmi2SetReal", "fmi2DoStep", "fmi2GetReal")
    counts_values = False  # fmi2SetReal(c, vr, nvr, value): no value count after the array

    @staticmethod
    def slave(args: dict):
        from fmpy.fmi2 import FMU2Slave

        return FMU2Slave(**args)

    @staticmethod
    def instantiate(fmu, log):
        """Instantiate with `log` as the logger; returns what must stay alive with the instance."""
        from fmpy import calloc, free
        from fmpy.fmi2 import (fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                               fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)

        # Our own Python logger, without FMPy's native proxy (fmpy.logging.addLoggerProxy): the
        # proxy formats the variadic arguments but keeps ONE logger for the whole process, so it
        # would send every FMU's messages to the last plant made, and to a freed callback once
        # that plant is gone (a crash, tests/cosim/test_cosim_plant_logging.py). ctypes cannot
        # read the variadic arguments: the message is the format as the FMU passed it.
        callbacks = fmi2CallbackFunctions()
        callbacks.logger = fmi2CallbackLoggerTYPE(lambda env, instance, status, category, message:
                                                  log(status, category, message))
        callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        fmu.instantiate(callbacks=callbacks, loggingOn=False)
        return callbacks

    @staticmethod
    def initialise(fmu, reals: tuple[list, list], integers: tuple[list, list], stop_time: float) -> None:
        """Set the parameters, (value references, values) of the Real and the Integer ones, and initialise."""
        if reals[0]:
            fmu.setReal(*reals)
        if integers[0]:
            fmu.setInteger(*integers)
        fmu.setupExperiment(startTime=0.0, stopTime=stop_time)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()

    @staticmethod
    def do_step_tail() -> tuple:
        """doStep's arguments after (instance, t, h): noSetFMUStatePriorToCurrentPoint."""
        return (1,)


class _Fmi3:
    """FMI 3.0 Co-Simulation: the same, with value counts and doStep's four output flags."""

    step_functions = ("fmi3SetFloat64", "fmi3DoStep", "fmi3GetFloat64")
    counts_values = True  # fmi3SetFloat64(c, vr, nvr, value, nValues)

    @staticmethod
    def slave(args: dict):
        from fmpy.fmi3 import FMU3Slave

        return FMU3Slave(**args)

    @staticmethod
    def instantiate(fmu, log):
        fmu.instantiate(loggingOn=False,
                        logMessage=lambda env, status, category, message: log(status, category, message))

    @staticmethod
    def initialise(fmu, reals: tuple[list, list], integers: tuple[list, list], stop_time: float) -> None:
        if reals[0]:
            fmu.setFloat64(*reals)
        if integers[0]:
            fmu.setInt32(*integers)
        fmu.enterInitializationMode(startTime=0.0, stopTime=stop_time)
        fmu.exitInitializationMode()

    @staticmethod
    def do_step_tail() -> tuple:
        """noSetFMUStatePriorToCurrentPoint, then where doStep writes eventHandlingNeeded,
        terminateSimulation, earlyReturn and lastSuccessfulTime (byref keeps them alive)."""
        from fmpy.fmi3 import fmi3Boolean, fmi3Float64

        return (True, *(ctypes.byref(v) for v in (fmi3Boolean(), fmi3Boolean(), fmi3Boolean(), fmi3Float64())))


_FMI = {2: _Fmi2, 3: _Fmi3}


class FmuPlant:
    """One instance of the plant FMU for one run, from t = 0.

    `parameters` are set before initialisation (names of docs/fmu.md). `fmi` (2 or 3)
    checks that the file is of that version. `measured`: the outputs read are OUTPUTS and then
    MEASURED_OUTPUTS (else OUTPUTS alone, which is all a plant that measures nothing needs).
    Use as a context manager, or call `close()`.
    """

    def __init__(self, fmu_path: str | Path, parameters: dict[str, float], stop_time: float, fmi: int | None = None,
                 unzipped: UnzippedFmu | None = None, measured: bool = False):
        self.path = Path(fmu_path)
        self.messages: list[str] = []
        self._unzip_dir = None
        self._fmu = None
        self._instantiated = False
        md = unzipped.model_description if unzipped is not None else _model_description(self.path)
        self.fmi_version = int(md.fmiVersion.split(".")[0])
        if fmi is not None and fmi != self.fmi_version:
            raise PlantError("fmi", f"{self.path} is an FMI {md.fmiVersion} FMU, not FMI {fmi}")
        if md.coSimulation is None:
            raise PlantError("fmu", f"{self.path} has no Co-Simulation interface")
        refs = {v.name: v.valueReference for v in md.modelVariables}
        integers = {v.name for v in md.modelVariables if v.type in ("Integer", "Int32")}
        outputs = OUTPUTS + (MEASURED_OUTPUTS if measured else ())
        for name in INPUTS + outputs:
            if name not in refs:
                raise PlantError("fmu", f"{self.path} has no variable {name!r} (docs/fmu.md)")
        for name in parameters:
            if name not in refs:
                raise PlantError(f"plant.{name}", f"the FMU has no parameter {name!r}")
        reals = {n: v for n, v in parameters.items() if n not in integers}
        ints = {n: int(v) for n, v in parameters.items() if n in integers}

        n_in, n_out = len(INPUTS), len(outputs)
        self._in = (ctypes.c_double * n_in)()
        self._out = (ctypes.c_double * n_out)()
        vr_in = (ctypes.c_uint32 * n_in)(*[refs[n] for n in INPUTS])
        vr_out = (ctypes.c_uint32 * n_out)(*[refs[n] for n in outputs])
        if unzipped is None:  # this plant's own folder, removed by close()
            self._unzip_dir = _unzip(self.path)
        args = dict(guid=md.guid, unzipDirectory=unzipped.directory if unzipped else self._unzip_dir,
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName="arm")
        version = _FMI[self.fmi_version]
        try:
            self._fmu = version.slave(args)
            self._callbacks = version.instantiate(self._fmu, self._log)
            self._instantiated = True
            version.initialise(self._fmu, ([refs[n] for n in reals], list(reals.values())),
                               ([refs[n] for n in ints], list(ints.values())), stop_time)
            c = self._c = self._fmu.component
            self._names = version.step_functions
            self._functions = tuple(_holding_the_gil(self._fmu._functions[n]) for n in self._names)
            counted = version.counts_values
            self._refs = (vr_in, vr_out)
            self._set_args = (c, vr_in, n_in, self._in) + ((n_in,) if counted else ())
            self._get_args = (c, vr_out, n_out, self._out) + ((n_out,) if counted else ())
            self._do_tail = version.do_step_tail()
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

    def _log(self, status: int, category: bytes | None, message: bytes | None) -> None:
        text = (message or b"").decode("utf-8", "replace")
        if self.fmi_version == 2:  # a printf format: our FMU passes it formatted, '%' doubled
            text = text.replace("%%", "%")
        self.messages.append(text)
        del self.messages[:-50]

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
        """The outputs (OUTPUTS order, then MEASURED_OUTPUTS if measured) at the current communication point."""
        status = self._functions[2](*self._get_args)
        if status > _WARNING:
            raise self._failure(self._names[2], status)
        return self._out[:]

    def compiled_interface(self) -> tuple:
        """What a compiled loop needs to step this instance itself (controller.cosim.compiled):
        (FMI version, the instance's address, the addresses of the set, doStep and get functions
        in FMPy's loaded library, the inputs' and the outputs' value references)."""
        import numpy as np

        functions = np.array([ctypes.cast(self._fmu._functions[n], ctypes.c_void_p).value for n in self._names],
                             dtype=np.int64)
        vr_in, vr_out = (np.array(list(refs), dtype=np.uint32) for refs in self._refs)
        return self.fmi_version, ctypes.cast(self._c, ctypes.c_void_p).value, functions, vr_in, vr_out

    def failure(self, which: int, status: int) -> FMICallException:
        """The exception a step would have raised for `status` from the set (0), doStep (1) or
        get (2) call, with the FMU's last log message as `fmu_message`."""
        return self._failure(self._names[which], status)

    def stepper(self):
        """A function step(t, h, tau1, tau2) -> outputs at t + h (as read_outputs).

        It holds (tau1, tau2) over [t, t + h]: one set call, one doStep, one get call, with
        everything bound locally for the master's hot loop.
        """
        vin, out, c, fail = self._in, self._out, self._c, self._failure
        (f_set, f_do, f_get), (set_name, do_name, get_name) = self._functions, self._names
        set_args, get_args, do_tail = self._set_args, self._get_args, self._do_tail

        def step(t: float, h: float, tau1: float, tau2: float) -> list[float]:
            vin[0] = tau1
            vin[1] = tau2
            s = f_set(*set_args)
            if s > _WARNING:
                raise fail(set_name, s)
            s = f_do(c, t, h, *do_tail)
            if s > _WARNING:
                raise fail(do_name, s)
            s = f_get(*get_args)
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
