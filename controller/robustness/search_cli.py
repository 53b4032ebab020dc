"""``search-worst-case BOX.toml --case NAME [--evaluations N] [--batch N] [--metric M] [--seed S]
[--sigma0 F] [--out DIR] [--scheduler ADDRESS] [--workers N]``: a thin layer over
:func:`controller.robustness.worst_case.search_worst_case`; its exit codes are :data:`EXIT_CODES`."""

from __future__ import annotations

import signal
import sys
from concurrent.futures import CancelledError

from controller.cli_common import (Once, add_dask_options, command_parser, internal_error, positive_float,
                                   positive_int, require_extra, stopped_status)
from controller.errors import InputError
from controller.sweep.stopping import StopOnSignals

PROG = "search-worst-case"
EXIT_CODES = {
    0: "the budget is spent: every evaluation has a result (outputs written)",
    1: "the Dask cluster dropped the search (the evaluations done are in the journal; run again)",
    2: "bad input: box file, case, its scenarios, FMU or option (one line, nothing written)",
    3: "internal error (a bug: with its traceback)",
    128 + signal.SIGINT: "stopped by SIGINT (Ctrl-C): evaluations done kept, outputs written; run again",
    128 + signal.SIGTERM: "stopped by SIGTERM, as by SIGINT",
}


def build_parser():
    parser = command_parser(
        PROG,
        "Search a box of scenarios for the worst case of one controller (a case of the box): "
        "CMA-ES over the box's factors, each in [0, 1], maximising the run's max |e| (a run that "
        "diverges is worse than any that finishes, the earlier the worse), candidates run on Dask "
        "(a local cluster by default). Writes worst.toml, a scenario file run-scenario runs. Run "
        "again with the same --out to go on from its journal.",
        EXIT_CODES)
    parser.add_argument("box", metavar="BOX.toml", help="box file, e.g. scenarios/robustness/box.toml")
    parser.add_argument("--case", action=Once, required=True, metavar="NAME",
                        help="the controller: a case of the box (e.g. robust, table1, best_fixed)")
    parser.add_argument("--evaluations", action=Once, type=positive_int, metavar="N",
                        help="evaluations in all, the box's centre included, rounded up to whole batches "
                             "(default 200)")
    parser.add_argument("--batch", action=Once, type=positive_int, metavar="N",
                        help="candidates per batch, CMA-ES's population (default 4 + 3 ln D)")
    parser.add_argument("--metric", action=Once, choices=("max_abs_e", "ss_max_abs_e"),
                        help="what is maximised: max |e| over the run (default), or over t >= run.settling_time")
    parser.add_argument("--seed", action=Once, type=positive_int, metavar="S", help="CMA-ES's seed (default 1)")
    parser.add_argument("--sigma0", action=Once, type=positive_float, metavar="F",
                        help="CMA-ES's initial step in units of the cube's side, in (0, 1] (default 0.3)")
    add_dask_options(parser)
    parser.add_argument("--out", action=Once, metavar="DIR",
                        help="output folder (default: results/worst-<box file stem>-<case>[-<metric>]/)")
    return parser


def main(argv: list[str] | None = None, *, fmu_path=None) -> int:
    """The command; ``fmu_path`` (from Python only) replaces the FMU built when stale."""
    args = build_parser().parse_args(argv)
    try:
        with StopOnSignals():
            require_extra(PROG)
            from controller.robustness.worst_case import WorstCaseSearch, search_worst_case

            search = WorstCaseSearch(args.box, args.case, evaluations=args.evaluations or 200,
                                     seed=args.seed or 1, sigma0=args.sigma0 or 0.3, batch=args.batch,
                                     metric=args.metric or "max_abs_e")
            outcome = search_worst_case(search, args.out, scheduler=args.scheduler, workers=args.workers,
                                        fmu_path=fmu_path)
    except InputError as err:
        print(err, file=sys.stderr)
        return 2
    except (OSError, TimeoutError) as err:
        print(f"{PROG}: {args.box}: cannot run: {type(err).__name__}: {err}".replace("\n", " "), file=sys.stderr)
        return 2
    except CancelledError as err:
        print(f"{PROG}: {args.box}: the Dask cluster dropped the search ({err}); the evaluations done are in "
              "the journal: run again to go on".replace("\n", " "), file=sys.stderr)
        return 1
    except KeyboardInterrupt as stopped:
        status = stopped_status(getattr(stopped, "signum", None))
        print(f"{PROG}: {args.box}: stopped by {signal.Signals(status - 128).name}", file=sys.stderr)
        return status
    except Exception as err:
        return internal_error(f"{PROG}: {args.box}", err,
                              "; the evaluations done are in the journal: run the same command again to go on")
    worst = (outcome.summary or {}).get("worst") or {}
    print(f"{outcome.out_dir}: {outcome.evaluations}/{outcome.budget} evaluations ({outcome.ran} run now); "
          f"worst: evaluation {worst.get('evaluation')}, {worst.get('status')}, max |e| "
          f"{worst.get('max_abs_e', float('nan')):.6g} rad (badness {worst.get('badness', float('nan')):.6g}): "
          f"{outcome.out_dir}/worst.toml"
          + (", interrupted: run again to go on" if outcome.interrupted else ""))
    if outcome.interrupted:
        return stopped_status(outcome.signum)
    return 0


if __name__ == "__main__":
    sys.exit(main())
