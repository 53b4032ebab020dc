"""The proposed law with the gains (alpha, beta, lambda, b1) of the Table 1 fuzzy scheduler
(docs/paper.md §5, §7; Figs. 12-15, 18-19).

Same law and discretisation as controller.laws.adaptive. The sampled law evaluates the
scheduler at the current errors e = q - qd every control step (schedule_period=None) or every
schedule_period seconds (a whole multiple of the control period, starting at step 0), holding
the gains in between. In `continuous()` the gains are functions of the current e.
"""

from __future__ import annotations

from pathlib import Path
from typing import ClassVar, Literal

from pydantic import PrivateAttr

from controller.compiling import compiled
from controller.fuzzy.fast import FuzzyScheduler, fuzzy_gains, paper_scheduler
from controller.schema import Positive

from ._common import GAINS, P_END, AdaptiveTerms, AdaptiveTermsConfig, adaptive_step

P_EVERY = P_END           # control steps between evaluations of the scheduler
P_SCHEDULER = P_END + 1   # the scheduler's numbers (controller.fuzzy.fast.LAYOUT)


@compiled
def kernel(k, t, q1, q2, dq1, dq2, qd1, qd2, dqd1, dqd2, ddqd1, ddqd2, p, state, sig):
    """One control period with the gains of the scheduler at the errors e = q - qd of every
    P_EVERY-th step (from step 0), held in state[GAINS:] in between."""
    if k % int(p[P_EVERY]) == 0:
        g0, g1, g2, g3 = fuzzy_gains(q1 - qd1, q2 - qd2, p, P_SCHEDULER)
        state[GAINS] = g0
        state[GAINS + 1] = g1
        state[GAINS + 2] = g2
        state[GAINS + 3] = g3
    return adaptive_step(q1, q2, dq1, dq2, qd1, qd2, dqd1, dqd2, ddqd1, ddqd2, state[GAINS],
                         state[GAINS + 1], state[GAINS + 2], state[GAINS + 3], p, state, sig)


def _whole_multiple(schedule_period: float, period: float) -> int | None:
    """schedule_period / period when it is a whole number >= 1, else None."""
    ratio = schedule_period / period
    n = round(ratio)
    return n if n >= 1 and abs(n - ratio) <= 1e-9 * ratio else None


class FuzzyConfig(AdaptiveTermsConfig):
    """`[controller] law = "fuzzy"`: the gains come from Table 1 (Figs. 12-15, 18-19) or from the
    scheduler file `scheduler` names."""

    law: Literal["fuzzy"] = "fuzzy"
    schedule_period: Positive | None = None   # s; None: every control step
    # A scheduler file (docs/formats.md), relative to the scenario file; None: Table 1.
    scheduler: str | None = None
    _spec = PrivateAttr(default=None)     # the loaded file, set by resolve_scheduler
    _spec_path = PrivateAttr(default=None)

    def resolve_scheduler(self, source: str) -> None:
        """Load `scheduler` relative to the scenario file `source` (an InputError naming the
        scheduler file if it is missing or bad)."""
        if self.scheduler is None:
            return
        from controller.fuzzy.scheduler_file import load_scheduler
        path = Path(self.scheduler).expanduser()
        if not path.is_absolute() and not source.startswith("<"):
            path = Path(source).parent / path
        self._spec = load_scheduler(path)
        self._spec_path = path.resolve()

    @property
    def scheduler_spec(self):
        """The SchedulerSpec this law runs (Table 1 when no file is named)."""
        from controller.fuzzy.scheduler_file import SchedulerSpec
        return self._spec if self._spec is not None else SchedulerSpec.table1()

    def period_problem(self, period: float) -> tuple[str, str] | None:
        """(key, problem) when the law cannot run at control period `period` (s)."""
        if self.schedule_period is not None and _whole_multiple(self.schedule_period, period) is None:
            return "schedule_period", (f"{self.schedule_period:g} s is not a whole number of "
                                       f"run.period = {period:g} s")
        return None


class FuzzyAdaptiveLaw(AdaptiveTerms):
    """`scheduler`: (e1, e2) -> (alpha, beta, lambda, b1), default the config's scheduler file or
    Table 1 (controller.fuzzy.paper_scheduler). A FuzzyScheduler's numbers go into the law's
    own (its kernel evaluates them); any other callable is called from Python, and the law then
    runs in the master's Python loop."""

    Config = FuzzyConfig
    kernel: ClassVar = staticmethod(kernel)

    def __init__(self, trajectory, period, config=None, *, scheduler=None, **kw):
        self.scheduler = None  # numbers() before the scheduler is known: none
        super().__init__(trajectory, period, config, **kw)
        if scheduler is None:
            spec = self.config._spec
            if spec is None and self.config.scheduler is not None:  # a config built by hand
                self.config.resolve_scheduler("<scenario>")
                spec = self.config._spec
            scheduler = paper_scheduler() if spec is None else FuzzyScheduler(spec=spec)
        if not callable(scheduler):
            raise ValueError(f"scheduler must be callable (e1, e2) -> 4 gains, got {scheduler!r}")
        self.scheduler = scheduler
        schedule_period = self.config.schedule_period
        if schedule_period is None:
            self.steps_per_schedule = 1
        else:
            n = _whole_multiple(schedule_period, self.period)
            if n is None:
                raise ValueError(f"schedule_period must be a whole multiple of the control "
                                 f"period {self.period}, got {schedule_period}")
            self.steps_per_schedule = n
        self.schedule_period = schedule_period
        self._set_numbers()

    @property
    def _own_scheduler(self) -> bool:
        return isinstance(self.scheduler, FuzzyScheduler)

    def numbers(self):
        every = getattr(self, "steps_per_schedule", 1)
        return [float(every)] + (self.scheduler.numbers.tolist() if self._own_scheduler else [])

    def continuous(self, t, q, dq, x):
        qd = self.trajectory.at(t)[0]
        gains = self.scheduler(float(q[0]) - qd[0], float(q[1]) - qd[1])
        return self._continuous(t, q, dq, x, tuple(float(g) for g in gains))

    def step(self, t, q1, q2, dq1, dq2):
        if self._own_scheduler:
            return super().step(t, q1, q2, dq1, dq2)
        # another callable: its gains, then the same step with them held
        (qd1, qd2), (dqd1, dqd2), (ddqd1, ddqd2) = self.trajectory.at(t)
        if self._k % self.steps_per_schedule == 0:
            self._state[GAINS:GAINS + 4] = [float(g) for g in self.scheduler(q1 - qd1, q2 - qd2)]
        self._k += 1
        g = self._state[GAINS:GAINS + 4]
        return adaptive_step(q1, q2, dq1, dq2, qd1, qd2, dqd1, dqd2, ddqd1, ddqd2, g[0], g[1], g[2],
                             g[3], self._pt, self._state, self._sig)

    def compiled_step(self):
        return super().compiled_step() if self._own_scheduler else None
