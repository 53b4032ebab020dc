"""The fuzzy scheduler as data: input universes, output set centres and the 64 rule consequents,
read from and written to a TOML file (docs/formats.md, "Scheduler files").

Table 1 of the paper is the committed default file, `table1.toml` beside this module: the one
description of Table 1 that the fast evaluator, the scikit-fuzzy reference and the controller
FMU are built from (docs/paper.md §7, §A8).
"""

from __future__ import annotations

import hashlib
import math
import os
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import tomli_w

from controller.errors import InputError, unknown_among

from .rules import INPUTS, N_SETS, OUTPUT_POINTS, OUTPUTS

TABLE1_FILE = Path(__file__).with_name("table1.toml")
_KEYS = ("description", "inputs", "centres", "rules")
# Centres within this fraction of their range of evenly spaced ones count as evenly spaced: the
# evaluator then uses the expression for even sets, which keeps Table 1's numbers bit for bit.
EVEN_TOLERANCE = 1e-12


def evenly_spaced(centres) -> bool:
    """Whether 8 centres are c0 + k (c7 - c0) / 7, to EVEN_TOLERANCE of c7 - c0."""
    c = np.asarray(centres, dtype=float)
    even = c[0] + np.arange(N_SETS) * ((c[-1] - c[0]) / (N_SETS - 1))
    return bool(np.max(np.abs(c - even)) <= EVEN_TOLERANCE * (c[-1] - c[0]))


@dataclass(frozen=True, eq=False)
class SchedulerSpec:
    """A Mamdani scheduler (e1, e2) -> (alpha, beta, lambda, b1) of 8 triangular sets per variable.

    inputs: the universe (lo, hi) in rad of each input's 8 evenly spaced sets; centres: the 8
    strictly increasing peaks of each output's sets (each set reaches 0 at its neighbours'
    peaks); rules: (8, 8, 4) 0-based output set per (e1 set, e2 set, output in OUTPUTS order).
    """

    description: str
    inputs: dict[str, tuple[float, float]]
    centres: dict[str, tuple[float, ...]]
    rules: np.ndarray = field(repr=False)

    def __post_init__(self):
        rules = np.array(self.rules, dtype=np.int64)
        rules.setflags(write=False)
        object.__setattr__(self, "rules", rules)
        object.__setattr__(self, "inputs", {n: tuple(float(v) for v in self.inputs[n]) for n in INPUTS})
        object.__setattr__(self, "centres", {n: tuple(float(v) for v in self.centres[n]) for n in OUTPUTS})
        problem = _problem(self)
        if problem:
            raise ValueError(f"{problem[0]}: {problem[1]}")

    def __eq__(self, other):
        return (isinstance(other, SchedulerSpec) and self.description == other.description
                and self.inputs == other.inputs and self.centres == other.centres
                and np.array_equal(self.rules, other.rules))

    @classmethod
    def table1(cls) -> "SchedulerSpec":
        """Table 1 of the paper (the committed default file)."""
        return load_scheduler(TABLE1_FILE)

    def universe(self, output: str) -> tuple[float, float]:
        return self.centres[output][0], self.centres[output][-1]

    def fast(self, output_points: int | None = OUTPUT_POINTS):
        """The fast evaluator of this scheduler (controller.fuzzy.fast)."""
        from .fast import FuzzyScheduler
        return FuzzyScheduler(output_points, spec=self)

    def reference(self, **kwargs):
        """A scikit-fuzzy ControlSystemSimulation of this scheduler (controller.fuzzy.reference)."""
        from .reference import simulation
        return simulation(self, **kwargs)

    def to_dict(self) -> dict:
        """The TOML document: rule sets numbered 1..8 as the paper numbers them."""
        return {"description": self.description,
                "inputs": {n: list(self.inputs[n]) for n in INPUTS},
                "centres": {n: list(self.centres[n]) for n in OUTPUTS},
                "rules": {n: (self.rules[:, :, o] + 1).tolist() for o, n in enumerate(OUTPUTS)}}

    def to_toml(self) -> str:
        """The file's text: inline arrays, one rule row (an e1 set) per line; floats as repr,
        the shortest text that reads back as the same double, so the file round-trips exactly."""
        d = self.to_dict()
        lines = [tomli_w.dumps({"description": d["description"]}).rstrip(), "", "[inputs]"]
        lines += [f"{n} = [{', '.join(repr(v) for v in d['inputs'][n])}]" for n in INPUTS]
        lines += ["", "[centres]"]
        lines += [f"{n} = [{', '.join(repr(v) for v in d['centres'][n])}]" for n in OUTPUTS]
        lines += ["", "# output set (1..8) per e1 set (row) and e2 set (column)", "[rules]"]
        for n in OUTPUTS:
            rows = ",\n".join("    [" + ", ".join(str(k) for k in row) + "]" for row in d["rules"][n])
            lines.append(f"{n} = [\n{rows},\n]")
        return "\n".join(lines) + "\n"

    def sha256(self) -> str:
        """SHA-256 of the file write_scheduler writes for this spec."""
        return hashlib.sha256(self.to_toml().encode()).hexdigest()


