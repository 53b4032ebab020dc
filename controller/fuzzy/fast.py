"""Fast evaluator of the Table 1 scheduler: the numbers of scikit-fuzzy in about a microsecond.

With 8 evenly spaced triangles (reading.md §A8) an input lies in one segment between two
neighbouring peaks, so it belongs to at most two sets, and at most 2 x 2 = 4 rules fire
(strength = min of the two memberships, Mamdani AND). Each output set's cut is the max of the
strengths of the rules that name it. Between two neighbouring peaks of an output, only the
falling set s (cut a) and the rising set s + 1 (cut b) are non-zero, so with t in [0, 1] across
the segment the aggregated membership is

    f(t) = max(min(a, 1 - t), min(b, t)),

piecewise linear with corners only at t in {1 - a, b, a, 1 - b, 1/2}. The centroid is
integral(x f) / integral(f), summed segment by segment in closed form.

scikit-fuzzy (skfuzzy.control.CrispValueCalculator.find_memberships + defuzzify.centroid)
integrates the polyline through the universe samples joined with the points where each set's
sampled membership crosses its cut (here t = 1 - a and t = b, added by interp_universe_fast).
The only corners it can miss are the crossings of two clipped sets (t = a, 1 - b or 1/2) that
fall strictly between samples; there its polyline takes the chord of the sample cell. The
evaluator adds exactly that chord-minus-corner difference for such cells, so it reproduces the
sampled centroid of a universe of `output_points` = 7 m + 1 points (so that every breakpoint is a
sample, controller.fuzzy.rules) up to rounding, at a cost independent of m.
`output_points=None` gives the exact continuous centroid instead.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .rules import (INPUT_UNIVERSE, N_SETS, OUTPUT_POINTS, OUTPUT_UNIVERSES, OUTPUTS,
                    check_points, read_rules)

N_SEG = N_SETS - 1


@njit(cache=True, inline="always")
def _f(t, a, b):
    return max(min(a, 1.0 - t), min(b, t))


@njit(cache=True)
def _polyline_integrals(ts, n, a, b):
    """(integral f dt, integral t f dt) over the sorted points ts[:n], f linear in between."""
    i0 = 0.0
    i1 = 0.0
    t1 = ts[0]
    f1 = _f(t1, a, b)
    for k in range(1, n):
        t2 = ts[k]
        f2 = _f(t2, a, b)
        h = t2 - t1
        i0 += 0.5 * h * (f1 + f2)
        i1 += h * (t1 * (2.0 * f1 + f2) + t2 * (f1 + 2.0 * f2)) / 6.0
        t1 = t2
        f1 = f2
    return i0, i1


@njit(cache=True)
def _sorted_points(buf, lo, hi, extra, n_extra):
    """buf[0] = lo, the extra points strictly inside (lo, hi) in ascending order, then hi."""
    m = 0
    buf[m] = lo
    m += 1
    for k in range(n_extra):
        c = extra[k]
        if lo < c < hi:
            j = m
            while j > 1 and buf[j - 1] > c:  # insertion sort, at most 5 points
                buf[j] = buf[j - 1]
                j -= 1
            buf[j] = c
            m += 1
    buf[m] = hi
    return m + 1


@njit(cache=True)
def _segment_integrals(a, b, m, buf, corners):
    """Integrals of f over one segment as scikit-fuzzy samples it (m cells; m = 0: exact)."""
    corners[0] = 1.0 - a
    corners[1] = b
    corners[2] = a
    corners[3] = 1.0 - b
    corners[4] = 0.5
    n = _sorted_points(buf, 0.0, 1.0, corners, 5)
    i0, i1 = _polyline_integrals(buf, n, a, b)
    if m == 0:
        return i0, i1
    last_tl = -1.0
    for k in range(2, 5):  # crossings of two clipped sets; 1 - a and b are samples
        c = corners[k]
        if not (0.0 < c < 1.0):
            continue
        j = math.floor(c * m)
        tl = j / m
        tr = (j + 1) / m
        for q in range(2):  # the cut points inserted by scikit-fuzzy split grid cells
            cut = corners[q]
            if 0.0 < cut < 1.0:
                if tl < cut <= c:
                    tl = cut
                if c <= cut < tr:
                    tr = cut
        if not (tl < c < tr) or tl == last_tl:
            continue  # c is a sample, or its cell was corrected already
        last_tl = tl
        n = _sorted_points(buf, tl, tr, corners[2:], 3)
        true0, true1 = _polyline_integrals(buf, n, a, b)
        fl = _f(tl, a, b)
        fr = _f(tr, a, b)
        h = tr - tl
        i0 += 0.5 * h * (fl + fr) - true0
        i1 += h * (tl * (2.0 * fl + fr) + tr * (fl + 2.0 * fr)) / 6.0 - true1
    return i0, i1


@njit(cache=True)
def _memberships(e, lo, width):
    """(segment s, membership in set s, membership in set s + 1) of a clipped input."""
    u = (e - lo) / width
    if u <= 0.0:
        return 0, 1.0, 0.0
    if u >= N_SEG:
        return N_SEG - 1, 0.0, 1.0
    s = min(int(u), N_SEG - 1)
    t = u - s
    return s, 1.0 - t, t


@njit(cache=True)
def fuzzy_gains(e1, e2, table, scale, out_cells):
    """(alpha, beta, lambda, b1) for errors (e1, e2): Table 1, Mamdani min/max, centroid.

    table: (8, 8, 4) output set per (e1 set, e2 set); scale: [input lo, input segment width,
    4 output lo, 4 output segment widths]; out_cells: grid cells per output segment (0: exact).
    """
    if math.isnan(e1) or math.isnan(e2):  # a diverged run: no gains rather than made-up ones
        return math.nan, math.nan, math.nan, math.nan
    s1, mu1a, mu1b = _memberships(e1, scale[0], scale[1])
    s2, mu2a, mu2b = _memberships(e2, scale[0], scale[1])
    n_out = table.shape[2]
    cut = np.zeros((n_out, N_SETS))
    for di in range(2):
        mu1 = mu1a if di == 0 else mu1b
        for dj in range(2):
            mu2 = mu2a if dj == 0 else mu2b
            w = min(mu1, mu2)
            if w > 0.0:
                for o in range(n_out):
                    k = table[s1 + di, s2 + dj, o]
                    if w > cut[o, k]:
                        cut[o, k] = w
    buf = np.empty(8)
    corners = np.empty(5)
    result = np.empty(n_out)
    for o in range(n_out):
        area = 0.0
        moment = 0.0
        for s in range(N_SEG):
            a = cut[o, s]
            b = cut[o, s + 1]
            if a == 0.0 and b == 0.0:
                continue
            i0, i1 = _segment_integrals(a, b, out_cells[o], buf, corners)
            area += i0
            moment += s * i0 + i1
        result[o] = scale[2 + o] + scale[2 + n_out + o] * moment / area
    return result[0], result[1], result[2], result[3]


class FuzzyScheduler:
    """Callable (e1, e2) -> (alpha, beta, lambda, b1), equal to scikit-fuzzy's
    ControlSystemSimulation of paper_control_system() on the same universes."""

    def __init__(self, output_points: int | None = OUTPUT_POINTS, rules=None):
        self.output_points = None if output_points is None else check_points(
            output_points, "output_points")
        self.table = read_rules() if rules is None else np.ascontiguousarray(rules, np.int64)
        if self.table.shape != (N_SETS, N_SETS, len(OUTPUTS)):
            raise ValueError(f"rules must be an (8, 8, 4) array, got {self.table.shape}")
        lo, hi = INPUT_UNIVERSE
        self.scale = np.array([lo, (hi - lo) / N_SEG]
                              + [OUTPUT_UNIVERSES[n][0] for n in OUTPUTS]
                              + [(OUTPUT_UNIVERSES[n][1] - OUTPUT_UNIVERSES[n][0]) / N_SEG
                                 for n in OUTPUTS])
        cells = 0 if output_points is None else (self.output_points - 1) // N_SEG
        self.out_cells = np.full(len(OUTPUTS), cells, dtype=np.int64)

    @property
    def kernel_args(self) -> tuple:
        """The arguments after (e1, e2) of fuzzy_gains, for use inside other compiled code."""
        return self.table, self.scale, self.out_cells

    def __call__(self, e1: float, e2: float) -> tuple[float, float, float, float]:
        return fuzzy_gains(float(e1), float(e2), self.table, self.scale, self.out_cells)


def paper_scheduler(output_points: int | None = OUTPUT_POINTS) -> FuzzyScheduler:
    """The fast evaluator of Table 1 (see the module docstring)."""
    return FuzzyScheduler(output_points)
