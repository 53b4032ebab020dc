"""The worst case of one controller inside a box (docs/robustness.md, "The worst case"):
CMA-ES, the tuner's optimiser (:mod:`controller.tuning.optimiser`), over the box's unit cube
[0, 1]^D, maximising how bad the run is; each candidate is one run of the box's scenario at
that point (:meth:`Box.scenario`) on Dask, through the tuner's evaluator and journal, so a
killed search goes on from its journal as ``tune-fuzzy`` does.

How bad a run is, its *badness* (:func:`badness`):

- a run that finished: its metric, by default max(max_abs_e1, max_abs_e2) (``metric``, as a
  tuning file's: ``ss_max_abs_e`` the same over t >= run.settling_time), below its
  ``run.error_bound``;
- a run that diverged at ``t_end`` of a run of length T: ``error_bound * (2 - t_end / T)``,
  above every run that finished, and the larger the earlier it diverged, so the search still
  has a slope to climb among divergences;
- a run that failed (an exception, not a divergence): 0, counted in the summary, so the search
  does not chase a point where nothing runs.

The optimiser minimises, so each evaluation's ``total`` is minus its badness. The ``cma``
package does not run in one dimension (CMA-ES/pycma#86, whose maintainer suggests this): a box
of one factor is searched with a second coordinate that nothing reads.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import time
from contextlib import ExitStack
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from controller import __version__
from controller.errors import InputError

COMMAND = "search-worst-case"
WORST = "worst.toml"
HISTORY = "history.parquet"
SUMMARY = "summary.json"
OUTPUTS = (WORST, HISTORY, SUMMARY)
OUTPUTS_EVERY_S = 10.0
# what the journal keeps of each run's summary.json
KEPT = ("t_end", "max_abs_e1", "max_abs_e2", "ss_max_abs_e1", "ss_max_abs_e2", "rms_e1", "rms_e2",
        "max_abs_tau1", "max_abs_tau2")


METRICS = ("max_abs_e", "ss_max_abs_e")


def badness(status: str, summary: dict, error_bound: float, duration: float, metric: str = "max_abs_e") -> float:
    """How bad one run is (the module's docstring): the search's figure, larger is worse."""
    from controller.tuning.objective import METRIC_OF

    if status == "ok":
        value = float(METRIC_OF[metric](summary))
        return value if math.isfinite(value) else 2.0 * error_bound
    if status == "diverged":
        t_end = summary.get("t_end")
        early = 1.0 if t_end is None or not math.isfinite(t_end) else 1.0 - min(max(t_end / duration, 0.0), 1.0)
        return error_bound * (1.0 + early)
    return 0.0


@dataclass(frozen=True)
class _Case:
    """The evaluator's one "scenario" per candidate: its template (the box's centre) names the
    FMI version and the file that relative paths start from; the candidate is the run itself."""

    name: str
    scenario: dict
    source: str


def run_unit(scenario: dict, _template: dict, source: str, fmu: bytes, fmu_sha256: str,
             fmu_client_path: str) -> dict:
    """What a worker runs for a candidate: its resolved scenario, without logs."""
    from controller.sweep.task import run_point

    result = run_point(scenario, source, fmu, fmu_sha256, fmu_client_path, logs=False)
    result.pop("files", None)
    return result


@dataclass
class SearchOutcome:
    out_dir: Path
    budget: int
    evaluations: int = 0
    ran: int = 0
    summary: dict | None = None
    interrupted: bool = False
    signum: int | None = None


@dataclass
class WorstCaseSearch:
    """One search: the box, the case, the optimiser's settings and budget."""

    box_path: Path
    case: str
    evaluations: int = 200
    seed: int = 1
    sigma0: float = 0.3
    batch: int | None = None
    metric: str = "max_abs_e"
    box: object = field(init=False)
    box_text: str = field(init=False)

    def __post_init__(self):
        from controller.robustness.box import load_box

        self.box_path = Path(self.box_path)
        self.box = load_box(self.box_path)  # a bad box file: its own one line
        self.box_text = self.box_path.read_text(encoding="utf-8")
        if self.case not in self.box.cases:
            raise InputError(self.box_path, "--case", f"no case {self.case!r} in the box (its cases: "
                                                      f"{', '.join(self.box.cases)})")
        if self.evaluations < 2:
            raise InputError("search-worst-case", "--evaluations", f"must be at least 2, got {self.evaluations}")
        if not 0.0 < self.sigma0 <= 1.0:
            raise InputError("search-worst-case", "--sigma0", f"must be in (0, 1], got {self.sigma0:g}")
        if self.metric not in METRICS:
            raise InputError("search-worst-case", "--metric", f"must be one of {', '.join(METRICS)}, got {self.metric!r}")
        if self.batch is not None and self.batch < 2:
            raise InputError("search-worst-case", "--batch", f"must be at least 2, got {self.batch}")
        self.names = tuple(f.name for f in self.box.factors)
        self.template = self.scenario(np.full(self.optimised, 0.5))
        run = self.template["run"]
        if self.metric == "ss_max_abs_e" and not run["duration"] > run["settling_time"]:
            raise InputError(self.box_path, "--metric", f"ss_max_abs_e needs run.duration > run.settling_time "
                                                        f"({run['duration']:g} s <= {run['settling_time']:g} s)")

    @property
    def dimension(self) -> int:
        return len(self.names)

    @property
    def optimised(self) -> int:
        """The optimiser's dimension: the box's, at least 2 (the module's docstring)."""
        return max(self.dimension, 2)

    def unit(self, x) -> np.ndarray:
        """The box's point of an optimiser's vector."""
        return np.asarray(x, dtype=float)[:self.dimension]

    def scenario(self, x) -> dict:
        """The resolved scenario of the box at vector ``x`` for this case (InputError naming
        the box when that point is not a valid scenario)."""
        try:
            return self.box.scenario(self.unit(x), self.case).to_dict()
        except InputError as err:
            raise InputError(self.box_path, f"cases.{self.case}", str(err)) from None

    @property
    def source(self) -> str:
        return str(self.box.base)

    @property
    def problem_sha256(self) -> str:
        """What the journal's results depend on: the box file, the case's scenario at the centre
        (base and case files resolved), the optimiser's settings; not the budget, so a larger
        one goes on where a finished search stopped."""
        blob = json.dumps({"box": self.box_text, "case": self.case, "centre": self.template,
                           "seed": self.seed, "sigma0": self.sigma0, "batch": self.batch, "metric": self.metric},
                          sort_keys=True, separators=(",", ":"), default=str)
        return hashlib.sha256(blob.encode()).hexdigest()

    def badness(self, result: dict, scenario: dict) -> float:
        run = scenario["run"]
        return badness(result["status"], result["summary"], float(run["error_bound"]), float(run["duration"]),
                       self.metric)

    def varied_keys(self, unit) -> dict:
        """The dotted keys the factors set at ``unit`` (the box's fixed keys left out)."""
        return {k: v for k, v in self.box.keys(self.unit(unit)).items() if k not in self.box.fixed}