def _problem(spec: SchedulerSpec) -> tuple[str, str] | None:
    """(key, problem) of the first thing wrong with a spec, or None."""
    for n in INPUTS:
        lo, hi = spec.inputs[n]
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            return f"inputs.{n}", f"must be [lo, hi] with finite lo < hi, got [{lo:g}, {hi:g}]"
    for n in OUTPUTS:
        c = spec.centres[n]
        if len(c) != N_SETS:
            return f"centres.{n}", f"must hold {N_SETS} numbers, got {len(c)}"
        if not all(math.isfinite(v) for v in c):
            return f"centres.{n}", "must be finite numbers"
        if any(b <= a for a, b in zip(c, c[1:])):
            return f"centres.{n}", "must be strictly increasing"
    if spec.rules.shape != (N_SETS, N_SETS, len(OUTPUTS)):
        return "rules", f"must be {N_SETS} x {N_SETS} per output, got shape {spec.rules.shape}"
    if spec.rules.min() < 0 or spec.rules.max() >= N_SETS:
        o = int(np.argwhere((spec.rules < 0) | (spec.rules >= N_SETS))[0][2])
        return f"rules.{OUTPUTS[o]}", f"set numbers must be 1..{N_SETS}"
    return None


def _floats(source, key, value, n) -> tuple[float, ...]:
    if (not isinstance(value, list) or len(value) != n
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)):
        raise InputError(source, key, f"must be a list of {n} numbers")
    return tuple(float(v) for v in value)


def scheduler_from_dict(d: dict, source: str | Path = "<scheduler>") -> SchedulerSpec:
    """A SchedulerSpec from a parsed scheduler file; InputError("source: key: problem")."""
    for key in d:
        if key not in _KEYS:
            raise InputError(source, key, unknown_among(str(key), _KEYS))
    for key in _KEYS:
        if key not in d:
            raise InputError(source, key, "missing")
    if not isinstance(d["description"], str):
        raise InputError(source, "description", "must be a string")
    tables = {}
    for section, names in (("inputs", INPUTS), ("centres", OUTPUTS), ("rules", OUTPUTS)):
        t = d[section]
        if not isinstance(t, dict):
            raise InputError(source, section, f"must be a table with keys {', '.join(names)}")
        for key in t:
            if key not in names:
                raise InputError(source, f"{section}.{key}", unknown_among(f"{section}.{key}", names))
        for key in names:
            if key not in t:
                raise InputError(source, f"{section}.{key}", "missing")
        tables[section] = t
    inputs = {n: _floats(source, f"inputs.{n}", tables["inputs"][n], 2) for n in INPUTS}
    centres = {n: _floats(source, f"centres.{n}", tables["centres"][n], N_SETS) for n in OUTPUTS}
    rules = np.zeros((N_SETS, N_SETS, len(OUTPUTS)), dtype=np.int64)
    for o, n in enumerate(OUTPUTS):
        rows = tables["rules"][n]
        if not (isinstance(rows, list) and len(rows) == N_SETS and all(
                isinstance(r, list) and len(r) == N_SETS
                and all(isinstance(k, int) and not isinstance(k, bool) for k in r) for r in rows)):
            raise InputError(source, f"rules.{n}", f"must be {N_SETS} rows (e1 sets) of "
                             f"{N_SETS} set numbers (e2 sets)")
        table = np.array(rows, dtype=np.int64)
        if table.min() < 1 or table.max() > N_SETS:
            raise InputError(source, f"rules.{n}", f"set numbers must be 1..{N_SETS}")
        rules[:, :, o] = table - 1
    try:
        return SchedulerSpec(d["description"], inputs, centres, rules)
    except ValueError as exc:
        key, _, problem = str(exc).partition(": ")
        raise InputError(source, key, problem) from None


def load_scheduler(path: str | Path) -> SchedulerSpec:
    """Read a scheduler file; a missing or bad file is InputError("FILE: key: problem")."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise InputError(path, "file", exc.strerror or str(exc)) from None
    try:
        d = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(path, "file", f"not valid TOML ({exc})") from None
    return scheduler_from_dict(d, path)


def write_scheduler(spec: SchedulerSpec, path: str | Path) -> Path:
    """Write spec as TOML, aside then renamed in (a reader never sees half a file)."""
    path = Path(path)
    aside = path.with_name(f".{path.name}.tmp")
    aside.write_text(spec.to_toml())
    os.replace(aside, path)
    return path
