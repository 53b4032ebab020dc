"""The points of a sweep: generated from the spec, checked against the base scenario, resolved.

A point is the base scenario with the ``[fixed]`` keys and the point's own values set, checked
again by the scenario validator (:func:`controller.cosim.scenario.override`) and written back
fully resolved (``Scenario.to_dict()``). Its identity is the SHA-256 of that
resolved dict, so a result stays valid however the sweep file that produced it is edited.
"""

from __future__ import annotations

import hashlib
import itertools
import json
from dataclasses import dataclass
from typing import Any

import numpy as np

from controller.errors import closest
from controller.sweep.spec import Range, SweepError, SweepSpec, flatten


@dataclass(frozen=True)
class Point:
    index: int
    values: dict[str, Any]   # varied dotted key -> value as applied
    scenario: dict           # resolved scenario (Scenario.to_dict())
    hash: str                # scenario_hash(scenario)
    logs: bool               # keep the full per-point logs

    @property
    def fmi(self) -> int:
        """The FMI version of the plant FMU the point runs on."""
        return int(self.scenario["run"]["fmi"])

    @property
    def description(self) -> str:
        """What the point varies, e.g. ``"controller.alpha = 50, controller.beta = 10"`` (the
        table's ``description``: the base scenario's own would be the same on every row)."""
        return ", ".join(f"{key} = {_text(value)}" for key, value in self.values.items())


def _text(value: Any) -> str:
    """A value as short as it reads exactly: 50.0 as 50, 0.1 as 0.1, 1/3 in full."""
    if isinstance(value, float) and float(f"{value:g}") == value:
        return f"{value:g}"
    if isinstance(value, list):
        return "[" + ", ".join(map(_text, value)) + "]"
    return str(value)


