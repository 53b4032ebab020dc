"""The figures of one run computed from its time series (the keys of summary.json,
docs/formats.md): maximum and RMS tracking error, steady-state maximum error, peak torque."""

from __future__ import annotations

import numpy as np
import pandas as pd

JOINTS = (1, 2)


def max_abs(values) -> float:
    """max |x| (NaN for an empty series)."""
    x = np.asarray(values, dtype=float)
    return float(np.max(np.abs(x))) if x.size else float("nan")


def rms(values) -> float:
    """sqrt(mean(x^2)) over the logged rows (they are equally spaced in time)."""
    x = np.asarray(values, dtype=float)
    return float(np.sqrt(np.mean(x * x))) if x.size else float("nan")


def steady_state(frame: pd.DataFrame, settling_time: float) -> pd.DataFrame:
    """The rows at or after `settling_time` seconds."""
    return frame[frame["t"] >= settling_time]


def run_figures(frame: pd.DataFrame, settling_time: float = 2.0) -> dict[str, float]:
    """max_abs_e*, rms_e*, ss_max_abs_e* (after `settling_time`) and max_abs_tau* of a run."""
    late = steady_state(frame, settling_time)
    figures: dict[str, float] = {}
    for j in JOINTS:
        figures[f"max_abs_e{j}"] = max_abs(frame[f"e{j}"])
        figures[f"rms_e{j}"] = rms(frame[f"e{j}"])
        figures[f"ss_max_abs_e{j}"] = max_abs(late[f"e{j}"])
        figures[f"max_abs_tau{j}"] = max_abs(frame[f"tau{j}"])
    return figures


def max_deviation(frame: pd.DataFrame, reference: pd.DataFrame, columns=("e1", "e2")) -> float:
    """max over `columns` and time of |frame - reference|, the reference interpolated
    linearly onto the frame's times (both must cover the same interval)."""
    t = frame["t"].to_numpy()
    worst = 0.0
    for name in columns:
        ref = np.interp(t, reference["t"].to_numpy(), reference[name].to_numpy())
        worst = max(worst, max_abs(frame[name].to_numpy() - ref))
    return worst
