"""The co-simulation master: the sampled controller closes the loop around the plant FMU.

One control period = one FMI communication step h (reading.md §5: the period is a scenario
parameter). At t_k = k h the master reads the plant's outputs, runs the law once
(`ControlLaw.step`), and holds its torque over [t_k, t_k + h] while the FMU integrates
(zero-order hold). Row k of the logs is the state at t_k, the law's signals computed from it,
the torque applied over the step, and the friction and disturbance the plant reported at t_k.

A run stops early, with status "diverged" and a reason, when the state or the torque is not
finite, when |e1| or |e2| exceeds run.error_bound, or when the FMU reports an error; the row
of that step is logged. SIGINT / SIGTERM (or an exception) stop it with status "interrupted":
the logs are still finished and the files moved to ``<out>.interrupted/``.
"""

from __future__ import annotations

import math
import signal
import sys
import threading
import time
from pathlib import Path

from fmpy.fmi1 import FMICallException

from controller.cosim.logs import ResultFolder, finite_or_none, open_row_logs
from controller.cosim.plant import FmuPlant, PlantError, sha256
from controller.cosim.stats import RunStatistics
from controller.cosim.scenario import Scenario, ScenarioError, load_scenario, override
from controller.laws.registry import build_law

ROW_BLOCK = 2000      # logged rows kept in memory before they are written
STAT_BLOCK = 20000    # control steps between reductions of the statistics (and progress)


class RunInterrupted(KeyboardInterrupt):
    """A run stopped by SIGINT / SIGTERM / Ctrl-C; its logs are complete up to that step."""

    def __init__(self, summary: dict, results_dir: Path | None, signum: int | None):
        self.summary = summary
        self.results_dir = results_dir
        self.signum = signum
        super().__init__(f"run interrupted at t = {summary.get('t_end')} s")


class _StopOnSignal:
    """SIGINT / SIGTERM set a flag that the loop reads at each step (a clean stop at a step
    boundary, never inside a write); a second signal raises KeyboardInterrupt at once."""

    def __init__(self):
        self.signum: int | None = None
        self._old = {}

    def _handler(self, signum, frame):
        if self.signum is not None:
            raise KeyboardInterrupt
        self.signum = signum

    def __enter__(self):
        if threading.current_thread() is threading.main_thread():
            for s in (signal.SIGINT, signal.SIGTERM):
                self._old[s] = signal.signal(s, self._handler)
        return self

    def __exit__(self, *exc):
        for s, old in self._old.items():
            signal.signal(s, old)


class _Outcome:
    """How the loop ended; kept up to date so that it is right even when the loop raises."""

    def __init__(self):
        self.status, self.reason, self.steps = "interrupted", None, 0


def _simulate(law, step_plant, y, steps, h, bound, log_every, emit_rows, emit_stats, stop, progress, outcome):
    """The loop; fills `outcome` (status, reason, steps done).

    The law's signals are read only for the rows that are logged; the statistics and the
    divergence check need only (e1, e2), which `step_errors` returns with the torque.
    """
    law_step, signals = law.step_errors, law.signals
    rows, stats = [], []
    rows_append, stats_append = rows.append, stats.append
    next_log, next_block = 0, STAT_BLOCK
    k = 0
    status, reason = "ok", None
    try:
        while k < steps:
            t = k * h
            tau1, tau2, e1, e2 = law_step(t, y[0], y[1], y[2], y[3])
            stats_append((e1, e2, tau1, tau2))
            logged = k == next_log
            if logged:
                rows_append((t, y, signals(), tau1, tau2))
                next_log += log_every
                if len(rows) >= ROW_BLOCK:
                    emit_rows(rows)
            check = y[0] + y[1] + y[2] + y[3] + tau1 + tau2
            if check - check != 0.0 or not (abs(e1) <= bound and abs(e2) <= bound):
                status, reason = "diverged", _divergence_reason(t, y, tau1, tau2, e1, e2, bound)
                if not logged:
                    rows_append((t, y, signals(), tau1, tau2))
                break
            try:
                y = step_plant(t, h, tau1, tau2)
            except FMICallException as exc:
                message = getattr(exc, "fmu_message", "")
                status, reason = "diverged", f"fmu_error: {exc} at t = {t:.6g} s ({message})"
                if not logged:
                    rows_append((t, y, signals(), tau1, tau2))
                break
            k += 1
            if stop.signum is not None:
                status = "interrupted"
                reason = f"signal: {signal.Signals(stop.signum).name} at t = {k * h:.6g} s"
                break
            if k == next_block:
                emit_stats(stats)
                progress(k)
                next_block += STAT_BLOCK
    except BaseException as exc:  # KeyboardInterrupt without our handler, or a bug
        status = "interrupted"
        reason = f"{type(exc).__name__}: {exc}".rstrip(": ") + f" at t = {k * h:.6g} s"
        raise
    finally:
        outcome.status, outcome.reason, outcome.steps = status, reason, k
        emit_stats(stats)
        emit_rows(rows)


