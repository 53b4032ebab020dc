"""The control period against the continuous-time reference (docs/paper.md §5): one scenario
run at several periods, each compared with the solve_ivp solution of the same plant and law."""

from __future__ import annotations

import numpy as np
import pandas as pd

from controller.analysis import runs
from controller.analysis.metrics import max_abs, max_deviation
from controller.analysis.reference import reference_for_scenario

LOG_DT = 1e-3  # s: every run logs at 1 kHz, so all periods are compared on the same times


def period_overrides(period: float, duration: float, settling_time: float, extra: dict | None = None) -> dict:
    """Dotted-key overrides for a run at `period` logged every LOG_DT seconds."""
    return {"run.period": period, "run.log_every": max(1, round(LOG_DT / period)),
            "run.duration": duration, "run.settling_time": settling_time, **(extra or {})}


def reference_of(name: str, duration: float, settling_time: float, extra: dict | None = None, **solver):
    """The reference frame of scenario `name` (period-independent) on the LOG_DT grid."""
    # The law's own period plays no part in continuous(); only the run's length is changed.
    changes = {"run.duration": duration, "run.settling_time": settling_time, **(extra or {})}
    scenario = runs.load_with_overrides(name, changes)
    t_eval = np.linspace(0.0, duration, round(duration / LOG_DT) + 1)
    return reference_for_scenario(scenario, t_eval=t_eval, **solver)


def compare_periods(name: str, periods, duration: float, settling_time: float, reference: pd.DataFrame,
                    extra: dict | None = None) -> tuple[pd.DataFrame, dict]:
    """One row per period: status, max |e| of the co-simulation and of the reference, and the
    largest deviation |e_cosim - e_ref| over the run (up to where it stopped if it diverged)."""
    rows, frames = [], {}
    ref_worst = max(max_abs(reference["e1"]), max_abs(reference["e2"]))
    for period in periods:
        run = runs.run(name, period_overrides(period, duration, settling_time, extra))
        frame = run.frame
        frames[period] = frame
        rows.append({
            "scenario": name, "period (s)": period, "status": run.summary["status"],
            "t_end (s)": run.summary["t_end"],
            "max|e| cosim (rad)": max(max_abs(frame["e1"]), max_abs(frame["e2"])),
            "max|e| reference (rad)": ref_worst,
            "max|e_cosim - e_ref| (rad)": max_deviation(frame, reference),
            "wall time (s)": run.summary["wall_time_s"],
        })
    return pd.DataFrame(rows), frames
