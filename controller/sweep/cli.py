"""``run-sweep SWEEP.toml [--out DIR] [--scheduler ADDRESS] [--workers N]``: a thin layer over
:func:`controller.sweep.runner.run_sweep`.

Exit status: 0 every point has a result and none failed; 1 some points failed (their reasons
are in the table); 2 bad input (one line on stderr, nothing written); 130 interrupted (the
points done so far are kept: run the same command again to finish).
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from concurrent.futures import CancelledError

from controller.sweep.spec import SweepError, load_sweep_file
from controller.sweep.store import StoreBusy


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


def _positive(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError("must be a positive integer")
    return value


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="run-sweep",
        description="Run every point of a sweep file on Dask (a local cluster by default).")
    parser.add_argument("sweep", help="sweep file (TOML), e.g. scenarios/sweeps/smoke.toml")
    parser.add_argument("--out", help="results folder (default: results/<sweep file stem>/)")
    parser.add_argument("--scheduler", metavar="ADDRESS",
                        help="address of a running Dask scheduler, e.g. tcp://host:8786 "
                             "(default: $DASK_SCHEDULER_ADDRESS, else a local cluster)")
    parser.add_argument("--workers", type=_positive, metavar="N",
                        help="local cluster: N worker processes (default: one per core); "
                             "with a scheduler: wait until N workers have joined")
    parser.add_argument("--fmu", metavar="PATH",
                        help="the plant FMU to use (default: build/fmi<N>/TwoLinkArm.fmu, built when stale)")
    parser.add_argument("--logs", type=_parse_logs, metavar="all|I,J,...",
                        help="keep the full logs of these points (overrides [logs] of the file)")
    parser.add_argument("--retry-failed", action="store_true",
                        help="run again the points whose result is 'failed'")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    from controller.sweep.runner import run_sweep  # after argument errors, which need no Dask

    try:
        spec = load_sweep_file(args.sweep)
        if args.logs is not None:
            spec = dataclasses.replace(spec, logs=args.logs)
        outcome = run_sweep(spec, args.out, scheduler=args.scheduler, workers=args.workers,
                            fmu_path=args.fmu, retry_failed=args.retry_failed,
                            progress=False if args.no_progress else None)
    except (SweepError, StoreBusy) as err:
        print(err, file=sys.stderr)
        return 2
    except (OSError, TimeoutError) as err:  # e.g. no scheduler at that address
        print(f"run-sweep: {args.sweep}: cannot run: {type(err).__name__}: {err}".replace("\n", " "),
              file=sys.stderr)
        return 2
    except CancelledError as err:  # the cluster went away mid-sweep; the journal has the rest
        print(f"run-sweep: {args.sweep}: the Dask cluster dropped the sweep ({err}); "
              "the points done are kept: run again to finish".replace("\n", " "), file=sys.stderr)
        return 1
    counts = outcome.counts
    ran = sum(counts.values())
    print(f"{outcome.out_dir}: {outcome.points} points, {outcome.skipped} done before, {ran} run now "
          f"({counts.get('ok', 0)} ok, {counts.get('diverged', 0)} diverged, {outcome.failed} failed)"
          + (", interrupted: run again to finish" if outcome.interrupted else ""))
    if outcome.interrupted:
        return 130
    return 1 if outcome.failed else 0


if __name__ == "__main__":
    sys.exit(main())