def default_out_dir(search: WorstCaseSearch) -> Path:
    stem = search.box_path.name.removesuffix(".toml")
    metric = "" if search.metric == "max_abs_e" else f"-{search.metric}"
    return Path("results") / f"worst-{stem}-{search.case}{metric}"


def search_worst_case(search: WorstCaseSearch, out_dir: str | Path | None = None, *,
                      scheduler: str | None = None, workers: int | None = None,
                      fmu_path: str | Path | None = None, progress: bool | None = None) -> SearchOutcome:
    """Run (or go on with) ``search`` into ``out_dir`` (default ``results/worst-<box>-<case>/``)
    on the Dask cluster at ``scheduler`` or a local one of ``workers`` processes. InputError
    for a bad box, case, FMU or folder before anything is written."""
    from controller.cosim import aot
    from controller.cosim.master import start_compiling
    from controller.cosim.scenario import scenario_from_dict
    from controller.sweep.cluster import scheduler_address, sweep_client
    from controller.sweep.stopping import StopOnSignals, stop_if_signalled
    from controller.tuning.evaluation import Evaluator, fmus_of
    from controller.tuning.journal import Journal
    from controller.tuning.optimiser import CmaOptimiser, run_batches
    from controller.tuning.progress import TuneProgress

    began = time.monotonic()
    with StopOnSignals() as stop:
        dim = search.optimised
        optimiser = CmaOptimiser(np.full(dim, 0.5), np.zeros(dim), np.ones(dim), [], search.sigma0,
                                 search.seed, search.batch)
        batch = optimiser.batch
        batches = math.ceil((search.evaluations - 1) / batch)
        out = Path(out_dir) if out_dir is not None else default_out_dir(search)
        cases = [_Case(search.case, search.template, search.source)]
        fmus = fmus_of(cases, search.source, fmu_path)
        unit = start_compiling(scenario_from_dict(search.template, search.source))
        outcome = SearchOutcome(out, 1 + batches * batch)
        stop_if_signalled()
        with ExitStack() as held:
            client = None
            if scheduler_address(scheduler):
                client = held.enter_context(sweep_client(scheduler, workers))
            journal = held.enter_context(Journal(out, search.problem_sha256, dim, command=COMMAND,
                                                 outputs=OUTPUTS, other="another search (the box, its scenario "
                                                 "files, the case or the optimiser's settings changed)"))
            bar = TuneProgress(outcome.budget, len(journal.records), progress, label=COMMAND,
                               bar_label="search", shown=lambda r: r["badness"])
            state = {"worst": _worst(journal.records), "written": time.monotonic(), "every": OUTPUTS_EVERY_S}
            bar.best(state["worst"])
            evaluator = None

            def run(candidates: list[tuple[int, int, list[float], dict]]) -> None:
                nonlocal evaluator
                if evaluator is None:
                    if unit is not None:
                        aot.load(unit)
                    evaluator = Evaluator(client or held.enter_context(sweep_client(scheduler, workers)),
                                          cases, fmus, task=run_unit, prefix="worst")
                by_number = {n: (b, x, s) for n, b, x, s in candidates}

                def done(n: int, results: dict[str, dict]) -> None:
                    b, x, scenario = by_number[n]
                    r = results[search.case]
                    bad = search.badness(r, scenario)
                    record = {"evaluation": n, "batch": b, "x": x, "status": r["status"], "reason": r["reason"],
                              "summary": {k: r["summary"].get(k) for k in KEPT}, "badness": bad, "total": -bad,
                              "wall_time_s": r["task_time_s"] if math.isfinite(r["task_time_s"]) else 0.0,
                              "worker": r["worker"], "finished_at": time.time()}
                    with stop.deferred():
                        journal.append(record)
                        outcome.ran += 1
                        if state["worst"] is None or (-bad, n) < (-state["worst"]["badness"],
                                                                 state["worst"]["evaluation"]):
                            state["worst"] = record
                            write_worst(out, search, record)
                    bar.advance(state["worst"])

                evaluator.evaluate([(n, s) for n, _, _, s in candidates], done)
                now = time.monotonic()
                if now - state["written"] > state["every"]:
                    with stop.deferred():
                        _write("running")
                    state["written"] = time.monotonic()
                    state["every"] = max(OUTPUTS_EVERY_S, 20 * (state["written"] - now))

            def _write(status):
                outcome.summary = write_outputs(out, search, journal.records, budget=outcome.budget, batch=batch,
                                                status=status, wall_time_s=time.monotonic() - began,
                                                sigma=optimiser.sigma)

            try:
                if 0 not in journal.records:
                    run([(0, 0, np.full(dim, 0.5).tolist(), search.template)])
                run_batches(optimiser, journal, batches, lambda x, n: search.scenario(x), run,
                            lambda b: bar.batch_done(b, batches, state["worst"]),
                            point=lambda x: np.clip(x, 0.0, 1.0).tolist())  # cma's bounds keep it inside already
            except KeyboardInterrupt as stopped:
                outcome.interrupted = True
                outcome.signum = getattr(stopped, "signum", None)
            finally:
                bar.close()
                with stop.deferred():
                    if journal.records:
                        _write("interrupted" if outcome.interrupted else
                               ("complete" if len(journal.records) >= outcome.budget else "running"))
                outcome.evaluations = len(journal.records)
    return outcome


