"""Python's ``repr`` text of a block of floats, as CSV rows, without calling ``repr`` per float.

``repr`` gives the shortest decimal string that reads back to the same double, but costs
0.3-0.5 us a float. Arrow's cast to string computes the same shortest digits (double-conversion,
about a fifth of that) in its own layout ("1e-05" is "0.00001" there, "1.0" is "1"); a small
compiled pass takes the digits and exponent from Arrow's text and lays them out as ``repr``
does (CPython's ``float_repr_style`` 'short': exponent form when the decimal exponent is below
-4 or above 15, at least two exponent digits, ".0" on integers), joined by commas and newlines.
NaN and infinities are taken from the floats themselves ("nan", "inf", "-inf").
tests/cosim/test_float_text.py compares it with ``repr`` on millions of doubles.
"""

from __future__ import annotations

import math

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc

from controller.compiling import compiled

# The longest repr of a double ("-2.2250738585072014e-308") and its separator.
_MAX_CHARS = 25

_MINUS, _PLUS, _POINT, _ZERO, _E_LOW, _E_HIGH = 45, 43, 46, 48, 101, 69


@compiled
def _exponent(out, o, e):
    """`e` >= 0 with at least two digits at out[o:]; returns the end."""
    n = 2 if e < 100 else 3
    for i in range(n - 1, -1, -1):
        out[o + i] = _ZERO + e % 10
        e //= 10
    return o + n


@compiled(inline=False)
def lay_out(values, n_cols, text, offsets, out):
    """The CSV text of `values` (row-major, `n_cols` a row) into `out`; returns its length.
    text[offsets[i]:offsets[i + 1]] is Arrow's shortest text of values[i]."""
    digits = np.empty(24, np.uint8)
    o = 0
    for i in range(values.size):
        x = values[i]
        if x != x:
            out[o], out[o + 1], out[o + 2] = 110, 97, 110  # nan
            o += 3
        elif math.isinf(x):
            if x < 0:
                out[o] = _MINUS
                o += 1
            out[o], out[o + 1], out[o + 2] = 105, 110, 102  # inf
            o += 3
        else:
            if math.copysign(1.0, x) < 0:
                out[o] = _MINUS
                o += 1
            # Arrow's text: [-]ddd[.ddd][e[+-]ddd]; keep the significant digits and where the
            # point is: x = 0.d1 d2 ... dn * 10**decpt
            j, end = offsets[i], offsets[i + 1]
            if text[j] == _MINUS:
                j += 1
            n, seen, lead, point, exp = 0, 0, 0, -1, 0
            while j < end:
                c = text[j]
                if c == _POINT:
                    point = seen
                elif c == _E_LOW or c == _E_HIGH:
                    j += 1
                    sign = 1
                    if text[j] == _MINUS or text[j] == _PLUS:
                        sign = -1 if text[j] == _MINUS else 1
                        j += 1
                    while j < end:
                        exp = exp * 10 + (text[j] - _ZERO)
                        j += 1
                    exp *= sign
                    break
                else:
                    if n == 0 and c == _ZERO:
                        lead += 1
                    else:
                        digits[n] = c
                        n += 1
                    seen += 1
                j += 1
            if point < 0:
                point = seen
            while n > 0 and digits[n - 1] == _ZERO:
                n -= 1
            if n == 0:  # zero, its sign written above
                out[o], out[o + 1], out[o + 2] = _ZERO, _POINT, _ZERO
                o += 3
            else:
                decpt = point - lead + exp
                if decpt <= -4 or decpt > 16:  # d.ddde[+-]XX
                    out[o] = digits[0]
                    o += 1
                    if n > 1:
                        out[o] = _POINT
                        o += 1
                        for d in range(1, n):
                            out[o] = digits[d]
                            o += 1
                    out[o] = _E_LOW
                    e = decpt - 1
                    out[o + 1] = _MINUS if e < 0 else _PLUS
                    o = _exponent(out, o + 2, abs(e))
                elif decpt <= 0:  # 0.000ddd
                    out[o], out[o + 1] = _ZERO, _POINT
                    o += 2
                    for d in range(-decpt):
                        out[o] = _ZERO
                        o += 1
                    for d in range(n):
                        out[o] = digits[d]
                        o += 1
                elif decpt >= n:  # ddd000.0
                    for d in range(n):
                        out[o] = digits[d]
                        o += 1
                    for d in range(decpt - n):
                        out[o] = _ZERO
                        o += 1
                    out[o], out[o + 1] = _POINT, _ZERO
                    o += 2
                else:  # ddd.ddd
                    for d in range(decpt):
                        out[o] = digits[d]
                        o += 1
                    out[o] = _POINT
                    o += 1
                    for d in range(decpt, n):
                        out[o] = digits[d]
                        o += 1
        out[o] = 10 if (i + 1) % n_cols == 0 else 44  # newline after a row, else a comma
        o += 1
    return o


def csv_rows(block: np.ndarray) -> bytes:
    """The rows of a 2-D float block as CSV lines: ``",".join(map(repr, row)) + "\\n"`` each."""
    block = np.ascontiguousarray(block, dtype=np.float64)
    if block.size == 0:
        return b""
    flat = block.reshape(-1)
    strings = pc.cast(pa.array(flat), pa.string())
    _, offsets, text = strings.buffers()
    offsets = np.frombuffer(offsets, np.int32, count=len(flat) + 1, offset=strings.offset * 4)
    out = np.empty(_MAX_CHARS * flat.size, np.uint8)
    from controller.cosim.common_unit import load
    return out[:load().lay_out(flat, block.shape[1], np.frombuffer(text, np.uint8), offsets, out)].tobytes()
