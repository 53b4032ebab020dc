"""The master's loop compiled: the law's step, its trajectory and the plant FMU's own C functions,
called through their addresses in the library FMPy loaded, one block of steps per call.

The same steps as `controller.cosim.master.simulate`, in the same order and with the same
floating-point operations, so the same numbers (tests/cosim/test_cosim_compiled.py); Python
runs between blocks only (logged rows, statistics, the progress bar, the stop flag). FMPy still
loads, instantiates, initialises and frees the FMU (controller.cosim.plant).

`loop(kernel, desired)` is plain Python, written once for every law and trajectory kind;
controller.cosim.aot compiles it with the law's kernel and the kind's `desired` inlined, once
per machine, into a module of its own. The FMU's addresses, instance and buffers are
arguments, never constants compiled in, so that module serves every process and every FMU.
"""

from __future__ import annotations

import signal
import sys

import numpy as np

from controller.compiling import compiled
from controller.cosim import aot
from controller.cosim.master import STAT_BLOCK, Outcome, _divergence_reason, _stopped_by
from controller.cosim.plant import MEASURED_AT
from controller.laws._common import S_E1, S_E2, S_QD1, S_QD2
from controller.laws.base import CompiledStep

# How a block ended.
BLOCK_DONE, BLOCK_DIVERGED, BLOCK_FMU_ERROR = 0, 1, 2
_WARNING = 1

SIGNATURE = ("Tuple((int64, int64, int64, int64, int32, int64))("
             "int64, int64[:], int64, uint32[:], uint32[:], float64[:], int64, int64, float64, "
             "float64, int64, int64, int64, float64[:], float64[:], float64[:], float64[:], "
             "float64[:, :], float64[:, :], int64)")


def loop(kernel, desired):
    """run_block for a law's kernel and a trajectory kind's desired (both `@compiled`)."""

    def run_block(fmi, functions, instance, vr_in, vr_out, y, k0, k_end, h, bound, log_every,
                  next_log, index, p, pt, state, sig, rows, stats, measured):
        """Steps k0 .. k_end - 1 from the plant's outputs `y` at t_k0 (updated in place); the
        law's step count is `index` + k. `measured` (0 or 1): as master.simulate's, the law fed
        the measured outputs and its errors in `sig` replaced by the true ones.

        Row r of `rows` is (t, y[10], sig, tau1, tau2) of a logged step, row i of `stats`
        (e1, e2, tau1, tau2) of step k0 + i. Returns (steps done, rows filled, next logged step,
        BLOCK_*, the FMU's status, which function: 0 set, 1 doStep, 2 get).
        """
        f_set, f_do, f_get = functions[0], functions[1], functions[2]
        p, pt, state, sig, y = aot.unowned(p), aot.unowned(pt), aot.unowned(state), aot.unowned(sig), aot.unowned(y)
        rows, stats = aot.unowned(rows), aot.unowned(stats)
        tau = np.zeros(2)
        out = np.zeros(len(y))
        flags = np.zeros(4, np.uint8)   # FMI 3 doStep's three Boolean outputs
        last = np.zeros(1)              # and lastSuccessfulTime
        n_in, n_out = np.uintp(len(vr_in)), np.uintp(len(y))
        vin, vout, ptau, pout = vr_in.ctypes.data, vr_out.ctypes.data, tau.ctypes.data, out.ctypes.data
        pflags, plast = flags.ctypes.data, last.ctypes.data
        n_sig = len(sig)
        n_rows = 0
        a = MEASURED_AT if measured else 0  # where the law's inputs are in y
        kk = k0
        while kk < k_end:
            t = kk * h
            qd1, qd2, dqd1, dqd2, ddqd1, ddqd2 = desired(t, pt)
            tau1, tau2 = kernel(index + kk, t, y[a], y[a + 1], y[a + 2], y[a + 3], qd1, qd2, dqd1, dqd2,
                                ddqd1, ddqd2, p, state, sig)
            if measured:
                sig[S_E1] = y[0] - sig[S_QD1]
                sig[S_E2] = y[1] - sig[S_QD2]
            e1 = sig[S_E1]
            e2 = sig[S_E2]
            i = kk - k0
            stats[i, 0] = e1
            stats[i, 1] = e2
            stats[i, 2] = tau1
            stats[i, 3] = tau2
            logged = kk == next_log
            if logged:
                _row(rows, n_rows, t, y, sig, n_sig, tau1, tau2)
                n_rows += 1
                next_log += log_every
            check = y[0] + y[1] + y[2] + y[3] + tau1 + tau2
            if check - check != 0.0 or not (abs(e1) <= bound and abs(e2) <= bound):
                if not logged:
                    _row(rows, n_rows, t, y, sig, n_sig, tau1, tau2)
                    n_rows += 1
                return kk - k0, n_rows, next_log, BLOCK_DIVERGED, np.int32(0), 0
            tau[0] = tau1
            tau[1] = tau2
            if fmi == 2:
                s = aot.c_call(f_set, (instance, vin, n_in, ptau))
                which = 0
                if s <= _WARNING:
                    s = aot.c_call(f_do, (instance, t, h, np.int32(1)))
                    which = 1
                if s <= _WARNING:
                    s = aot.c_call(f_get, (instance, vout, n_out, pout))
                    which = 2
            else:
                s = aot.c_call(f_set, (instance, vin, n_in, ptau, n_in))
                which = 0
                if s <= _WARNING:
                    # fmi3Boolean is C's bool: passed as a whole register holding 1
                    s = aot.c_call(f_do, (instance, t, h, np.int32(1), pflags, pflags + 1, pflags + 2, plast))
                    which = 1
                if s <= _WARNING:
                    s = aot.c_call(f_get, (instance, vout, n_out, pout, n_out))
                    which = 2
            if s > _WARNING:
                if not logged:
                    _row(rows, n_rows, t, y, sig, n_sig, tau1, tau2)
                    n_rows += 1
                return kk - k0, n_rows, next_log, BLOCK_FMU_ERROR, s, which
            for j in range(len(out)):  # not y[:] = out, whose shape check costs seconds to compile
                y[j] = out[j]
            kk += 1
        return kk - k0, n_rows, next_log, BLOCK_DONE, np.int32(0), 0

    return run_block


