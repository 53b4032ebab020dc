"""A tuning run: evaluation 0 is the start itself, then batches of candidates asked of the
optimiser, evaluated on Dask, journaled one by one, told back; the outputs are rebuilt from the
journal at the end (and every ten seconds or more while running).

A run started again with the same output folder replays its journal: every batch is asked
again, checked equal to the journaled one and told the journaled scores, and only the
evaluations missing from the journal run. SIGINT and SIGTERM stop it as they stop run-sweep
(:mod:`controller.sweep.stopping`): the evaluations running are dropped, the outputs written.
"""

from __future__ import annotations

import math
import time
from contextlib import ExitStack
from dataclasses import dataclass
from pathlib import Path

from controller.cosim import aot
from controller.errors import InputError
from controller.sweep.stopping import StopOnSignals, stop_if_signalled
from controller.tuning.journal import Journal
from controller.tuning.objective import combine, scenario_score
from controller.tuning.optimiser import make_optimiser, run_batches
from controller.tuning.outputs import History, best_record, write_best, write_outputs
from controller.tuning.parametrisation import Parametrisation
from controller.tuning.progress import TuneProgress
from controller.tuning.spec import TuningSpec, load_tuning_file

OUTPUTS_EVERY_S = 10.0


@dataclass
class TuneOutcome:
    out_dir: Path
    budget: int                  # evaluations the run makes in all (whole batches)
    evaluations: int = 0         # evaluations in the journal at the end
    ran: int = 0                 # evaluations run by this call
    summary: dict | None = None
    interrupted: bool = False
    signum: int | None = None


def default_out_dir(tuning: TuningSpec) -> Path:
    return Path("results") / f"tune-{tuning.stem}"


def start_scheduler(tuning: TuningSpec):
    from controller.fuzzy.scheduler_file import SchedulerSpec, load_scheduler

    return SchedulerSpec.table1() if tuning.start_path is None else load_scheduler(tuning.start_path)


def _start_compiling(tuning: TuningSpec) -> list:
    """Start building the compiled loop of each tuning scenario if it is not built yet (a
    candidate's scheduler is numbers of the loop's law, not code); their aot.Units."""
    from controller.cosim.master import start_compiling
    from controller.cosim.scenario import scenario_from_dict

    units = (start_compiling(scenario_from_dict(s.scenario, tuning.source)) for s in tuning.scenarios)
    return list({u for u in units if u is not None})


