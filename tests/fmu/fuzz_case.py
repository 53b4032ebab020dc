"""One case of the FMI API fuzz test (test_fmu_api_fuzz.py), run in a child process of its own so that
a crash is a failing case: a seeded random sequence of calls, in any order and state, with hostile
values, on one FMU (TwoLinkArm or ArmController, FMI 2 or 3), through FMPy.

    python fuzz_case.py UNZIPPED_FMU SEED CALLS

prints one JSON line: calls made, OK steps, errors, and the violations of the properties:
  - no call succeeds (OK or Warning) in a state where the FMI state machine forbids it, in particular
    after an error (FMI 2.0 4.2.4; FMI 3.0 2.3: an fmi3Error enters Terminated);
  - after an OK doStep every output the model computes is finite;
  - a refused non-finite measurement of the controller is named in the log;
  - serialised bytes that were altered are never loaded.
The expected state is tracked here from the standard's transitions, not read from the FMU."""

from __future__ import annotations

import ctypes
import json
import math
import random
import sys

from fmpy import read_model_description
from fmpy.fmi1 import FMICallException, calloc, free
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE, fmi2CallbackFunctions,
                       fmi2CallbackLoggerTYPE)
from fmpy.fmi3 import FMU3Slave

INST, INIT, STEP, TERM, ERROR = 1, 2, 4, 8, 16
ANY = INST | INIT | STEP | TERM | ERROR
SETTABLE = INST | INIT | STEP
# Where each call may succeed: the FMI 2.0 CS table (4.2.4) and the FMI 3.0 CS state machine; getters
# also before initialisation (both FMUs document it, to read start values). 0: never (unsupported).
ALLOWED = {"set_input": SETTABLE, "set_parameter": INST | INIT, "set_string": INST | INIT, "do_step": STEP,
           "get_outputs": ANY, "get_unknown": 0, "setup": INST, "enter_init": INST, "exit_init": INIT,
           "terminate": STEP, "reset": ANY, "get_state": ANY, "set_state": ANY, "free_state": ANY,
           "serialize": ANY, "deserialize_altered": 0, "unsupported": 0, "null_arrays": 0, "real_status": STEP | TERM,
           "free_instance": ANY}
HOSTILE = (0.0, -0.0, 5e-324, 1e-300, -1.0, 1e6, 1e300, -1e300, sys.float_info.max, math.nan, math.inf, -math.inf)
STRINGS = ("robust", "adaptive", "fuzzy", "norm", "elementwise", "eq13", "eq21", "cosine", "quintic", "pid", "",
           "FUZZY", "x" * 40)


