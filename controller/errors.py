"""The one error type for bad input: a file (or the command line), a dotted key, a problem.

Its ``str()`` is the single line ``"<file>: <key>: <problem>"`` that every command prints
before it exits with status 2.
"""

from __future__ import annotations

from pathlib import Path


class InputError(ValueError):
    """Bad input (a scenario, a sweep file, a command-line option): file, dotted key, problem."""

    def __init__(self, source: str | Path, key: str, problem: str):
        self.source = str(source)
        self.key = key
        self.problem = problem
        super().__init__(f"{self.source}: {key}: {problem}")
