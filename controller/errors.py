"""The one error type for bad input: a file (or the command line), a dotted key, a problem;
and the wording of an unknown key, which names the valid key it most likely stands for.

Its ``str()`` is the single line ``"<file>: <key>: <problem>"`` that every command prints
before it exits with status 2.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable
from pathlib import Path
from typing import Any


class InputError(ValueError):
    """Bad input (a scenario, a sweep file, a command-line option): file, dotted key, problem."""

    def __init__(self, source: str | Path, key: str, problem: str):
        self.source = str(source)
        self.key = key
        self.problem = problem
        super().__init__(f"{self.source}: {key}: {problem}")


def closest(key: Any, valid: Iterable[str] | None) -> str | None:
    """The valid key a mistyped ``key`` most likely means (difflib's closest match), or None."""
    if not isinstance(key, str) or not valid:
        return None
    found = difflib.get_close_matches(key, sorted(valid), n=1)
    return found[0] if found else None


def unknown_key(key: str, match: str | None) -> str:
    """The problem of an unknown dotted ``key`` whose table has the key ``match`` close to it
    (:func:`closest`): "unknown key (did you mean run.duration?)", or "unknown key"."""
    parent, dot, _ = key.rpartition(".")
    return f"unknown key (did you mean {parent}{dot}{match}?)" if match else "unknown key"


def unknown_among(key: str, valid: Iterable[str]) -> str:
    """The problem of an unknown dotted ``key`` of a table whose keys are ``valid``, for the
    files checked by hand: the close one if any, else the list."""
    valid = list(valid)
    match = closest(key.rpartition(".")[2], valid)
    return unknown_key(key, match) if match else f"unknown key (expected one of: {', '.join(valid)})"
