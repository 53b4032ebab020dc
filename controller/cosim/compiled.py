"""The master's loop compiled (Numba): the law's kernel and the plant FMU's own C functions,
called through their addresses in the library FMPy loaded, one block of steps per call.

The same steps as `controller.cosim.master.simulate`, in the same order and with the same
floating-point operations, so the same numbers (tests/cosim/test_cosim_compiled.py); Python
runs between blocks only (logged rows, statistics, the progress bar, the stop flag). FMPy still
loads, instantiates, initialises and frees the FMU (controller.cosim.plant).

The FMU's addresses, instance and buffers are arguments, never constants compiled in, so the
code cached beside this file (cache=True) serves every process and every FMU. That cache holds
the law kernels compiled into the loop, but Numba checks it against this file's timestamp only:
`_recompile_if_the_kernels_changed` compiles everything afresh when the kernels' sources are
not those the cache was made from.
"""

from __future__ import annotations

import signal
import zlib
from pathlib import Path

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.core.dispatcher import Dispatcher
from numba.extending import intrinsic
from numba.np.arrayobj import populate_array

from controller import dynamics
from controller.cosim.master import STAT_BLOCK, Outcome, _divergence_reason, _stopped_by
from controller.laws import _kernels as k
from controller.fuzzy import fast
from controller.laws.base import CompiledStep

# The kernels, by the name a law's `compiled_step()` gives (controller.laws.base.CompiledStep).
KIND_ROBUST, KIND_ADAPTIVE, KIND_FUZZY = 0, 1, 2
_KINDS = {"robust": KIND_ROBUST, "adaptive": KIND_ADAPTIVE, "fuzzy": KIND_FUZZY}

# How a block ended.
BLOCK_DONE, BLOCK_DIVERGED, BLOCK_FMU_ERROR = 0, 1, 2
_WARNING = 1


@intrinsic
def _ccall(typingctx, address, args):
    """int32 f(args...) for the C function at `address` (an integer); integers and pointers
    (passed as integers) and doubles, as the x86-64 and AArch64 C conventions take them."""
    sig = types.int32(address, args)

    def codegen(context, builder, signature, llargs):
        arg_types = signature.args[1].types
        values = [builder.extract_value(llargs[1], i) for i in range(len(arg_types))]
        fnty = ir.FunctionType(ir.IntType(32), [context.get_value_type(t) for t in arg_types])
        return builder.call(builder.inttoptr(llargs[0], fnty.as_pointer()), values)

    return sig, codegen


@intrinsic
def _unowned(typingctx, array):
    """The same array without its owner (no meminfo): the loop's kernels take the law's arrays as
    arguments, and Numba increments and decrements an owned array's count (atomic operations) at every
    such call, every step; an unowned view skips them. The caller keeps the array alive."""
    def codegen(context, builder, signature, args):
        src = context.make_array(signature.args[0])(context, builder, value=args[0])
        out = context.make_array(signature.return_type)(context, builder)
        populate_array(out, data=src.data, shape=src.shape, strides=src.strides, itemsize=src.itemsize,
                       meminfo=None)
        return out._getvalue()

    return array(array), codegen


@njit(cache=True)
def run_block(kind, fmi, functions, instance, vr_in, vr_out, y, k0, k_end, h, bound, log_every,
              next_log, p, x, gains, sig, table, scale, cells, every, index, rows, stats):
    """Steps k0 .. k_end - 1 from the plant's outputs `y` at t_k0 (updated in place).

    Row r of `rows` is (t, y[10], sig, tau1, tau2) of a logged step, row i of `stats`
    (e1, e2, tau1, tau2) of step k0 + i. Returns (steps done, rows filled, next logged step,
    the fuzzy schedule's step count, BLOCK_*, the FMU's status, which function: 0 set, 1 doStep,
    2 get).
    """
    f_set, f_do, f_get = functions[0], functions[1], functions[2]
    p, x, gains, sig, y = _unowned(p), _unowned(x), _unowned(gains), _unowned(sig), _unowned(y)
    table, scale, cells, rows, stats = _unowned(table), _unowned(scale), _unowned(cells), _unowned(rows), _unowned(stats)
    tau = np.zeros(2)
    out = np.zeros(len(y))
    flags = np.zeros(4, np.uint8)   # FMI 3 doStep's three Boolean outputs
    last = np.zeros(1)              # and lastSuccessfulTime
    n_in, n_out = np.uintp(len(vr_in)), np.uintp(len(y))
    vin, vout, ptau, pout = vr_in.ctypes.data, vr_out.ctypes.data, tau.ctypes.data, out.ctypes.data
    pflags, plast = flags.ctypes.data, last.ctypes.data
    n_sig = len(sig)
    n_rows = 0
    kk = k0
    while kk < k_end:
        t = kk * h
        if kind == KIND_ROBUST:
            tau1, tau2, e1, e2 = k.robust_step_packed(t, y[0], y[1], y[2], y[3], p, sig)
        elif kind == KIND_ADAPTIVE:
            tau1, tau2, e1, e2 = k.adaptive_step_packed(t, y[0], y[1], y[2], y[3], gains[0], gains[1],
                                                        gains[2], gains[3], p, x, sig)
        else:
            evaluate = index % every == 0
            index += 1
            tau1, tau2, e1, e2 = k.fuzzy_step_packed(t, y[0], y[1], y[2], y[3], evaluate, gains, p, x,
                                                     sig, table, scale, cells)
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
            return kk - k0, n_rows, next_log, index, BLOCK_DIVERGED, 0, 0
        tau[0] = tau1
        tau[1] = tau2
        if fmi == 2:
            s = _ccall(f_set, (instance, vin, n_in, ptau))
            which = 0
            if s <= _WARNING:
                s = _ccall(f_do, (instance, t, h, np.int32(1)))
                which = 1
            if s <= _WARNING:
                s = _ccall(f_get, (instance, vout, n_out, pout))
                which = 2
        else:
            s = _ccall(f_set, (instance, vin, n_in, ptau, n_in))
            which = 0
            if s <= _WARNING:
                # fmi3Boolean is C's bool: passed as a whole register holding 1
                s = _ccall(f_do, (instance, t, h, np.int32(1), pflags, pflags + 1, pflags + 2, plast))
                which = 1
            if s <= _WARNING:
                s = _ccall(f_get, (instance, vout, n_out, pout, n_out))
                which = 2
        if s > _WARNING:
            if not logged:
                _row(rows, n_rows, t, y, sig, n_sig, tau1, tau2)
                n_rows += 1
            return kk - k0, n_rows, next_log, index, BLOCK_FMU_ERROR, s, which
        y[:] = out
        kk += 1
    return kk - k0, n_rows, next_log, index, BLOCK_DONE, 0, 0


