"""docs/foxglove-layout.json: valid JSON in Foxglove's layout shape, written by
controller.viewing.foxglove, and every message path names a topic and a numeric field that a
real run.mcap has (read back with mcap's own reader and mcap-ros2-support's decoder, as Foxglove
reads its ROS 2 message definitions and CDR messages)."""

from __future__ import annotations

import json
import math
from pathlib import Path

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from controller.viewing.foxglove import layout_json

LAYOUT = Path(__file__).resolve().parents[2] / "docs" / "foxglove-layout.json"


def _leaves(tree) -> list[str]:
    if isinstance(tree, str):
        return [tree]
    assert tree["direction"] in ("row", "column") and 0 < tree["splitPercentage"] < 100
    return _leaves(tree["first"]) + _leaves(tree["second"])


def _fields_by_topic(mcap_path: Path) -> dict[str, dict[str, list]]:
    """topic -> field -> values, of every message in the file."""
    out: dict[str, dict[str, list]] = {}
    with open(mcap_path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _schema, channel, _message, decoded in reader.iter_decoded_messages():
            for key in decoded.__slots__:
                out.setdefault(channel.topic, {}).setdefault(key, []).append(getattr(decoded, key))
    return out


def test_the_committed_layout_is_the_one_the_module_writes():
    assert LAYOUT.read_text() == layout_json()


def test_the_layout_tree_holds_exactly_the_configured_plot_panels():
    layout = json.loads(LAYOUT.read_text())
    panels = _leaves(layout["layout"])
    assert sorted(panels) == sorted(layout["configById"])
    assert all(p.startswith("Plot!") for p in panels)


def test_every_plotted_path_is_a_numeric_field_of_a_real_run_mcap(runs):
    layout = json.loads(LAYOUT.read_text())
    paths = [p["value"] for config in layout["configById"].values() for p in config["paths"]]
    wanted = {"/arm/desired.e1", "/arm/desired.e2", "/controller/torque.tau1",
              "/controller/torque.tau2", "/controller/gains.alpha", "/controller/gains.beta",
              "/controller/gains.lambda", "/controller/gains.b1"}
    assert set(paths) == wanted
    fields = _fields_by_topic(runs["fig19"] / "run.mcap")
    for path in paths:
        topic, _, field = path.rpartition(".")
        assert topic in fields, f"{path}: no topic {topic} in run.mcap"
        values = fields[topic].get(field)
        assert values, f"{path}: no field {field} on {topic}"
        assert all(isinstance(v, float) and math.isfinite(v) for v in values), path
