"""controller.cosim.float_text: the CSV text of a block of floats is, byte for byte, Python's
``",".join(map(repr, row))`` of every row, over the whole range of doubles."""

from __future__ import annotations

import math

import numpy as np

from controller.cosim.float_text import csv_rows


def _repr_rows(block: np.ndarray) -> bytes:
    return "".join(",".join(map(repr, row)) + "\n" for row in block.tolist()).encode()


def test_the_text_of_special_and_boundary_values_is_reprs():
    values = [0.0, -0.0, math.nan, -math.nan, math.inf, -math.inf, 1.0, -1.0, 0.1, 1 / 3,
              1e-5, 1.5e-5, 1e-4, 0.00012, 9.999999999999999e-5,  # repr's switch to exponents below
              1e15, 1e16, 1.5e16, 9999999999999998.0, 2.0 ** 53, 1e22, 1e23, 123456789012345680.0,
              5e-324, -5e-324, 2.2250738585072014e-308, 2.225073858507201e-308, 1.7976931348623157e308,
              1e100, 1e-100, 100.0, 1234.5, 92.85714285714286, -7.131048204795966e-06]
    block = np.array(values).reshape(-1, 1)
    assert csv_rows(block) == _repr_rows(block)
    assert csv_rows(block.reshape(1, -1)) == _repr_rows(block.reshape(1, -1))


def test_a_million_doubles_of_every_kind_are_written_as_repr_writes_them():
    rng = np.random.default_rng(20261216)
    n = 250_000
    every_bit_pattern = rng.integers(0, 2 ** 64, n, dtype=np.uint64).view(np.float64)
    every_magnitude = rng.standard_normal(n) * 10.0 ** rng.integers(-30, 30, n)
    short_decimals = rng.integers(-10 ** 6, 10 ** 6, n) / rng.choice([1, 2, 8, 10, 100, 1000, 10 ** 7], n)
    near_one_step = 1e-4 * rng.integers(0, 10 ** 6, n)  # as the times of a run, t = k h
    for values in (every_bit_pattern, every_magnitude, short_decimals, near_one_step):
        block = values.reshape(-1, 25)
        assert csv_rows(block) == _repr_rows(block)


def test_an_empty_block_is_no_text_and_a_block_of_other_floats_is_taken_as_doubles():
    assert csv_rows(np.empty((0, 24))) == b""
    assert csv_rows(np.array([[0.5, 2]], dtype=np.float32)) == b"0.5,2.0\n"
