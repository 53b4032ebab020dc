"""The files of one run (docs/formats.md): timeseries.csv, run.mcap, summary.json, scenario.toml.

The folder they are written into, aside and then put in place complete, is
`controller.cosim.results.ResultFolder`.

Rows arrive in blocks (lists of tuples in CSV column order) so that the per-step cost of the
master stays small: the CSV gets one write per block, the MCAP one message per topic per row.
Floats are written with ``repr`` (shortest string that reads back to the same double), so CSV
and MCAP hold bit-identical values. JSON has no NaN or infinity: they become ``null`` in MCAP.
"""

from __future__ import annotations

import json
import math
import multiprocessing
import operator
import os
import re
import signal
from pathlib import Path

from mcap.writer import CompressionType, Writer

from controller.cosim.plant import OUTPUTS as PLANT_OUTPUTS
from controller.signals import TABLE, SignalTable

# Derived from the table of logged signals (controller/signals.py): CSV columns in order, `t`
# first; one MCAP topic per signal group, every message carrying `t` (s) first.
CSV_COLUMNS: tuple[str, ...] = TABLE.columns
TOPICS: dict[str, tuple[str, ...]] = TABLE.topic_fields
SCHEMA_NAMES: dict[str, str] = TABLE.schema_names

_NON_FINITE = re.compile(r"-?inf|nan")


def message_fields(topic: str, table: SignalTable = TABLE) -> tuple[str, ...]:
    """The fields of a topic's messages, in order: the time, then the topic's signals."""
    return table.time + table.topic_fields[topic]


def json_schema(topic: str, table: SignalTable = TABLE) -> bytes:
    fields = message_fields(topic, table)
    schema = {
        "title": table.schema_names[topic],
        "type": "object",
        "properties": {
            name: {"type": ["number", "null"], "description": table.schema_description(name)}
            for name in fields
        },
        "required": list(fields),
    }
    return json.dumps(schema).encode()


def finite_or_none(value):
    """The same structure with every NaN and infinity replaced by None (JSON's null)."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: finite_or_none(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [finite_or_none(v) for v in value]
    return value


def write_json(path: Path, content: dict) -> None:
    """Write JSON strictly (NaN -> null) through a temporary file and an atomic rename."""
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(finite_or_none(content), indent=2, allow_nan=False) + "\n")
    os.replace(tmp, path)


class CsvLog:
    """timeseries.csv, written a block of rows at a time."""

    def __init__(self, path: Path, table: SignalTable = TABLE):
        self._file = open(path, "w", encoding="ascii", newline="")
        self._file.write(",".join(table.columns) + "\n")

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

    def __init__(self, path: Path, metadata: dict[str, str] | None = None, chunk_size: int = 256 * 1024,
                 table: SignalTable = TABLE):
        from controller import __version__

        self._file = open(path, "wb")
        # A small chunk loses less on a hard kill (docs/dependencies.md).
        self._writer = Writer(self._file, chunk_size=chunk_size, compression=CompressionType.ZSTD)
        self._writer.start(profile="", library=f"twolink-robust-fuzzy {__version__}")
        if metadata:
            self._writer.add_metadata("scenario", metadata)
        self._channels = []
        column = {name: i for i, name in enumerate(table.columns)}
        for topic in table.topic_fields:
            schema_id = self._writer.register_schema(
                name=table.schema_names[topic], encoding="jsonschema", data=json_schema(topic, table)
            )
            channel_id = self._writer.register_channel(
                topic=topic, message_encoding="json", schema_id=schema_id
            )
            # '{"t":%r,"q1":%r,...}' filled with repr of the row's floats.
            fields = message_fields(topic, table)
            template = "{" + ",".join(f'"{name}":%r' for name in fields) + "}"
            pick = operator.itemgetter(*[column[name] for name in fields])
            self._channels.append((channel_id, template, pick))
        self._sequence = 0
        self._finished = False

    def write_rows(self, rows: list[tuple]) -> None:
        add = self._writer.add_message
        null = _NON_FINITE.sub
        for row in rows:
            time_ns = round(row[0] * 1e9)
            for channel_id, template, pick in self._channels:
                values = pick(row)
                text = template % values
                check = sum(values)
                if check - check != 0.0:  # a NaN or an infinity among them
                    text = null("null", text)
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


# row_from_parts(t, y, sig, tau1, tau2): one row in CSV_COLUMNS order from what the master keeps
# of a step: t, the plant's outputs y (plant.OUTPUTS order), the law's signals, the torque; each
# column picked by its name.
row_from_parts = TABLE.row_assembler(PLANT_OUTPUTS)


class RowLogs:
    """CSV + MCAP of a run, written in this process. `write` takes rows as (t, y, sig, tau1, tau2)."""

    def __init__(self, csv_path: Path, mcap_path: Path, metadata: dict[str, str] | None = None):
        self._csv = CsvLog(csv_path)
        self._mcap = McapLog(mcap_path, metadata)

    def write(self, parts: list[tuple]) -> None:
        row = row_from_parts
        rows = [row(*p) for p in parts]
        self._csv.write_rows(rows)
        self._mcap.write_rows(rows)

    def close(self) -> None:
        try:
            self._csv.close()
        finally:
            self._mcap.close()


def _writer_process(conn, sender, csv_path, mcap_path, metadata) -> None:
    """Body of the writer process: rows from the pipe until None or end of file, then finish.

    It ignores SIGINT and SIGTERM: a Ctrl-C reaches the whole process group, and the master
    (which stops at a step boundary) tells the writer when to finish; if the master dies, the
    pipe's end of file finishes the files all the same.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    sender.close()  # the forked copy of the master's end: else the pipe never reaches its end
    logs = RowLogs(Path(csv_path), Path(mcap_path), metadata)
    try:
        while True:
            try:
                parts = conn.recv()
            except EOFError:
                break
            if parts is None:
                break
            logs.write(parts)
    finally:
        logs.close()


