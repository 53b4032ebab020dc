"""A rest-to-rest point-to-point move: each joint goes from `start` to `end` along the quintic
polynomial with zero velocity and acceleration at both ends, over `duration` seconds, and holds
`end` afterwards (and `start` before t = 0).

With s = t / T and d = end - start (a textbook minimum-jerk profile, not from the paper):

    qd = start + d s^3 (10 - 15 s + 6 s^2),
    qd' = d / T s^2 (30 - 60 s + 30 s^2),
    qd'' = d / T^2 s (60 - 180 s + 120 s^2).
"""

from __future__ import annotations

from typing import ClassVar, Literal

from pydantic import ConfigDict

from controller.compiling import compiled
from controller.schema import Pair, PositivePair, Section

from .base import Trajectory


@compiled
def joint(t, q0, q1, T):
    """(qd, qd', qd'') of one joint moving from q0 to q1 over T seconds."""
    if t <= 0.0:
        return q0, 0.0, 0.0
    if t >= T:
        return q1, 0.0, 0.0
    s = t / T
    d = q1 - q0
    return (q0 + d * (s * s * s) * (10.0 + s * (-15.0 + s * 6.0)),
            d / T * (s * s) * (30.0 + s * (-60.0 + s * 30.0)),
            d / (T * T) * s * (60.0 + s * (-180.0 + s * 120.0)))


@compiled
def desired(t, p):
    """(qd1, qd2, qd1', qd2', qd1'', qd2'') for p = (start, end, duration), per joint."""
    qd1, dqd1, ddqd1 = joint(t, p[0], p[2], p[4])
    qd2, dqd2, ddqd2 = joint(t, p[1], p[3], p[5])
    return qd1, qd2, dqd1, dqd2, ddqd1, ddqd2


class QuinticTrajectory(Section, Trajectory):
    """Its fields are the keys of `[trajectory] kind = "quintic"`: `end` and `duration` (s, per
    joint) are required, `start` defaults to the arm's rest at q = 0."""

    model_config = ConfigDict(frozen=True)

    kind: Literal["quintic"] = "quintic"
    start: Pair = [0.0, 0.0]
    end: Pair
    duration: PositivePair

    desired: ClassVar = staticmethod(desired)
    NUMBERS: ClassVar[tuple[str, ...]] = ("start", "end", "duration")
