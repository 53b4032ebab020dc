"""``analyse-study RESULTS_DIR [--out DIR] [--print-commands]``: the robustness study's summary
from a box sweep's results folder (:mod:`controller.robustness.analysis`, docs/robustness.md)."""

from __future__ import annotations

import sys
from pathlib import Path

from controller.cli_common import Once, command_parser, internal_error, require_extra

EXIT_CODES = {
    0: "the summary is written",
    2: "bad input: not a box sweep's complete results, or an output that may not be written (one line)",
    3: "internal error (a bug: with its traceback)",
}


def build_parser():
    parser = command_parser(
        "analyse-study",
        "Summarise a robustness study (a run-sweep of kind [box]): per case the share of runs that "
        "diverged, quantiles of max |e|, RMS error and peak torques; the worst samples with the "
        "run-scenario command that runs each again; Sobol indices of each factor (Saltelli's design).",
        EXIT_CODES)
    parser.add_argument("results", type=Path, help="the study's results folder, e.g. results/study")
    parser.add_argument("--out", action=Once, type=Path, metavar="DIR",
                        help="where summary.md, cases.csv, worst.csv, sobol.csv go (default: RESULTS/summary)")
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        require_extra("analyse-study")
        from controller.errors import InputError
        from controller.robustness.analysis import load_study, write_summary

        try:
            study = load_study(args.results)
            paths = write_summary(study, args.out if args.out is not None else args.results / "summary")
        except InputError as err:
            print(err, file=sys.stderr)
            return 2
    except Exception as err:  # a bug: with where it happened
        return internal_error(f"analyse-study: {args.results}", err)
    for path in paths:
        print(f"analyse-study: wrote {path}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
