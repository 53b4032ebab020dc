"""The fuzzy claim on a held-back sample (docs/robustness-search.md, "The held-back comparison"):
from a box sweep's results folder, per case the failure rate and the medians of max |e| (the
whole run, and t >= run.settling_time), each against the best fixed set's; and the floor that
an initial error puts under max |e| (the run starts at e(0) = q(0) - qd(0), which no law can
lower), the median over the samples of max(|e1(0)|, |e2(0)|).

    python -m controller.robustness.heldback results/heldback [--against best_fixed]

prints the table as Markdown; it writes nothing.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np
import pandas as pd

GOAL = 2.0   # the issue's: at least 2x lower median max |e| than the best fixed set


def _median(values: np.ndarray) -> float:
    # the sample's own value, a diverged run (inf) counted as the worst
    return float(np.quantile(values, 0.5, method="inverted_cdf"))


def initial_error_floor(study) -> float:
    """Median over the samples of max(|e1(0)|, |e2(0)|): the base trajectory starts at qd(0),
    so e(0) is the factors' q_start (checked against qd(0) of the base scenario)."""
    keys = [study.box.keys(u) for u in study.unit]
    q0 = np.array([[k.get("plant.q1_start", 0.0), k.get("plant.q2_start", 0.0)] for k in keys])
    qd0, _, _ = study.box.base_scenario().trajectory.at(0.0)
    return _median(np.abs(q0 - np.array(qd0)).max(axis=1))


def comparison(study, against: str = "best_fixed") -> pd.DataFrame:
    """One row per case: runs, failures (diverged or failed) and their share, the medians, and
    the ratio of the ``against`` case's median to this case's (above 1: this case is better)."""
    from controller.robustness.analysis import errors

    rows = []
    for case in study.cases:
        r = study.rows(case)
        failed = int((r["status"] != "ok").sum())
        rows.append({"case": case, "runs": len(r), "failures": failed, "failure_rate": failed / len(r),
                     "median_max_abs_e": _median(errors(r, settled=False)),
                     "median_ss_max_abs_e": _median(errors(r, settled=True))})
    table = pd.DataFrame(rows).set_index("case")
    for name in ("median_max_abs_e", "median_ss_max_abs_e"):
        table[f"{against}/{name}"] = table.loc[against, name] / table[name]
    reached = ((table[f"{against}/median_max_abs_e"] >= GOAL)
               & (table["failure_rate"] <= table.loc[against, "failure_rate"]))
    table["goal"] = np.where(reached, "yes", "no")
    return table.reset_index()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m controller.robustness.heldback", description=__doc__.split("\n\n")[0])
    parser.add_argument("results", help="a box sweep's results folder (run-sweep of kind [box])")
    parser.add_argument("--against", default="best_fixed", help="the case the others are compared with")
    args = parser.parse_args(argv)
    from controller.errors import InputError
    from controller.robustness.analysis import load_study

    try:
        study = load_study(args.results)
        if args.against not in study.cases:
            raise InputError(args.results, "--against", f"no case {args.against!r} in the study")
    except InputError as err:
        print(err, file=sys.stderr)
        return 2
    from controller.robustness.analysis import _markdown

    table = comparison(study, args.against)
    print("\n".join(_markdown(table, {c: c for c in table.columns})))
    print(f"\nfloor under max |e|: median over the {len(study.unit)} samples of max(|e1(0)|, |e2(0)|) = "
          f"{initial_error_floor(study):.3g} rad")
    return 0


if __name__ == "__main__":
    sys.exit(main())
