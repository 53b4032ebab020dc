"""The co-simulation master: the sampled controller closes the loop around the plant FMU.

One control period = one FMI communication step h (docs/paper.md §5: the period is a scenario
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

import functools
import math
import signal
import sys
import threading
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from fmpy.fmi1 import FMICallException

from controller.cosim import aot, results
from controller.cosim.plant import MEASURED_AT, FmuPlant, PlantError, sha256
from controller.cosim.recorder import RunRecorder
from controller.cosim.scenario import RunSection, Scenario, ScenarioError, load_scenario, override
from controller.laws._common import S_E1, S_E2, S_QD1, S_QD2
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


@dataclass(frozen=True)
class Outcome:
    """How the loop ended: "ok", "diverged" or "interrupted", why, and the steps it made."""

    status: str
    reason: str | None
    steps: int


def _stopped_by(exc: BaseException, t: float) -> str:
    return f"{type(exc).__name__}: {exc}".rstrip(": ") + f" at t = {t:.6g} s"


def simulate(law, step_plant, y, run: RunSection, recorder: RunRecorder, stop: _StopOnSignal,
             figures=None, block: int = STAT_BLOCK, measured: bool = False) -> Outcome:
    """The loop, from the plant's outputs `y` at t = 0; returns how it ended. An exception
    (a second signal, a bug in a law) leaves it with the Outcome as its `outcome` attribute.
    Either way every row and statistic made so far has reached `recorder`.

    The law's signals are read only for the rows that are logged; the statistics and the
    divergence check need only (e1, e2), which `step_errors` returns with the torque.
    `figures`: the statistics' block_figures compiled (a compiled module's), else as written.
    `block`: steps between looks at the progress and the pace (`recorder.pace`); below
    STAT_BLOCK (a live view) the rows are handed over there too. The statistics are reduced
    every STAT_BLOCK steps whatever `block` is.

    `measured`: the plant measures (docs/fmu.md#the-measurement): the law is fed its measured outputs,
    and the errors logged, checked and summed are the true ones, q - qd with the law's qd, in place
    of the law's (measured - qd). Without it the law is fed the state (the measured outputs are the
    state then, bit for bit) and its errors are the true ones already.
    """
    if figures is not None:
        recorder.stats.figures = figures
    law_step, signals = law.step_errors, law.signals
    if measured:
        signals = _TrueErrors(signals)
    a = MEASURED_AT if measured else 0  # where the law's inputs are in y
    steps, h, bound, log_every = run.steps, run.period, run.error_bound, run.log_every
    rows, stats = [], []
    rows_append, stats_append = rows.append, stats.append
    block = max(1, min(int(block), STAT_BLOCK))
    hand_over_each_block = block < STAT_BLOCK
    next_log, next_block, next_stat = 0, block, STAT_BLOCK
    k = 0
    status, reason = "ok", None
    try:
        while k < steps:
            t = k * h
            tau1, tau2, e1, e2 = law_step(t, y[a], y[a + 1], y[a + 2], y[a + 3])
            if measured:
                e1, e2 = signals.true_errors(y)
            stats_append((e1, e2, tau1, tau2))
            logged = k == next_log
            if logged:
                rows_append((t, *y, *signals(), tau1, tau2))
                next_log += log_every
                if len(rows) >= ROW_BLOCK:
                    _hand_over(rows, recorder)
            check = y[0] + y[1] + y[2] + y[3] + tau1 + tau2
            if check - check != 0.0 or not (abs(e1) <= bound and abs(e2) <= bound):
                status, reason = "diverged", _divergence_reason(t, y, tau1, tau2, e1, e2, bound)
                if not logged:
                    rows_append((t, *y, *signals(), tau1, tau2))
                break
            try:
                y = step_plant(t, h, tau1, tau2)
            except FMICallException as exc:
                message = getattr(exc, "fmu_message", "")
                status, reason = "diverged", f"fmu_error: {exc} at t = {t:.6g} s ({message})"
                if not logged:
                    rows_append((t, *y, *signals(), tau1, tau2))
                break
            k += 1
            if k == 1:  # us_per_step starts after the first step (its first calls, imports)
                recorder.loop_started(1)
            if stop.signum is not None:
                status = "interrupted"
                reason = f"signal: {signal.Signals(stop.signum).name} at t = {k * h:.6g} s"
                break
            if k == next_block:
                if k == next_stat:
                    recorder.statistics(stats)
                    recorder.progress(k)
                    next_stat += STAT_BLOCK
                recorder.pace(k, stop)
                if hand_over_each_block:
                    _hand_over(rows, recorder)
                next_block = min(k + block, next_stat)
    except BaseException as exc:  # KeyboardInterrupt without our handler, or a bug
        exc.outcome = Outcome("interrupted", _stopped_by(exc, k * h), k)
        raise
    finally:
        recorder.statistics(stats)
        _hand_over(rows, recorder)
    return Outcome(status, reason, k)


class _TrueErrors:
    """A law's signals with its errors e1, e2 replaced by the true ones, q - qd (the plant's true q, the law's
    qd): what `simulate` logs of a law fed measured outputs."""

    def __init__(self, signals):
        self._signals = signals
        self._last = None

    def true_errors(self, y) -> tuple[float, float]:
        """The true (e1, e2) at the plant's outputs `y`, kept for the step's signals."""
        sig = list(self._signals())
        sig[S_E1] = e1 = y[0] - sig[S_QD1]
        sig[S_E2] = e2 = y[1] - sig[S_QD2]
        self._last = sig
        return e1, e2

    def __call__(self):
        return self._last


def _hand_over(rows: list, recorder: RunRecorder) -> None:
    """The rows kept so far (tuples in logs.ROW_LAYOUT order) to the recorder as one block."""
    if rows:
        block = np.array(rows, dtype=np.float64)
        rows.clear()  # first: a writer that failed is not given the same rows again
        recorder.rows(block)


def jacobi(step_plant):
    """The plant stepped as by an engine that steps every FMU before it exchanges values: over
    step k it applies the torque the law computed at t_{k-1} (at k = 0 the one of t_0, which
    such an engine exchanges after initialisation). docs/ssp.md."""
    held = None

    def step(t, h, tau1, tau2):
        nonlocal held
        applied = (tau1, tau2) if held is None else held
        held = (tau1, tau2)
        return step_plant(t, h, *applied)

    return step


def nanosecond_clock(step_plant, period: float):
    """The plant stepped on a clock of whole nanoseconds, as libcosim counts time: step k goes
    from t_k = k n / 1e9 to t_{k+1}, with n = the period in ns. The law keeps t_k = k h. At the
    level of one rounding the closed loop is chaotic (the robust terms switch), so two engines
    agree to the last digit only on the same clock (docs/ssp.md)."""
    n = round(period * 1e9)
    k = 0

    def step(t, h, tau1, tau2):
        nonlocal k
        start, end = (k * n) / 1e9, ((k + 1) * n) / 1e9
        k += 1
        return step_plant(start, end - start, tau1, tau2)

    return step


def summed_clock(step_plant):
    """The plant stepped on a clock that sums its steps, as ecos counts time: step k goes from
    t_k = t_{k-1} + h (t_0 = 0, in floating point) over h. After a few steps t_k differs from
    k h in the last bits, which the chaotic loop amplifies (see nanosecond_clock)."""
    start = 0.0

    def step(t, h, tau1, tau2):
        nonlocal start
        y = step_plant(start, h, tau1, tau2)
        start += h
        return y

    return step


CLOCKS = {"float": lambda step, period: step,
          "nanoseconds": nanosecond_clock,
          "summed": lambda step, period: summed_clock(step)}


def _stepper(plant: FmuPlant, run: RunSection):
    """The plant's step function in the scenario's exchange order and clock."""
    step = plant.stepper()
    if run.exchange == "jacobi":
        step = jacobi(step)
    return CLOCKS[run.clock](step, run.period)


def _engine(scenario: Scenario, plant_fmu: Path):
    """The engine's execution of the scenario's SSP (written aside, with both FMUs), as the
    (law, step_plant) pair `simulate` drives; the plant instance the master also opens gives the
    outputs at t_0 and checks the set-up."""
    import tempfile

    from controller.cosim.engines import LOOPS, fmu_pair
    from controller.cosim.ssp import export_ssp

    _, controller = fmu_pair(scenario.run.fmi, scenario.source)
    with tempfile.TemporaryDirectory(prefix="twolink-ssp-") as tmp:
        ssp = export_ssp(scenario, Path(tmp), plant_fmu, controller)
        return LOOPS[scenario.run.engine](ssp, scenario)  # the engine has unpacked the SSP: the file may go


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
    from fmu_src.build import BuildError, ensure_fmu, fmu_path as built_fmu

    try:
        return Path(ensure_fmu(fmi))  # the same place from any directory (fmu_src.build.default_build_dir)
    except (BuildError, OSError) as exc:  # no compiler, build/ not writable, ...
        raise ScenarioError(source, "--fmu", f"none given, and building {built_fmu(fmi)} failed: {exc}") from None


def _open(scenario: Scenario, fmu: Path, unzipped=None) -> FmuPlant:
    try:
        return FmuPlant(fmu, scenario.plant.overrides(), stop_time=scenario.run.duration, fmi=scenario.run.fmi,
                        unzipped=unzipped)
    except PlantError as exc:
        raise ScenarioError(scenario.source, exc.key, exc.problem) from None


@contextmanager
def _bad_out(scenario: Scenario, out_dir=None):
    """An output folder that cannot be written is bad input, named as the user gave it."""
    try:
        yield
    except OSError as exc:
        problem = f"{out_dir}: cannot be written ({exc.strerror})" if out_dir and exc.strerror else str(exc)
        raise ScenarioError(scenario.source, "--out", problem) from None


def _summary_head(scenario: Scenario, fmu: Path, digest: str | None = None) -> dict:
    """summary.json's keys known before the run, in their order in the file."""
    from controller import __version__

    run = scenario.run
    head = {"scenario": scenario.name, "status": "interrupted", "reason": None,
            "description": scenario.description, "t_end": 0.0, "steps": 0, "fmi": run.fmi,
            "period": run.period, "log_every": run.log_every, "logged_rows": 0,
            "fmu_path": str(fmu.resolve()), "fmu_sha256": digest or sha256(fmu), "package_version": __version__}
    # A scheduler file named by the scenario: which file, and exactly what it held.
    scheduler = getattr(scenario.controller, "_spec_path", None)
    if scheduler is not None:
        head.update(scheduler_path=str(scheduler), scheduler_sha256=sha256(scheduler))
    return head