@compiled
def _row(rows, r, t, y, sig, n_sig, tau1, tau2):
    rows[r, 0] = t
    n_y = len(y)
    for j in range(n_y):
        rows[r, 1 + j] = y[j]
    for j in range(n_sig):
        rows[r, 1 + n_y + j] = sig[j]
    rows[r, 1 + n_y + n_sig] = tau1
    rows[r, 2 + n_y + n_sig] = tau2


def law_step(kernel, desired):
    """One step of a law's kernel on its trajectory kind, for the Python loop (PythonCaller)."""

    def step(k, t, q1, q2, dq1, dq2, numbers, n_p, n_pt, n_state):
        """`numbers`: p, pt, state and sig end to end (n_p, n_pt, n_state long, sig the rest):
        one array to convert at each call from Python, not four."""
        numbers = aot.unowned(numbers)
        p = aot.unowned(numbers[:n_p])
        pt = aot.unowned(numbers[n_p:n_p + n_pt])
        state = aot.unowned(numbers[n_p + n_pt:n_p + n_pt + n_state])
        sig = aot.unowned(numbers[n_p + n_pt + n_state:])
        qd1, qd2, dqd1, dqd2, ddqd1, ddqd2 = desired(t, pt)
        return kernel(k, t, q1, q2, dq1, dq2, qd1, qd2, dqd1, dqd2, ddqd1, ddqd2, p, state, sig)

    return step


STEP_SIGNATURE = ("UniTuple(float64, 2)(int64, float64, float64, float64, float64, float64, "
                  "float64[:], int64, int64, int64)")


def statistics_exports() -> dict:
    """The statistics of a block of steps (controller.cosim.stats), which each module holds."""
    from controller.cosim import stats

    return {"block_figures": (stats.block_figures, "void(float64[:, :], int64, float64, float64, float64[:, :])")}


def exports(kernel, desired) -> dict:
    """The loop module's functions (aot.Unit's factory): the loop and the statistics."""
    return {"run_block": (loop(kernel, desired), SIGNATURE), **statistics_exports()}


def step_exports(kernel, desired) -> dict:
    """The step module's functions (aot.Unit's factory), which the Python loop calls: the
    law's step and the statistics."""
    return {"law_step": (law_step(kernel, desired), STEP_SIGNATURE), **statistics_exports()}


# The statistics alone: for the Python loop running a law that has no compiled form.
STATISTICS = aot.Unit("statistics", f"{__name__}:statistics_exports", (), "the run's statistics")


def unit(step: CompiledStep) -> aot.Unit:
    """The compiled module of the master's loop for a law's kernel with a trajectory kind."""
    return _unit(step, "loop", "exports", "the master's loop")


def step_unit(step: CompiledStep) -> aot.Unit:
    """The compiled module of a law's step with a trajectory kind, which the Python loop calls
    (kept apart from the loop's: a compiled run does not wait for it)."""
    return _unit(step, "step", "step_exports", "the law's step")


def _unit(step: CompiledStep, prefix: str, factory: str, what: str) -> aot.Unit:
    refs = [f"{fn.__module__}:{fn.__name__}" for fn in (step.kernel, step.desired)]
    law, kind = (fn.__module__ for fn in (step.kernel, step.desired))
    short = lambda module: module.rsplit(".", 1)[-1]  # noqa: E731
    return aot.Unit(f"{prefix}_{short(law)}_{short(kind)}", f"{__name__}:{factory}", tuple(refs),
                    f"{what} for {law} on {kind}", tuple(sys.modules[m].__file__ for m in (law, kind)))