def _divergence_reason(t, y, tau1, tau2, e1, e2, bound) -> str:
    if not all(math.isfinite(v) for v in y[:4]):
        return f"non_finite_state: q = ({y[0]}, {y[1]}), dq = ({y[2]}, {y[3]}) at t = {t:.6g} s"
    if not (math.isfinite(tau1) and math.isfinite(tau2)):
        return f"non_finite_torque: tau = ({tau1}, {tau2}) at t = {t:.6g} s"
    worst, e = (1, e1) if not abs(e1) <= bound else (2, e2)
    return f"error_bound: |e{worst}| = {abs(e):.6g} rad > {bound:g} rad at t = {t:.6g} s"


def _resolve_fmu(fmu_path, fmi: int, source: str) -> Path:
    if fmu_path is not None:
        path = Path(fmu_path)
        if not path.is_file():
            raise ScenarioError(source, "--fmu", f"{path} does not exist" if not path.exists() else f"{path} is not a file")
        return path
    from fmu_src.build import BuildError, ensure_fmu

    try:
        return Path(ensure_fmu(fmi, build_dir=Path("build")))
    except (BuildError, OSError) as exc:  # no compiler, build/ not writable, ...
        raise ScenarioError(source, "--fmu", f"none given, and building build/fmi{fmi}/TwoLinkArm.fmu failed: {exc}") from None