def _say_what_was_replaced(folder: results.ResultFolder | None, summary: dict, scenario: Scenario) -> None:
    """A result replaced by a diverged run, or by a run of an edited scenario file, is named
    on the terminal (docs/results.md)."""
    old = folder.replaced if folder is not None else None
    if not old:
        return
    if old["summary"].get("status") == "ok" and summary["status"] == "diverged":
        print(f"{scenario.name}: this diverged run replaced the complete ok result in {folder.out_dir}",
              file=sys.stderr)
    elif old["scenario"] != scenario.to_dict():
        what = (f"another version of {scenario.source}" if old["summary"].get("scenario") == scenario.name
                else f"scenario {old['summary'].get('scenario')!r}")
        print(f"{scenario.name}: replaced the result in {folder.out_dir}, a run of {what}", file=sys.stderr)


MASTERS = ("compiled", "python")


def _loop(law, plant: FmuPlant, run: RunSection, master: str, measured: bool = False):
    """The loop that runs: (simulate, its first argument, its second). The compiled one
    (controller.cosim.compiled) where the law has a compiled form and the plant is stepped
    as it stands (gauss-seidel, float clock, our master), else the Python loop above.
    `measured`: the plant measures (simulate's)."""
    step = _compiled_step(law, run, master)
    if step is not None:
        from controller.cosim import compiled

        aot.load(compiled.unit(step))  # built, if it must be, before the run's clock starts
        return functools.partial(compiled.simulate, measured=measured), step, plant
    law, figures = _python_caller(law)
    return functools.partial(simulate, figures=figures, measured=measured), law, _stepper(plant, run)


