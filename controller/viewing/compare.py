"""One row per run: status and the figures of its summary.json (docs/formats.md), which are
taken over every control step, not only the logged rows of timeseries.csv."""

from __future__ import annotations

import math

import pandas as pd

from .results import RunResult

# Summary keys shown, in this order, with the header they get in the terminal and Markdown.
COLUMNS: dict[str, str] = {
    "scenario": "scenario",
    "status": "status",
    "t_end": "t_end (s)",
    "max_abs_e1": "max|e1| (rad)",
    "max_abs_e2": "max|e2| (rad)",
    "rms_e1": "rms e1 (rad)",
    "rms_e2": "rms e2 (rad)",
    "ss_max_abs_e1": "ss max|e1| (rad)",
    "ss_max_abs_e2": "ss max|e2| (rad)",
    "max_abs_tau1": "max|tau1| (N m)",
    "max_abs_tau2": "max|tau2| (N m)",
    "wall_time_s": "wall time (s)",
}
TEXT_COLUMNS = ("scenario", "status")


def _number(value) -> float:
    """A summary figure as a float; NaN for null (JSON's NaN), a missing key or a non-number."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return math.nan
    return float(value)


def compare_runs(runs: list[RunResult]) -> pd.DataFrame:
    """The table: a `run` column (the runs' labels) and the summary keys of COLUMNS.

    `ss_max_abs_e*` are over t >= the scenario's settling time (NaN for a shorter run).
    """
    rows = []
    for run in runs:
        row = {"run": run.label}
        for key in COLUMNS:
            value = run.summary.get(key)
            if key in TEXT_COLUMNS:
                row[key] = str(value) if value is not None else (run.scenario if key == "scenario" else "")
            else:
                row[key] = _number(value)
        rows.append(row)
    return pd.DataFrame(rows, columns=["run", *COLUMNS])


def for_reading(table: pd.DataFrame) -> pd.DataFrame:
    """The table with the headers of COLUMNS (units) and numbers as 4 significant digits."""
    shown = table.rename(columns=COLUMNS).copy()
    for key, header in COLUMNS.items():
        if key not in TEXT_COLUMNS:
            shown[header] = [("-" if math.isnan(v) else f"{v:.4g}") for v in table[key]]
    return shown


def to_terminal(table: pd.DataFrame) -> str:
    return for_reading(table).to_string(index=False)


def to_markdown(table: pd.DataFrame) -> str:
    """A GitHub Markdown table (pandas' own to_markdown needs the tabulate package)."""
    shown = for_reading(table)
    def cell(value) -> str:
        return str(value).replace("|", "\\|")

    lines = ["| " + " | ".join(map(cell, shown.columns)) + " |",
             "|" + "|".join("---" if c in ("run", *TEXT_COLUMNS) else "---:" for c in table.columns) + "|"]
    for values in shown.itertuples(index=False):
        lines.append("| " + " | ".join(map(cell, values)) + " |")
    return "\n".join(lines) + "\n"


def to_csv(table: pd.DataFrame) -> str:
    """The table with summary key names as headers and numbers at full precision."""
    return table.to_csv(index=False, float_format="%.17g")