def scenario_hash(resolved: dict) -> str:
    """SHA-256 of a resolved scenario dict in canonical JSON (sorted keys, exact float repr)."""
    text = json.dumps(resolved, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def coerce(value: Any, like: Any, fail) -> Any:
    """``value`` as the type of the base scenario's ``like``, or ``fail(problem)``."""
    if isinstance(like, bool):
        if not isinstance(value, bool):
            fail(f"must be true or false like the base scenario's value, got {value!r}")
        return value
    if isinstance(like, int):
        if isinstance(value, float) and value.is_integer():
            return int(value)
        if not isinstance(value, int) or isinstance(value, bool):
            fail(f"must be an integer like the base scenario's value {like!r}, got {value!r}")
        return value
    if isinstance(like, float):
        if not isinstance(value, (int, float)) or isinstance(value, bool):
            fail(f"must be a number like the base scenario's value {like!r}, got {value!r}")
        return float(value)
    if isinstance(like, str):
        if not isinstance(value, str):
            fail(f"must be a string like the base scenario's value {like!r}, got {value!r}")
        return value
    if isinstance(like, list):
        if not isinstance(value, list) or len(value) != len(like):
            fail(f"must be a list of {len(like)} like the base scenario's value {like!r}, got {value!r}")
        return [coerce(v, l, fail) for v, l in zip(value, like)]
    fail(f"cannot be varied (base value {like!r})")


def _draws(spec: SweepSpec, base_flat: dict) -> list[dict[str, Any]]:
    """The raw values of every point, in generation order."""
    if spec.mode == "grid":
        axes = [ax.values() if isinstance(ax, Range) else ax for ax in spec.grid.values()]
        return [dict(zip(spec.grid, combo)) for combo in itertools.product(*axes)]
    if spec.mode == "points":
        return [dict(p) for p in spec.points]
    rng = np.random.default_rng(spec.random_seed)
    columns = {}
    for key, (low, high) in spec.random_ranges.items():
        like = base_flat.get(key)
        if isinstance(like, int) and not isinstance(like, bool):
            columns[key] = [int(v) for v in rng.integers(int(low), int(high), endpoint=True,
                                                         size=spec.random_n)]
        else:
            columns[key] = [float(v) for v in rng.uniform(low, high, size=spec.random_n)]
    return [{k: columns[k][i] for k in columns} for i in range(spec.random_n)]


def _where(spec: SweepSpec, index: int, key: str) -> str:
    if spec.mode == "grid":
        return f"grid.{key}"
    if spec.mode == "points":
        return f"points[{index}].{key}"
    return f"random.ranges.{key}"


def resolve_points(spec: SweepSpec) -> list[Point]:
    """Every point of the sweep, checked and resolved; raises SweepError on the first problem."""
    from controller.cosim.scenario import PLANT_DEFAULTS, ScenarioError, load_scenario, override

    if spec.mode == "box":
        return box_points(spec)
    try:
        base = load_scenario(spec.base)
    except ScenarioError as err:  # the base file's own one-line message
        raise SweepError(spec.source, "base", f"bad base scenario: {err}") from None
    # [plant] of a resolved scenario lists only what it sets; every FMU parameter is a key of it
    # all the same, with the FMU's default (docs/fmu-variables.md).
    base_flat = {**{f"plant.{k}": v for k, v in PLANT_DEFAULTS.items()}, **flatten(base.to_dict())}

    def check_key(key: str, where: str) -> None:
        if key not in base_flat:
            parent, dot, leaf = key.rpartition(".")
            siblings = [k.rpartition(".")[2] for k in base_flat if k.rpartition(".")[0] == parent]
            sibling = closest(leaf, siblings)  # a key of the same table, else any key
            match = f"{parent}{dot}{sibling}" if sibling else closest(key, base_flat)
            raise SweepError(spec.source, where, f"the base scenario {spec.base.name} has no key {key}"
                             + (f" (did you mean {match}?)" if match else ""))

    def typed(key: str, value: Any, where: str) -> Any:
        def fail(problem: str):
            raise SweepError(spec.source, where, problem)
        return coerce(value, base_flat[key], fail)

    fixed = {}
    for key, value in spec.fixed.items():
        check_key(key, f"fixed.{key}")
        fixed[key] = typed(key, value, f"fixed.{key}")

    draws = _draws(spec, base_flat)
    if isinstance(spec.logs, tuple) and spec.logs and spec.logs[-1] >= len(draws):
        raise SweepError(spec.source, "logs.points",
                         f"index {spec.logs[-1]} beyond the {len(draws)} points (0..{len(draws) - 1})")

    points: list[Point] = []
    seen: dict[str, int] = {}
    for index, raw_values in enumerate(draws):
        values = {}
        for key, value in raw_values.items():
            where = _where(spec, index, key)
            check_key(key, where)
            values[key] = typed(key, value, where)
        try:
            resolved = override(base, {**fixed, **values}).to_dict()
        except ScenarioError as err:
            where = _where(spec, index, err.key) if err.key in values else f"point {index}"
            raise SweepError(spec.source, where, f"refused by the scenario: {err.key}: {err.problem}") from None
        digest = scenario_hash(resolved)
        if digest in seen:
            raise SweepError(spec.source, f"point {index}",
                             f"the same scenario as point {seen[digest]} ({values})")
        seen[digest] = index
        logs = spec.logs == "all" or index in spec.logs
        points.append(Point(index, values, resolved, digest, logs))
    return points


def _cannot_coerce(problem: str):
    # the case validated at both corners with these keys set: a value of another type is a bug
    raise RuntimeError(f"a box sample's value: {problem}")


def box_points(spec: SweepSpec) -> list[Point]:
    """A box sweep's points: sample 0 in every case (in the sweep's order of cases), then
    sample 1, ...; ``values`` are the case, the sample's index and the factors' values.

    Every case validates at both corners of the box (:func:`controller.robustness.box.load_box`),
    and every key's bound is an interval, so each point is the case's resolved scenario at
    sample 0 with the sample's keys written in, typed as there: what ``Box.scenario`` gives
    (checked here on the first and the last sample) at a hundredth of its cost. Two samples may
    make the same scenario (an integer factor of Saltelli's design): both rows share one run.
    """
    from controller.cosim.scenario import ScenarioError

    box = spec.box.with_fixed(spec.fixed)
    unit = box.sample(spec.box_n, spec.box_seed, spec.box_method)
    if isinstance(spec.logs, tuple) and spec.logs and spec.logs[-1] >= len(unit) * len(spec.box_cases):
        total = len(unit) * len(spec.box_cases)
        raise SweepError(spec.source, "logs.points", f"index {spec.logs[-1]} beyond the {total} points (0..{total - 1})")
    try:
        templates = {case: box.scenario(unit[0], case).to_dict() for case in spec.box_cases}
    except ScenarioError as err:
        raise SweepError(spec.source, "fixed", f"refused by the scenario: {err.key}: {err.problem}") from None

    def resolved(u, case: str) -> dict:
        scenario = dict(templates[case])
        for key, value in box.keys(u).items():
            section, leaf = key.split(".", 1)
            if scenario[section] is templates[case][section]:
                scenario[section] = dict(scenario[section])
            like = templates[case][section][leaf]
            scenario[section][leaf] = coerce(value, like, _cannot_coerce)
        return scenario

    for i in {0, len(unit) - 1}:
        for case in spec.box_cases:
            if resolved(unit[i], case) != box.scenario(unit[i], case).to_dict():
                raise RuntimeError(f"sample {i} of case {case}: the resolved scenario differs from Box.scenario's")
    points = []
    for sample, u in enumerate(unit):
        factor_values = box.values(u)
        for case in spec.box_cases:
            index = len(points)
            scenario = resolved(u, case)
            logs = spec.logs == "all" or index in spec.logs
            points.append(Point(index, {"case": case, "sample": sample, **factor_values}, scenario,
                                scenario_hash(scenario), logs))
    return points
