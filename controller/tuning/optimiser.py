"""The optimiser's ask/tell loop: CMA-ES (the ``cma`` package) over the whole vector, with its
integer handling for the consequents (docs/commands.md, tune-fuzzy).

It is deterministic for a given seed and the scores it is told, so a resumed run rebuilds its
state by replaying the journal: ask a batch, check it is the journaled one, tell the journaled
scores. NumPy's global generator, which ``cma`` draws from, is swapped for the optimiser's own
state around each call, so nothing else in the process can shift its draws.
"""

from __future__ import annotations

import math
import warnings
from contextlib import contextmanager
from typing import Callable

import numpy as np

from controller.errors import InputError


class CmaOptimiser:
    def __init__(self, x0: np.ndarray, lower: np.ndarray, upper: np.ndarray, integer: list[int],
                 sigma0: float, seed: int, batch: int | None):
        import cma

        rng = np.random.RandomState(seed)
        self._state = rng.get_state()
        options = {
            "bounds": [lower.tolist(), upper.tolist()],
            # sigma0 is a fraction of each coordinate's range
            "CMA_stds": (upper - lower).tolist(),
            "integer_variables": list(integer),
            "seed": math.nan,  # cma leaves NumPy's generator alone: ours is swapped in
            "verbose": -9, "verb_log": 0, "verb_disp": 0, "verb_filenameprefix": "",
            "signals_filename": "",
            # the budget ends the run, not CMA-ES's convergence tests (a flat batch of diverged
            # runs would stop it at once)
            "tolfun": 0, "tolfunhist": 0, "tolx": 0, "tolflatfitness": math.inf,
            "tolstagnation": math.inf, "tolxstagnation": False, "tolconditioncov": math.inf,
            "tolfacupx": math.inf, "tolupsigma": math.inf,
        }
        if batch is not None:
            options["popsize"] = batch
        with self._own_generator(), warnings.catch_warnings():
            # cma warns that its own default signals_filename "is not a safe string"
            warnings.simplefilter("ignore", UserWarning)
            self.es = cma.CMAEvolutionStrategy(np.asarray(x0, dtype=float).tolist(), sigma0, options)

    @property
    def batch(self) -> int:
        return int(self.es.popsize)

    @contextmanager
    def _own_generator(self):
        outside = np.random.get_state()
        np.random.set_state(self._state)
        try:
            yield
        finally:
            self._state = np.random.get_state()
            np.random.set_state(outside)

    def ask(self) -> list[np.ndarray]:
        with self._own_generator():
            return [np.asarray(x, dtype=float) for x in self.es.ask()]

    def tell(self, xs: list[np.ndarray], scores: list[float]) -> None:
        with self._own_generator():
            self.es.tell(xs, scores)

    @property
    def sigma(self) -> float:
        return float(self.es.sigma)


def make_optimiser(file, x0, parametrisation) -> CmaOptimiser:
    """The optimiser the tuning file names (``[optimiser]``, ``[budget] batch``)."""
    opt = file.optimiser
    return CmaOptimiser(x0, parametrisation.lower, parametrisation.upper, parametrisation.integer,
                        opt.sigma0, opt.seed, file.budget.batch)


def run_batches(optimiser: CmaOptimiser, journal, batches: int, candidate: Callable, run: Callable,
                batch_done: Callable[[int], None], point: Callable = lambda x: x.tolist()) -> None:
    """Batches 1 .. `batches` of the ask/tell loop, after evaluation 0: each evaluation the journal
    (``journal.records``, by number) holds is checked to be the one asked and not run again; the
    others of the batch are `run` together as (number, batch, x, candidate(x, number)), x =
    point(the optimiser's vector); then the batch's journaled totals are told, and
    `batch_done(batch)` is called if any ran."""
    batch = optimiser.batch
    for b in range(1, batches + 1):
        xs = optimiser.ask()
        numbers = range(1 + (b - 1) * batch, 1 + b * batch)
        todo = []
        for n, x in zip(numbers, xs):
            x = point(x)
            record = journal.records.get(n)
            if record is None:
                todo.append((n, b, x, candidate(x, n)))
            elif record["x"] != x:
                raise InputError(journal.path, f"evaluation {n}",
                                 "the optimiser does not replay this journal (another version "
                                 "of cma or NumPy?): give another --out")
        if todo:
            run(todo)
        optimiser.tell(xs, [journal.records[n]["total"] for n in numbers])
        if todo:
            batch_done(b)
