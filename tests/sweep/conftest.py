"""Fixtures shared by the sweep tests."""

from pathlib import Path

import pytest

FIG11 = Path(__file__).resolve().parents[2] / "scenarios" / "fig11.toml"


@pytest.fixture()
def alpha_sweep(tmp_path):
    """``write(n, duration)``: the path of a sweep file (in tmp_path) of n Fig. 11 points,
    alpha = 50, 55, ..., each cut to ``duration`` seconds with no settling time."""
    def write(n: int, duration: float) -> Path:
        path = tmp_path / "alphas.toml"
        alphas = ", ".join(f"{50.0 + 5.0 * i}" for i in range(n))
        path.write_text(f'base = "{FIG11}"\n[fixed]\n"run.duration" = {duration}\n"run.settling_time" = 0.0\n'
                        f'[grid]\n"controller.alpha" = [{alphas}]\n')
        return path
    return write
