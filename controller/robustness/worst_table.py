"""The committed table of worst cases (docs/robustness.md, "The worst case of each controller"):
from the output folders of ``search-worst-case``, each folder's worst point as a scenario file
in ``--into`` (``<case>.toml``, or ``<case>-<metric>.toml`` for another metric than max |e|) and
one row per folder in ``worst_cases.csv`` there: the case, the metric, the file, the run's
status and figures, and the factors' values.

    python -m controller.robustness.worst_table results/worst-box-* --into scenarios/robustness/worst

Each file is written only where this module wrote it before, or nothing stood
(controller/written.py); the rows are in the order of the folders given.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from controller import written
from controller.errors import InputError

COMMAND = "controller.robustness.worst_table"
TABLE = "worst_cases.csv"
FIGURES = ("status", "t_end", "max_abs_e1", "max_abs_e2", "ss_max_abs_e1", "ss_max_abs_e2", "max_abs_e",
           "ss_max_abs_e", "badness", "max_abs_tau1", "max_abs_tau2")


def _search_of(folder: Path):
    """The search a folder's summary.json describes, and its worst record from the journal."""
    from controller.robustness.worst_case import WorstCaseSearch, _worst

    try:
        summary = json.loads((folder / "summary.json").read_text(encoding="utf-8"))
        journal = [json.loads(line) for line in (folder / "journal.jsonl").read_text(encoding="utf-8").splitlines()]
    except (OSError, ValueError) as err:
        raise InputError(folder, "(folder)", f"not a search-worst-case output folder ({err})") from None
    search = WorstCaseSearch(summary["box"], summary["case"], evaluations=max(summary["budget"], 2),
                             seed=summary["optimiser"]["seed"], sigma0=summary["optimiser"]["sigma0"],
                             batch=summary["batch"], metric=summary.get("metric", "max_abs_e"))
    records = {r["evaluation"]: r for r in journal[1:] if r.get("kind") == "evaluation"}
    return search, summary, _worst(records)


def write_table(folders: list[Path], into: Path) -> list[dict]:
    import pandas as pd

    from controller.robustness.worst_case import describe, worst_text

    rows = []
    for folder in folders:
        search, summary, record = _search_of(Path(folder))
        stem = search.case if search.metric == "max_abs_e" else f"{search.case}-{search.metric}"
        path = into / f"{stem}.toml"
        text = worst_text(search, record, into)
        written.write_file(path, lambda p, text=text: p.write_text(text, encoding="utf-8"), COMMAND, "--into")
        worst = describe(search, record)
        rows.append({"case": search.case, "metric": search.metric, "file": path.name,
                     "evaluations": summary["evaluations"], "seed": search.seed,
                     **{k: worst.get(k) for k in FIGURES},
                     **{f"factor.{name}": value for name, value in search.box.values(search.unit(record["x"])).items()}})
    table = pd.DataFrame(rows)
    written.write_file(into / TABLE, lambda p: table.to_csv(p, index=False, float_format="%.17g"), COMMAND, "--into")
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog=f"python -m {COMMAND}", description=__doc__.split("\n\n")[0])
    parser.add_argument("folders", nargs="+", type=Path, metavar="RESULT_DIR", help="search-worst-case output folders")
    parser.add_argument("--into", type=Path, required=True, metavar="DIR", help="where the scenario files and table go")
    args = parser.parse_args(argv)
    try:
        rows = write_table(args.folders, args.into)
    except InputError as err:
        print(err, file=sys.stderr)
        return 2
    print(f"{args.into / TABLE}: {len(rows)} worst cases")
    return 0


if __name__ == "__main__":
    sys.exit(main())
