"""The search space of the tuner: a vector of named coordinates <-> a scheduler (SchedulerSpec).

Every coordinate has a box (CMA-ES's bounds) and a range that sets its share of the step size:

- ``input_scale.<input>``: u in [0, 1], the input's universe = the start's times a factor
  10 ** (log10 lo + u (log10 hi - log10 lo)): errors of 1e-6 rad and Table 1's 0.05 rad are
  decades apart, so the scale is searched on a log scale.
- ``centres.<output>.gap<k>``, k = 0..8: the output's 8 centres are cumulative positive
  increments, c_k = lo + (hi - lo) (w_0 + ... + w_k) / (w_0 + ... + w_8), so they stay strictly
  increasing inside [lo, hi] whatever the vector. The 7 inner weights are 10 ** (2 u - 1)
  (u = 1/2: one unit; ratios up to 100), the two end weights (room left below c_0 and above
  c_7) are 7 u (u = 0: the centre at the bound, as Table 1 puts it).
- ``rules.<output>.<i>.<j>``: the consequent (output set 1..8) of rule (e1 set i, e2 set j) as a
  real in [0.5, 8.5] rounded to the nearest set; CMA-ES knows these coordinates are integers
  (its ``integer_variables``), so their step size never shrinks below the grid.
- ``keys.<dotted key>``: a scenario key (a fixed law's gain) in its own [lo, hi], linearly.
Parts the tuning file does not vary keep the start's values exactly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from controller.fuzzy.rules import INPUTS, N_SETS, OUTPUTS

INNER_GAPS = N_SETS - 1
END_WEIGHT = float(INNER_GAPS)   # an end weight of 1 (u = 1) is as wide as all inner gaps together


@dataclass(frozen=True)
class Coordinate:
    name: str
    lower: float
    upper: float
    integer: bool = False


class Parametrisation:
    """Built from the tuning file's ``[vary]`` and the start; ``vector(spec)`` and ``spec(x)``."""

    def __init__(self, vary, start, start_keys: dict | None = None):
        self.start = start
        self.key_bounds = dict(getattr(vary, "keys", {}) or {})
        self.start_keys = dict(start_keys or {})
        self.scale_bounds = {name: tuple(math.log10(b) for b in vary.input_scale[name])
                             for name in INPUTS if name in vary.input_scale}
        self.centre_bounds = {name: tuple(vary.centres[name]) for name in OUTPUTS if name in vary.centres}
        self.consequents = [name for name in OUTPUTS if name in vary.consequents]
        coords = [Coordinate(f"input_scale.{name}", 0.0, 1.0) for name in self.scale_bounds]
        for name in self.centre_bounds:
            coords += [Coordinate(f"centres.{name}.gap{k}", 0.0, 1.0) for k in range(N_SETS + 1)]
        for name in self.consequents:
            coords += [Coordinate(f"rules.{name}.{i + 1}.{j + 1}", 0.5, N_SETS + 0.5, integer=True)
                       for i in range(N_SETS) for j in range(N_SETS)]
        coords += [Coordinate(f"keys.{key}", float(lo), float(hi)) for key, (lo, hi) in self.key_bounds.items()]
        self.coordinates = tuple(coords)
        self.names = tuple(c.name for c in coords)
        self.lower = np.array([c.lower for c in coords])
        self.upper = np.array([c.upper for c in coords])
        self.integer = [k for k, c in enumerate(coords) if c.integer]

    @property
    def tunes_scheduler(self) -> bool:
        """Whether any coordinate is the scheduler's (else only scenario keys vary)."""
        return bool(self.scale_bounds or self.centre_bounds or self.consequents)

    @property
    def dimension(self) -> int:
        return len(self.coordinates)

    # -- vector -> scheduler ------------------------------------------------------------------
    def spec(self, x, description: str = "tuned by tune-fuzzy"):
        """The scheduler of vector ``x`` (clipped into the box)."""
        from controller.fuzzy.scheduler_file import SchedulerSpec

        x = np.clip(np.asarray(x, dtype=float), self.lower, self.upper)
        k = 0
        inputs = dict(self.start.inputs)
        for name, (a, b) in self.scale_bounds.items():
            factor = 10.0 ** (a + x[k] * (b - a))
            lo, hi = self.start.inputs[name]
            inputs[name] = (lo * factor, hi * factor)
            k += 1
        centres = dict(self.start.centres)
        for name, (lo, hi) in self.centre_bounds.items():
            centres[name] = _centres(x[k:k + N_SETS + 1], lo, hi)
            k += N_SETS + 1
        rules = np.array(self.start.rules, dtype=np.int64, copy=True)
        for o, name in enumerate(OUTPUTS):
            if name in self.consequents:
                block = x[k:k + N_SETS * N_SETS].reshape(N_SETS, N_SETS)
                rules[:, :, o] = np.clip(np.rint(block), 1, N_SETS).astype(np.int64) - 1
                k += N_SETS * N_SETS
        return SchedulerSpec(description=description, inputs=inputs, centres=centres, rules=rules)

    def keys(self, x) -> dict[str, float]:
        """The scenario keys of vector ``x`` (clipped into their bounds), by dotted name."""
        n = len(self.key_bounds)
        if not n:
            return {}
        x = np.clip(np.asarray(x, dtype=float), self.lower, self.upper)[-n:]
        return {key: float(v) for key, v in zip(self.key_bounds, x)}

    # -- scheduler -> vector ------------------------------------------------------------------
    def vector(self, spec, keys: dict | None = None) -> np.ndarray:
        """The coordinates of ``spec`` and ``keys`` (default the start's keys; a value outside
        the box is clipped into it)."""
        keys = self.start_keys if keys is None else keys
        x = []
        for name, (a, b) in self.scale_bounds.items():
            ratio = spec.inputs[name][1] / self.start.inputs[name][1]
            x.append((math.log10(ratio) - a) / (b - a))
        for name, (lo, hi) in self.centre_bounds.items():
            x += list(_weights_of(spec.centres[name], lo, hi))
        for o, name in enumerate(OUTPUTS):
            if name in self.consequents:
                x += list((np.asarray(spec.rules)[:, :, o] + 1).astype(float).ravel())
        x += [float(keys[key]) for key in self.key_bounds]
        return np.clip(np.array(x, dtype=float), self.lower, self.upper)

    def parameters(self, spec) -> dict[str, float | int]:
        """The varied parts of ``spec`` by name, as the history's columns show them: each input
        scale, each centre, each consequent (set number 1..8)."""
        out: dict[str, float | int] = {}
        for name in self.scale_bounds:
            out[f"input_scale.{name}"] = spec.inputs[name][1] / self.start.inputs[name][1]
        for name in self.centre_bounds:
            for k, c in enumerate(spec.centres[name]):
                out[f"centres.{name}.{k + 1}"] = float(c)
        rules = np.asarray(spec.rules)
        for o, name in enumerate(OUTPUTS):
            if name in self.consequents:
                for i in range(N_SETS):
                    for j in range(N_SETS):
                        out[f"rules.{name}.{i + 1}.{j + 1}"] = int(rules[i, j, o]) + 1
        return out


