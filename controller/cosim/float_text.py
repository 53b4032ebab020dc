"""Python's ``repr`` text of a block of floats, as CSV rows, without calling ``repr`` per float.

``repr`` writes the shortest decimal that reads back to the same double (the closest of them),
and costs 0.3-0.5 us a float. Here Ryu (Ulf Adams, PLDI 2018: the shortest digits from two
128-bit products with exact tables) computes the same digits in compiled code, and they are
laid out as ``repr`` does (CPython's 'r' format: exponent form when the decimal exponent is
below -4 or above 15, at least two exponent digits, ".0" on integers; "nan", "inf", "-inf",
"-0.0"), joined by commas and newlines: about 20 times faster than ``repr``.
tests/cosim/test_float_text.py compares it with ``repr`` on a million doubles of every kind.
"""

from __future__ import annotations

import math

import numpy as np
from numba import int64, njit

# The longest repr of a double ("-2.2250738585072014e-308") and its separator.
_MAX_CHARS = 25
_MINUS, _PLUS, _POINT, _ZERO, _E = 45, 43, 46, 48, 101

POW5_INV_BITCOUNT = 125
POW5_BITCOUNT = 125

def _tables() -> tuple[np.ndarray, np.ndarray]:
    """Ryu's tables, exact from Python's integers: 2**j / 5**i rounded up (negative decimal
    exponents) and 5**i's top 125 bits (positive), each as (low, high) 64-bit words."""
    inv = np.zeros((342, 2), np.uint64)
    for i in range(342):
        p = 5 ** i
        j = p.bit_length() - 1 + POW5_INV_BITCOUNT
        v = (1 << j) // p + 1
        inv[i, 0] = v & ((1 << 64) - 1); inv[i, 1] = v >> 64
    pos = np.zeros((326, 2), np.uint64)
    for i in range(326):
        p = 5 ** i
        s = p.bit_length() - POW5_BITCOUNT
        v = p >> s if s >= 0 else p << -s
        pos[i, 0] = v & ((1 << 64) - 1); pos[i, 1] = v >> 64
    return inv, pos

_POW5_INV_SPLIT, _POW5_SPLIT = _tables()
_M32 = np.uint64(0xFFFFFFFF)
_S32 = np.uint64(32)

@njit(cache=True, inline="always")
def _umul128(a, b):
    a_lo = a & _M32; a_hi = a >> _S32
    b_lo = b & _M32; b_hi = b >> _S32
    b00 = a_lo * b_lo; b01 = a_lo * b_hi; b10 = a_hi * b_lo; b11 = a_hi * b_hi
    mid1 = b10 + (b00 >> _S32)
    mid2 = b01 + (mid1 & _M32)
    hi = b11 + (mid1 >> _S32) + (mid2 >> _S32)
    lo = (mid2 << _S32) | (b00 & _M32)
    return hi, lo

@njit(cache=True, inline="always")
def _mul_shift(m, mul0, mul1, j):
    # ((m * mul) >> j), mul = mul1 * 2**64 + mul0, 64 <= j < 128
    hi0, lo0 = _umul128(m, mul0)
    hi2, lo2 = _umul128(m, mul1)
    s_lo = lo2 + hi0
    s_hi = hi2 + (np.uint64(1) if s_lo < lo2 else np.uint64(0))
    s = np.uint64(j - 64)
    if s == 0:
        return s_lo
    return (s_lo >> s) | (s_hi << (np.uint64(64) - s))

@njit(cache=True, inline="always")
def _pow5bits(e):
    return ((e * 1217359) >> 19) + 1

@njit(cache=True, inline="always")
def _pow5_factor(v):
    count = 0
    five = np.uint64(5)
    while v % five == 0:
        v //= five
        count += 1
    return count

