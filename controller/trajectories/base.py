"""What every desired trajectory offers the laws: qd(t) with exact derivatives, and optionally a
packed form that the compiled kernels evaluate (docs/paper.md §6; docs/extending.md)."""

from __future__ import annotations

from abc import ABC, abstractmethod

Pair = tuple[float, float]


class Trajectory(ABC):
    """A desired trajectory of the two joints."""

    @abstractmethod
    def at(self, t: float) -> tuple[Pair, Pair, Pair]:
        """(qd, qd', qd'') at time t, each a 2-tuple of floats."""

    def packed(self) -> tuple[str, dict[str, list[float]]] | None:
        """(kind, {name: numbers}) for the compiled kernels (controller.laws._kernels lays them
        out), or None: the laws then call `at(t)` from Python at every step."""
        return None
