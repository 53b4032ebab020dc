"""The 14 scenario files: they validate, and they say what docs/paper.md §6 says of each figure."""

from __future__ import annotations

import math
import tomllib

import pytest

from controller.cosim.scenario import load_scenario, scenario_from_dict
from cosim_helpers import SCENARIOS

# docs/paper.md §6, written again: figure -> (law, (alpha, beta, lambda, b1), f + d on, fast trajectory)
TABLE = {
    4: ("robust", None, False, False),
    5: ("robust", None, True, False),
    6: ("adaptive", (10, 20, -80, 100), False, False),
    7: ("adaptive", (10, 20, -80, 100), True, False),
    8: ("adaptive", (100, 100, -40, 120), False, False),
    9: ("adaptive", (100, 100, -40, 120), True, False),
    10: ("adaptive", (100, 10, -40, 120), False, False),
    11: ("adaptive", (100, 10, -40, 120), True, False),
    12: ("fuzzy", None, False, False),
    13: ("fuzzy", None, True, False),
    16: ("adaptive", (100, 10, -40, 120), False, True),
    17: ("adaptive", (100, 10, -40, 120), True, True),
    18: ("fuzzy", None, False, True),
    19: ("fuzzy", None, True, True),
}
FD = {"d_c": 10.0, "d_a": 10.0, "d_w": 10.0, "d_b": 10.0, "d_v": 15.0}


def test_there_is_one_file_per_figure_and_none_for_figs_14_15():
    names = sorted(p.stem for p in SCENARIOS.glob("fig*.toml"))
    assert names == sorted(f"fig{n}" for n in TABLE)


@pytest.mark.parametrize("fig", sorted(TABLE))
def test_scenario_file_validates_and_matches_the_papers_table(fig):
    s = load_scenario(SCENARIOS / f"fig{fig}.toml")
    law, gains, fd_on, fast = TABLE[fig]
    assert s.description.startswith(f"Fig. {fig}:")
    assert s.controller.law == law
    if gains is not None:
        c = s.controller
        assert (c.alpha, c.beta, c.lam, c.b1) == gains
    assert tuple(s.controller.Lambda) == (30, 30) and tuple(s.controller.K) == (60, 60)  # §A6
    plant = s.plant.overrides()
    expected_plant = {f"{k}{j}": v for k, v in FD.items() for j in (1, 2)} if fd_on else {}
    assert plant == expected_plant
    amp, w = (2.0, 2.0) if fast else (1.5, 1.0)
    t = s.trajectory
    assert t.amplitude == [amp, amp] and t.frequency == [w, w] and t.offset == [-amp, -amp]
    # qd(0) = 0: the desired trajectory starts where the arm rests (docs/paper.md §6).
    assert t.amplitude[0] + t.offset[0] == 0.0
    # The period is a whole divisor of the duration and the file says why it was chosen.
    assert math.isclose(s.run.steps * s.run.period, s.run.duration)
    text = (SCENARIOS / f"fig{fig}.toml").read_text()
    period_line = next(i for i, line in enumerate(text.splitlines()) if line.startswith("period"))
    assert text.splitlines()[period_line - 1].startswith("#"), "a comment above period says why"


def test_high_gain_figures_run_faster_than_1_khz():
    # docs/paper.md §5: beta^2 alpha^2 = 1e8 makes 1 kHz unstable and 10 kHz marginal for Figs. 8-9.
    for fig in (8, 9):
        assert load_scenario(SCENARIOS / f"fig{fig}.toml").run.period <= 1e-5


@pytest.mark.parametrize("fig", sorted(TABLE))
def test_to_dict_is_a_fixed_point_of_validation(fig):
    s = load_scenario(SCENARIOS / f"fig{fig}.toml")
    again = scenario_from_dict(s.to_dict(), s.source)
    assert again.to_dict() == s.to_dict()


def test_defaults_are_filled_in_to_dict():
    s = scenario_from_dict({"controller": {"law": "robust"}}, "x.toml")
    d = s.to_dict()
    assert d["run"] == {"duration": 10.0, "period": 1e-4, "log_every": 1, "settling_time": 2.0,
                        "error_bound": 1.0, "fmi": 2, "exchange": "gauss-seidel", "clock": "float",
                        "engine": "master"}
    assert d["trajectory"] == {"kind": "cosine", "amplitude": [1.5, 1.5], "frequency": [1.0, 1.0],
                               "offset": [-1.5, -1.5]}
    assert d["controller"]["Lambda"] == [30.0, 30.0] and d["controller"]["K"] == [60.0, 60.0]
    assert "alpha" not in d["controller"]  # not a key of the robust law
    tomllib.loads(__import__("tomli_w").dumps(d))  # TOML-serialisable
