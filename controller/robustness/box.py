"""The uncertainty box of the robustness study: a base scenario, the keys every sample sets,
the box's dimensions (factors) and the controllers (cases) run on the same samples.

A box file is TOML (docs/robustness.md)::

    description = "..."
    base = "../fig19.toml"                 # relative to the box file

    [fixed]                                # dotted scenario keys set for every sample
    "plant.tau_max1" = 400.0

    [factors.m2]                           # one dimension: the value is set at one key ...
    key = "plant.m2"
    low = 5.0
    high = 15.0

    [factors.fd_scale]                     # ... or multiplies the base values of several keys
    scale = ["plant.d_c1", "plant.d_a1"]
    low = 0.0
    high = 3.0

    [factors.measurement_delay]            # integer: low, low + 1, ..., high, equally likely
    key = "plant.measurement_delay"
    low = 0
    high = 2
    integer = true

    [cases.robust]                         # a controller: dotted keys, as `run-scenario BASE
    "controller.law" = "robust"            # --set` takes them (a scheduler file relative to BASE)

A point of the unit cube [0, 1]^D (one coordinate per factor, in file order) is a sample;
``Box.keys(unit)`` turns it into dotted keys, ``Box.scenario(unit, case)`` into a validated
scenario. ``Box.sample`` draws the points: scrambled Sobol (scipy.stats.qmc) or Saltelli's
design of SALib, whose rows SALib's Sobol indices expect in that order.
"""

from __future__ import annotations

import math
import tomllib
import warnings
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from controller.errors import InputError, closest, unknown_among

__all__ = ["Box", "BoxError", "Factor", "METHODS", "load_box"]

# A bad box file: one line "file: key: problem" (str()).
BoxError = InputError

METHODS = ("sobol", "saltelli")
_TOP_LEVEL = ("description", "base", "fixed", "factors", "cases")
_FACTOR_KEYS = ("key", "scale", "low", "high", "integer", "log")


@dataclass(frozen=True)
class Factor:
    """One dimension of the box: a coordinate u in [0, 1] becomes a value in [low, high]
    (uniform; log-uniform with ``log``; for ``integer`` each of low .. high equally likely),
    set at ``keys[0]``, or, for a scale (``base`` given), multiplying each key's base value."""

    name: str
    low: float
    high: float
    integer: bool
    keys: tuple[str, ...]
    base: tuple[float, ...] | None = None  # a scale: the base scenario's values of its keys
    log: bool = False

    @property
    def is_scale(self) -> bool:
        return self.base is not None

    def value(self, u: float) -> float | int:
        """The factor's value at coordinate ``u`` of the unit interval."""
        u = min(max(float(u), 0.0), 1.0)
        if self.integer:
            return min(int(self.low) + math.floor(u * (self.high - self.low + 1)), int(self.high))
        if self.log:
            return float(self.low * (self.high / self.low) ** u)
        return float(self.low + u * (self.high - self.low))

    def settings(self, value: float | int) -> dict[str, Any]:
        """The dotted keys this factor sets for ``value``."""
        if self.base is None:
            return {self.keys[0]: value}
        return {key: float(value * b) for key, b in zip(self.keys, self.base)}


