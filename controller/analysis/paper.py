"""What the paper ran and what it reports, as data (docs/paper.md §6 and §8)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Figure:
    """One response figure of docs/paper.md §6: its scenario file and what it shows."""

    number: int
    law: str            # "robust" | "adaptive" | "fuzzy"
    with_fd: bool       # f + d = 10 sin 10t + 10 sin 15t + 10 at each joint
    trajectory: str     # "1.5 cos t - 1.5" | "2 cos 2t - 2"
    gains: str          # caption's gains, for titles

    @property
    def scenario(self) -> str:
        return f"fig{self.number}"

    @property
    def title(self) -> str:
        fd = "with f + d" if self.with_fd else "without f + d"
        return f"Fig. {self.number}: {self.gains}, {fd}"


_SLOW, _FAST = "1.5 cos t - 1.5", "2 cos 2t - 2"
_G6 = "alpha=10, beta=20, lambda=-80, b1=100"
_G8 = "alpha=100, beta=100, lambda=-40, b1=120"
_G10 = "alpha=100, beta=10, lambda=-40, b1=120"

FIGURES: dict[int, Figure] = {f.number: f for f in (
    Figure(4, "robust", False, _SLOW, "pure robust"),
    Figure(5, "robust", True, _SLOW, "pure robust"),
    Figure(6, "adaptive", False, _SLOW, _G6),
    Figure(7, "adaptive", True, _SLOW, _G6),
    Figure(8, "adaptive", False, _SLOW, _G8),
    Figure(9, "adaptive", True, _SLOW, _G8),
    Figure(10, "adaptive", False, _SLOW, _G10),
    Figure(11, "adaptive", True, _SLOW, _G10),
    Figure(12, "fuzzy", False, _SLOW, "fuzzy gains"),
    Figure(13, "fuzzy", True, _SLOW, "fuzzy gains"),
    Figure(16, "adaptive", False, _FAST, _G10),
    Figure(17, "adaptive", True, _FAST, _G10),
    Figure(18, "fuzzy", False, _FAST, "fuzzy gains"),
    Figure(19, "fuzzy", True, _FAST, "fuzzy gains"),
)}

# Figures drawn side by side: (without f + d, with f + d).
PAIRS: tuple[tuple[int, int], ...] = ((4, 5), (6, 7), (8, 9), (10, 11), (12, 13), (16, 17), (18, 19))

# Figs. 14-15 plot the fuzzy gains of the runs of Figs. 12-13.
GAIN_FIGURES: dict[int, int] = {14: 12, 15: 13}


@dataclass(frozen=True)
class Reported:
    """One number the paper states (docs/paper.md §8) and which of our figures it matches."""

    figure: int
    quantity: str       # what the paper says, in words
    value: float        # rad
    ours: str           # key of our run figures, or "max(a, b)" of two keys

    def our_value(self, figures: dict[str, float]) -> float:
        keys = self.ours.removeprefix("max(").removesuffix(")").split(", ")
        return max(figures[key] for key in keys)


REPORTED: tuple[Reported, ...] = (
    Reported(9, "max tracking error, joint 1 (transient)", 4.6e-3, "max_abs_e1"),
    Reported(9, "max tracking error, joint 2 (transient)", 5.7e-3, "max_abs_e2"),
    Reported(9, "tracking error in steady state", 1e-3, "max(ss_max_abs_e1, ss_max_abs_e2)"),
    Reported(11, "max tracking error", 2.8e-3, "max(max_abs_e1, max_abs_e2)"),
)
