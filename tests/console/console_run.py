"""Run a console command as its script does (its ``[project.scripts]`` entry point), in a fresh
interpreter, with some Python code before and after the entry point is loaded."""

from __future__ import annotations

import os
import subprocess
import sys
import threading
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]

CHILD = """
import importlib.metadata, sys
{before}
(entry,) = importlib.metadata.entry_points(group="console_scripts", name=sys.argv[1])
main = entry.load()
{after}
sys.argv = sys.argv[1:]
sys.exit(main())
"""

# A meta-path finder first in line that refuses some top-level packages, as if not installed.
HIDE = """
class _Refuse:
    def find_spec(self, name, path=None, target=None):
        if name.partition(".")[0] in {hidden!r}:
            raise ModuleNotFoundError(f"No module named {{name!r}} (hidden by the test)", name=name)
sys.meta_path.insert(0, _Refuse())
"""


def hide(*modules: str) -> str:
    return HIDE.format(hidden=set(modules))


def console_argv(name: str, args: list, *, before: str = "", after: str = "") -> list[str]:
    return [sys.executable, "-c", CHILD.format(before=before, after=after), name, *map(str, args)]


def run_console(name: str, args: list[str], *, before: str = "", after: str = "", tty_stderr: bool = False,
                timeout: float = 300, **popen) -> subprocess.CompletedProcess:
    """The command's exit status, stdout and stderr; with ``tty_stderr`` its stderr is a pty (so
    that it shows its progress bar), and ``stderr`` holds what the pty showed."""
    argv = console_argv(name, args, before=before, after=after)
    popen.setdefault("cwd", REPO)
    if not tty_stderr:
        return subprocess.run(argv, capture_output=True, text=True, timeout=timeout, **popen)
    master, slave = os.openpty()
    shown = bytearray()

    def read():
        while True:
            try:
                data = os.read(master, 65536)
            except OSError:  # EIO: the command has gone
                return
            if not data:
                return
            shown.extend(data)

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    try:
        result = subprocess.run(argv, stdout=subprocess.PIPE, stderr=slave, text=True, timeout=timeout, **popen)
    finally:
        os.close(slave)
        reader.join(5)
        os.close(master)
    result.stderr = shown.decode(errors="replace")
    return result
