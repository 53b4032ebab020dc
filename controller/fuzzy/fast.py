"""Fast evaluator of the Table 1 scheduler: the numbers of scikit-fuzzy in about a microsecond.

With 8 evenly spaced triangles (docs/paper.md §A8) an input lies in one segment between two
neighbouring peaks, so it belongs to at most two sets, and at most 2 x 2 = 4 rules fire
(strength = min of the two memberships, Mamdani AND). Each output set's cut is the max of the
strengths of the rules that name it. Between two neighbouring peaks of an output, only the
falling set s (cut a) and the rising set s + 1 (cut b) are non-zero, so with t in [0, 1] across
the segment the aggregated membership is

    f(t) = max(min(a, 1 - t), min(b, t)),

piecewise linear with corners at t = 1 - a, t = b and where the two clipped sets cross
(t = a, 1 - b or 1/2). The centroid integral(x f) / integral(f) is summed segment by segment
in closed form.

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


@njit(cache=True, inline="always")
def _trapezoid(t1, f1, t2, f2):
    """(integral f dt, integral t f dt) of the line from (t1, f1) to (t2, f2)."""
    h = t2 - t1
    return 0.5 * h * (f1 + f2), h * (t1 * (2.0 * f1 + f2) + t2 * (f1 + 2.0 * f2)) / 6.0


@njit(cache=True)
def _segment_integrals(a, b, m):
    """(integral f dt, integral t f dt) over one segment as scikit-fuzzy samples it with m
    cells (m = 0: exactly). f is one of three polylines, by which clipped set is on top where
    the falling set s (cut a) and the rising set s + 1 (cut b) meet, at t = tc:
    a, b >= 1/2: a | 1 - t | t | b, tc = 1/2;  a < 1/2, a <= b: a | t | b, tc = a;
    otherwise (b < a, b < 1/2): a | 1 - t | b, tc = 1 - b.
    """
    if a >= 0.5 and b >= 0.5:
        tc = 0.5
        i0, i1 = _trapezoid(0.0, a, 1.0 - a, a)
        j0, j1 = _trapezoid(1.0 - a, a, 0.5, 0.5)
        k0, k1 = _trapezoid(0.5, 0.5, b, b)
        l0, l1 = _trapezoid(b, b, 1.0, b)
    elif a <= b:
        tc = a
        i0, i1 = _trapezoid(0.0, a, a, a)
        j0, j1 = 0.0, 0.0
        k0, k1 = _trapezoid(a, a, b, b)
        l0, l1 = _trapezoid(b, b, 1.0, b)
    else:
        tc = 1.0 - b
        i0, i1 = _trapezoid(0.0, a, 1.0 - a, a)
        j0, j1 = 0.0, 0.0
        k0, k1 = _trapezoid(1.0 - a, a, tc, b)
        l0, l1 = _trapezoid(tc, b, 1.0, b)
    i0 += j0 + k0 + l0
    i1 += j1 + k1 + l1
    if m == 0 or not (0.0 < tc < 1.0):
        return i0, i1
    # scikit-fuzzy's polyline takes the chord of the sample cell around the corner tc; the
    # cut points 1 - a and b are samples too and may narrow that cell.
    j = math.floor(tc * m)
    tl = j / m
    tr = (j + 1) / m
    for cut in (1.0 - a, b):
        if 0.0 < cut < 1.0:
            if tl < cut <= tc:
                tl = cut
            if tc <= cut < tr:
                tr = cut
    if not (tl < tc < tr):
        return i0, i1
    fl = _f(tl, a, b)
    fc = _f(tc, a, b)
    fr = _f(tr, a, b)
    c0, c1 = _trapezoid(tl, fl, tr, fr)
    l0, l1 = _trapezoid(tl, fl, tc, fc)
    r0, r1 = _trapezoid(tc, fc, tr, fr)
    return i0 + c0 - l0 - r0, i1 + c1 - l1 - r1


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
    result = np.empty(n_out)
    for o in range(n_out):
        area = 0.0
        moment = 0.0
        for s in range(N_SEG):
            a = cut[o, s]
            b = cut[o, s + 1]
            if a == 0.0 and b == 0.0:
                continue
            i0, i1 = _segment_integrals(a, b, out_cells[o])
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
