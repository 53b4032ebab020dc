"""The Foxglove layout of docs/foxglove-layout.json: run.mcap's tracking errors, torques and
gains already plotted, each gain on its fuzzy output's universe (controller/fuzzy/rules.py).

Built from the MCAP topics of controller/cosim/logs.py, so the layout names what the logs
write; `python -m controller.viewing.foxglove > docs/foxglove-layout.json` writes it again.
"""

from __future__ import annotations

import json

from controller.cosim.logs import TOPICS
from controller.fuzzy.rules import OUTPUT_UNIVERSES
from controller.signals import TABLE


def _topic_of(field: str) -> str:
    return next(topic for topic, fields in TOPICS.items() if field in fields)


def _plot(title: str, fields: tuple[str, ...], y_range: tuple[float, float] | None = None) -> dict:
    """A Foxglove Plot panel's config: one series per field, against the log time (the
    simulated time, docs/formats.md)."""
    config = {
        "foxglovePanelTitle": title,
        "title": title,
        "paths": [{"value": f"{_topic_of(f)}.{f}", "enabled": True, "timestampMethod": "receiveTime",
                   "label": f"{f} ({TABLE.by_name[f].unit})"} for f in fields],
        "showXAxisLabels": True,
        "showYAxisLabels": True,
        "showLegend": True,
        "legendDisplay": "floating",
        "showPlotValuesInLegend": True,
        "isSynced": True,
        "xAxisVal": "timestamp",
        "sidebarDimension": 240,
    }
    if y_range is not None:
        config["minYValue"], config["maxYValue"] = y_range
    return config


def _split(direction: str, items: list) -> dict | str:
    """A mosaic tree giving each item an equal share along `direction` ("row" or "column")."""
    if len(items) == 1:
        return items[0]
    return {"direction": direction, "first": items[0], "second": _split(direction, items[1:]),
            "splitPercentage": round(100 / len(items), 2)}


def layout() -> dict:
    """The layout as Foxglove exports it (configById, layout tree, playback settings)."""
    panels = {"Plot!errors": _plot("tracking errors (rad)", ("e1", "e2")),
              "Plot!torques": _plot("torques (N m)", ("tau1", "tau2"))}
    gains = []
    for name, universe in OUTPUT_UNIVERSES.items():
        panels[f"Plot!gain_{name}"] = _plot(f"{name} on its universe {list(universe)}", (name,), universe)
        gains.append(f"Plot!gain_{name}")
    return {
        "configById": panels,
        "globalVariables": {},
        "userNodes": {},
        "linkedGlobalVariables": [],
        "playbackConfig": {"speed": 1},
        "layout": _split("column", ["Plot!errors", "Plot!torques", _split("row", gains)]),
    }


def layout_json() -> str:
    return json.dumps(layout(), indent=2) + "\n"


if __name__ == "__main__":
    print(layout_json(), end="")
