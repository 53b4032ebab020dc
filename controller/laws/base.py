"""The one interface every control law offers to the co-simulation master.

A law is defined in continuous time by `continuous(t, q, dq, x)`: the torque and the
derivative of the law's own states `x` (for the proposed law: the integral of sigma per joint
and omega_hat). The sampled controller that the master runs (`step`) evaluates it once per
control period and advances `x` with that period; a continuous-time reference (solve_ivp)
integrates the same function together with the plant.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Callable, NamedTuple

import numpy as np

from controller.signals import TABLE, LawSignals

# The names `signals()` answers to: the table's signals computed by the law (controller/signals.py).
SIGNAL_NAMES: tuple[str, ...] = TABLE.law


class CompiledStep(NamedTuple):
    """A law's step as the compiled master runs it (controller.cosim.compiled): the law's
    `@compiled` kernel and its trajectory's `desired` (controller.laws._common.KernelLaw), their
    numbers p and pt, and the law's state and signals as arrays, which the loop updates in
    place as `step` would; `index`: the law's step count at the start."""

    kernel: Callable
    desired: Callable
    p: np.ndarray
    pt: np.ndarray
    state: np.ndarray
    sig: np.ndarray
    index: int = 0


class ControlLaw(ABC):
    """A sampled control law with period `period` (s)."""

    period: float

    @property
    @abstractmethod
    def n_states(self) -> int:
        """Length of the law's own state vector x (0 for a static law)."""

    @abstractmethod
    def initial_state(self) -> np.ndarray:
        """x at t = 0."""

    @abstractmethod
    def continuous(self, t: float, q, dq, x) -> tuple[tuple[float, float], np.ndarray]:
        """Torque (tau1, tau2) and dx/dt at time t, joint state (q, dq) and law state x."""

    @abstractmethod
    def reset(self) -> None:
        """Back to t = 0: the sampled state is set to initial_state()."""

    @abstractmethod
    def step(self, t: float, q1: float, q2: float, dq1: float, dq2: float) -> tuple[float, float]:
        """One control period starting at t: the torque to hold over [t, t + period)."""

    @abstractmethod
    def signals(self) -> LawSignals:
        """The internal signals of the last `step`, by name: `signals()["e1"]` (NaN where none)."""

    def compiled_step(self) -> CompiledStep | None:
        """The law's step for the compiled master, from its current state (after `reset`), or
        None: a law without a compiled form runs in the master's Python loop."""
        return None

    def step_errors(self, t: float, q1: float, q2: float, dq1: float, dq2: float) -> tuple[float, float, float, float]:
        """`step`, and the errors (e1, e2) of its `signals()`: (tau1, tau2, e1, e2).

        What the master needs at every step (it reads the other signals only on logged steps);
        a law may do it in one call.
        """
        tau1, tau2 = self.step(t, q1, q2, dq1, dq2)
        sig = LawSignals(self.signals())  # also from a law that returns a tuple in SIGNAL_NAMES order
        return tau1, tau2, sig["e1"], sig["e2"]