class RowLogsProcess:
    """The same as RowLogs, written by a second process fed through a pipe, so that JSON
    encoding and MCAP record writing (about 10 us a message in the `mcap` package) run beside
    the control loop instead of inside it."""

    def __init__(self, csv_path: Path, mcap_path: Path, metadata: dict[str, str] | None = None):
        # fork: no re-import of __main__ (a script without a main guard would start itself again)
        ctx = multiprocessing.get_context("fork")
        receiver, self._conn = ctx.Pipe(duplex=False)
        self._proc = ctx.Process(target=_writer_process, name="run-scenario-logs",
                                 args=(receiver, self._conn, str(csv_path), str(mcap_path), metadata))
        self._proc.start()
        receiver.close()

    def write(self, parts: list[tuple]) -> None:
        # The law's signals go as plain tuples: a tuple subclass pickles about four times slower,
        # and the pickling happens in the master's loop.
        self._conn.send([(t, y, tuple(sig), tau1, tau2) for t, y, sig, tau1, tau2 in parts])

    def close(self) -> None:
        try:
            self._conn.send(None)
        except (BrokenPipeError, OSError):
            pass
        finally:
            self._conn.close()
        self._proc.join()
        if self._proc.exitcode != 0:
            raise RuntimeError(f"the log writer process failed (exit code {self._proc.exitcode})")


def open_row_logs(csv_path: Path, mcap_path: Path, metadata: dict[str, str] | None = None, *,
                  separate_process: bool = True):
    """A writer process when one can be started safely, else in-process: not inside a daemonic
    worker (it may not have children), and only from the main thread (forking a process whose
    other threads may hold locks, as in a Dask worker, is not safe)."""
    import sys
    import threading

    if (separate_process and not multiprocessing.current_process().daemon
            and threading.current_thread() is threading.main_thread()):
        for stream in (sys.stdout, sys.stderr):  # else the child would write them out again
            try:
                stream.flush()
            except Exception:
                pass
        try:
            return RowLogsProcess(csv_path, mcap_path, metadata)
        except Exception:  # e.g. no way to start a process here: write in this one
            pass
    return RowLogs(csv_path, mcap_path, metadata)
