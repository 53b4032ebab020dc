"""qd_i = amplitude_i cos(frequency_i t) + offset_i: the paper's trajectories (docs/paper.md §6;
Figs. 4-15: 1.5 cos t - 1.5, Figs. 16-19: 2 cos 2t - 2)."""

from __future__ import annotations

import math
from typing import Literal

from pydantic import ConfigDict

from controller.schema import Pair, Section

from .base import Trajectory


class CosineTrajectory(Section, Trajectory):
    """Its fields are the keys of `[trajectory] kind = "cosine"`, with their defaults."""

    model_config = ConfigDict(frozen=True)

    kind: Literal["cosine"] = "cosine"
    amplitude: Pair = [1.5, 1.5]
    frequency: Pair = [1.0, 1.0]
    offset: Pair = [-1.5, -1.5]

    def at(self, t: float):
        (a1, a2), (w1, w2), (c1, c2) = self.amplitude, self.frequency, self.offset
        cos1, sin1 = math.cos(w1 * t), math.sin(w1 * t)
        cos2, sin2 = math.cos(w2 * t), math.sin(w2 * t)
        return ((a1 * cos1 + c1, a2 * cos2 + c2),
                (-a1 * w1 * sin1, -a2 * w2 * sin2),
                (-a1 * w1 * w1 * cos1, -a2 * w2 * w2 * cos2))

    def packed(self):
        return "cosine", {"amplitude": self.amplitude, "frequency": self.frequency,
                          "offset": self.offset}