def tune(tuning: TuningSpec | str | Path, out_dir: str | Path | None = None, *,
         scheduler: str | None = None, workers: int | None = None,
         fmu_path: str | Path | None = None, progress: bool | None = None) -> TuneOutcome:
    """Run (or go on with) the tuning of ``tuning`` into ``out_dir`` (default
    ``results/tune-<stem>/``), on the Dask cluster at ``scheduler`` or a local one of
    ``workers`` processes (:func:`controller.sweep.cluster.sweep_client`). ``fmu_path``: the
    plant FMU (default: built when stale, as run-sweep does). Raises InputError
    for a bad tuning file, FMU or folder before anything is written."""
    from controller.sweep.cluster import scheduler_address, sweep_client
    from controller.tuning.evaluation import Candidate, Evaluator, fmus_of

    began = time.monotonic()
    with StopOnSignals() as stop:
        tuning = tuning if isinstance(tuning, TuningSpec) else load_tuning_file(tuning)
        start = start_scheduler(tuning)
        par = Parametrisation(tuning.file.vary, start, tuning.start_keys)
        optimiser = make_optimiser(tuning.file, par.vector(start), par)
        tuned = tuning.file.vary.scheduler  # else each fuzzy scenario keeps its own scheduler

        def candidate(x, n):
            return Candidate(par.spec(x, description=f"tune-fuzzy evaluation {n}") if tuned else None, par.keys(x))

        batch = optimiser.batch
        batches = math.ceil((tuning.file.budget.evaluations - 1) / batch)
        out = Path(out_dir) if out_dir is not None else default_out_dir(tuning)
        fmus = fmus_of(tuning.scenarios, tuning.source, fmu_path)
        loops = _start_compiling(tuning)
        outcome = TuneOutcome(out, 1 + batches * batch)
        weights = {s.name: s.weight for s in tuning.scenarios}
        objective = tuning.file.objective
        stop_if_signalled()
        with ExitStack() as held:
            client = None
            if scheduler_address(scheduler):
                # before the folder is made: a scheduler that does not answer leaves nothing behind
                client = held.enter_context(sweep_client(scheduler, workers))
            journal = held.enter_context(Journal(out, tuning.problem_sha256, par.dimension))
            bar = TuneProgress(outcome.budget, len(journal.records), progress)
            bar.best(best_record(journal.records))
            evaluator = None
            history = History(par, [s.name for s in tuning.scenarios])
            state = {"best": best_record(journal.records), "written": time.monotonic(),
                     "every": OUTPUTS_EVERY_S}

            def run(candidates: list[tuple[int, int, list[float], object]]) -> None:
                nonlocal evaluator
                if evaluator is None:  # a local cluster is started when the first evaluation is due
                    for unit in loops:  # built here, once, rather than by each worker
                        aot.load(unit)
                    evaluator = Evaluator(client or held.enter_context(sweep_client(scheduler, workers)),
                                          tuning.scenarios, fmus)
                by_number = {n: (b, x) for n, b, x, _ in candidates}

                def done(n: int, results: dict[str, dict]) -> None:
                    b, x = by_number[n]
                    if n == 0:  # a start that cannot run at all is a setup problem, not a score
                        for name, r in results.items():
                            if r["status"] == "failed":
                                raise InputError(tuning.source, "start.scheduler",
                                                 f"the start failed on scenario {name!r}: {r['reason']}")
                    scores = {name: scenario_score(objective, r["status"], r["summary"])
                              for name, r in results.items()}
                    times = [r["task_time_s"] for r in results.values()]
                    record = {"evaluation": n, "batch": b, "x": x,
                              "scores": scores,
                              "statuses": {name: r["status"] for name, r in results.items()},
                              "reasons": {name: r["reason"] for name, r in results.items()},
                              "total": combine(objective, scores, weights),
                              "wall_time_s": sum(t for t in times if math.isfinite(t)),
                              "worker": ",".join(sorted({r["worker"] for r in results.values() if r["worker"]})),
                              "finished_at": time.time()}
                    with stop.deferred():  # its journal line, its best file and its count, or none
                        journal.append(record)
                        outcome.ran += 1
                        if state["best"] is None or (record["total"], n) < (state["best"]["total"],
                                                                           state["best"]["evaluation"]):
                            state["best"] = record
                            write_best(out, record, par, tuning.stem)
                    bar.advance(state["best"])

                evaluator.evaluate([(n, spec) for n, _, _, spec in candidates], done)
                now = time.monotonic()
                if now - state["written"] > state["every"]:
                    with stop.deferred():
                        _write(journal, "running")
                    state["written"] = time.monotonic()
                    # a long history takes long to write: keep that under ~5 % of the client's time
                    state["every"] = max(OUTPUTS_EVERY_S, 20 * (state["written"] - now))

            def _write(journal, status):
                outcome.summary = write_outputs(out, tuning, par, journal.records, history, budget=outcome.budget,
                                                batch=batch, status=status,
                                                wall_time_s=time.monotonic() - began, sigma=optimiser.sigma)

            try:
                if 0 not in journal.records:
                    run([(0, 0, par.vector(start).tolist(), Candidate(start if tuned else None))])
                run_batches(optimiser, journal, batches, candidate, run,
                            lambda b: bar.batch_done(b, batches, state["best"]))
            except KeyboardInterrupt as stopped:
                outcome.interrupted = True
                outcome.signum = getattr(stopped, "signum", None)
            finally:
                bar.close()
                with stop.deferred():  # a second signal waits for the outputs
                    if journal.records:
                        _write(journal, "interrupted" if outcome.interrupted else
                               ("complete" if len(journal.records) >= outcome.budget else "running"))
                outcome.evaluations = len(journal.records)
    return outcome

