"""Burkan & Mutlu (Robotica 2022) for a two-link arm: dynamics, trajectories, control laws,
the fuzzy gain scheduler, and the co-simulation tools built on them."""

__version__ = "0.1.0"
