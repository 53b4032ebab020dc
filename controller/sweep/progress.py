"""The sweep's progress bar, whose time left comes from the rate at which points finish.

tqdm's own rate counts from when the bar appeared, so the start of the cluster and each
worker's first imports weigh on it for many points (the smoothed rate forgets them slowly,
the plain average never). Here the clock starts at the first result: the rate is the points
finished since then over the time since then, and the time left stays "?" until a second
result has come.
"""

from __future__ import annotations

import sys
import time

from tqdm import tqdm


class SweepProgress(tqdm):
    """A tqdm bar of points; ``clock`` (seconds) is what the rate is measured with."""

    def __init__(self, *args, clock=time.monotonic, **kwargs):
        self._clock = clock
        self._first: tuple[float, float] | None = None  # (time, n) at the first result
        super().__init__(*args, **kwargs)

    def update(self, n=1):
        if self._first is None:
            self._first = (self._clock(), self.n + n)
        return super().update(n)

    @property
    def real_rate(self) -> float | None:
        """Points per second since the first result, or None before a second one."""
        if self._first is None:
            return None
        t0, n0 = self._first
        elapsed = self._clock() - t0
        return (self.n - n0) / elapsed if self.n > n0 and elapsed > 0 else None

    @property
    def format_dict(self):
        d = super().format_dict
        d["rate"] = self.real_rate or 0.0  # 0, not None: tqdm replaces None by its own average
        return d


def progress_bar(total: int, initial: int, progress: bool | None) -> SweepProgress | None:
    """A bar on stderr (default: when stderr is a terminal), or None."""
    if progress is None:
        progress = sys.stderr.isatty()
    if not progress:
        return None
    return SweepProgress(total=total, initial=initial, unit="pt", file=sys.stderr, desc="sweep")