@njit(cache=True, inline="always")
def _row(rows, r, t, y, sig, n_sig, tau1, tau2):
    rows[r, 0] = t
    n_y = len(y)
    for j in range(n_y):
        rows[r, 1 + j] = y[j]
    for j in range(n_sig):
        rows[r, 1 + n_y + j] = sig[j]
    rows[r, 1 + n_y + n_sig] = tau1
    rows[r, 2 + n_y + n_sig] = tau2


# The sources compiled into run_block besides this file (the signal table: _kernels' own check).
_KERNEL_SOURCES = (k.__file__, dynamics.__file__, fast.__file__)
_FINGERPRINT = zlib.crc32(b"".join(Path(f).read_bytes() for f in _KERNEL_SOURCES))
_checked = False


@njit(cache=True)
def _fingerprint_when_cached():
    return _FINGERPRINT


def _recompile_if_the_kernels_changed() -> None:
    """Once per process, before the first block: recompile (and re-cache) the kernels and this
    file's loop when the kernels' sources changed since they were cached."""
    global _checked
    if _checked:
        return
    _checked = True
    k.recompile_if_the_table_changed()
    if _fingerprint_when_cached() != _FINGERPRINT:
        for namespace in (vars(k), globals()):
            for kernel in list(namespace.values()):
                if isinstance(kernel, Dispatcher):
                    kernel.recompile()


def compiled_step(law) -> CompiledStep | None:
    """The law's CompiledStep, or None when it has none (then the Python loop runs it). Asked of
    the law's class: an object that only forwards to a law (and may change its step) has none."""
    method = getattr(type(law), "compiled_step", None)
    step = method(law) if method is not None else None
    return step if step is not None and step.kernel in _KINDS else None


def simulate(step: CompiledStep, plant, y, run, recorder, stop) -> Outcome:
    """`controller.cosim.master.simulate` for a law's CompiledStep on an FmuPlant: the same
    rows, statistics (in the same blocks of STAT_BLOCK steps), divergence reasons and Outcome.
    The stop flag and the progress are looked at between blocks of STAT_BLOCK steps."""
    _recompile_if_the_kernels_changed()
    fmi, instance, functions, vr_in, vr_out = plant.compiled_interface()
    y = np.array(y, dtype=float)
    n_y, n_sig = len(y), len(step.sig)
    steps, h, bound, log_every = run.steps, run.period, run.error_bound, run.log_every
    x = step.x if step.x is not None else np.zeros(3)
    gains = step.gains if step.gains is not None else np.zeros(4)
    table, scale, cells = step.fuzzy if step.fuzzy is not None else (
        np.zeros((1, 1, 1), np.int64), np.zeros(1), np.zeros(1, np.int64))
    block_rows = np.empty((STAT_BLOCK // log_every + 2, n_y + n_sig + 3))
    block_stats = np.empty((STAT_BLOCK, 4))
    keep_rows = recorder.keeps_rows
    k, next_log, index = 0, 0, step.index
    # An empty block first (no step made): Numba compiles run_block, or loads it from its cache, at
    # its first call in a process, which us_per_step does not count.
    run_block(_KINDS[step.kernel], fmi, functions, instance, vr_in, vr_out, y, 0, 0, h, bound, log_every,
              next_log, step.p, x, gains, step.sig, table, scale, cells, step.every, index, block_rows,
              block_stats)
    recorder.loop_started(0)
    status, reason = "ok", None
    try:
        while k < steps:
            done, n_rows, next_log, index, code, fmu_status, which = run_block(
                _KINDS[step.kernel], fmi, functions, instance, vr_in, vr_out, y, k, min(k + STAT_BLOCK, steps),
                h, bound, log_every, next_log, step.p, x, gains, step.sig, table, scale, cells,
                step.every, index, block_rows, block_stats)
            recorder.statistics(block_stats[:done + (code != BLOCK_DONE)])
            if keep_rows:  # rows in logs.ROW_LAYOUT, as _row fills them
                recorder.rows(block_rows[:n_rows])
            else:
                recorder.count_rows(n_rows)
            if code != BLOCK_DONE:
                last = block_rows[n_rows - 1].tolist()
                t, y_k, tau1, tau2 = last[0], last[1:1 + n_y], last[-2], last[-1]
                if code == BLOCK_DIVERGED:
                    e1, e2 = block_stats[done, 0], block_stats[done, 1]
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
    return Outcome(status, reason, k)
