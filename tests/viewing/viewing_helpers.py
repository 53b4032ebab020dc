"""Helpers of the viewing tests: the commands as a user runs them."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path


def command(name: str) -> list[str]:
    """The console script as a user runs it, or the same code by -m without a script folder."""
    script = Path(sys.executable).with_name(name)
    return [str(script)] if script.exists() else [sys.executable, "-m", "controller.viewing.cli", name]


def run_command(name: str, *args, cwd=None) -> subprocess.CompletedProcess:
    return subprocess.run([*command(name), *map(str, args)], capture_output=True, text=True,
                          cwd=cwd, timeout=300)
