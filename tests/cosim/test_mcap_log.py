"""run.mcap as controller.cosim.mcap_log writes it, read back by the mcap package's readers and
decoded by mcap-ros2-support (as Foxglove reads ROS 2 message definitions and CDR): every value
bit for bit, NaN and infinities included, log times, sequence, metadata, indexes that point
at their messages, files that do not depend on how rows were grouped, unfinished files."""

from __future__ import annotations

import io
import math
import struct

import numpy as np
import pytest
import zstandard
from mcap.exceptions import EndOfFile
from mcap.reader import NonSeekingReader, make_reader
from mcap.records import Chunk, Message, MessageIndex
from mcap.stream_reader import StreamReader
from mcap_ros2.decoder import DecoderFactory

from controller.cosim.logs import CSV_COLUMNS, TOPICS
from controller.cosim.mcap_log import McapLog

METADATA = {"scenario": "test", "description": "rows of every kind"}


def _rows(n: int, seed: int = 1) -> np.ndarray:
    """Rows in CSV column order, t = k * 1e-3, the other columns doubles of every kind."""
    rng = np.random.default_rng(seed)
    rows = rng.integers(0, 2 ** 64, (n, len(CSV_COLUMNS)), dtype=np.uint64).view(np.float64)
    rows[:, 0] = np.arange(n) * 1e-3
    rows[::7, 3] = math.nan
    rows[::11, 5] = math.inf
    rows[::13, 6] = -math.inf
    rows[::17, 7] = -0.0
    return rows


def _write(path, rows: np.ndarray, block: int, **options) -> None:
    log = McapLog(path, METADATA, **options)
    for i in range(0, len(rows), block):
        log.write_rows(rows[i:i + block])
    log.close()


def _bits(x: float) -> bytes:
    return struct.pack("<d", x)


def test_every_value_log_time_and_sequence_is_read_back_as_written(tmp_path):
    rows = _rows(1500)
    _write(tmp_path / "run.mcap", rows, 400, chunk_size=64 * 1024)
    column = {name: i for i, name in enumerate(CSV_COLUMNS)}
    seen = {topic: 0 for topic in TOPICS}
    with open(tmp_path / "run.mcap", "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        assert reader.get_header().library.startswith("twolink-robust-fuzzy ")
        assert [(m.name, m.metadata) for m in reader.iter_metadata()] == [("scenario", METADATA)]
        stats = reader.get_summary().statistics
        assert stats.message_count == 6 * len(rows) and stats.chunk_count > 2
        assert stats.message_end_time == round(rows[-1, 0] * 1e9)
        for _, channel, message, decoded in reader.iter_decoded_messages(log_time_order=False):
            k = message.sequence
            assert k == seen[channel.topic]
            seen[channel.topic] += 1
            assert message.log_time == message.publish_time == round(rows[k, 0] * 1e9)
            fields = ("t",) + TOPICS[channel.topic]
            assert list(decoded.__slots__) == list(fields)
            assert [_bits(getattr(decoded, n)) for n in fields] == [_bits(rows[k, column[n]]) for n in fields]
    assert set(seen.values()) == {len(rows)}


def test_the_file_is_the_same_however_the_rows_were_grouped(tmp_path):
    rows = _rows(1000, seed=2)
    files = []
    for i, block in enumerate((1, 7, 333, 1000)):
        _write(tmp_path / f"{i}.mcap", rows, block, chunk_size=16 * 1024)
        files.append((tmp_path / f"{i}.mcap").read_bytes())
    assert all(f == files[0] for f in files)


def test_each_message_index_entry_points_at_a_message_of_its_channel_and_time(tmp_path):
    rows = _rows(700, seed=3)
    _write(tmp_path / "run.mcap", rows, 100, chunk_size=32 * 1024)
    with open(tmp_path / "run.mcap", "rb") as f:
        records = list(StreamReader(f, emit_chunks=True, validate_crcs=True).records)
    checked = 0
    chunk = None
    for record in records:
        if isinstance(record, Chunk):
            chunk = zstandard.ZstdDecompressor().decompress(record.data, max_output_size=record.uncompressed_size)
            assert len(chunk) == record.uncompressed_size
        elif isinstance(record, MessageIndex):
            for log_time, offset in record.records:
                message = next(iter(StreamReader(io.BytesIO(chunk[offset:]), skip_magic=True).records))
                assert isinstance(message, Message)
                assert message.channel_id == record.channel_id and message.log_time == log_time
                checked += 1
    assert checked == 6 * len(rows)


def test_an_unfinished_file_holds_every_whole_chunk_written_so_far(tmp_path):
    rows = _rows(1000, seed=4)
    log = McapLog(tmp_path / "run.mcap", METADATA, chunk_size=16 * 1024)
    log.write_rows(rows)
    log.flush()
    with open(tmp_path / "run.mcap", "rb") as f:
        with pytest.raises(Exception):
            make_reader(f).get_summary()  # no summary yet
        f.seek(0)
        sequences = []
        with pytest.raises(EndOfFile):  # where the writer will go on
            for _, _, message in NonSeekingReader(f).iter_messages(log_time_order=False):
                sequences.append(message.sequence)
    whole = len(sequences) // 6
    assert 0 < whole < len(rows) and sequences[::6] == list(range(whole))
    log.close()
    with open(tmp_path / "run.mcap", "rb") as f:
        assert make_reader(f).get_summary().statistics.message_count == 6 * len(rows)