def run_scenario(scenario, out_dir=None, *, fmu_path=None, fmi=None, logs=True, quiet=True,
                 log_process=True) -> dict:
    """Run one scenario and write its results into `out_dir` (contracts.md §4).

    `scenario`: a Scenario or the path of a TOML file. `out_dir`: default
    ``results/<scenario stem>/``; with ``logs=False`` only summary.json is written there
    (``out_dir=None`` with ``logs=False``: nothing is written). `fmu_path`: the plant FMU
    (default: ``fmu_src.build.ensure_fmu`` under ./build). `fmi`: 2 or 3, overrides run.fmi.
    `quiet=False` shows a progress bar when stderr is a terminal. `log_process`: write the CSV
    and MCAP in a second process beside the loop (the default; in-process where a process
    cannot be started, or with False).

    Returns the summary (summary.json's content; a figure that does not exist, such as
    ss_max_abs_e1 of a run shorter than its settling time, is None). Bad input raises ScenarioError before
    anything is written; a stop by SIGINT / SIGTERM / KeyboardInterrupt raises RunInterrupted
    after the logs are finished and moved to ``<out_dir>.interrupted/``; any other exception
    does the same and then propagates.
    """
    from controller import __version__

    if not isinstance(scenario, Scenario):
        scenario = load_scenario(scenario)
    if fmi is not None:
        scenario = override(scenario, {"run.fmi": fmi})
    run = scenario.run
    if out_dir is None and logs:
        out_dir = Path("results") / scenario.name
    if out_dir is not None and Path(out_dir).exists() and not Path(out_dir).is_dir():
        raise ScenarioError(scenario.source, "--out", f"{out_dir} exists and is not a directory")
    fmu = _resolve_fmu(fmu_path, run.fmi, scenario.source)
    try:
        plant = FmuPlant(fmu, scenario.plant.overrides(), stop_time=run.duration, fmi=run.fmi)
    except PlantError as exc:
        raise ScenarioError(scenario.source, exc.key, exc.problem) from None
    try:
        law = build_law(scenario)
    except BaseException:
        plant.close()
        raise

    summary = {
        "scenario": scenario.name,
        "status": "interrupted",
        "reason": None,
        "description": scenario.description,
        "t_end": 0.0,
        "steps": 0,
        "fmi": run.fmi,
        "period": run.period,
        "log_every": run.log_every,
        "logged_rows": 0,
        "fmu_path": str(fmu.resolve()),
        "fmu_sha256": sha256(fmu),
        "package_version": __version__,
    }
    stats = RunStatistics(run.period, run.settling_time)
    outcome = _Outcome()
    folder = row_logs = bar = None
    logged = [0]
    interrupted = None
    started = time.perf_counter()
    try:
        with _StopOnSignal() as stop:
            if out_dir is not None:
                try:
                    folder = ResultFolder(Path(out_dir))
                except OSError as exc:
                    raise ScenarioError(scenario.source, "--out", str(exc)) from None
                if logs:
                    folder.write_scenario(scenario.to_dict())
                    row_logs = open_row_logs(folder.path("timeseries.csv"), folder.path("run.mcap"), metadata={
                        "scenario": scenario.name, "description": scenario.description,
                        "fmu_sha256": summary["fmu_sha256"], "package_version": __version__,
                    }, separate_process=log_process)

            def emit_rows(rows):
                if rows and row_logs is not None:
                    row_logs.write(list(rows))
                logged[0] += len(rows)
                rows.clear()

            def emit_stats(block):
                stats.add(block)
                block.clear()

            if not quiet and sys.stderr.isatty():
                from tqdm import tqdm

                bar = tqdm(total=run.steps, unit="step", unit_scale=True, desc=scenario.name,
                           file=sys.stderr, leave=False)

            def progress(k):
                if bar is not None:
                    bar.update(k - bar.n)

            law.reset()
            _simulate(law, plant.stepper(), plant.read_outputs(), run.steps, run.period,
                      run.error_bound, run.log_every, emit_rows, emit_stats, stop, progress, outcome)
    except KeyboardInterrupt as exc:
        interrupted = exc
    finally:
        plant.close()
        if bar is not None:
            bar.close()
        log_error = None
        if row_logs is not None:
            try:
                row_logs.close()  # waits for the writer process: part of the run's wall time
            except Exception as exc:  # e.g. disk full: the logs are not complete
                log_error = exc
                outcome.status, outcome.reason = "interrupted", f"log writer failed: {exc}"
        summary.update(status=outcome.status, reason=outcome.reason, steps=outcome.steps,
                       t_end=outcome.steps * run.period, logged_rows=logged[0],
                       wall_time_s=time.perf_counter() - started, **stats.as_dict())
        summary["us_per_step"] = summary["wall_time_s"] / max(outcome.steps, 1) * 1e6
        summary = finite_or_none(summary)  # as in summary.json: JSON has no NaN
        if folder is not None:
            folder.write_summary(summary)
            if outcome.status == "interrupted":
                folder.keep_interrupted()
            else:
                folder.commit()
        if log_error is not None:
            raise log_error
    if outcome.status == "interrupted":
        results_dir = folder.interrupted_dir if folder is not None else None
        raise RunInterrupted(summary, results_dir, stop.signum) from interrupted
    return summary