def _worst(records: dict[int, dict]) -> dict | None:
    """The largest badness; the earliest evaluation among equals."""
    if not records:
        return None
    return min(records.values(), key=lambda r: (-r["badness"], r["evaluation"]))


def worst_text(search: WorstCaseSearch, record: dict, folder: Path) -> str:
    """The scenario file of ``record``'s point: the whole resolved scenario, its scheduler file
    (if any) named relative to ``folder``, where the file goes, after comment lines that say
    where it comes from; ``run-scenario`` runs it as the search did."""
    import tomli_w

    scenario = search.scenario(record["x"])
    controller = scenario.get("controller", {})
    if controller.get("scheduler"):
        path = Path(controller["scheduler"]).expanduser()
        if not path.is_absolute():
            path = Path(search.source).parent / path
        controller["scheduler"] = os.path.relpath(path.resolve(), Path(folder).resolve())
    figure = _larger(record["summary"]["max_abs_e1"], record["summary"]["max_abs_e2"])
    scenario["description"] = (f"the worst case of {search.case!r} found in {search.box_path.name} by "
                               f"search-worst-case (evaluation {record['evaluation']}, {record['status']}"
                               + (f", max |e| {figure:.6g} rad)" if record["status"] == "ok" else
                                  f" at t = {record['summary']['t_end']:.6g} s)"))
    head = [(f"# {COMMAND} {search.box_path} --case {search.case} (metric {search.metric}, seed {search.seed}): "
             f"evaluation {record['evaluation']}, badness {record['badness']:.6g}"),
            "# the box's point, each factor in [0, 1]:"]
    head += [f"#   {name} = {u!r}" for name, u in zip(search.names, record["x"])]
    return "\n".join(head) + "\n" + tomli_w.dumps(scenario)