@njit(cache=True)
def _shortest(bits, inv, pos):
    """(digits, exponent) with |x| = digits * 10**exponent, digits as few as round-trip needs
    (the closest such, ties to even), for the finite nonzero double x of these bits."""
    one = np.uint64(1)
    mant = bits & np.uint64((1 << 52) - 1)
    iexp = int64((bits >> np.uint64(52)) & np.uint64(0x7FF))
    if iexp == 0:
        e2 = 1 - 1023 - 52 - 2
        m2 = mant
    else:
        e2 = iexp - 1023 - 52 - 2
        m2 = (one << np.uint64(52)) | mant
    even = (m2 & one) == 0
    accept = even
    mv = np.uint64(4) * m2
    mm_shift = np.uint64(1) if (mant != 0 or iexp <= 1) else np.uint64(0)
    vm_tz = False
    vr_tz = False
    if e2 >= 0:
        q = ((e2 * 78913) >> 18) - (1 if e2 > 3 else 0)
        e10 = q
        k = POW5_INV_BITCOUNT + _pow5bits(q) - 1
        i = -e2 + q + k
        m0 = inv[q, 0]; m1 = inv[q, 1]
        vr = _mul_shift(mv, m0, m1, i)
        vp = _mul_shift(mv + np.uint64(2), m0, m1, i)
        vm = _mul_shift(mv - one - mm_shift, m0, m1, i)
        if q <= 21:
            if mv % np.uint64(5) == 0:
                vr_tz = _pow5_factor(mv) >= q
            elif accept:
                vm_tz = _pow5_factor(mv - one - mm_shift) >= q
            else:
                vp -= np.uint64(1) if _pow5_factor(mv + np.uint64(2)) >= q else np.uint64(0)
    else:
        q = ((-e2 * 732923) >> 20) - (1 if -e2 > 1 else 0)
        e10 = q + e2
        i = -e2 - q
        k = _pow5bits(i) - POW5_BITCOUNT
        j = q - k
        m0 = pos[i, 0]; m1 = pos[i, 1]
        vr = _mul_shift(mv, m0, m1, j)
        vp = _mul_shift(mv + np.uint64(2), m0, m1, j)
        vm = _mul_shift(mv - one - mm_shift, m0, m1, j)
        if q <= 1:
            vr_tz = True
            if accept:
                vm_tz = mm_shift == one
            else:
                vp -= one
        elif q < 63:
            vr_tz = (mv & ((one << np.uint64(q)) - one)) == 0
    removed = 0
    last = np.uint64(0)
    ten = np.uint64(10)
    if vm_tz or vr_tz:
        while vp // ten > vm // ten:
            vm_tz = vm_tz and (vm % ten == 0)
            vr_tz = vr_tz and (last == 0)
            last = vr % ten
            vr //= ten; vp //= ten; vm //= ten
            removed += 1
        if vm_tz:
            while vm % ten == 0:
                vr_tz = vr_tz and (last == 0)
                last = vr % ten
                vr //= ten; vp //= ten; vm //= ten
                removed += 1
        if vr_tz and last == 5 and vr % np.uint64(2) == 0:
            last = np.uint64(4)
        up = (vr == vm and (not accept or not vm_tz)) or last >= 5
        out = vr + (one if up else np.uint64(0))
    else:
        round_up = False
        while vp // ten > vm // ten:
            round_up = vr % ten >= 5
            vr //= ten; vp //= ten; vm //= ten
            removed += 1
        out = vr + (one if (vr == vm or round_up) else np.uint64(0))
    return out, e10 + removed


@njit(cache=True)
def _exponent(out, o, e):
    """`e` >= 0 with at least two digits at out[o:]; returns the end."""
    n = 2 if e < 100 else 3
    for i in range(n - 1, -1, -1):
        out[o + i] = _ZERO + e % 10
        e //= 10
    return o + n


@njit(cache=True)
def _lay_out(values, n_cols, inv, pos, out):
    """The CSV text of `values` (row-major, `n_cols` a row) into `out`; returns its length."""
    digits = np.empty(20, np.uint8)
    bits = values.view(np.uint64)
    ten = np.uint64(10)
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
        elif x == 0.0:
            if math.copysign(1.0, x) < 0:
                out[o] = _MINUS
                o += 1
            out[o], out[o + 1], out[o + 2] = _ZERO, _POINT, _ZERO
            o += 3
        else:
            if x < 0:
                out[o] = _MINUS
                o += 1
            d, e10 = _shortest(bits[i], inv, pos)
            n = 0  # the digits, most significant first, trailing zeros dropped
            while d % ten == 0:
                d //= ten
                e10 += 1
            while d > 0:
                digits[n] = _ZERO + int64(d % ten)
                d //= ten
                n += 1
            for a in range(n // 2):
                digits[a], digits[n - 1 - a] = digits[n - 1 - a], digits[a]
            decpt = n + e10  # |x| = 0.d1 d2 ... dn * 10**decpt
            if decpt <= -4 or decpt > 16:  # d.ddde[+-]XX
                out[o] = digits[0]
                o += 1
                if n > 1:
                    out[o] = _POINT
                    o += 1
                    for a in range(1, n):
                        out[o] = digits[a]
                        o += 1
                out[o] = _E
                e = decpt - 1
                out[o + 1] = _MINUS if e < 0 else _PLUS
                o = _exponent(out, o + 2, abs(e))
            elif decpt <= 0:  # 0.000ddd
                out[o], out[o + 1] = _ZERO, _POINT
                o += 2
                for a in range(-decpt):
                    out[o] = _ZERO
                    o += 1
                for a in range(n):
                    out[o] = digits[a]
                    o += 1
            elif decpt >= n:  # ddd000.0
                for a in range(n):
                    out[o] = digits[a]
                    o += 1
                for a in range(decpt - n):
                    out[o] = _ZERO
                    o += 1
                out[o], out[o + 1] = _POINT, _ZERO
                o += 2
            else:  # ddd.ddd
                for a in range(decpt):
                    out[o] = digits[a]
                    o += 1
                out[o] = _POINT
                o += 1
                for a in range(decpt, n):
                    out[o] = digits[a]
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
    out = np.empty(_MAX_CHARS * flat.size, np.uint8)
    return out[:_lay_out(flat, block.shape[1], _POW5_INV_SPLIT, _POW5_SPLIT, out)].tobytes()
