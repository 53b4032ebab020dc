"""The console commands of ``[project.scripts]``: each runs its ``main()`` and ends the process as
soon as everything is flushed, without the interpreter's teardown of its modules (0.25-0.3 s
after a run-scenario, `benchmarks/bench_startup.py`'s "process end").

Nothing is skipped but that teardown: ``sys.exit`` still joins the threads that are not daemons
(thread pools included) and runs every ``atexit`` handler (logging's, multiprocessing's, which
join its child processes and run its finalizers, Dask's, ``weakref.finalize``'s) except the one
registered here, first, which therefore runs last: it flushes stdout and stderr and calls
``os._exit``. An exception other than ``SystemExit``, or a handler registered before this module
was imported (a ``sitecustomize``'s, coverage's), leaves the ordinary exit in place. The
``main(argv)`` functions, which tests call in-process, never end the process.

Imported first by each command's script, so it imports only the standard library.
"""

from __future__ import annotations

import atexit
import importlib
import os
import sys
from collections.abc import Callable
from typing import NoReturn

_status: int | None = None  # set once a command's main() has returned or raised SystemExit
_first = getattr(atexit, "_ncallbacks", lambda: 0)() == 0


def _end_now() -> None:
    if _status is None or not _first:
        return
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (AttributeError, OSError, ValueError):  # closed, or no stream at all
            pass
    os._exit(_status)


atexit.register(_end_now)


def run(main: Callable[[], int | None]) -> NoReturn:
    """``sys.exit(main())``, then the process's end as described above."""
    global _status
    try:
        code = main()
    except SystemExit as stop:  # argparse's --help and errors, a missing extra
        code = stop.code
    if code is None or isinstance(code, int):
        _status = code or 0
        sys.exit(code)
    _status = 1  # sys.exit("message") prints it and exits with 1
    sys.exit(code)


def _run(target: str) -> NoReturn:
    """:func:`run` of a ``"module:function"``, imported after this module."""
    module, _, function = target.partition(":")
    run(getattr(importlib.import_module(module), function))


def build_fmu() -> None:
    _run("fmu_src.build:main")


def run_scenario() -> None:
    _run("controller.cosim.cli:main")


def export_ssp() -> None:
    _run("controller.cosim.export_cli:main")


def check_compatibility() -> None:
    _run("controller.compatibility.cli:main")


def run_sweep() -> None:
    _run("controller.sweep.cli:main")


def tune_fuzzy() -> None:
    _run("controller.tuning.cli:main")


def search_worst_case() -> None:
    _run("controller.robustness.search_cli:main")


def run_notebooks() -> None:
    _run("controller.analysis.notebooks:main")


def plot_run() -> None:
    _run("controller.viewing.cli:plot_main")


def compare_runs() -> None:
    _run("controller.viewing.cli:compare_main")


def analyse_study() -> None:
    _run("controller.robustness.cli:main")
