"""``tune-fuzzy TUNE.toml [--scheduler ADDRESS] [--workers N] [--out DIR]``: a thin layer over
:func:`controller.tuning.runner.tune`; its exit codes are :data:`EXIT_CODES`."""

from __future__ import annotations

import signal
import sys
from concurrent.futures import CancelledError

from controller.cli_common import (Once, add_dask_options, command_parser, internal_error, require_extra,
                                   stopped_status)
from controller.errors import InputError
from controller.sweep.stopping import StopOnSignals

EXIT_CODES = {
    0: "the budget is spent: every evaluation has a result (outputs written)",
    1: "the Dask cluster dropped the run (the evaluations done are in the journal; run again)",
    2: "bad input: tuning file, its scenarios, start scheduler, FMU or option (one line, nothing written)",
    3: "internal error (a bug: with its traceback)",
    128 + signal.SIGINT: "stopped by SIGINT (Ctrl-C): evaluations done kept, outputs written; run again",
    128 + signal.SIGTERM: "stopped by SIGTERM, as by SIGINT",
}


def build_parser():
    parser = command_parser(
        "tune-fuzzy",
        "Tune the fuzzy scheduler (input scales, output centres, rule consequents) on the "
        "scenarios of a tuning file with CMA-ES, evaluating candidates on Dask (a local cluster "
        "by default). Run again with the same --out to go on from its journal.",
        EXIT_CODES)
    parser.add_argument("tuning", metavar="TUNE.toml", help="tuning file, e.g. scenarios/tuned/fig13_fig19.tune.toml")
    add_dask_options(parser)
    parser.add_argument("--out", action=Once, metavar="DIR",
                        help="output folder (default: results/tune-<tuning file stem>/)")
    return parser


def main(argv: list[str] | None = None, *, fmu_path=None) -> int:
    """The command; ``fmu_path`` (from Python only) replaces the FMU built when stale."""
    args = build_parser().parse_args(argv)
    try:
        with StopOnSignals():  # from the start, Dask's imports included
            require_extra("tune-fuzzy")
            from controller.tuning.runner import tune  # after argument errors, which need no Dask

            outcome = tune(args.tuning, args.out, scheduler=args.scheduler, workers=args.workers,
                               fmu_path=fmu_path)
    except InputError as err:
        print(err, file=sys.stderr)
        return 2
    except (OSError, TimeoutError) as err:  # e.g. no scheduler at that address
        print(f"tune-fuzzy: {args.tuning}: cannot run: {type(err).__name__}: {err}".replace("\n", " "),
              file=sys.stderr)
        return 2
    except CancelledError as err:
        print(f"tune-fuzzy: {args.tuning}: the Dask cluster dropped the run ({err}); the evaluations "
              "done are in the journal: run again to go on".replace("\n", " "), file=sys.stderr)
        return 1
    except KeyboardInterrupt as stopped:
        status = stopped_status(getattr(stopped, "signum", None))
        print(f"tune-fuzzy: {args.tuning}: stopped by {signal.Signals(status - 128).name}", file=sys.stderr)
        return status
    except Exception as err:  # a bug, not bad input: show where
        return internal_error(f"tune-fuzzy: {args.tuning}", err,
                              "; the evaluations done are in the journal: run the same command again to go on")
    summary = outcome.summary or {}
    best, start = summary.get("best") or {}, summary.get("start") or {}
    print(f"{outcome.out_dir}: {outcome.evaluations}/{outcome.budget} evaluations ({outcome.ran} run now); "
          f"start {start.get('score', float('nan')):.6g}, best {best.get('score', float('nan')):.6g} "
          f"(evaluation {best.get('evaluation')})"
          + (", interrupted: run again to go on" if outcome.interrupted else ""))
    if outcome.interrupted:
        return stopped_status(outcome.signum)
    return 0


if __name__ == "__main__":
    sys.exit(main())
