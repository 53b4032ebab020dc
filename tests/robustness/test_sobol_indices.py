"""The Sobol-index wrapper on a function whose indices are known in closed form, with the
samples of a box: Ishigami's, f = sin x1 + 7 sin^2 x2 + 0.1 x3^4 sin x1 on [-pi, pi]^3."""

import math
import textwrap
from pathlib import Path

import numpy as np
import pytest

from controller.robustness.analysis import sobol_indices
from controller.robustness.box import load_box

FIG19 = Path(__file__).resolve().parents[2] / "scenarios" / "fig19.toml"

# Ishigami & Homma (1990), a = 7, b = 0.1; the closed forms (e.g. Saltelli et al., Global
# Sensitivity Analysis: The Primer, 2008, §4.3): V = a^2/8 + b pi^4/5 + b^2 pi^8/18 + 1/2,
# V1 = (1 + b pi^4/5)^2 / 2, V2 = a^2/8, V13 = b^2 pi^8 (1/18 - 1/50), V3 = V12 = V23 = 0
A, B = 7.0, 0.1
V1 = (1 + B * math.pi ** 4 / 5) ** 2 / 2
V2 = A ** 2 / 8
V13 = B ** 2 * math.pi ** 8 * (1 / 18 - 1 / 50)
V = V1 + V2 + V13
EXPECTED = {"S1": [V1 / V, V2 / V, 0.0], "ST": [(V1 + V13) / V, V2 / V, V13 / V]}


def test_the_expected_values_are_the_literatures():
    # the values usually quoted: S = 0.3139, 0.4424, 0; ST = 0.5576, 0.4424, 0.2437
    assert EXPECTED["S1"] == pytest.approx([0.3139, 0.4424, 0.0], abs=5e-5)
    assert EXPECTED["ST"] == pytest.approx([0.5576, 0.4424, 0.2437], abs=5e-5)


def test_ishigami_indices_from_a_boxs_saltelli_samples(tmp_path):
    box_file = tmp_path / "ishigami.toml"
    factors = "".join(f'[factors.x{i + 1}]\nkey = "plant.{key}"\nlow = {-math.pi!r}\nhigh = {math.pi!r}\n'
                      for i, key in enumerate(("q1_start", "q2_start", "dq1_start")))
    box_file.write_text(textwrap.dedent(f'base = "{FIG19}"\n{factors}[cases.table1]\n'))
    box = load_box(box_file)
    unit = box.sample(2 ** 13, 5, "saltelli")
    x = np.array([list(box.values(u).values()) for u in unit])
    y = np.sin(x[:, 0]) + A * np.sin(x[:, 1]) ** 2 + B * x[:, 2] ** 4 * np.sin(x[:, 0])
    found = sobol_indices(box.names, y)
    assert list(found["factor"]) == ["x1", "x2", "x3"]
    for what in ("S1", "ST"):
        assert found[what].to_numpy() == pytest.approx(EXPECTED[what], abs=0.02), what
        # each estimate within a few of its own 95 % half-widths of the truth
        assert np.all(np.abs(found[what] - EXPECTED[what]) <= 3 * found[f"{what}_conf"] + 1e-3), what
    # the bootstrap is seeded: the same samples give the same confidence intervals
    assert sobol_indices(box.names, y).equals(found)
