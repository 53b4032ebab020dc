"""Results of a sweep on disk: an append-only journal and the tables rebuilt from it.

``journal.jsonl`` gets one JSON line per finished point, flushed and fsynced before the point
counts as done (the points reported together share one fsync), so a kill loses at most the
points still running or not yet reported. It is the record of truth:
``sweep.parquet`` and ``sweep.csv`` are rebuilt from it (written aside, then renamed), and a
restarted sweep skips every point whose scenario hash is already in it. A line cut short by a
kill is dropped when the journal is opened again.
"""

from __future__ import annotations

import fcntl
import json
import math
import os
from pathlib import Path
from typing import Any, Iterable

import pandas as pd

from controller import written
from controller.sweep.points import Point

JOURNAL = "journal.jsonl"
FILES = (JOURNAL, ".lock", "sweep.toml", "box.toml", "sweep.parquet", "sweep.csv", "points")  # what a sweep writes in its folder
# Row columns before the varied keys and after them (then every other key of summary.json).
# OWN_COLUMNS are the sweep's own: its description of the point replaces the summary's, which
# is the base scenario's on every row.
LEAD_COLUMNS = ("point", "hash")
OWN_COLUMNS = ("status", "reason", "description")
TAIL_COLUMNS = ("worker", "task_time_s")


class StoreBusy(RuntimeError):
    """Another process holds the results folder."""


class ResultStore:
    def __init__(self, out_dir: str | Path):
        self.out_dir = Path(out_dir)
        # Never into a folder of the user's, nor over a file run-sweep did not write.
        written.claim_folder(self.out_dir, "run-sweep", FILES, earlier=lambda folder: (folder / JOURNAL).is_file())
        self._lock = open(self.out_dir / ".lock", "w")
        try:
            fcntl.flock(self._lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            self._lock.close()
            raise StoreBusy(f"{self.out_dir}: another run-sweep is writing this folder") from None
        self.journal_path = self.out_dir / JOURNAL
        self.records: dict[str, dict] = self._read_journal()
        self._journal = open(self.journal_path, "a", encoding="utf-8")

    def _read_journal(self) -> dict[str, dict]:
        if not self.journal_path.exists():
            return {}
        data = self.journal_path.read_bytes()
        complete = data[: data.rfind(b"\n") + 1]
        if len(complete) != len(data):  # the last line was cut by a kill: drop it
            with open(self.journal_path, "r+b") as fh:
                fh.truncate(len(complete))
        records = {}
        for line in complete.splitlines():
            try:
                record = json.loads(line)
            except json.JSONDecodeError:
                continue
            records[record["hash"]] = record
        return records

    def has(self, digest: str) -> bool:
        return digest in self.records

    def forget(self, status: str) -> None:
        """Treat the points with this status as not run (their journal lines stay; a new
        result for the same point, appended later, wins)."""
        self.records = {h: r for h, r in self.records.items() if r["status"] != status}

    def append(self, *records: dict) -> None:
        """Add finished points, durably (one fsync for all of them), before returning."""
        self._journal.write("".join(json.dumps(r, separators=(",", ":")) + "\n" for r in records))
        self._journal.flush()
        os.fsync(self._journal.fileno())
        for record in records:
            self.records[record["hash"]] = record

    def table(self, points: Iterable[Point], varied_keys: list[str]) -> pd.DataFrame:
        """One row per point that has a result, in point order."""
        rows, summary_keys = [], []
        for point in points:
            record = self.records.get(point.hash)
            if record is None:
                continue
            summary = record.get("summary") or {}
            summary_keys += [k for k in summary if k not in summary_keys and k not in OWN_COLUMNS]
            rows.append({"point": point.index, "hash": point.hash, **point.values,
                         "status": record["status"], "reason": record.get("reason", ""),
                         "description": point.description,
                         **{k: v for k, v in summary.items() if k not in OWN_COLUMNS},
                         "worker": record.get("worker", ""),
                         "task_time_s": record.get("task_time_s", math.nan)})
        columns = [*LEAD_COLUMNS, *varied_keys, *OWN_COLUMNS, *summary_keys, *TAIL_COLUMNS]
        return pd.DataFrame(rows, columns=columns)

    def write_tables(self, points: Iterable[Point], varied_keys: list[str]) -> pd.DataFrame:
        """Rewrite sweep.parquet and sweep.csv from the journal, each atomically."""
        frame = self.table(points, varied_keys)
        write_atomically(self.out_dir / "sweep.parquet", lambda p: frame.to_parquet(p, index=False))
        write_atomically(self.out_dir / "sweep.csv", lambda p: frame.to_csv(p, index=False))
        return frame

    def write_point_files(self, point: Point, files: dict[str, bytes]) -> Path:
        """The full logs of one point, in points/<index>-<hash prefix>/."""
        folder = self.out_dir / "points" / f"{point.index:06d}-{point.hash[:12]}"
        folder.mkdir(parents=True, exist_ok=True)
        for name, content in files.items():
            write_atomically(folder / Path(name).name, lambda p, c=content: p.write_bytes(c))
        return folder

    def close(self) -> None:
        self._journal.close()
        self._lock.close()

    def __enter__(self) -> "ResultStore":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


def write_atomically(path: Path, write) -> None:
    """Write through ``write(tmp_path)`` and rename over ``path``: readers never see half a file."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        write(tmp)
        with open(tmp, "rb") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
