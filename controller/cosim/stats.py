"""The figures of a run in summary.json (docs/formats.md), over every control step.

max |x|, rms x, max |x| for t >= settling time (NaN when the run is shorter): the statistics
that the table of logged signals asks for (controller/signals.py), keyed `max_abs_e1`, `rms_e1`,
`ss_max_abs_e1`, ..., `max_abs_tau1`, in table order. The master hands over blocks of
STEP_COLUMNS, one tuple per step, in step order.
"""

from __future__ import annotations

import math

import numpy as np

from controller.signals import TABLE, SignalTable

# What the master hands over for every control step, in this order.
STEP_COLUMNS = ("e1", "e2", "tau1", "tau2")


class RunStatistics:
    """Statistics of docs/formats.md over every control step (not only the logged ones).

    A NaN (the step where a run diverged) does not hide the figures of the steps before it:
    maxima skip NaN, the RMS is over the finite values.
    """

    def __init__(self, period: float, settling_time: float, table: SignalTable = TABLE):
        self.h, self.settling = period, settling_time
        for key, _, name in table.summary_keys:
            if name not in STEP_COLUMNS:
                raise ValueError(f"summary key {key!r}: the master hands over {STEP_COLUMNS} "
                                 f"for every step, not {name!r}")
        self._keys = table.summary_keys
        n = len(STEP_COLUMNS)
        self.max_abs = np.full(n, np.nan)
        self.ss_max_abs = np.full(n, np.nan)
        self.sum_sq = np.zeros(n)
        self.n_finite = np.zeros(n, dtype=np.int64)
        self.n = 0

    def add(self, block) -> None:
        """block: STEP_COLUMNS of steps n, n+1, ... (tuples, or the rows of an array)"""
        if len(block) == 0:
            return
        a = np.ascontiguousarray(block, dtype=float)
        max_abs, ss_max_abs, sum_sq, n_finite = _block_figures(a, self.n, self.h, self.settling - 1e-12)
        self.max_abs = np.fmax(self.max_abs, max_abs)
        self.ss_max_abs = np.fmax(self.ss_max_abs, ss_max_abs)
        self.sum_sq += sum_sq
        self.n_finite += n_finite
        self.n += len(a)

    def as_dict(self) -> dict:
        with np.errstate(invalid="ignore", divide="ignore"):
            rms = np.where(self.n_finite > 0, np.sqrt(self.sum_sq / np.maximum(self.n_finite, 1)), np.nan)
        value = {"max_abs": self.max_abs, "rms": rms, "ss_max_abs": self.ss_max_abs}
        column = {name: i for i, name in enumerate(STEP_COLUMNS)}
        return {key: float(value[stat][column[name]]) for key, stat, name in self._keys}


def _block_figures(a, n, h, settled):
    """Per column of a block of steps n, n+1, ...: max |x| and max |x| over t >= `settled`
    (NaN skipped; NaN for none), the sum of the squares of the finite values (added row by row,
    in step order, as NumPy's sum over the first axis of a C-ordered array does) and their
    count. A few passes of NumPy over a block of 20,000 steps: about 0.01 us a step."""
    x = np.abs(a)
    max_abs = np.fmax.reduce(x, axis=0)
    after = x[(n + np.arange(len(a))) * h >= settled]  # t of each step, as the loop computes it
    ss_max_abs = np.fmax.reduce(after, axis=0) if len(after) else np.full(a.shape[1], np.nan)
    finite = np.isfinite(a)
    sum_sq = np.where(finite, a * a, 0.0).sum(axis=0)
    return max_abs, ss_max_abs, sum_sq, finite.sum(axis=0)
