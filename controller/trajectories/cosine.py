"""qd_i = amplitude_i cos(frequency_i t) + offset_i: the paper's trajectories (docs/paper.md §6;
Figs. 4-15: 1.5 cos t - 1.5, Figs. 16-19: 2 cos 2t - 2)."""

from __future__ import annotations

import math
from typing import ClassVar, Literal

from pydantic import ConfigDict

from controller.compiling import compiled
from controller.schema import Pair, Section

from .base import Trajectory


@compiled
def desired(t, p):
    """(qd1, qd2, qd1', qd2', qd1'', qd2'') for p = (amplitude, frequency, offset), per joint."""
    a1, a2, w1, w2, c1, c2 = p[0], p[1], p[2], p[3], p[4], p[5]
    cos1 = math.cos(w1 * t)
    sin1 = math.sin(w1 * t)
    if w2 == w1:  # one frequency for both joints (every paper figure): the same doubles, once
        cos2 = cos1
        sin2 = sin1
    else:
        cos2 = math.cos(w2 * t)
        sin2 = math.sin(w2 * t)
    return (a1 * cos1 + c1, a2 * cos2 + c2,
            -a1 * w1 * sin1, -a2 * w2 * sin2,
            -a1 * w1 * w1 * cos1, -a2 * w2 * w2 * cos2)


class CosineTrajectory(Section, Trajectory):
    """Its fields are the keys of `[trajectory] kind = "cosine"`, with their defaults."""

    model_config = ConfigDict(frozen=True)

    kind: Literal["cosine"] = "cosine"
    amplitude: Pair = [1.5, 1.5]
    frequency: Pair = [1.0, 1.0]
    offset: Pair = [-1.5, -1.5]

    desired: ClassVar = staticmethod(desired)
    NUMBERS: ClassVar[tuple[str, ...]] = ("amplitude", "frequency", "offset")
