"""``run-sweep SWEEP.toml [--out DIR] [--scheduler ADDRESS] [--workers N] ...``: a thin layer
over :func:`controller.sweep.runner.run_sweep`; its exit codes are :data:`EXIT_CODES`.

SIGINT and SIGTERM stop the sweep the same way (:mod:`controller.sweep.stopping`): the points
running are dropped, the tables are written from the journal, and the exit status is 128 + the
signal's number, even when a script's shell started the command with SIGINT ignored.
"""

from __future__ import annotations

import argparse
import dataclasses
import signal
import sys
from concurrent.futures import CancelledError

from controller.cli_common import (Once, add_dask_options, command_parser, internal_error, require_extra,
                                   stopped_status)
from controller.sweep.spec import SweepError, load_sweep_file
from controller.sweep.stopping import StopOnSignals

EXIT_CODES = {
    0: "every point has a result and none failed",
    1: "failed rows remain (--retry-failed runs them), or the cluster dropped the sweep",
    2: "bad input: sweep file, base scenario, FMU or option (one line, nothing written)",
    3: "internal error (a bug: with its traceback)",
    128 + signal.SIGINT: "stopped by SIGINT (Ctrl-C): points done kept, tables written; run again",
    128 + signal.SIGTERM: "stopped by SIGTERM, as by SIGINT",
}


def _parse_logs(text: str) -> tuple[int, ...] | str:
    if text == "all":
        return "all"
    try:
        indexes = tuple(sorted({int(part) for part in text.split(",") if part.strip()}))
    except ValueError:
        raise argparse.ArgumentTypeError("expected 'all' or point indexes like 0,3,7") from None
    if any(i < 0 for i in indexes):
        raise argparse.ArgumentTypeError("point indexes start at 0")
    return indexes


class _AddLogs(argparse.Action):
    """``--logs`` may be repeated: the points add up (``all`` wins)."""

    def __call__(self, parser, namespace, values, option_string=None):
        before = getattr(namespace, self.dest)
        if "all" in (before, values):
            setattr(namespace, self.dest, "all")
        else:
            setattr(namespace, self.dest, tuple(sorted({*(before or ()), *values})))


def build_parser() -> argparse.ArgumentParser:
    parser = command_parser(
        "run-sweep",
        "Run every point of a sweep file on Dask (a local cluster by default). A point with a "
        "result in the results folder is not run again. Every option may be given once, except "
        "--logs, whose points add up.",
        EXIT_CODES)
    parser.add_argument("sweep", help="sweep file (TOML), e.g. scenarios/sweeps/smoke.toml")
    parser.add_argument("--out", action=Once, metavar="DIR", help="results folder (default: results/<sweep file stem>/)")
    add_dask_options(parser)
    parser.add_argument("--fmu", action=Once, metavar="PATH",
                        help="the plant FMU to use (default: build/fmi<N>/TwoLinkArm.fmu, built when "
                             "stale); it is started once before any point runs")
    parser.add_argument("--logs", action=_AddLogs, type=_parse_logs, metavar="all|I,J,...",
                        help="keep the full logs of these points (overrides [logs] of the file; "
                             "may be repeated)")
    parser.add_argument("--retry-failed", action="store_true",
                        help="run again the points whose result is 'failed'")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        # from the start, pandas' and Dask's imports included (run_sweep sets its own as well)
        with StopOnSignals():
            require_extra("run-sweep")
            from controller.sweep.runner import run_sweep  # after argument errors, which need no Dask

            spec = load_sweep_file(args.sweep)
            if spec.mode == "box":  # its samples: scipy's Sobol sequence, SALib's Saltelli design
                require_extra("run-sweep [box]")
            if args.logs is not None:
                spec = dataclasses.replace(spec, logs=args.logs)
            outcome = run_sweep(spec, args.out, scheduler=args.scheduler, workers=args.workers,
                                fmu_path=args.fmu, retry_failed=args.retry_failed,
                                progress=False if args.no_progress else None)
    except KeyboardInterrupt as stopped:  # before the points ran, or while the tables were written
        status = stopped_status(getattr(stopped, "signum", None))
        print(f"run-sweep: {args.sweep}: stopped by {signal.Signals(status - 128).name}; "
              "the points done are in the journal", file=sys.stderr)
        return status
    except Exception as err:
        return _failed(args.sweep, err)
    counts = outcome.counts
    ran = sum(counts.values())
    print(f"{outcome.out_dir}: {outcome.points} points, {outcome.skipped} done before, {ran} run now "
          f"({counts.get('ok', 0)} ok, {counts.get('diverged', 0)} diverged, {outcome.failed} failed)"
          + (", interrupted: run again to finish" if outcome.interrupted else ""))
    if outcome.failed_rows:
        earlier = outcome.failed_rows - outcome.failed
        print(f"{outcome.out_dir}: {outcome.failed_rows} of {outcome.points} points have failed"
              + (f" ({earlier} in an earlier run, not run again)" if earlier else "")
              + ": their reasons are in sweep.csv, and --retry-failed runs them again", file=sys.stderr)
    if outcome.interrupted:
        return stopped_status(outcome.signum)
    return 1 if outcome.failed_rows else 0


def _failed(sweep: str, err: Exception) -> int:
    """The message and exit status of a sweep that raised ``err``."""
    from controller.sweep.store import StoreBusy  # pandas: not before the signals are handled

    if isinstance(err, (SweepError, StoreBusy)):
        print(err, file=sys.stderr)
        return 2
    if isinstance(err, (OSError, TimeoutError)):  # e.g. no scheduler at that address
        print(f"run-sweep: {sweep}: cannot run: {type(err).__name__}: {err}".replace("\n", " "), file=sys.stderr)
        return 2
    if isinstance(err, CancelledError):  # the cluster went away mid-sweep; the journal has the rest
        print(f"run-sweep: {sweep}: the Dask cluster dropped the sweep ({err}); "
              "the points done are kept: run again to finish".replace("\n", " "), file=sys.stderr)
        return 1
    # a bug, not bad input: show where; exit 1 means failed points
    return internal_error(f"run-sweep: {sweep}", err,
                          "; the points done are in the journal: run the same command again to go on")


if __name__ == "__main__":
    sys.exit(main())