def write_worst(out_dir: Path, search: WorstCaseSearch, record: dict) -> None:
    from controller.sweep.store import write_atomically

    text = worst_text(search, record, out_dir)
    write_atomically(out_dir / WORST, lambda p: p.write_text(text, encoding="utf-8"))


def history_table(search: WorstCaseSearch, records: dict[int, dict]):
    """One row per evaluation: number, batch, ``unit.<factor>``, the keys the factors set,
    status, reason, the run's figures, badness, wall time, worker."""
    import pandas as pd

    rows = []
    for n in sorted(records):
        r = records[n]
        row = {"evaluation": n, "batch": r["batch"]}
        row.update({f"unit.{name}": u for name, u in zip(search.names, r["x"])})
        row.update(search.varied_keys(r["x"]))
        row.update({"status": r["status"], "reason": r["reason"], **r["summary"], "badness": r["badness"],
                    "wall_time_s": r["wall_time_s"], "worker": r["worker"]})
        rows.append(row)
    return pd.DataFrame(rows)


def write_outputs(out_dir: Path, search: WorstCaseSearch, records: dict[int, dict], *, budget: int, batch: int,
                  status: str, wall_time_s: float, sigma: float | None) -> dict:
    """history.parquet, worst.toml and summary.json from the journal's records."""
    from controller.sweep.store import write_atomically

    table = history_table(search, records)
    if len(table):
        write_atomically(out_dir / HISTORY, lambda p: table.to_parquet(p, index=False))
    worst = _worst(records)
    if worst is not None:
        write_worst(out_dir, search, worst)
    start = records.get(0)
    statuses = [r["status"] for r in records.values()]

    summary = {
        "box": str(search.box_path),
        "box_sha256": hashlib.sha256(search.box_text.encode("utf-8")).hexdigest(),
        "case": search.case,
        "problem_sha256": search.problem_sha256,
        "status": status,
        "evaluations": len(records),
        "budget": budget,
        "batch": batch,
        "dimension": search.dimension,
        "factors": list(search.names),
        "metric": search.metric,
        "counts": {s: statuses.count(s) for s in ("ok", "diverged", "failed")},
        "start": None if start is None else describe(search, start),
        "worst": None if worst is None else {**describe(search, worst), "file": WORST},
        "optimiser": {"name": "cma", "seed": search.seed, "sigma0": search.sigma0,
                      "sigma": None if sigma is None or not math.isfinite(sigma) else sigma},
        "wall_time_s": wall_time_s,
        "evaluation_time_s": sum(r["wall_time_s"] for r in records.values()),
        "package_version": __version__,
        "written_at": time.time(),
    }
    text = json.dumps(summary, indent=2, allow_nan=False, default=_plain) + "\n"
    write_atomically(out_dir / SUMMARY, lambda p: p.write_text(text))
    return summary


def _larger(a, b):
    """The larger of two joints' figures; None when the run has neither (a figure over
    t >= run.settling_time of a run that ended before it)."""
    known = [v for v in (a, b) if v is not None]
    return max(known) if known else None


def describe(search: WorstCaseSearch, r: dict) -> dict:
    """An evaluation as summary.json shows it: its badness and run, ``max_abs_e`` and
    ``ss_max_abs_e`` (the larger joint's), its point by factor and the keys it sets."""
    s = r["summary"]
    return {"evaluation": r["evaluation"], "badness": r["badness"], "status": r["status"], "reason": r["reason"],
            **s, "max_abs_e": _larger(s["max_abs_e1"], s["max_abs_e2"]),
            "ss_max_abs_e": _larger(s.get("ss_max_abs_e1"), s.get("ss_max_abs_e2")),
            "unit": dict(zip(search.names, r["x"])), "keys": search.varied_keys(r["x"])}


def _plain(value):
    """NumPy scalars (a factor's integer key) as JSON numbers."""
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"{type(value).__name__} is not JSON")
