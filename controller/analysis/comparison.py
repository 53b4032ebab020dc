"""The paper's numbers beside ours (docs/paper.md §8), and the figures of every run."""

from __future__ import annotations

import pandas as pd

from controller.analysis.paper import FIGURES, REPORTED

FIGURE_COLUMNS = ("max_abs_e1", "max_abs_e2", "rms_e1", "rms_e2",
                  "ss_max_abs_e1", "ss_max_abs_e2", "max_abs_tau1", "max_abs_tau2")


def ratio_beyond(ratio: float, factor: float = 2.0) -> bool:
    """True when ours and the paper's differ by more than `factor` either way."""
    return not (1.0 / factor <= ratio <= factor)


def reported_table(figures_by_number: dict[int, dict[str, float]]) -> pd.DataFrame:
    """One row per number the paper reports: its value, ours, ours / paper."""
    rows = []
    for item in REPORTED:
        ours = item.our_value(figures_by_number[item.figure])
        ratio = ours / item.value
        rows.append({"figure": item.figure, "quantity": item.quantity, "ours is": item.ours,
                     "paper (rad)": item.value, "ours (rad)": ours, "ours / paper": ratio,
                     "beyond 2x": ratio_beyond(ratio)})
    return pd.DataFrame(rows)


def figures_table(runs: dict) -> pd.DataFrame:
    """Per figure: status and the run figures (max, RMS, steady-state max error, peak torque)
    computed from its time series (controller.analysis.metrics)."""
    rows = []
    for number, run in runs.items():
        figures = run.figures
        row = {"figure": number, "law": FIGURES[number].law, "f + d": FIGURES[number].with_fd,
               "status": run.summary.get("status"), "t_end (s)": run.summary.get("t_end")}
        row.update({key: figures[key] for key in FIGURE_COLUMNS})
        rows.append(row)
    return pd.DataFrame(rows).set_index("figure")


def worst_error(figures: dict[str, float]) -> float:
    """max(max |e1|, max |e2|) of a run."""
    return max(figures["max_abs_e1"], figures["max_abs_e2"])


def claims_table(figures_by_number: dict[int, dict[str, float]]) -> pd.DataFrame:
    """The paper's qualitative statements (docs/paper.md §8) as ratios of our worst errors."""
    w = {n: worst_error(f) for n, f in figures_by_number.items()}
    rows = []

    def claim(text, value, holds):
        rows.append({"paper says": text, "our measure": value[0], "value": value[1], "holds": holds})

    for a, b in ((6, 7), (8, 9), (10, 11), (12, 13), (16, 17), (18, 19)):
        r = w[b] / w[a]
        claim(f"Figs. {a}/{b}: with and without f + d almost the same",
              (f"max|e| Fig. {b} / Fig. {a}", r), 0.5 <= r <= 2.0)
    best_fixed = min(w[n] for n in (6, 8, 10))
    claim("Fig. 12: fuzzy gains better than any fixed set (Figs. 6, 8, 10)",
          ("max|e| Fig. 12 / best fixed", w[12] / best_fixed), w[12] < best_fixed)
    best_fixed = min(w[n] for n in (7, 9, 11))
    claim("Fig. 13: fuzzy gains better than any fixed set (Figs. 7, 9, 11)",
          ("max|e| Fig. 13 / best fixed", w[13] / best_fixed), w[13] < best_fixed)
    for fast, slow in ((16, 10), (17, 11), (18, 12), (19, 13)):
        r = w[fast] / w[slow]
        claim(f"Fig. {fast}: faster trajectory, larger error than Fig. {slow}",
              (f"max|e| Fig. {fast} / Fig. {slow}", r), r > 1.0)
    r = w[4] / min(w[n] for n in (6, 8, 10, 12))
    claim("Fig. 4: pure robust law, large error", ("max|e| Fig. 4 / best proposed", r), r > 1.0)
    return pd.DataFrame(rows)