class Case:
    def __init__(self, unzipped: str, seed: int):
        self.unzipped = unzipped
        self.md = read_model_description(unzipped)
        self.version = int(self.md.fmiVersion[0])
        self.model = self.md.coSimulation.modelIdentifier
        self.controller = self.model == "ArmController"
        self.rng = random.Random(seed)
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.inputs = [v for v in self.md.modelVariables if v.causality == "input"]
        self.outputs = [v for v in self.md.modelVariables if v.causality == "output"]
        self.reals = [v for v in self.md.modelVariables if v.causality == "parameter" and v.type in ("Real", "Float64")]
        self.strings = [v for v in self.md.modelVariables if v.causality == "parameter" and v.type == "String"]
        self.messages: list[str] = []
        self.violations: list[str] = []
        self.calls = self.ok_steps = self.errors = 0
        self.saved: list[tuple] = []
        self.fmu = None
        self.new_instance()

    # --- the instance and what the standard says about it -------------------------------------

    def new_instance(self):
        cls = FMU2Slave if self.version == 2 else FMU3Slave
        self.fmu = cls(guid=self.md.guid,
                       unzipDirectory=self.unzipped, modelIdentifier=self.model, instanceName="fuzz")
        if self.version == 2:
            self.callbacks = fmi2CallbackFunctions()
            self.callbacks.logger = fmi2CallbackLoggerTYPE(lambda e, n, s, c, m: self.messages.append(m.decode()))
            self.callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
            self.callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
            self.fmu.instantiate(callbacks=self.callbacks)
        else:
            self.fmu.instantiate(logMessage=lambda e, s, c, m: self.messages.append(m.decode()))
        self.saved = []
        self.defaults()
        self.state = INST

    def defaults(self):
        """What reset and instantiation restore: the start values the fuzz tracks."""
        self.t = 0.0
        self.pending = {"law": "fuzzy", "period": 1e-4 if self.controller else None}
        self.law, self.period = "fuzzy", 1e-4

    def call(self, what: str, f, *args):
        """Call f, give its status (0 OK or Warning, else the error status), check the state table, track
        the state: any error enters the error state."""
        self.calls += 1
        try:
            result, status = f(*args), 0
        except FMICallException as e:
            result, status = None, e.status
        if status == 0 and not ALLOWED[what] & self.state:
            self.violations.append(f"call {self.calls}: {what} returned OK in state {self.state}")
        if status != 0:
            self.errors += 1
            self.state = ERROR
        return status, result

    def raw(self, what: str, name: str, *args):
        """A raw C call (NULL arrays and such, which FMPy's wrappers do not make)."""
        self.calls += 1
        status = getattr(self.fmu.dll, name)(self.fmu.component, *args)
        if status <= 1 and not ALLOWED[what] & self.state:
            self.violations.append(f"call {self.calls}: {what} ({name}) returned {status} in state {self.state}")
        if status > 1:
            self.errors += 1
            self.state = ERROR
        return status

    # --- values ---------------------------------------------------------------------------------

    def value(self, v):
        r = self.rng.random()
        if r < 0.6:
            return float(v.start) if v.start is not None else 0.0
        if r < 0.8:
            return (float(v.start) if v.start else 1.0) * self.rng.uniform(0.5, 2.0)
        return self.rng.choice(HOSTILE)

    def measurement(self):
        if self.rng.random() < 0.8:
            return self.rng.uniform(-3.0, 3.0) if self.controller else self.rng.uniform(-50.0, 50.0)
        return self.rng.choice(HOSTILE)

    def computed(self):
        """The outputs the model computes (the robust law has no gains nor estimates: NaN by design)."""
        if self.controller and self.law == "robust":
            return [v for v in self.outputs if v.name in ("tau1", "tau2", "qd1", "qd2", "e1", "e2")]
        return self.outputs

    # --- the calls ------------------------------------------------------------------------------

    def set_real(self, refs, values):
        return (self.fmu.setReal if self.version == 2 else self.fmu.setFloat64)(refs, values)

    def get_real(self, refs):
        return (self.fmu.getReal if self.version == 2 else self.fmu.getFloat64)(refs)

    def step(self, t, h):
        return self.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)

    def check_outputs(self, after: str):
        out = self.computed()
        status, values = self.call("get_outputs", self.get_real, [v.valueReference for v in out])
        if status != 0:
            self.violations.append(f"call {self.calls}: outputs refused after {after}: {self.messages[-1:]}")
            return
        bad = [(v.name, x) for v, x in zip(out, values) if not math.isfinite(x)]
        if bad:
            self.violations.append(f"call {self.calls}: {after} returned OK with non-finite outputs {bad}")

    def one(self):
        usual = {INST: ("enter_init", "setup" if self.version == 2 else "set_parameter"),
                 INIT: ("exit_init", "set_string" if self.controller else "set_parameter"),
                 STEP: ("do_step", "set_input"), TERM: ("reset", "get_outputs"), ERROR: ("set_state", "reset")}
        what = self.rng.choice(usual[self.state]) if self.rng.random() < 0.75 else self.rng.choice(list(ALLOWED))
        getattr(self, "do_" + what)()

    def do_set_input(self):
        v, x, before = self.rng.choice(self.inputs), self.measurement(), self.state
        status, _ = self.call("set_input", self.set_real, [v.valueReference], [x])
        if self.controller and before & SETTABLE and not math.isfinite(x):
            if status == 0:
                self.violations.append(f"call {self.calls}: measurement {v.name} = {x} accepted")
            elif not any(f"input {v.name} = " in m for m in self.messages[-1:]):
                self.violations.append(f"call {self.calls}: {v.name} = {x} refused without naming it")

    def do_set_parameter(self):
        v = self.rng.choice(self.reals)
        x = self.value(v)
        status, _ = self.call("set_parameter", self.set_real, [v.valueReference], [x])
        if status == 0 and v.name == "run.period":
            self.pending["period"] = x

    def do_set_string(self):
        if not self.strings:
            return self.do_unsupported()
        v, s = self.rng.choice(self.strings), self.rng.choice(STRINGS)
        status, _ = self.call("set_string", self.fmu.setString, [v.valueReference], [s])
        if status == 0 and v.name == "controller.law":
            self.pending["law"] = s

    def do_do_step(self):
        if self.rng.random() < 0.75:
            h = self.period if self.controller else self.rng.choice((1e-3, 1e-4, 2e-3))
        else:
            h = self.rng.choice((0.0, -1e-4, math.nan, math.inf, -math.inf, 1e300, 1e20, 2e-4, 1e-300, 5e-324))
        t = self.t if self.rng.random() < 0.9 else self.rng.choice((self.t + 1.0, math.nan, -1.0))
        status, _ = self.call("do_step", self.step, t, h)
        if status == 0:
            self.ok_steps += 1
            self.t += h
            self.check_outputs("doStep")

    def do_get_outputs(self):
        out = self.computed()
        status, values = self.call("get_outputs", self.get_real, [v.valueReference for v in out])
        if status == 0 and self.state == STEP and self.controller:
            bad = [(v.name, x) for v, x in zip(out, values) if not math.isfinite(x)]
            if bad:
                self.violations.append(f"call {self.calls}: getReal returned OK with non-finite outputs {bad}")

    def do_get_unknown(self):
        self.call("get_unknown", self.get_real, [999999])

    def do_setup(self):
        if self.version == 2:
            self.call("setup", self.fmu.setupExperiment, None, 0.0)
        else:
            self.do_enter_init()

    def do_enter_init(self):
        if self.version == 2:
            status, _ = self.call("enter_init", self.fmu.enterInitializationMode)
        else:
            status, _ = self.call("enter_init", self.fmu.enterInitializationMode, None, 0.0)
        if status == 0:
            self.state = INIT

    def do_exit_init(self):
        status, _ = self.call("exit_init", self.fmu.exitInitializationMode)
        if status == 0:
            self.state, self.t = STEP, 0.0
            self.law = self.pending["law"]
            self.period = self.pending["period"]

    def do_terminate(self):
        status, _ = self.call("terminate", self.fmu.terminate)
        if status == 0:
            self.state = TERM

    def do_reset(self):
        status, _ = self.call("reset", self.fmu.reset)
        if status == 0:
            self.defaults()
            self.state = INST

    def _snapshot(self):
        return (self.state, self.t, dict(self.pending), self.law, self.period)

    def do_get_state(self):
        status, state = self.call("get_state", self.fmu.getFMUstate if self.version == 2 else self.fmu.getFMUState)
        if status == 0:
            self.saved.append((state, self._snapshot()))

    def do_set_state(self):
        if not self.saved:
            return self.do_get_state()
        state, snap = self.rng.choice(self.saved)
        status, _ = self.call("set_state", self.fmu.setFMUstate if self.version == 2 else self.fmu.setFMUState, state)
        if status == 0:
            self.state, self.t, self.pending, self.law, self.period = snap[0], snap[1], dict(snap[2]), snap[3], snap[4]

    def do_free_state(self):
        if not self.saved:
            return self.do_get_state()
        item = self.saved.pop(self.rng.randrange(len(self.saved)))
        self.call("free_state", self.fmu.freeFMUstate if self.version == 2 else self.fmu.freeFMUState, item[0])

    def do_serialize(self):
        """Serialise a saved state and load it back: as it is (then set it), or altered (must be refused)."""
        if not self.saved:
            return self.do_get_state()
        state, snap = self.rng.choice(self.saved)
        serialize = self.fmu.serializeFMUstate if self.version == 2 else self.fmu.serializeFMUState
        deserialize = self.fmu.deSerializeFMUstate if self.version == 2 else self.fmu.deserializeFMUState
        status, data = self.call("serialize", serialize, state)
        if status != 0:
            return
        if self.rng.random() < 0.5:
            altered = bytearray(data)
            i = self.rng.randrange(len(altered))
            altered[i] ^= 1 << self.rng.randrange(8)
            self.call("deserialize_altered", deserialize, bytes(altered))
            return
        status, copy = self.call("serialize", deserialize, data)
        if status == 0:
            self.saved.append((copy, snap))

    def do_deserialize_altered(self):
        self.do_serialize()

    def do_unsupported(self):
        if self.version == 2:
            self.call("unsupported", self.fmu.setInteger, [0], [1])
        else:
            self.call("unsupported", self.fmu.enterEventMode)

    def do_null_arrays(self):
        if self.version == 2:
            self.raw("null_arrays", "fmi2GetReal", None, 3, None)
        else:
            vr = (ctypes.c_uint32 * 2)(0, 1)
            values = (ctypes.c_double * 2)()
            self.raw("null_arrays", "fmi3GetFloat64", vr, 2, values, 1)  # nValues != nValueReferences

    def do_real_status(self):
        if self.version == 2:
            value = ctypes.c_double()
            self.raw("real_status", "fmi2GetRealStatus", 2, ctypes.byref(value))  # fmi2LastSuccessfulTime
        else:
            self.do_get_outputs()

    def do_free_instance(self):
        if self.rng.random() < 0.2:  # rarely: it unloads the library
            for state, _ in self.saved:
                self.call("free_state", self.fmu.freeFMUstate if self.version == 2 else self.fmu.freeFMUState, state)
            self.fmu.freeInstance()
            self.new_instance()

    def run(self, n: int):
        while self.calls < n:
            self.one()
        for state, _ in self.saved:
            try:
                (self.fmu.freeFMUstate if self.version == 2 else self.fmu.freeFMUState)(state)
            except FMICallException:
                pass
        self.fmu.freeInstance()
        return {"calls": self.calls, "ok_steps": self.ok_steps, "errors": self.errors,
                "violations": self.violations[:20], "n_violations": len(self.violations)}


if __name__ == "__main__":
    unzipped, seed, calls = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
    print(json.dumps(Case(unzipped, seed).run(calls)))
