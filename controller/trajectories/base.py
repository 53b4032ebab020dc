"""What every desired trajectory offers the laws: qd(t) with exact derivatives (docs/paper.md
§6; docs/extending.md).

A kind written once: its `desired(t, p)`, a `@compiled` function of time and the trajectory's
numbers `p` (its fields in `NUMBERS` order), which Python runs for `at(t)` and the compiled
master compiles into its loop. A trajectory without one (`desired = None`) overrides `at` and
runs in the master's Python loop.
"""

from __future__ import annotations

from abc import ABC
from typing import ClassVar

import numpy as np

Pair = tuple[float, float]


class Trajectory(ABC):
    """A desired trajectory of the two joints."""

    # (qd1, qd2, qd1', qd2', qd1'', qd2'') = desired(t, p), as a staticmethod; None: see above
    desired: ClassVar = None
    # The fields `p` is made of, in order, each a pair (one number per joint)
    NUMBERS: ClassVar[tuple[str, ...]] = ()

    def numbers(self) -> np.ndarray:
        """p: the values of NUMBERS, joint by joint within each."""
        return np.array([float(v) for name in self.NUMBERS for v in getattr(self, name)])

    def at(self, t: float) -> tuple[Pair, Pair, Pair]:
        """(qd, qd', qd'') at time t, each a 2-tuple of floats."""
        if type(self).desired is None:
            raise NotImplementedError(f"{type(self).__name__} defines neither desired nor at")
        qd1, qd2, dqd1, dqd2, ddqd1, ddqd2 = type(self).desired(float(t), self._numbers())
        return (qd1, qd2), (dqd1, dqd2), (ddqd1, ddqd2)

    def _numbers(self) -> tuple[float, ...]:
        # p as Python floats, which Python indexes and adds faster than an array's elements;
        # kept in __dict__, which a frozen model still takes
        p = self.__dict__.get("_numbers_cache")
        if p is None:
            p = self.__dict__["_numbers_cache"] = tuple(self.numbers().tolist())
        return p
