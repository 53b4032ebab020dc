"""The files of one run (contracts.md §4): timeseries.csv, run.mcap, summary.json, scenario.toml.

Everything is written into a temporary sibling folder first; `ResultFolder.commit()` puts a
complete result in place of the old one (rename aside, rename in, delete the old), so a
previous complete result is never half overwritten. An interrupted run is moved to
``<out>.interrupted/`` instead, leaving the previous complete result alone.

Rows arrive in blocks (lists of tuples in CSV column order) so that the per-step cost of the
master stays small: the CSV gets one write per block, the MCAP one message per topic per row.
Floats are written with ``repr`` (shortest string that reads back to the same double), so CSV
and MCAP hold bit-identical values. JSON has no NaN or infinity: they become ``null`` in MCAP.
"""

from __future__ import annotations

import json
import math
import os
import re
import shutil
from pathlib import Path

import tomli_w
from mcap.writer import CompressionType, Writer

# contracts.md §4, in this order, `t` first.
CSV_COLUMNS: tuple[str, ...] = (
    "t", "q1", "q2", "dq1", "dq2", "qd1", "qd2", "e1", "e2", "tau1", "tau2",
    "tau_f1", "tau_f2", "tau_d1", "tau_d2",
    "alpha", "beta", "lambda", "b1", "omega_hat", "f_hat1", "f_hat2", "d_hat1", "d_hat2",
)

# One MCAP topic per signal group; every message also carries `t` (s).
TOPICS: dict[str, tuple[str, ...]] = {
    "/arm/joint_state": ("q1", "q2", "dq1", "dq2"),
    "/arm/desired": ("qd1", "qd2", "e1", "e2"),
    "/controller/torque": ("tau1", "tau2"),
    "/controller/gains": ("alpha", "beta", "lambda", "b1"),
    "/controller/estimates": ("omega_hat", "f_hat1", "f_hat2", "d_hat1", "d_hat2"),
    "/plant/friction_disturbance": ("tau_f1", "tau_f2", "tau_d1", "tau_d2"),
}

SCHEMA_NAMES: dict[str, str] = {
    "/arm/joint_state": "twolink.JointState",
    "/arm/desired": "twolink.Desired",
    "/controller/torque": "twolink.Torque",
    "/controller/gains": "twolink.Gains",
    "/controller/estimates": "twolink.Estimates",
    "/plant/friction_disturbance": "twolink.FrictionDisturbance",
}

UNITS: dict[str, str] = {
    "t": "s", "q1": "rad", "q2": "rad", "dq1": "rad/s", "dq2": "rad/s",
    "qd1": "rad", "qd2": "rad", "e1": "rad, q1 - qd1", "e2": "rad, q2 - qd2",
    "tau1": "N.m", "tau2": "N.m", "tau_f1": "N.m, friction the plant applied",
    "tau_f2": "N.m, friction the plant applied", "tau_d1": "N.m, disturbance the plant applied",
    "tau_d2": "N.m, disturbance the plant applied",
    "alpha": "-", "beta": "-", "lambda": "-", "b1": "-", "omega_hat": "N.m",
    "f_hat1": "N.m", "f_hat2": "N.m", "d_hat1": "N.m", "d_hat2": "N.m",
}

_NON_FINITE = re.compile(r"-?inf|nan")
_COLUMN_INDEX = {name: i for i, name in enumerate(CSV_COLUMNS)}


def json_schema(topic: str) -> bytes:
    fields = ("t",) + TOPICS[topic]
    schema = {
        "title": SCHEMA_NAMES[topic],
        "type": "object",
        "properties": {
            name: {"type": ["number", "null"], "description": UNITS[name]} for name in fields
        },
        "required": list(fields),
    }
    return json.dumps(schema).encode()


def _finite_or_none(value):
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _finite_or_none(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite_or_none(v) for v in value]
    return value


def write_json(path: Path, content: dict) -> None:
    """Write JSON strictly (NaN -> null) through a temporary file and an atomic rename."""
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(_finite_or_none(content), indent=2, allow_nan=False) + "\n")
    os.replace(tmp, path)