def _centres(u: np.ndarray, lo: float, hi: float) -> tuple[float, ...]:
    w = np.empty(N_SETS + 1)
    w[0], w[-1] = END_WEIGHT * u[0], END_WEIGHT * u[-1]
    w[1:-1] = 10.0 ** (2.0 * u[1:-1] - 1.0)
    cum = np.cumsum(w)
    c = lo + (hi - lo) * (cum[:N_SETS] / cum[-1])
    return tuple(float(v) for v in np.minimum(c, hi))


def _weights_of(centres, lo: float, hi: float) -> np.ndarray:
    """u of the 9 weights that give ``centres`` in [lo, hi]. The weights are known up to a
    common unit: the geometric mean of the inner gaps, moved where every weight fits its box
    when some unit lets them (so that any vector's centres encode back to them)."""
    c = np.clip(np.asarray(centres, dtype=float), lo, hi)
    inner = np.maximum(np.diff(c), 1e-12 * (hi - lo))
    ends = max(c[0] - lo, hi - c[-1])
    unit = math.exp(float(np.mean(np.log(inner))))
    least, most = max(inner.max() / 10.0, ends / END_WEIGHT), inner.min() * 10.0
    if least <= most:
        unit = min(max(unit, least), most)
    u = np.empty(N_SETS + 1)
    u[1:-1] = (np.log10(inner / unit) + 1.0) / 2.0
    u[0] = (c[0] - lo) / unit / END_WEIGHT
    u[-1] = (hi - c[-1]) / unit / END_WEIGHT
    return u