@dataclass(frozen=True)
class Box:
    source: Path
    base: Path
    description: str
    fixed: dict[str, Any]
    factors: tuple[Factor, ...]
    cases: dict[str, dict[str, Any]]
    raw: dict = field(default_factory=dict, compare=False, repr=False)  # the file's content
    _base_scenario: Any = field(default=None, compare=False, repr=False)

    @property
    def names(self) -> list[str]:
        """The factors' names, in file order (the columns of a sample)."""
        return [f.name for f in self.factors]

    @property
    def dimension(self) -> int:
        return len(self.factors)

    def values(self, unit) -> dict[str, float | int]:
        """The factors' values at a point of the unit cube, by name."""
        unit = self._unit(unit)
        return {f.name: f.value(u) for f, u in zip(self.factors, unit)}

    def keys(self, unit) -> dict[str, Any]:
        """The dotted scenario keys of a point of [0, 1]^D: ``fixed``, then each factor's."""
        keys = dict(self.fixed)
        for factor, value in zip(self.factors, self.values(unit).values()):
            keys.update(factor.settings(value))
        return keys

    def sample(self, n: int, seed: int, method: str = "sobol") -> np.ndarray:
        """Points of [0, 1]^D, one row each, a pure function of (n, seed, method).

        ``sobol``: the first ``n`` points of a scrambled Sobol sequence (scipy.stats.qmc;
        n a power of 2 keeps its balance). ``saltelli``: SALib's Saltelli design for first-
        and total-order indices, ``n (D + 2)`` rows from a scrambled Sobol sequence of
        dimension 2D, in the order ``SALib.analyze.sobol.analyze(..., calc_second_order=False)``
        reads them.
        """
        if method not in METHODS:
            raise ValueError(f"method must be one of {', '.join(METHODS)}, not {method!r}")
        if method == "sobol":
            from scipy.stats import qmc

            with warnings.catch_warnings():  # n not a power of 2: allowed, only less balanced
                warnings.simplefilter("ignore", UserWarning)
                return qmc.Sobol(d=self.dimension, scramble=True, seed=seed).random(n)
        from SALib.sample import sobol as saltelli

        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)
            return saltelli.sample(self.unit_problem(), n, calc_second_order=False, scramble=True, seed=seed)

    def unit_problem(self) -> dict:
        """SALib's problem over the unit cube: the factors' names, bounds [0, 1]."""
        return {"num_vars": self.dimension, "names": self.names, "bounds": [[0.0, 1.0]] * self.dimension}

    def scenario(self, unit, case: str):
        """The base scenario with ``keys(unit)`` and the case's keys set, validated
        (:func:`controller.cosim.scenario.override`; ScenarioError when refused)."""
        from controller.cosim.scenario import override

        if case not in self.cases:
            raise KeyError(f"no case {case!r} in {self.source} (cases: {', '.join(self.cases)})")
        return override(self.base_scenario(), {**self.keys(unit), **self.cases[case]})

    def base_scenario(self):
        from controller.cosim.scenario import load_scenario

        if self._base_scenario is None:
            object.__setattr__(self, "_base_scenario", load_scenario(self.base))
        return self._base_scenario

    def with_fixed(self, more: dict[str, Any]) -> "Box":
        """The same box with more fixed keys (a sweep's ``[fixed]``, e.g. ``run.duration``)."""
        return replace(self, fixed={**self.fixed, **more})

    def _unit(self, unit) -> np.ndarray:
        unit = np.asarray(unit, dtype=float)
        if unit.shape != (self.dimension,):
            raise ValueError(f"a point of the box has {self.dimension} coordinates, got shape {unit.shape}")
        return unit


