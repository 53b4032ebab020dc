"""Desired joint trajectories qd(t) with exact first and second derivatives (docs/paper.md §6).

`KINDS` maps each `[trajectory] kind` to its class; the class is also that table's schema (its
fields and defaults), so a scenario's trajectory is the object the laws use.
"""

from __future__ import annotations

from typing import Annotated, Union

from pydantic import Field

from .base import Pair, Trajectory
from .cosine import CosineTrajectory
from .quintic import QuinticTrajectory

KINDS: dict[str, type[Trajectory]] = {
    "cosine": CosineTrajectory,
    "quintic": QuinticTrajectory,
}

# The [trajectory] table: one model per kind, chosen by its `kind` key.
TrajectoryConfig = Annotated[Union[tuple(KINDS.values())], Field(discriminator="kind")]

__all__ = ["KINDS", "CosineTrajectory", "Pair", "QuinticTrajectory", "Trajectory", "TrajectoryConfig"]
