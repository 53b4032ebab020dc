"""The tuner's progress on stderr: the best score so far and the evaluations per second, as a
bar on a terminal (run-sweep's, :mod:`controller.sweep.progress`) or a line per batch in a log."""

from __future__ import annotations

import sys
import time

from controller.sweep.progress import SweepProgress


class TuneProgress:
    """``label`` starts each line (``bar_label`` the bar); ``shown(record)`` is the score shown of a record (its total:
    a search that maximises shows it negated)."""

    def __init__(self, total: int, initial: int, progress: bool | None, *, label: str = "tune-fuzzy",
                 bar_label: str = "tune", shown=lambda record: record["total"]):
        self.label, self.shown = label, shown
        self.bar = None
        self.lines = False
        self._t0, self._n0, self.n = None, initial, initial
        if progress is None:
            progress = True
        if progress and sys.stderr.isatty():
            self.bar = SweepProgress(total=total, initial=initial, unit="eval", file=sys.stderr, desc=bar_label)
        else:
            self.lines = progress
        self.total = total

    def best(self, record: dict | None) -> None:
        if self.bar is not None and record is not None:
            self.bar.set_postfix({"best": f"{self.shown(record):.4g}", "of evaluation": record["evaluation"]},
                                refresh=False)

    def advance(self, best: dict | None) -> None:
        if self._t0 is None:
            self._t0, self._n0 = time.monotonic(), self.n
        self.n += 1
        if self.bar is not None:
            self.best(best)
            self.bar.update(1)

    def rate(self) -> float | None:
        """Evaluations per second since the first of this run finished."""
        if self._t0 is None or self.n - self._n0 < 1:
            return None
        elapsed = time.monotonic() - self._t0
        return (self.n - self._n0) / elapsed if elapsed > 0 else None

    def batch_done(self, b: int, batches: int, best: dict | None) -> None:
        if not self.lines or best is None:
            return
        rate = self.rate()
        print(f"{self.label}: batch {b}/{batches}: {self.n}/{self.total} evaluations, best "
              f"{self.shown(best):.6g} (evaluation {best['evaluation']}), "
              + (f"{rate:.2f} evaluations/s" if rate else "rate ?"), file=sys.stderr, flush=True)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
