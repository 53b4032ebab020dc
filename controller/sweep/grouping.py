"""How many points one sweep task runs: as many as fill about :data:`GROUP_S` seconds by their
expected length, so that Dask's few milliseconds per task vanish beside the runs, and fewer
towards the end (down to :data:`TAIL_GROUP_S`), so that no worker is left with a long group
while the others are idle.

A point's expected length is its planned steps (``run.duration / run.period``) times the cost of
a planned step, plus a fixed cost per point; that cost is learned from the results as they come
(:class:`StepCost`), so a slower law or machine gets smaller groups, and a sweep whose points
often diverge early (a gain map's unstable corner) larger ones. A point with logs has a
task of its own: its files travel back as that task's value.
"""

from __future__ import annotations

import math
from collections import deque
from typing import Iterable

from controller.sweep.points import Point

GROUP_S = 0.5            # a task's expected length: Dask's 4-8 ms per task is then ~1 %
FIXED_S = 0.002          # a point's cost besides its steps in a worker (benchmarks/bench_sweep.py)
PRIOR_S_PER_STEP = 1e-6  # until results say otherwise: about twice the compiled loop's step
LEARNED_AFTER_S = 0.05   # of measured run time, before the measurement replaces the prior
TAIL_GROUPS_PER_THREAD = 4  # at the end, each worker thread gets at least this many more tasks
TAIL_GROUP_S = 0.1       # ... but none shorter: the last tasks differ by at most this much


def planned_steps(point: Point) -> float:
    run = point.scenario["run"]
    return run["duration"] / run["period"]


class StepCost:
    """Seconds per planned control step in a worker, from the results so far (a prior before):
    a point that diverged ran fewer steps than planned, so its cost is spread over its planned
    ones, and the mean is what a point of this sweep costs per planned step."""

    def __init__(self) -> None:
        self._seconds = 0.0
        self._steps = 0.0

    def learn(self, result: dict, planned: float) -> None:
        """Take a finished point's own run time and its planned steps (a failed point has no
        run time)."""
        seconds = result.get("task_time_s")
        if isinstance(seconds, float) and math.isfinite(seconds) and planned > 0:
            self._seconds += max(seconds - FIXED_S, 0.0)
            self._steps += planned

    @property
    def per_step(self) -> float:
        return self._seconds / self._steps if self._seconds >= LEARNED_AFTER_S else PRIOR_S_PER_STEP

    def of(self, point: Point) -> float:
        """The expected length of a point, in seconds."""
        return FIXED_S + planned_steps(point) * self.per_step


class Groups:
    """The points still to run, cut into tasks in their order (points of one FMI version per
    task: a task names one FMU)."""

    def __init__(self, points: Iterable[Point], cost: StepCost | None = None):
        self._queue = deque(points)
        self._steps_left = sum(map(planned_steps, self._queue))
        self.cost = cost or StepCost()

    def __len__(self) -> int:
        """Points not yet handed out."""
        return len(self._queue)

    def next(self, threads: int) -> list[Point]:
        """The next task's points (empty when none are left), for a cluster of ``threads``
        worker threads."""
        if not self._queue:
            return []
        left_s = len(self._queue) * FIXED_S + self._steps_left * self.cost.per_step
        target = min(GROUP_S, max(left_s / (TAIL_GROUPS_PER_THREAD * max(threads, 1)), TAIL_GROUP_S))
        group = [self._take()]
        spent = self.cost.of(group[0])
        while (not group[0].logs and self._queue and not self._queue[0].logs
               and self._queue[0].fmi == group[0].fmi and spent + self.cost.of(self._queue[0]) <= target):
            spent += self.cost.of(self._queue[0])
            group.append(self._take())
        return group

    def _take(self) -> Point:
        point = self._queue.popleft()
        self._steps_left -= planned_steps(point)
        return point
