"""Desired joint trajectories qd(t) with exact first and second derivatives (reading.md §6)."""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass

Pair = tuple[float, float]


class Trajectory(ABC):
    """A desired trajectory of the two joints."""

    @abstractmethod
    def at(self, t: float) -> tuple[Pair, Pair, Pair]:
        """(qd, qd', qd'') at time t, each a 2-tuple of floats."""


def _pair(name: str, value) -> Pair:
    try:
        a, b = (float(v) for v in value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be two numbers, got {value!r}") from None
    if not (math.isfinite(a) and math.isfinite(b)):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return a, b


@dataclass(frozen=True)
class CosineTrajectory(Trajectory):
    """qd_i = amplitude_i cos(frequency_i t) + offset_i (Figs. 4-15: 1.5 cos t - 1.5;
    Figs. 16-19: 2 cos 2t - 2)."""

    amplitude: Pair = (1.5, 1.5)
    frequency: Pair = (1.0, 1.0)
    offset: Pair = (-1.5, -1.5)

    def __post_init__(self):
        for name in ("amplitude", "frequency", "offset"):
            object.__setattr__(self, name, _pair(name, getattr(self, name)))

    def at(self, t: float) -> tuple[Pair, Pair, Pair]:
        (a1, a2), (w1, w2), (c1, c2) = self.amplitude, self.frequency, self.offset
        cos1, sin1 = math.cos(w1 * t), math.sin(w1 * t)
        cos2, sin2 = math.cos(w2 * t), math.sin(w2 * t)
        return ((a1 * cos1 + c1, a2 * cos2 + c2),
                (-a1 * w1 * sin1, -a2 * w2 * sin2),
                (-a1 * w1 * w1 * cos1, -a2 * w2 * w2 * cos2))
