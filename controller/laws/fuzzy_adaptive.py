"""The proposed law with the gains (alpha, beta, lambda, b1) of the Table 1 fuzzy scheduler
(reading.md §5, §7; Figs. 12-15, 18-19).

Same law and discretisation as controller.laws.adaptive. The sampled law evaluates the
scheduler at the current errors e = q - qd every control step (schedule_period=None) or every
schedule_period seconds (a whole multiple of the control period, starting at step 0), holding
the gains in between. In `continuous()` the gains are functions of the current e.
"""

from __future__ import annotations

import numpy as np

from controller.dynamics import PI0, RHO
from controller.fuzzy.fast import FuzzyScheduler, paper_scheduler

from . import _kernels as k
from ._common import AdaptiveTerms, positive


class FuzzyAdaptiveLaw(AdaptiveTerms):
    def __init__(self, trajectory, period, scheduler=None, schedule_period=None,
                 Lambda=(30.0, 30.0), K=(60.0, 60.0), pi0=PI0, rho=RHO, eps_p=0.01,
                 eps_d=0.01, form: str = "norm", friction_gain: str = "eq13", g: float = 9.81):
        super().__init__(trajectory, period, Lambda=Lambda, K=K, pi0=pi0, rho=rho,
                         eps_p=eps_p, eps_d=eps_d, form=form, friction_gain=friction_gain, g=g)
        self.scheduler = paper_scheduler() if scheduler is None else scheduler
        if not callable(self.scheduler):
            raise ValueError(f"scheduler must be callable (e1, e2) -> 4 gains, got {scheduler!r}")
        if schedule_period is None:
            self.steps_per_schedule = 1
        else:
            ratio = positive("schedule_period", schedule_period) / self.period
            n = round(ratio)
            if n < 1 or abs(n - ratio) > 1e-9 * ratio:
                raise ValueError(f"schedule_period must be a whole multiple of the control "
                                 f"period {self.period}, got {schedule_period}")
            self.steps_per_schedule = n
        self.schedule_period = schedule_period
        self._compiled = isinstance(self.scheduler, FuzzyScheduler)
        self._fuzzy_args = self.scheduler.kernel_args if self._compiled else ()
        self.reset()

    def reset(self) -> None:
        self._x = self.initial_state()
        self._sig[:] = np.nan
        self._gains = np.full(4, np.nan)
        self._step_index = 0

    def continuous(self, t, q, dq, x):
        qd = self.trajectory.at(t)[0]
        gains = self.scheduler(float(q[0]) - qd[0], float(q[1]) - qd[1])
        return self._core(t, q, dq, x, tuple(float(g) for g in gains))

    def step(self, t, q1, q2, dq1, dq2):
        if self._compiled and self._cosine:
            tau1, tau2, _, _ = self.step_errors(t, q1, q2, dq1, dq2)
            return tau1, tau2
        (qd1, qd2), (dqd1, dqd2), (ddqd1, ddqd2) = self.trajectory.at(t)
        evaluate = self._step_index % self.steps_per_schedule == 0
        self._step_index += 1
        if self._compiled:
            return k.fuzzy_step(q1, q2, dq1, dq2, qd1, qd2, dqd1, dqd2, ddqd1, ddqd2, evaluate,
                                self._gains, self._p, self._x, self._sig, *self._fuzzy_args)
        if evaluate:
            self._gains[:] = self.scheduler(q1 - qd1, q2 - qd2)
        g = self._gains
        return k.adaptive_step(q1, q2, dq1, dq2, qd1, qd2, dqd1, dqd2, ddqd1, ddqd2,
                               g[0], g[1], g[2], g[3], self._p, self._x, self._sig)

    def step_errors(self, t, q1, q2, dq1, dq2):
        if self._compiled and self._cosine:
            evaluate = self._step_index % self.steps_per_schedule == 0
            self._step_index += 1
            return k.fuzzy_step_cosine(t, q1, q2, dq1, dq2, evaluate, self._gains, self._p,
                                       self._x, self._sig, *self._fuzzy_args)
        return super().step_errors(t, q1, q2, dq1, dq2)
