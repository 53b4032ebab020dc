"""The trajectories under their former module name (they live in controller.trajectories)."""

from controller.trajectories import CosineTrajectory, QuinticTrajectory, Trajectory

__all__ = ["CosineTrajectory", "QuinticTrajectory", "Trajectory"]