def _python_caller(law):
    """The law as the Python loop calls it and the statistics compiled: the law's step
    compiled where it has a compiled form (controller.cosim.compiled.PythonCaller), else the
    law itself."""
    from controller.cosim import compiled

    step = compiled.compiled_step(law)
    if step is None:
        return law, aot.load(compiled.STATISTICS).block_figures
    module = aot.load(compiled.step_unit(step))
    return compiled.PythonCaller(step, module), module.block_figures


def _compiled_step(law, run: RunSection, master: str):
    """The law's CompiledStep where the compiled loop runs it, else None."""
    if master == "compiled" and run.engine == "master" and run.exchange == "gauss-seidel" and run.clock == "float":
        from controller.cosim import compiled

        return compiled.compiled_step(law)
    return None


def start_compiling(scenario: Scenario, master: str = "compiled", law=None):
    """Start building the scenario's compiled loop (or, for the Python loop, its law's compiled
    step) if it is not built yet (run_scenario: while
    the FMU is looked up, built and loaded); its aot.Unit, which aot.load waits for, or None
    when the scenario runs in the Python loop. `law`: the scenario's, if it is built already."""
    if scenario.run.engine != "master":
        return None
    from controller.cosim import compiled

    law = law if law is not None else build_law(scenario)
    step = _compiled_step(law, scenario.run, master)
    if step is not None:
        unit = compiled.unit(step)
    else:  # the Python loop, which calls the law's step compiled if it has one
        step = compiled.compiled_step(law)
        unit = compiled.step_unit(step) if step is not None else compiled.STATISTICS
    aot.start(unit)
    return unit