class CsvLog:
    """timeseries.csv, written a block of rows at a time."""

    def __init__(self, path: Path):
        self._file = open(path, "w", encoding="ascii", newline="")
        self._file.write(",".join(CSV_COLUMNS) + "\n")

    def write_rows(self, rows: list[tuple]) -> None:
        if rows:
            self._file.write("\n".join([",".join(map(repr, row)) for row in rows]) + "\n")

    def close(self) -> None:
        if not self._file.closed:
            self._file.flush()
            os.fsync(self._file.fileno())
            self._file.close()


class McapLog:
    """run.mcap: one JSON message per topic per logged row, log_time = simulated time (ns)."""

    def __init__(self, path: Path, metadata: dict[str, str] | None = None, chunk_size: int = 256 * 1024):
        from controller import __version__

        self._file = open(path, "wb")
        # A small chunk loses less on a hard kill (shared/pitfalls.md).
        self._writer = Writer(self._file, chunk_size=chunk_size, compression=CompressionType.ZSTD)
        self._writer.start(profile="", library=f"twolink-robust-fuzzy {__version__}")
        if metadata:
            self._writer.add_metadata("scenario", metadata)
        self._channels = []
        for topic, fields in TOPICS.items():
            schema_id = self._writer.register_schema(
                name=SCHEMA_NAMES[topic], encoding="jsonschema", data=json_schema(topic)
            )
            channel_id = self._writer.register_channel(
                topic=topic, message_encoding="json", schema_id=schema_id
            )
            # '{"t":%r,"q1":%r,...}' filled with repr of the row's floats.
            template = "{" + ",".join(f'"{name}":%r' for name in ("t",) + fields) + "}"
            columns = [0] + [_COLUMN_INDEX[name] for name in fields]
            self._channels.append((channel_id, template, columns))
        self._sequence = 0
        self._finished = False

    def write_rows(self, rows: list[tuple]) -> None:
        add = self._writer.add_message
        nonfinite = _NON_FINITE.search
        for row in rows:
            time_ns = round(row[0] * 1e9)
            for channel_id, template, columns in self._channels:
                text = template % tuple([row[i] for i in columns])
                if nonfinite(text):
                    text = _NON_FINITE.sub("null", text)
                add(channel_id, time_ns, text.encode(), time_ns, self._sequence)
            self._sequence += 1

    def close(self) -> None:
        """Finish the file (summary and index); without it the last chunk is lost."""
        if not self._finished:
            self._finished = True
            try:
                self._writer.finish()
            finally:
                self._file.flush()
                os.fsync(self._file.fileno())
                self._file.close()


class ResultFolder:
    """The results folder of one run, written aside and put in place only when complete."""

    def __init__(self, out_dir: Path):
        self.out_dir = Path(out_dir)
        if self.out_dir.exists() and not self.out_dir.is_dir():
            raise NotADirectoryError(f"{self.out_dir} exists and is not a directory")
        self.out_dir.parent.mkdir(parents=True, exist_ok=True)
        self.work_dir = self.out_dir.with_name(f"{self.out_dir.name}.partial-{os.getpid()}")
        if self.work_dir.exists():
            shutil.rmtree(self.work_dir)
        self.work_dir.mkdir()

    @property
    def interrupted_dir(self) -> Path:
        return self.out_dir.with_name(self.out_dir.name + ".interrupted")

    def path(self, name: str) -> Path:
        return self.work_dir / name

    def write_scenario(self, scenario_dict: dict) -> None:
        self.path("scenario.toml").write_text(tomli_w.dumps(scenario_dict))

    def write_summary(self, summary: dict) -> None:
        write_json(self.path("summary.json"), summary)

    def commit(self) -> Path:
        """Replace the old result (if any) by this complete one."""
        return self._move_to(self.out_dir)

    def keep_interrupted(self) -> Path:
        """Move an interrupted run beside the result folder, which stays as it was."""
        return self._move_to(self.interrupted_dir)

    def _move_to(self, target: Path) -> Path:
        old = None
        if target.exists():
            old = target.with_name(f"{target.name}.old-{os.getpid()}")
            if old.exists():
                shutil.rmtree(old)
            os.rename(target, old)
        os.rename(self.work_dir, target)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
        return target

    def discard(self) -> None:
        shutil.rmtree(self.work_dir, ignore_errors=True)
