"""The layout of the fuzzy variables (docs/paper.md §7, §A8): names, set counts, Table 1's
universes and the universe resolution. The schedulers themselves, Table 1 included, are data
(controller.fuzzy.scheduler_file).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

N_SETS = 8
INPUTS = ("e1", "e2")
INPUT_UNIVERSE = (-0.05, 0.05)  # rad
OUTPUTS = ("alpha", "beta", "lambda", "b1")
OUTPUT_UNIVERSES = {"alpha": (0.0, 250.0), "beta": (-500.0, 500.0),
                    "lambda": (-200.0, 200.0), "b1": (0.0, 500.0)}
# Set names of the paper, from negative/low to positive/high (te is lambda).
SET_PREFIX = {"e1": "e1", "e2": "e2", "alpha": "a", "beta": "be", "lambda": "te", "b1": "b1"}

# Universe resolution. With 8 evenly spaced triangles the breakpoints are lo + k (hi - lo) / 7;
# a universe of 7 m + 1 points contains all of them, so scikit-fuzzy's sampled triangles are the
# exact triangles and interpolated input memberships are exact at any m: the inputs need few
# points (m = 100). For the outputs, scikit-fuzzy's centroid is that of the polyline through the
# universe samples (plus the points where a set is cut); it misses only the corners where two
# clipped sets cross between samples, an error falling as 1/m^2. Against the exact continuous
# centroid, the largest error over 2000 inputs is 1e-3 of the output range at 71 points,
# 1e-5 at 701 and 9e-8 at 7001 (benchmarks/bench_controller.py). 7001 points (m = 1000) is the
# default: below 1e-6 of the range, while a scikit-fuzzy compute() still costs only tens of ms.
# The fast evaluator reproduces the sampled centroid at any m for the same cost.
INPUT_POINTS = 7 * 100 + 1
OUTPUT_POINTS = 7 * 1000 + 1


def set_names(variable: str) -> list[str]:
    return [f"{SET_PREFIX[variable]}{k}" for k in range(1, N_SETS + 1)]


def triangle_breakpoints(universe: np.ndarray) -> list[list[float]]:
    """[a, b, c] of the 8 evenly spaced triangles of docs/paper.md §A8 on a universe of 7 m + 1
    points: the peaks are every m-th sample, the end sets peak at the universe's ends (as
    scikit-fuzzy's automf lays them out).

    The breakpoints are the universe's own samples, not lo + k (hi - lo) / 7 computed anew: then
    every membership is exactly 0 or 1 at a breakpoint. Otherwise rounding leaves memberships
    of ~1e-16 where they should be 0, scikit-fuzzy turns those into cuts of ~1e-16, inserts
    a spurious sample somewhere in the neighbouring cell, and its centroid moves by up to a few
    1e-6 of the output range (seen at 701 points).
    """
    m = (len(universe) - 1) // (N_SETS - 1)
    peaks = [float(v) for v in universe[::m]]
    step = peaks[1] - peaks[0]
    left = [peaks[0] - step] + peaks[:-1]
    right = peaks[1:] + [peaks[-1] + step]
    return [[a, b, c] for a, b, c in zip(left, peaks, right)]


def check_points(points: int, what: str) -> int:
    points = int(points)
    if points < N_SETS or (points - 1) % (N_SETS - 1):
        raise ValueError(f"{what} must be 7 m + 1 points (m >= 1) so that the universe holds "
                         f"every breakpoint of the sets, got {points}")
    return points


def read_rules(path: Path | str | None = None) -> np.ndarray:
    """The rules of a scheduler file (default Table 1, controller/fuzzy/table1.toml) as an
    (8, 8, 4) int array: [e1 set, e2 set, output] -> output set, all 0-based, outputs in
    OUTPUTS order."""
    from .scheduler_file import TABLE1_FILE, load_scheduler
    return np.array(load_scheduler(TABLE1_FILE if path is None else path).rules)