def run_scenario(scenario, out_dir=None, *, fmu_path=None, fmi=None, logs=True, quiet=True,
                 log_process=True, index=None, master="compiled", unzipped=None, live=None,
                 block_steps=None) -> dict:
    """Run one scenario and write its results into `out_dir` (docs/formats.md).

    `scenario`: a Scenario or the path of a TOML file. `out_dir`: default the folder that says
    what ran, under `results.results_root()` (docs/results.md); with ``logs=False`` only
    summary.json is written there (``out_dir=None`` with ``logs=False``: nothing is written).
    `fmu_path`: the plant FMU (default: ``fmu_src.build.ensure_fmu``). `fmi`: 2
    or 3, overrides run.fmi. `quiet=False` shows a progress bar when stderr is a terminal.
    `log_process`: write the CSV and MCAP in a second process beside the loop (the default;
    in-process where a process cannot be started, or with False). `index`: refresh the
    index.csv beside the result (default: only in the default folder). `master`: "compiled"
    (the loop compiled with Numba where the law and the run allow it, controller.cosim.compiled)
    or "python" (this module's loop); the same numbers either way. `unzipped`: an
    :class:`~controller.cosim.plant.UnzippedFmu` to use instead of `fmu_path` (a sweep's
    worker unzips its FMU once for all its runs); the same numbers and summary. `live`: a
    :class:`~controller.cosim.live.LiveView` that serves the rows as they come (and paces the
    loop when it is asked to). `block_steps`: the steps the loop makes between hand-overs
    (default STAT_BLOCK, or what `live` asks for); the same numbers whatever it is.

    Returns the summary (summary.json's content; a figure that does not exist, such as
    ss_max_abs_e1 of a run shorter than its settling time, is None). Bad input raises ScenarioError before
    anything is written; a stop by SIGINT / SIGTERM / KeyboardInterrupt raises RunInterrupted
    after the logs are finished and moved to ``<out_dir>.interrupted/``; any other exception
    does the same and then propagates.
    """
    if not isinstance(scenario, Scenario):
        scenario = load_scenario(scenario)
    if master not in MASTERS:
        raise ScenarioError(scenario.source, "--master", f"must be one of {', '.join(MASTERS)}, got {master!r}")
    if fmi is not None:
        scenario = override(scenario, {"run.fmi": fmi})
    if out_dir is None and logs:
        out_dir, index = results.default_folder(scenario, fmu_path), index is not False
    if out_dir is not None:
        with _bad_out(scenario):
            results.check_writable(Path(out_dir))
    law = build_law(scenario) if scenario.run.engine == "master" else None
    start_compiling(scenario, master, law)
    fmu = unzipped.path if unzipped is not None else _resolve_fmu(fmu_path, scenario.run.fmi, scenario.source)
    head = _summary_head(scenario, fmu, unzipped.sha256 if unzipped is not None else None)
    stop, error = _StopOnSignal(), None
    engine = _engine(scenario, fmu) if scenario.run.engine != "master" else None
    with _open(scenario, fmu, unzipped) as plant:
        law = engine if engine is not None else law
        law.reset()
        measured = scenario.plant.measures()
        if engine is None:
            loop, stepped, step = _loop(law, plant, scenario.run, master, measured)
        else:
            loop, stepped, step = functools.partial(simulate, measured=measured), law, engine.step_plant
        with _bad_out(scenario, out_dir):
            folder = results.ResultFolder(Path(out_dir), index=bool(index)) if out_dir is not None else None
            recorder = RunRecorder(scenario, folder, head, logs=logs, log_process=log_process,
                                   progress_bar=not quiet, live=live)
        if block_steps is None:
            block_steps = live.block_steps(scenario.run.period, STAT_BLOCK) if live is not None else STAT_BLOCK
        try:
            with stop:
                outcome = loop(stepped, step, plant.read_outputs(), scenario.run, recorder, stop, block=block_steps)
        except BaseException as exc:
            error, outcome = exc, getattr(exc, "outcome", Outcome("interrupted", _stopped_by(exc, 0.0), 0))
    try:
        summary = recorder.finish(outcome)
        if isinstance(error, OSError):  # the logs failed while the loop ran
            raise error
    except OSError as exc:  # a full disk, a folder gone read-only: one line, as at the start
        kept = f"; the rows written before are in {folder.kept_at}" if folder is not None and folder.kept_at else ""
        raise ScenarioError(scenario.source, "--out", f"{out_dir}: cannot be written ({exc.strerror or exc}){kept}") from None
    _say_what_was_replaced(folder, summary, scenario)
    if error is not None and not isinstance(error, KeyboardInterrupt):
        raise error
    if outcome.status == "interrupted":
        raise RunInterrupted(summary, folder.kept_at if folder else None, stop.signum) from error
    return summary
