"""The paper's figure layouts in matplotlib (docs/paper.md §6): tracking errors of both joints
over time, without and with f + d side by side; the four fuzzy gains of Figs. 14-15."""

from __future__ import annotations

import matplotlib.pyplot as plt

ERRORS = (("e1", "$e_1$ (rad)"), ("e2", "$e_2$ (rad)"))
TORQUES = (("tau1", r"$\tau_1$ (N·m)"), ("tau2", r"$\tau_2$ (N·m)"))
GAINS = (("alpha", r"$\alpha$ (-)"), ("beta", r"$\beta$ (-)"),
         ("lambda", r"$\lambda$ (-)"), ("b1", r"$b_1$ (-)"))


def side_by_side(left, right, titles: tuple[str, str], rows=ERRORS, height: float = 2.6):
    """One column per frame (`left`, `right`), one row per (column, y label) in `rows`,
    each signal over time t (s)."""
    fig, axes = plt.subplots(len(rows), 2, figsize=(11, height * len(rows)), sharex="col",
                             squeeze=False, constrained_layout=True)
    for col, (frame, title) in enumerate(zip((left, right), titles)):
        for row, (column, label) in enumerate(rows):
            ax = axes[row, col]
            ax.plot(frame["t"], frame[column], lw=0.8)
            ax.set_ylabel(label)
            ax.ticklabel_format(axis="y", style="sci", scilimits=(-2, 3), useOffset=False)
            ax.grid(alpha=0.3)
        axes[0, col].set_title(title, fontsize=10)
        axes[-1, col].set_xlabel("t (s)")
    return fig
