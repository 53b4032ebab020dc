"""run.mcap read by Foxglove's own readers: @mcap/core (the MCAP library Foxglove is built on)
and @foxglove/rosmsg2-serialization (its ROS 2 CDR decoder), installed from the npm registry
at the versions locked in foxglove_reader/package-lock.json and run by Node.js. Every message
of a real run is decoded and compared with timeseries.csv, value for value."""

from __future__ import annotations

import json
import math
import shutil
import subprocess
from pathlib import Path

import pandas as pd
import pytest

from controller.signals import TABLE

READER = Path(__file__).with_name("foxglove_reader")


@pytest.fixture(scope="session")
def foxglove_reader(tmp_path_factory) -> Path:
    """A folder with the locked npm packages installed and the reader script."""
    for tool in ("node", "npm"):
        assert shutil.which(tool), f"{tool} (Node.js) is needed to run Foxglove's MCAP reader"
    folder = tmp_path_factory.mktemp("foxglove_reader")
    for name in ("package.json", "package-lock.json", "read_run.mjs"):
        shutil.copy(READER / name, folder / name)
    subprocess.run(["npm", "ci", "--no-audit", "--no-fund", "--loglevel=error"], cwd=folder, check=True,
                   capture_output=True, timeout=300)
    return folder


def _decode(reader: Path, mcap: Path) -> tuple[list[dict], dict]:
    out = subprocess.run(["node", "read_run.mjs", str(mcap)], cwd=reader, check=True,
                         capture_output=True, text=True, timeout=300).stdout.splitlines()
    return [json.loads(line) for line in out[:-1]], json.loads(out[-1])


def test_foxglove_reads_every_message_of_a_run_with_the_csv_values(foxglove_reader, runs):
    folder = runs["fig19"]
    messages, totals = _decode(foxglove_reader, folder / "run.mcap")
    csv = pd.read_csv(folder / "timeseries.csv", dtype=float)
    by_time = {round(t * 1e9): i for i, t in enumerate(csv["t"])}
    assert totals["stream_messages"] == len(messages) == len(csv) * len(TABLE.topic_fields)
    assert totals["metadata"] == ["scenario"]
    seen = {topic: 0 for topic in TABLE.topic_fields}
    for m in messages:
        assert m["encoding"] == ["ros2msg", "cdr"]
        fields = TABLE.time + TABLE.topic_fields[m["topic"]]
        assert list(m["values"]) == list(fields)  # names and order
        row = csv.iloc[by_time[int(m["log_time"])]]
        for name in fields:
            got, want = float(m["values"][name]), float(row[name])
            assert got == want or (math.isnan(got) and math.isnan(want)), (m["topic"], name)
        seen[m["topic"]] += 1
    assert set(seen.values()) == {len(csv)}
