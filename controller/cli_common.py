"""What every command line of the package shares: ``--version`` and the exit codes in ``--help``;
options given at most once; the Dask options and the exit status of a stop by signal, shared by
the commands that run on Dask (run-sweep, tune-fuzzy); the optional dependencies a command needs.
"""

from __future__ import annotations

import argparse
import importlib
import importlib.util
import signal
import sys

from controller import __version__


def command_parser(prog: str, description: str, exit_codes: dict[int, str]) -> argparse.ArgumentParser:
    """An ArgumentParser with ``--version`` whose ``--help`` ends with the command's exit codes."""
    epilog = "exit status:\n" + "\n".join(f"  {code:<4} {meaning}" for code, meaning in exit_codes.items())
    parser = argparse.ArgumentParser(prog=prog, description=description, epilog=epilog,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    return parser


class Once(argparse.Action):
    """A value given at most once: argparse would silently keep the last of two."""

    def __call__(self, parser, namespace, values, option_string=None):
        if getattr(namespace, self.dest) is not None:
            parser.error(f"argument {option_string}: given twice (it may be given once)")
        setattr(namespace, self.dest, values)


def positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError("must be a positive integer")
    return value


def positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = 0.0
    if not 0.0 < value < float("inf"):
        raise argparse.ArgumentTypeError("must be a positive number")
    return value


def add_dask_options(parser: argparse.ArgumentParser) -> None:
    """``--scheduler ADDRESS`` and ``--workers N``, as every command on Dask takes them."""
    parser.add_argument("--scheduler", action=Once, metavar="ADDRESS",
                        help="address of a running Dask scheduler, e.g. tcp://host:8786 "
                             "(default: $DASK_SCHEDULER_ADDRESS, else a local cluster)")
    parser.add_argument("--workers", action=Once, type=positive_int, metavar="N",
                        help="local cluster: N worker processes (default: one per core); "
                             "with a scheduler: wait until N workers have joined")


def stopped_status(signum: int | None) -> int:
    """The exit status of a command stopped by `signum` (SIGINT when not known)."""
    return 128 + (signum or signal.SIGINT)


def internal_error(prog: str, exc: BaseException, where: str = "") -> int:
    """Exit status 3 for a bug: its traceback, then one line that says so and what to send."""
    import traceback

    traceback.print_exc()
    print(f"{prog}: internal error ({type(exc).__name__}: {exc}): a bug, not your input; please "
          f"report it with the traceback above{where}", file=sys.stderr)
    return 3


# What a command (or a command with one option: "plot-run --rerun") imports from an extra of
# pyproject.toml ([project.optional-dependencies]); `kernel` modules are imported by the notebooks'
# kernels only, so run-notebooks checks that they are there.
EXTRAS = {
    "plot-run": ("plots", ("pandas", "matplotlib"), ()),
    "plot-run --rerun": ("viewing", ("rerun",), ()),
    "compare-runs": ("plots", ("pandas",), ()),
    "run-sweep": ("sweep", ("pandas", "dask", "distributed"), ()),
    "run-sweep [box]": ("study", ("scipy", "SALib"), ()),
    "analyse-study": ("study", ("pandas", "scipy", "SALib"), ()),
    "tune-fuzzy": ("tuning", ("pandas", "dask", "distributed", "cma"), ()),
    "search-worst-case": ("tuning", ("pandas", "dask", "distributed", "cma"), ()),
    "check-compatibility": ("engines", ("libcosimpy", "ecospy", "fmu_manipulation_toolbox"), ()),
    "run-scenario --live": ("live", ("foxglove",), ()),
    "run-notebooks": ("notebooks", ("nbformat", "nbclient", "nbconvert"),
                      ("ipykernel", "pandas", "matplotlib", "scipy", "dask", "distributed", "SALib")),
}


class MissingExtra(SystemExit):
    """Exit status 2 for a command whose extra is not installed; the line went to stderr."""


def require_extra(prog: str) -> None:
    """Import what `prog` needs beyond the core dependencies, or print one line naming the extra
    to install and exit with status 2 (argparse's status for a bad command line)."""
    extra, imported, kernel = EXTRAS[prog]
    for module in imported + kernel:
        try:
            if module in imported:
                importlib.import_module(module)
            elif importlib.util.find_spec(module) is None:
                raise ModuleNotFoundError(f"No module named {module!r}", name=module)
        except ImportError as exc:
            reason = f"{type(exc).__name__}: {exc}".replace("\n", " ")
            print(f"{prog} needs the [{extra}] extra: pip install 'twolink-robust-fuzzy[{extra}]' "
                  f"({reason})", file=sys.stderr)
            raise MissingExtra(2) from None
