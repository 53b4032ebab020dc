"""The tuner's journal: ``journal.jsonl`` in the output folder, one JSON line per finished
evaluation, flushed and fsynced before the next is recorded; the record of truth from which
a restarted run replays its optimiser and builds its outputs.

Its first line names the tuning problem (a hash of the tuning file and its resolved
scenarios): a folder holds one problem's journal. A line cut short by a kill is dropped when
the journal is opened again. The folder is locked while a ``tune-fuzzy`` writes it.
"""

from __future__ import annotations

import fcntl
import json
import os
from pathlib import Path

from controller import written
from controller.errors import InputError

JOURNAL = "journal.jsonl"


class Journal:
    """``command`` (default tune-fuzzy) owns the folder; ``outputs``: the other files it writes
    there (default tune-fuzzy's); ``other``: what a journal of another problem is called."""

    def __init__(self, out_dir: str | Path, problem: str, dimension: int, *, command: str = "tune-fuzzy",
                 outputs: tuple[str, ...] | None = None,
                 other: str = "another tuning problem (the tuning file or its scenarios changed)"):
        if outputs is None:
            from controller.tuning.outputs import BEST, HISTORY, SUMMARY
            outputs = (BEST, HISTORY, SUMMARY)

        self.out_dir = Path(out_dir)
        self.command = command
        # Never into a folder of the user's, nor over a file the command did not write.
        written.claim_folder(self.out_dir, command, (JOURNAL, ".lock", *outputs),
                             earlier=lambda folder: (folder / JOURNAL).is_file())
        try:
            self._lock = open(self.out_dir / ".lock", "w")
        except OSError as err:
            raise InputError(self.out_dir, "--out", f"cannot write there: {err.strerror or err}") from None
        try:
            fcntl.flock(self._lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            self._lock.close()
            raise InputError(self.out_dir, "--out", f"another {command} is writing this folder") from None
        self.path = self.out_dir / JOURNAL
        header = {"kind": "header", "problem_sha256": problem, "dimension": dimension}
        self.records: dict[int, dict] = {}
        lines = self._read()
        if lines:
            if lines[0].get("problem_sha256") != problem or lines[0].get("dimension") != dimension:
                self.close()
                raise InputError(self.path, "problem_sha256",
                                 f"this folder holds the journal of {other}: give another --out")
            for record in lines[1:]:
                self.records[record["evaluation"]] = record
        self._file = open(self.path, "a", encoding="utf-8")
        if not lines:
            self._write(header)

    def _read(self) -> list[dict]:
        if not self.path.exists():
            return []
        data = self.path.read_bytes()
        complete = data[: data.rfind(b"\n") + 1]
        if len(complete) != len(data):  # the last line was cut by a kill: drop it
            with open(self.path, "r+b") as fh:
                fh.truncate(len(complete))
        lines = []
        for line in complete.splitlines():
            try:
                lines.append(json.loads(line))
            except json.JSONDecodeError:
                continue
        return lines

    def _write(self, record: dict) -> None:
        self._file.write(json.dumps(record, separators=(",", ":")) + "\n")
        self._file.flush()
        os.fsync(self._file.fileno())

    def append(self, record: dict) -> None:
        """Record one finished evaluation, durably, before returning."""
        self._write({"kind": "evaluation", **record})
        self.records[record["evaluation"]] = record

    def close(self) -> None:
        if getattr(self, "_file", None) is not None:
            self._file.close()
            self._file = None
        self._lock.close()

    def __enter__(self) -> "Journal":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
