"""What ``tune-fuzzy`` leaves in its output folder besides the journal (docs/formats.md,
"The results of a tuning run"): ``best_scheduler.toml``, ``history.parquet`` and
``summary.json``, each rebuilt from the journal and written aside, then renamed in."""

from __future__ import annotations

import hashlib
import json
import math
import time
from pathlib import Path

import pandas as pd

from controller import __version__
from controller.sweep.store import write_atomically

BEST = "best_scheduler.toml"
HISTORY = "history.parquet"
SUMMARY = "summary.json"


def spec_of(record: dict, parametrisation):
    """The scheduler an evaluation ran: the start itself for evaluation 0, else its vector's."""
    if record["evaluation"] == 0:
        return parametrisation.start
    return parametrisation.spec(record["x"], description=f"tune-fuzzy evaluation {record['evaluation']}")


def keys_of(record: dict, parametrisation) -> dict:
    """The varied scenario keys of an evaluation: the scenarios' own for evaluation 0."""
    if record["evaluation"] == 0:
        return dict(parametrisation.start_keys)
    return parametrisation.keys(record["x"])


def best_record(records: dict[int, dict]) -> dict | None:
    """The lowest total score; the earliest evaluation among equals."""
    if not records:
        return None
    return min(records.values(), key=lambda r: (r["total"], r["evaluation"]))


class History:
    """The history's rows, one per evaluation, kept between rewrites: a row never changes once
    its evaluation is journaled, and decoding thousands of vectors again every few seconds
    would take the client's time from the runs."""

    def __init__(self, parametrisation, scenario_names):
        self.parametrisation = parametrisation
        self.names = list(scenario_names)
        self._rows: dict[int, dict] = {}

    def row(self, r: dict) -> dict:
        row = {"evaluation": r["evaluation"], "batch": r["batch"]}
        row.update(self.parametrisation.parameters(spec_of(r, self.parametrisation)))
        row.update({f"keys.{k}": v for k, v in keys_of(r, self.parametrisation).items()})
        for name in self.names:
            row[f"score.{name}"] = r["scores"][name]
            row[f"status.{name}"] = r["statuses"][name]
            row[f"reason.{name}"] = r["reasons"][name]
        row.update({"total": r["total"], "wall_time_s": r["wall_time_s"], "worker": r["worker"],
                    "finished_at": r["finished_at"]})
        return row

    def table(self, records: dict[int, dict]) -> pd.DataFrame:
        """One row per evaluation, in evaluation order: number, batch, the varied parameters by
        name, each scenario's score, status and reason, the total, wall time, workers."""
        for n, r in records.items():
            if n not in self._rows:
                self._rows[n] = self.row(r)
        return pd.DataFrame([self._rows[n] for n in sorted(records)])


def write_best(out_dir: Path, record: dict, parametrisation, stem: str) -> None:
    from controller.fuzzy.scheduler_file import write_scheduler

    if not parametrisation.tunes_scheduler:  # only scenario keys vary: summary.json names them
        return
    spec = spec_of(record, parametrisation)
    spec = type(spec)(description=f"{stem}: the best of tune-fuzzy's evaluations (evaluation "
                                  f"{record['evaluation']}, score {record['total']:.6g})",
                      inputs=spec.inputs, centres=spec.centres, rules=spec.rules)
    write_scheduler(spec, out_dir / BEST)


def write_outputs(out_dir: Path, tuning, parametrisation, records: dict[int, dict], history: History, *,
                  budget: int, batch: int, status: str, wall_time_s: float, sigma: float | None) -> dict:
    """history.parquet, best_scheduler.toml and summary.json from the journal's records."""
    table = history.table(records)
    if len(table):
        write_atomically(out_dir / HISTORY, lambda p: table.to_parquet(p, index=False))
    best = best_record(records)
    if best is not None:
        write_best(out_dir, best, parametrisation, tuning.stem)
    start = records.get(0)
    opt = tuning.file.optimiser
    summary = {
        "tuning_file": str(tuning.source),
        "tuning_sha256": hashlib.sha256(tuning.text.encode("utf-8")).hexdigest(),
        "problem_sha256": tuning.problem_sha256,
        "status": status,
        "evaluations": len(records),
        "budget": budget,
        "batch": batch,
        "dimension": parametrisation.dimension,
        "scenarios": {s.name: {"file": s.source, "weight": s.weight} for s in tuning.scenarios},
        "objective": tuning.file.objective.model_dump(),
        "start": None if start is None else {"score": start["total"], "scores": start["scores"]},
        "best": None if best is None else {"evaluation": best["evaluation"], "batch": best["batch"],
                                           "score": best["total"], "scores": best["scores"],
                                           **({"file": BEST} if parametrisation.tunes_scheduler else {}),
                                           **({"keys": keys_of(best, parametrisation)}
                                              if parametrisation.key_bounds else {})},
        "improvement": (start["total"] / best["total"]
                        if start and best and best["total"] > 0 else None),
        "optimiser": {"name": opt.name, "seed": opt.seed, "sigma0": opt.sigma0,
                      "sigma": None if sigma is None or not math.isfinite(sigma) else sigma},
        "wall_time_s": wall_time_s,
        "evaluation_time_s": sum(r["wall_time_s"] for r in records.values()
                                 if math.isfinite(r["wall_time_s"])),
        "package_version": __version__,
        "written_at": time.time(),
        "tuning_text": tuning.text,
    }
    text = json.dumps(summary, indent=2, allow_nan=False) + "\n"
    write_atomically(out_dir / SUMMARY, lambda p: p.write_text(text))
    return summary

