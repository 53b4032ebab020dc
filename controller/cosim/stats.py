"""The figures of a run in summary.json (contracts.md §4), over every control step.

max |e_i|, rms e_i, max |e_i| for t >= settling time (NaN when the run is shorter), max |tau_i|.
The master hands over blocks of (e1, e2, tau1, tau2), one tuple per step, in step order.
"""

from __future__ import annotations

import math

import numpy as np


class RunStatistics:
    """Statistics of contracts.md §4 over every control step (not only the logged ones)."""

    def __init__(self, period: float, settling_time: float):
        self.h, self.settling = period, settling_time
        self.max_e = np.zeros(2)
        self.ss_max_e = np.full(2, np.nan)
        self.sum_sq = np.zeros(2)
        self.max_tau = np.zeros(2)
        self.n = 0

    def add(self, block: list[tuple]) -> None:
        """block: (e1, e2, tau1, tau2) of steps n, n+1, ..."""
        if not block:
            return
        a = np.array(block, dtype=float)
        e, tau = a[:, :2], a[:, 2:]
        with np.errstate(invalid="ignore"):
            self.max_e = np.fmax(self.max_e, np.abs(e).max(axis=0))
            self.max_tau = np.fmax(self.max_tau, np.abs(tau).max(axis=0))
            self.sum_sq += (e * e).sum(axis=0)
            t = (self.n + np.arange(len(a))) * self.h
            after = t >= self.settling - 1e-12
            if after.any():
                self.ss_max_e = np.fmax(self.ss_max_e, np.abs(e[after]).max(axis=0))
        self.n += len(a)

    def as_dict(self) -> dict:
        rms = np.sqrt(self.sum_sq / self.n) if self.n else np.full(2, np.nan)
        out = {}
        for i in (0, 1):
            out[f"max_abs_e{i + 1}"] = float(self.max_e[i]) if self.n else math.nan
            out[f"rms_e{i + 1}"] = float(rms[i])
            out[f"ss_max_abs_e{i + 1}"] = float(self.ss_max_e[i])
        for i in (0, 1):
            out[f"max_abs_tau{i + 1}"] = float(self.max_tau[i]) if self.n else math.nan
        return out
