"""The figures of a run in summary.json (contracts.md §4), over every control step.

max |e_i|, rms e_i, max |e_i| for t >= settling time (NaN when the run is shorter), max |tau_i|.
The master hands over blocks of (e1, e2, tau1, tau2), one tuple per step, in step order.
"""

from __future__ import annotations

import numpy as np


class RunStatistics:
    """Statistics of contracts.md §4 over every control step (not only the logged ones).

    A NaN (the step where a run diverged) does not hide the figures of the steps before it:
    maxima skip NaN, the RMS is over the finite values.
    """

    def __init__(self, period: float, settling_time: float):
        self.h, self.settling = period, settling_time
        self.max_e = np.full(2, np.nan)
        self.ss_max_e = np.full(2, np.nan)
        self.max_tau = np.full(2, np.nan)
        self.sum_sq = np.zeros(2)
        self.n_finite = np.zeros(2, dtype=np.int64)
        self.n = 0

    def add(self, block: list[tuple]) -> None:
        """block: (e1, e2, tau1, tau2) of steps n, n+1, ..."""
        if not block:
            return
        a = np.array(block, dtype=float)
        e, tau = a[:, :2], a[:, 2:]
        t = (self.n + np.arange(len(a))) * self.h
        after = t >= self.settling - 1e-12
        self.max_e = np.fmax(self.max_e, _nanmax(np.abs(e)))
        self.max_tau = np.fmax(self.max_tau, _nanmax(np.abs(tau)))
        if after.any():
            self.ss_max_e = np.fmax(self.ss_max_e, _nanmax(np.abs(e[after])))
        finite = np.isfinite(e)
        self.sum_sq += (np.where(finite, e, 0.0) ** 2).sum(axis=0)
        self.n_finite += finite.sum(axis=0)
        self.n += len(a)

    def as_dict(self) -> dict:
        with np.errstate(invalid="ignore", divide="ignore"):
            rms = np.where(self.n_finite > 0, np.sqrt(self.sum_sq / np.maximum(self.n_finite, 1)), np.nan)
        out = {}
        for i in (0, 1):
            out[f"max_abs_e{i + 1}"] = float(self.max_e[i])
            out[f"rms_e{i + 1}"] = float(rms[i])
            out[f"ss_max_abs_e{i + 1}"] = float(self.ss_max_e[i])
        for i in (0, 1):
            out[f"max_abs_tau{i + 1}"] = float(self.max_tau[i])
        return out


def _nanmax(x: np.ndarray) -> np.ndarray:
    """Column maxima skipping NaN; NaN for a column of NaN only (no warning)."""
    x = np.where(np.isnan(x), -np.inf, x).max(axis=0)
    return np.where(x == -np.inf, np.nan, x)