class PythonCaller:
    """A law whose step the Python loop (controller.cosim.master.simulate) calls compiled: its
    kernel from the step module, on the law's numbers, state and signals as arrays, which it
    updates as the law's own `step` would update its lists. The same numbers as the law's
    step run by Python (tests/cosim/test_cosim_compiled.py), at a few microseconds a step."""

    def __init__(self, step: CompiledStep, module):
        self._call = module.law_step
        self._numbers = np.concatenate((step.p, step.pt, step.state, step.sig))
        self._sizes = len(step.p), len(step.pt), len(step.state)
        self._sig = self._numbers[sum(self._sizes):]  # a view: what the step fills
        self._k = step.index

    def step_errors(self, t, q1, q2, dq1, dq2):
        n_p, n_pt, n_state = self._sizes
        tau1, tau2 = self._call(self._k, t, q1, q2, dq1, dq2, self._numbers, n_p, n_pt, n_state)
        self._k += 1
        sig = self._sig
        return tau1, tau2, float(sig[S_E1]), float(sig[S_E2])

    def signals(self) -> list[float]:
        return self._sig.tolist()


def compiled_step(law) -> CompiledStep | None:
    """The law's CompiledStep, or None when it has none (then the Python loop runs it). Asked of
    the law's class: an object that only forwards to a law (and may change its step) has none."""
    method = getattr(type(law), "compiled_step", None)
    return method(law) if method is not None else None


def simulate(step: CompiledStep, plant, y, run, recorder, stop, block: int = STAT_BLOCK,
             measured: bool = False) -> Outcome:
    """`controller.cosim.master.simulate` for a law's CompiledStep on an FmuPlant: the same
    rows, statistics (in the same blocks of STAT_BLOCK steps), divergence reasons and Outcome.
    The loop runs `block` steps per call at most (a live view asks for fewer), never across a
    multiple of STAT_BLOCK, and fills the statistics' block over as many calls as it takes:
    the statistics are reduced over the same blocks, so the numbers do not depend on `block`
    (tests/cosim/test_live.py). Between calls: the rows, the pace (`recorder.pace`), the stop
    flag; the progress at each multiple of STAT_BLOCK. `measured`: as master.simulate's."""
    module = aot.load(unit(step))
    run_block = module.run_block
    recorder.stats.figures = module.block_figures
    fmi, instance, functions, vr_in, vr_out = plant.compiled_interface()
    y = np.array(y, dtype=float)
    n_y, n_sig = len(y), len(step.sig)
    steps, h, bound, log_every = run.steps, run.period, run.error_bound, run.log_every
    p, pt, state, sig = step.p, step.pt, step.state, step.sig
    block = max(1, min(int(block), STAT_BLOCK))
    block_rows = np.empty((block // log_every + 2, n_y + n_sig + 3))
    block_stats = np.empty((STAT_BLOCK, 4))
    keep_rows = recorder.keeps_rows
    k, next_log, filled = 0, 0, 0  # filled: steps of block_stats not yet reduced
    recorder.loop_started(0)
    status, reason = "ok", None
    try:
        while k < steps:
            end = min(k + block, (k // STAT_BLOCK + 1) * STAT_BLOCK, steps)
            done, n_rows, next_log, code, fmu_status, which = run_block(
                fmi, functions, instance, vr_in, vr_out, y, k, end, h, bound,
                log_every, next_log, step.index, p, pt, state, sig, block_rows, block_stats[filled:], int(measured))
            last_step = filled + done  # the row of block_stats of the step that stopped a block
            filled += done + (code != BLOCK_DONE)
            if code != BLOCK_DONE or (k + done) % STAT_BLOCK == 0 or k + done == steps:
                recorder.statistics(block_stats[:filled])
                filled = 0
            recorder.pace(k + done, stop)
            if keep_rows:  # rows in logs.ROW_LAYOUT, as _row fills them
                recorder.rows(block_rows[:n_rows])
            else:
                recorder.count_rows(n_rows)
            if code != BLOCK_DONE:
                last = block_rows[n_rows - 1].tolist()
                t, y_k, tau1, tau2 = last[0], last[1:1 + n_y], last[-2], last[-1]
                if code == BLOCK_DIVERGED:
                    e1, e2 = block_stats[last_step, 0], block_stats[last_step, 1]
                    status, reason = "diverged", _divergence_reason(t, y_k, tau1, tau2, float(e1), float(e2), bound)
                else:
                    exc = plant.failure(which, int(fmu_status))
                    status, reason = "diverged", f"fmu_error: {exc} at t = {t:.6g} s ({exc.fmu_message})"
                k += done
                break
            k += done
            if stop.signum is not None:
                status = "interrupted"
                reason = f"signal: {signal.Signals(stop.signum).name} at t = {k * h:.6g} s"
                break
            if k % STAT_BLOCK == 0:
                recorder.progress(k)
    except BaseException as exc:  # a second signal, a failed writer
        exc.outcome = Outcome("interrupted", _stopped_by(exc, k * h), k)
        raise
    finally:
        if filled:  # stopped inside a block of statistics
            recorder.statistics(block_stats[:filled])
    return Outcome(status, reason, k)
