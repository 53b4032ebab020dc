"""Fast evaluator of the Table 1 scheduler: the numbers of scikit-fuzzy in about 0.13 µs a call
inside compiled code (benchmarks/bench_controller.py).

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

from controller.compiling import compiled

from .rules import INPUTS, N_SETS, OUTPUT_POINTS, OUTPUTS, check_points

N_SEG = N_SETS - 1
# The lowest set bit of each N_SEG-bit mask of segments (a constant array inside compiled code)
LOWEST_BIT = np.array([(m & -m).bit_length() - 1 for m in range(1 << N_SEG)], dtype=np.int64)

# A scheduler's numbers `f`, from f[o] on (fuzzy_gains): per input (lo, segment width); per
# output a block of (lo, segment width, 1.0 if the centres are evenly spaced else 0.0, the 8
# centres); the output set of each rule (e1 set, e2 set, output), row-major; per output the
# grid cells of a segment (0: the exact centroid). Integers are stored as floats.
OUT_BLOCK = 3 + N_SETS
LAYOUT: tuple[tuple[str, int], ...] = (
    ("inputs", 2 * len(INPUTS)),
    ("outputs", OUT_BLOCK * len(OUTPUTS)),
    ("rules", N_SETS * N_SETS * len(OUTPUTS)),
    ("cells", len(OUTPUTS)),
)
F_OUTPUTS = 2 * len(INPUTS)
F_RULES = F_OUTPUTS + OUT_BLOCK * len(OUTPUTS)
F_CELLS = F_RULES + N_SETS * N_SETS * len(OUTPUTS)
F_SIZE = F_CELLS + len(OUTPUTS)
N_OUT = len(OUTPUTS)


def pack(spec, output_points: int | None = OUTPUT_POINTS) -> np.ndarray:
    """The numbers f of a SchedulerSpec for fuzzy_gains (layout above)."""
    from .scheduler_file import evenly_spaced
    values = []
    for n in INPUTS:
        lo, hi = spec.inputs[n]
        values += [lo, (hi - lo) / N_SEG]
    for n in OUTPUTS:
        c = spec.centres[n]
        values += [c[0], (c[-1] - c[0]) / N_SEG, 1.0 if evenly_spaced(c) else 0.0, *c]
    values += np.asarray(spec.rules, dtype=np.int64).ravel().tolist()
    cells = 0 if output_points is None else (output_points - 1) // N_SEG
    values += [cells] * len(OUTPUTS)
    f = np.array(values, dtype=np.float64)
    assert len(f) == F_SIZE
    return f


def unpack(f) -> dict:
    """pack's numbers by name: {"e1": (lo, width), ..., "alpha": (lo, width, even, centres),
    "rules": (8, 8, 4) int array, "cells": per output}."""
    out = {n: (float(f[2 * i]), float(f[2 * i + 1])) for i, n in enumerate(INPUTS)}
    for o, n in enumerate(OUTPUTS):
        b = F_OUTPUTS + o * OUT_BLOCK
        out[n] = (float(f[b]), float(f[b + 1]), bool(f[b + 2]),
                  tuple(float(v) for v in f[b + 3:b + 3 + N_SETS]))
    out["rules"] = np.asarray(f[F_RULES:F_CELLS], dtype=np.int64).reshape(N_SETS, N_SETS, N_OUT)
    out["cells"] = tuple(int(c) for c in f[F_CELLS:F_SIZE])
    return out


@compiled(inline=False)
def _f(t, a, b):
    return max(min(a, 1.0 - t), min(b, t))


@compiled(inline=False)
def _trapezoid(t1, f1, t2, f2):
    """(integral f dt, integral t f dt) of the line from (t1, f1) to (t2, f2)."""
    h = t2 - t1
    return 0.5 * h * (f1 + f2), h * (t1 * (2.0 * f1 + f2) + t2 * (f1 + 2.0 * f2)) / 6.0


@compiled(inline=False)
def _flat(x, a):
    """_trapezoid(0, a, x, a) for a > 0, x >= 0 without its zero terms (0 * y = +0, +0 + y = y)."""
    return 0.5 * x * (a + a), x * (x * (2.0 * a + a)) / 6.0


@compiled
def _rising(b):
    """(integral f dt, integral t f dt) over a segment where only the rising set is cut (at b > 0):
    _trapezoid(0, 0, b, b) + _trapezoid(b, b, 1, b) without the zero terms."""
    h = 1.0 - b
    t = 2.0 * b + b
    return 0.5 * b * b + 0.5 * h * (b + b), b * (b * (2.0 * b)) / 6.0 + h * (b * t + t) / 6.0


@compiled
def _falling(a):
    """The same where only the falling set is cut (at a > 0):
    _trapezoid(0, a, 1 - a, a) + _trapezoid(1 - a, a, 1, 0) without the zero terms."""
    u = 1.0 - a
    h = 1.0 - u
    i0, i1 = _flat(u, a)
    return i0 + 0.5 * h * a, i1 + h * (u * (2.0 * a) + a) / 6.0


@compiled
def _crossing(a, b, m):
    """The same where both sets are cut (a, b > 0), as scikit-fuzzy samples it with m cells
    (m = 0: exactly). f is one of three polylines, by which clipped set is on top where the
    falling and the rising set meet, at the corner (tc, fc):
    a, b >= 1/2: a | 1 - t | t | b, corner (1/2, 1/2);  a < 1/2, a <= b: a | t | b, corner (a, a);
    otherwise (b < a, b < 1/2): a | 1 - t | b, corner (1 - b, f(1 - b)).
    (The first only at a = b = 1/2: at most one rule is stronger than 1/2.) The sums are those
    of the polyline (0, a) (x1, a) (x2, y2) (x3, b) (1, b), whose piece from x1 to x2 has zero
    width in the last two cases: it adds exactly +0, so it is left out there.
    """
    rising = False
    if (a >= 0.5) & (b >= 0.5):
        tc = fc = 0.5
        i0, i1 = _flat(1.0 - a, a)
        j0, j1 = _trapezoid(1.0 - a, a, 0.5, 0.5)
        k0, k1 = _trapezoid(0.5, 0.5, b, b)
        l0, l1 = _trapezoid(b, b, 1.0, b)
        i0 += j0 + k0 + l0
        i1 += j1 + k1 + l1
    else:
        rising = a <= b
        if rising:
            x1 = tc = fc = a  # = x2 = y2
            x3 = b
        else:
            x1 = 1.0 - a
            x3 = tc = 1.0 - b
            fc = _f(tc, a, b)
        i0, i1 = _flat(x1, a)
        k0, k1 = _trapezoid(x1, a, x3, b)
        l0, l1 = _trapezoid(x3, b, 1.0, b)
        i0 += k0 + l0
        i1 += k1 + l1
    if m == 0:
        return i0, i1
    # scikit-fuzzy's polyline takes the chord of the sample cell around the corner tc (here
    # strictly inside the segment); the cut points 1 - a and b are samples too and may narrow
    # that cell.
    j = float(math.floor(tc * m))  # j / m: the quotient of the same two doubles as int / int
    tl = j / m
    tr = (j + 1.0) / m
    for cut in (1.0 - a, b):
        inside = (0.0 < cut) & (cut < 1.0)
        tl = cut if inside & (tl < cut) & (cut <= tc) else tl
        tr = cut if inside & (tc <= cut) & (cut < tr) else tr
    if not ((tl < tc) & (tc < tr)):
        return i0, i1
    # With the rising set on top, f is a left of the corner (tl < a < 1/2) and t right of it
    # up to b (tc < tr <= b), exactly.
    fl = a if rising else _f(tl, a, b)
    fr = tr if rising else _f(tr, a, b)
    c0, c1 = _trapezoid(tl, fl, tr, fr)
    l0, l1 = _trapezoid(tl, fl, tc, fc)
    r0, r1 = _trapezoid(tc, fc, tr, fr)
    return i0 + c0 - l0 - r0, i1 + c1 - l1 - r1


@compiled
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


@compiled(inline=False)
def _cut(k, k0, k1, k2, k3, b0, b1, b2, b3):
    """Cut of output set k: the largest strength among the four rules that name it (0: none),
    for rules given strongest first, so the first that names k."""
    return b0 if k0 == k else b1 if k1 == k else b2 if k2 == k else b3 if k3 == k else 0.0


@compiled(inline=False)
def _ordered(x, y):
    """Two rules (strength, e1 set, e2 set), the stronger first."""
    return (x, y) if x[0] >= y[0] else (y, x)


# error_model="numpy": no division here is by zero (width > 0, area > 0, m > 0 where divided
# by), and without Python's zero-division checks Numba also drops the reference counting of
# the array.
@compiled(inline=False, error_model="numpy")
def fuzzy_gains(e1, e2, f, o):
    """(alpha, beta, lambda, b1) for errors (e1, e2): Table 1 (or a scheduler file's rules),
    Mamdani min/max, centroid; the scheduler's numbers are f[o:o + F_SIZE] (LAYOUT above).

    It runs at every control step of the compiled loop, so it allocates nothing. Per output,
    only the segments next to a cut set are visited (a bit mask, lowest first), in increasing
    order, so the sums round as a sweep over all seven would; each cut is found once. The
    outputs are one loop rather than four inlined copies, which compile four times longer and
    run slower.
    """
    if math.isnan(e1) or math.isnan(e2):  # a diverged run: no gains rather than made-up ones
        return math.nan, math.nan, math.nan, math.nan
    s1, mu1a, mu1b = _memberships(e1, f[o], f[o + 1])
    s2, mu2a, mu2b = _memberships(e2, f[o + 2], f[o + 3])
    rules = o + F_RULES
    # The four rules around (s1, s2) as (strength, e1 set, e2 set), sorted
    # strongest first by a sorting network, once for the four outputs.
    ra = (min(mu1a, mu2a), s1, s2)
    rb = (min(mu1a, mu2b), s1, s2 + 1)
    rc = (min(mu1b, mu2a), s1 + 1, s2)
    rd = (min(mu1b, mu2b), s1 + 1, s2 + 1)
    ra, rb = _ordered(ra, rb)
    rc, rd = _ordered(rc, rd)
    ra, rc = _ordered(ra, rc)
    rb, rd = _ordered(rb, rd)
    rb, rc = _ordered(rb, rc)
    (b0, p0, q0), (b1, p1, q1), (b2, p2, q2), (b3, p3, q3) = ra, rb, rc, rd
    r0 = r1 = r2 = r3 = 0.0
    for j in range(N_OUT):
        # The output set of each rule; a rule of zero strength names none (N_SETS matches no k
        # in _cut). The strongest rule's strength is >= 1/2: one membership of each input is.
        k0 = int(f[rules + (p0 * N_SETS + q0) * N_OUT + j])
        k1 = int(f[rules + (p1 * N_SETS + q1) * N_OUT + j]) if b1 > 0 else N_SETS
        k2 = int(f[rules + (p2 * N_SETS + q2) * N_OUT + j]) if b2 > 0 else N_SETS
        k3 = int(f[rules + (p3 * N_SETS + q3) * N_OUT + j]) if b3 > 0 else N_SETS
        cut = (1 << k0) | (1 << k1) | (1 << k2) | (1 << k3)
        # Segment s lies between sets s (falling, cut a) and s + 1 (rising, cut b); those next
        # to a cut set, as bits.
        segments = (cut | (cut >> 1)) & ((1 << N_SEG) - 1)
        m = int(f[o + F_CELLS + j])
        base = o + F_OUTPUTS + j * OUT_BLOCK
        even = f[base + 2] != 0.0
        area = 0.0
        moment = 0.0
        b = _cut(0, k0, k1, k2, k3, b0, b1, b2, b3) if cut & 1 else 0.0
        while segments:
            s = int(LOWEST_BIT[segments])
            segments &= segments - 1
            a = b  # if set s is cut, s = 0 or segment s - 1 was the last one visited
            if cut & (2 << s):
                b = _cut(s + 1, k0, k1, k2, k3, b0, b1, b2, b3)
                i0, i1 = _crossing(a, b, m) if cut & (1 << s) else _rising(b)
            else:
                i0, i1 = _falling(a)
            if even:  # in units of the common width, as the expression below expects
                area += i0
                moment += s * i0 + i1
            else:  # x = c_s + w t on segment s of width w: dx = w dt
                c = f[base + 3 + s]
                w = f[base + 4 + s] - c
                area += w * i0
                moment += w * (c * i0 + w * i1)
        r = f[base] + f[base + 1] * moment / area if even else moment / area
        if j == 0:
            r0 = r
        elif j == 1:
            r1 = r
        elif j == 2:
            r2 = r
        else:
            r3 = r
    return r0, r1, r2, r3


class FuzzyScheduler:
    """Callable (e1, e2) -> (alpha, beta, lambda, b1) of a SchedulerSpec (default Table 1), equal
    to scikit-fuzzy's ControlSystemSimulation of the same spec on a universe of `output_points`
    (controller.fuzzy.reference); output_points=None: the exact continuous centroid."""

    def __init__(self, output_points: int | None = OUTPUT_POINTS, rules=None, spec=None):
        from .scheduler_file import SchedulerSpec
        self.output_points = None if output_points is None else check_points(
            output_points, "output_points")
        spec = SchedulerSpec.table1() if spec is None else spec
        if rules is not None:
            rules = np.asarray(rules)
            if rules.shape != (N_SETS, N_SETS, len(OUTPUTS)):
                raise ValueError(f"rules must be an (8, 8, 4) array, got {rules.shape}")
            spec = SchedulerSpec(spec.description, spec.inputs, spec.centres, rules)
        self.spec = spec
        self.numbers = pack(spec, self.output_points)  # f of fuzzy_gains
        self._numbers = tuple(self.numbers.tolist())   # Python indexes floats faster

    def __call__(self, e1: float, e2: float) -> tuple[float, float, float, float]:
        return fuzzy_gains(float(e1), float(e2), self._numbers, 0)


def paper_scheduler(output_points: int | None = OUTPUT_POINTS) -> FuzzyScheduler:
    """The fast evaluator of Table 1 (see the module docstring)."""
    return FuzzyScheduler(output_points)
