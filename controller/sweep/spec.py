"""The sweep file: which base scenario, which of its keys to vary and how.

A sweep file is TOML::

    description = "alpha x beta on Fig. 11"
    base = "../fig11.toml"          # relative to the sweep file

    [fixed]                         # set for every point (optional)
    "run.duration" = 1.0

    [grid]                          # the product of value lists or ranges, in file order
    "controller.alpha" = [50.0, 100.0]
    "controller.beta" = { start = -500.0, stop = 500.0, num = 21 }   # or step = 50.0

    # or: an explicit list of points
    [[points]]
    "controller.alpha" = 10.0
    "controller.beta" = 20.0

    # or: n random points, uniform in [low, high] per key
    [random]
    n = 100
    seed = 1
    ranges = { "controller.alpha" = [0.0, 250.0] }

    # or: every case of a box file on the same samples of its unit cube (docs/robustness.md);
    # the box names the base scenario, so the sweep file has no `base`
    [box]
    file = "box.toml"               # relative to the sweep file
    n = 1024                        # sobol: n samples; saltelli: n base samples, n (D + 2) in all
    seed = 1
    method = "saltelli"             # or "sobol"
    cases = ["robust", "table1"]    # optional: these cases only (default: all, in the box's order)

    [logs]                          # full per-point logs, off by default
    points = [0, 3]                 # indexes of points in generation order, or "all"

Keys are the scenario's dotted names; a TOML table (``[grid.controller] alpha = ...``) means
the same as the quoted dotted key. Exactly one of ``grid``, ``points``, ``random`` or ``box``.
This module checks the file's own shape; whether the keys exist in the base scenario and the
values suit them is checked against that scenario in :mod:`controller.sweep.points`.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from controller.errors import InputError, unknown_among

TOP_LEVEL_KEYS = ("description", "base", "fixed", "grid", "points", "random", "box", "logs")
MODES = ("grid", "points", "random", "box")
BOX_KEYS = ("file", "n", "seed", "method", "cases")
# The columns a box sweep's points vary before the factors' own (by their names in the box file).
BOX_COLUMNS = ("case", "sample")
RANGE_KEYS = ("start", "stop", "num", "step")


# Bad sweep file; ``str()`` is the one line ``"<file>: <key>: <problem>"``.
SweepError = InputError


@dataclass(frozen=True)
class Range:
    """An inclusive range of a grid axis: ``num`` evenly spaced values, or a fixed ``step``."""

    start: float
    stop: float
    num: int | None = None
    step: float | None = None

    def values(self) -> list[float]:
        if self.num is not None:
            if self.num == 1:
                return [float(self.start)]
            width = (self.stop - self.start) / (self.num - 1)
            # start + i * width, not a running sum, so the last value is exactly stop
            return [float(self.start + i * width) if i < self.num - 1 else float(self.stop)
                    for i in range(self.num)]
        count = int(math.floor((self.stop - self.start) / self.step * (1 + 1e-12) + 1e-9)) + 1
        return [float(self.start + i * self.step) for i in range(max(count, 0))]


@dataclass(frozen=True)
class SweepSpec:
    """A parsed sweep file. ``grid`` maps a dotted key to a list of values or a Range;
    ``points`` is a list of {dotted key: value}; ``random`` maps a key to (low, high)."""

    source: Path
    base: Path
    description: str = ""
    fixed: dict[str, Any] = field(default_factory=dict)
    mode: str = "grid"
    grid: dict[str, list | Range] = field(default_factory=dict)
    points: list[dict[str, Any]] = field(default_factory=list)
    random_n: int = 0
    random_seed: int = 0
    random_ranges: dict[str, tuple[float, float]] = field(default_factory=dict)
    logs: tuple[int, ...] | str = ()
    raw: dict = field(default_factory=dict, compare=False, repr=False)  # the file's content
    box: Any = None                    # mode "box": the controller.robustness.box.Box
    box_n: int = 0
    box_seed: int = 0
    box_method: str = "sobol"
    box_cases: tuple[str, ...] = ()

    @property
    def stem(self) -> str:
        return self.source.stem

    @property
    def varied_keys(self) -> list[str]:
        """The dotted keys that change from point to point, in file order."""
        if self.mode == "grid":
            return list(self.grid)
        if self.mode == "random":
            return list(self.random_ranges)
        if self.mode == "box":
            return [*BOX_COLUMNS, *self.box.names]
        keys: list[str] = []
        for point in self.points:
            keys += [k for k in point if k not in keys]
        return keys

    def as_run(self) -> dict:
        """The file's content with its paths absolute, as ``sweep.toml`` of the results keeps it:
        readable again from anywhere (a box sweep's box file is copied beside it as box.toml)."""
        if self.mode == "box":
            return {**self.raw, "box": {**self.raw["box"], "file": "box.toml"}}
        return {**self.raw, "base": str(self.base.resolve())}


def load_sweep_file(path: str | Path) -> SweepSpec:
    """Read and check a sweep file (its own shape only)."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise SweepError(path, "(file)", "no such file") from None
    except (OSError, UnicodeDecodeError) as err:
        raise SweepError(path, "(file)", f"cannot read: {err}") from None
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise SweepError(path, "(toml)", str(err).replace("\n", " ")) from None
    return parse_sweep(raw, path)


def parse_sweep(raw: dict, source: str | Path) -> SweepSpec:
    """Check the shape of a sweep file's content and return the spec."""
    source = Path(source)

    def fail(key: str, problem: str):
        raise SweepError(source, key, problem)

    for key in raw:
        if key not in TOP_LEVEL_KEYS:
            fail(key, unknown_among(key, TOP_LEVEL_KEYS))
    if "box" in raw:
        if "base" in raw:
            fail("base", "a box sweep takes its base scenario from the box file: leave base out")
        box_spec = _parse_box(raw["box"], source, fail)
        raw = {**raw, "base": str(box_spec["box"].base.resolve())}
    if "base" not in raw:
        fail("base", "missing: the path of the base scenario file")
    if not isinstance(raw["base"], str) or not raw["base"]:
        fail("base", "must be the path of a scenario file (a string)")
    base = Path(raw["base"])
    if not base.is_absolute():
        base = source.parent / base
    if not base.is_file():
        fail("base", f"no such scenario file: {base}")
    description = raw.get("description", "")
    if not isinstance(description, str):
        fail("description", "must be a string")

    modes = [m for m in MODES if m in raw]
    if len(modes) != 1:
        fail("(file)", "needs exactly one of [grid], [[points]], [random] or [box]"
             + (f", found {', '.join(modes)}" if modes else ""))
    mode = modes[0]

    fixed = flatten(raw.get("fixed", {}), "fixed", fail)
    spec: dict[str, Any] = {}
    if mode == "grid":
        spec["grid"] = _parse_grid(raw["grid"], fail)
        clash = sorted(set(spec["grid"]) & set(fixed))
    elif mode == "points":
        spec["points"] = _parse_points(raw["points"], fail)
        clash = sorted({k for p in spec["points"] for k in p} & set(fixed))
    elif mode == "random":
        spec.update(_parse_random(raw["random"], fail))
        clash = sorted(set(spec["random_ranges"]) & set(fixed))
    else:
        spec.update(box_spec)
        clash = sorted({k for f in box_spec["box"].factors for k in f.keys} & set(fixed))
    if clash:
        fail(f"fixed.{clash[0]}", f"is also varied in [{mode}]")
    logs = _parse_logs(raw.get("logs", {}), fail)
    if mode == "box":
        raw = {k: v for k, v in raw.items() if k != "base"}
    return SweepSpec(source=source, base=base, description=description, fixed=fixed,
                     mode=mode, logs=logs, raw=raw, **spec)


def _is_range(value: Any) -> bool:
    return isinstance(value, dict) and "start" in value


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def flatten(table: Any, where: str = "", fail=None, leaf=lambda v: not isinstance(v, dict)):
    """{dotted key: leaf value}; nested tables become dotted names (lists are leaves).
    ``fail(where, problem)`` is called when ``table`` is not a table."""
    if not isinstance(table, dict):
        fail(where, "must be a table")
    flat: dict[str, Any] = {}
    for key, value in table.items():
        if leaf(value):
            flat[key] = value
        else:
            for sub, v in flatten(value, f"{where}.{key}", fail, leaf).items():
                flat[f"{key}.{sub}"] = v
    return flat


def _parse_grid(table: Any, fail) -> dict[str, list | Range]:
    flat = flatten(table, "grid", fail, leaf=lambda v: not isinstance(v, dict) or _is_range(v))
    if not flat:
        fail("grid", "empty grid: give at least one key with its values")
    axes: dict[str, list | Range] = {}
    for key, value in flat.items():
        where = f"grid.{key}"
        if isinstance(value, dict):
            axes[key] = _parse_range(value, where, fail)
            if not axes[key].values():
                fail(where, "empty range")
        elif isinstance(value, list):
            if not value:
                fail(where, "empty list of values")
            for i, v in enumerate(value):
                if v in value[:i]:
                    fail(where, f"value {v!r} appears twice")
            axes[key] = list(value)
        else:
            fail(where, "must be a list of values or a range {start, stop, num | step}")
    return axes


def _parse_range(table: dict, where: str, fail) -> Range:
    unknown = sorted(set(table) - set(RANGE_KEYS))
    if unknown:
        fail(f"{where}.{unknown[0]}", unknown_among(f"{where}.{unknown[0]}", RANGE_KEYS))
    for key in ("start", "stop"):
        if key not in table:
            fail(where, f"a range needs {key}")
        if not _is_number(table[key]) or not math.isfinite(table[key]):
            fail(f"{where}.{key}", "must be a finite number")
    if ("num" in table) == ("step" in table):
        fail(where, "a range needs exactly one of num or step")
    if "num" in table:
        num = table["num"]
        if not isinstance(num, int) or isinstance(num, bool) or num < 1:
            fail(f"{where}.num", "must be a positive integer")
        return Range(float(table["start"]), float(table["stop"]), num=num)
    step = table["step"]
    if not _is_number(step) or not step > 0 or not math.isfinite(step):
        fail(f"{where}.step", "must be a positive number")
    if table["stop"] < table["start"]:
        fail(where, "stop is below start")
    return Range(float(table["start"]), float(table["stop"]), step=float(step))


def _parse_points(items: Any, fail) -> list[dict[str, Any]]:
    if not isinstance(items, list) or not all(isinstance(p, dict) for p in items):
        fail("points", "must be an array of tables [[points]]")
    if not items:
        fail("points", "empty list of points")
    points = [flatten(p, f"points[{i}]", fail) for i, p in enumerate(items)]
    for i, point in enumerate(points):
        if not point:
            fail(f"points[{i}]", "empty point: give at least one key")
    return points


def _parse_random(table: Any, fail) -> dict[str, Any]:
    if not isinstance(table, dict):
        fail("random", "must be a table")
    for key in table:
        if key not in ("n", "seed", "ranges"):
            fail(f"random.{key}", unknown_among(f"random.{key}", ("n", "seed", "ranges")))
    n = table.get("n")
    if not isinstance(n, int) or isinstance(n, bool) or n < 1:
        fail("random.n", "must be a positive integer (the number of points)")
    seed = table.get("seed")
    if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
        fail("random.seed", "must be a non-negative integer (so that the points can be drawn again)")
    ranges = flatten(table.get("ranges", {}), "random.ranges", fail)
    if not ranges:
        fail("random.ranges", "empty: give at least one key with [low, high]")
    parsed: dict[str, tuple[float, float]] = {}
    for key, value in ranges.items():
        where = f"random.ranges.{key}"
        if (not isinstance(value, list) or len(value) != 2
                or not all(_is_number(v) and math.isfinite(v) for v in value)):
            fail(where, "must be [low, high], two finite numbers")
        if value[1] < value[0]:
            fail(where, "high is below low")
        parsed[key] = (value[0], value[1])
    return {"random_n": n, "random_seed": seed, "random_ranges": parsed}


def _parse_box(table: Any, source: Path, fail) -> dict[str, Any]:
    from controller.robustness.box import METHODS, BoxError, load_box

    if not isinstance(table, dict):
        fail("box", "must be a table: file, n, seed, method")
    for key in table:
        if key not in BOX_KEYS:
            fail(f"box.{key}", unknown_among(f"box.{key}", BOX_KEYS))
    if not isinstance(table.get("file"), str) or not table["file"]:
        fail("box.file", "missing: the path of the box file, relative to the sweep file")
    path = source.parent / table["file"]  # an absolute file stays itself
    try:
        box = load_box(path)
    except BoxError as err:
        fail("box.file", f"bad box file: {err}")
    n, seed = table.get("n"), table.get("seed")
    if not isinstance(n, int) or isinstance(n, bool) or n < 1:
        fail("box.n", "must be a positive integer (the number of samples)")
    if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
        fail("box.seed", "must be a non-negative integer (so that the samples can be drawn again)")
    method = table.get("method", "sobol")
    if method not in METHODS:
        fail("box.method", f"must be one of {', '.join(map(repr, METHODS))}, not {method!r}")
    cases = table.get("cases", list(box.cases))
    if not isinstance(cases, list) or not cases or not all(isinstance(c, str) for c in cases):
        fail("box.cases", "must be a non-empty list of the box's case names")
    for i, case in enumerate(cases):
        if case not in box.cases:
            fail(f"box.cases[{i}]", unknown_among(case, box.cases).replace("unknown key", f"no case {case!r} in the box"))
        if case in cases[:i]:
            fail(f"box.cases[{i}]", f"case {case!r} appears twice")
    return {"box": box, "box_n": n, "box_seed": seed, "box_method": method, "box_cases": tuple(cases)}


def _parse_logs(table: Any, fail) -> tuple[int, ...] | str:
    if not isinstance(table, dict):
        fail("logs", "must be a table with points = [indexes] or points = \"all\"")
    for key in table:
        if key != "points":
            fail(f"logs.{key}", unknown_among(f"logs.{key}", ("points",)))
    points = table.get("points", [])
    if points == "all":
        return "all"
    if (not isinstance(points, list)
            or not all(isinstance(i, int) and not isinstance(i, bool) and i >= 0 for i in points)):
        fail("logs.points", "must be a list of point indexes (0, 1, ...) or \"all\"")
    return tuple(sorted(set(points)))