def _number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def load_box(path: str | Path) -> Box:
    """Read and check a box file; raise BoxError (one line ``file: key: problem``)."""
    from controller.cosim.scenario import PLANT_DEFAULTS, ScenarioError, load_scenario
    from controller.sweep.spec import flatten

    path = Path(path)

    def fail(key: str, problem: str):
        raise BoxError(path, key, problem)

    try:
        raw = tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        fail("(file)", "no such file")
    except IsADirectoryError:
        fail("(file)", "is a directory, not a box file")
    except (OSError, UnicodeDecodeError) as err:
        fail("(file)", f"cannot read: {err}")
    except tomllib.TOMLDecodeError as err:
        fail("(TOML syntax)", str(err).replace("\n", " "))
    for key in raw:
        if key not in _TOP_LEVEL:
            fail(key, unknown_among(key, _TOP_LEVEL))
    description = raw.get("description", "")
    if not isinstance(description, str):
        fail("description", "must be a string")
    if not isinstance(raw.get("base"), str) or not raw["base"]:
        fail("base", "missing: the path of the base scenario file, relative to the box file")
    base = path.parent / raw["base"]  # an absolute base stays itself
    try:
        base_scenario = load_scenario(base)
    except ScenarioError as err:
        fail("base", f"bad base scenario: {err}")
    base_flat = {**{f"plant.{k}": v for k, v in PLANT_DEFAULTS.items()}, **flatten(base_scenario.to_dict())}

    def known(key: Any, where: str) -> str:
        if not isinstance(key, str) or not key:
            fail(where, "must be a dotted scenario key (a string)")
        if key not in base_flat:
            match = closest(key, base_flat)
            fail(where, f"the base scenario {base.name} has no key {key}"
                 + (f" (did you mean {match}?)" if match else ""))
        return key

    for section in ("fixed", "factors", "cases"):
        if section in raw and not isinstance(raw[section], dict):
            fail(section, "must be a table")
    fixed = flatten(raw.get("fixed", {}), "fixed", fail)
    for key in fixed:
        known(key, f"fixed.{key}")

    tables = raw.get("factors", {})
    if not tables:
        fail("factors", "empty: give at least one [factors.NAME] table")
    factors, set_by = [], {}
    for name, table in tables.items():
        where = f"factors.{name}"
        if not isinstance(table, dict):
            fail(where, "must be a table with key (or scale), low, high")
        for key in table:
            if key not in _FACTOR_KEYS:
                fail(f"{where}.{key}", unknown_among(f"{where}.{key}", _FACTOR_KEYS))
        if ("key" in table) == ("scale" in table):
            fail(where, "needs exactly one of key (the value is set there) or scale (a list of keys it multiplies)")
        for bound in ("low", "high"):
            if not _number(table.get(bound)):
                fail(f"{where}.{bound}", "must be a finite number")
        low, high = table["low"], table["high"]
        if high <= low:
            fail(f"{where}.high", f"must be above low = {low}")
        integer, log = table.get("integer", False), table.get("log", False)
        for flag, value in (("integer", integer), ("log", log)):
            if not isinstance(value, bool):
                fail(f"{where}.{flag}", "must be true or false")
        if integer and not (float(low).is_integer() and float(high).is_integer()):
            fail(where, "an integer factor needs whole numbers low and high")
        if integer and log:
            fail(f"{where}.log", "an integer factor cannot be log-uniform")
        if log and low <= 0:
            fail(f"{where}.low", "a log-uniform factor needs low > 0")
        if "key" in table:
            keys, base_values = (known(table["key"], f"{where}.key"),), None
        else:
            scale = table["scale"]
            if not isinstance(scale, list) or not scale:
                fail(f"{where}.scale", "must be a non-empty list of dotted scenario keys")
            keys = tuple(known(k, f"{where}.scale[{i}]") for i, k in enumerate(scale))
            base_values = []
            for i, key in enumerate(keys):
                value = fixed.get(key, base_flat[key])
                if not _number(value):
                    fail(f"{where}.scale[{i}]", f"{key} is not a number in the base scenario ({value!r})")
                base_values.append(float(value))
            base_values = tuple(base_values)
        for key in keys:
            if key in fixed:
                if base_values is None:
                    fail(f"{where}", f"{key} is also in [fixed]")
            if key in set_by:
                fail(where, f"{key} is set by factor {set_by[key]} too")
            set_by[key] = name
        if integer:
            low, high = int(low), int(high)
        else:
            low, high = float(low), float(high)
        factors.append(Factor(name, low, high, integer, keys, base_values, log))

    cases = {}
    raw_cases = raw.get("cases", {})
    if not raw_cases:
        fail("cases", "empty: give at least one [cases.NAME] table")
    for name, table in raw_cases.items():
        if not isinstance(table, dict):
            fail(f"cases.{name}", "must be a table of dotted scenario keys")
        keys = flatten(table, f"cases.{name}", fail)
        for key in keys:
            if key in set_by:
                fail(f"cases.{name}.{key}", f"is set by factor {set_by[key]}")
        cases[name] = keys

    box = Box(path, base, description, fixed, tuple(factors), cases, raw, base_scenario)
    # Every key's bound is monotone in its factor's coordinate: both corners of the cube
    # validate iff every point does.
    for name in cases:
        for corner in (0.0, 1.0):
            try:
                box.scenario(np.full(box.dimension, corner), name)
            except ScenarioError as err:
                fail(f"cases.{name}", f"refused by the scenario at the box's "
                     f"{'low' if corner == 0 else 'high'} corner: {err.key}: {err.problem}")
    return box
