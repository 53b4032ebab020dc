"""A worker process freezes its long-lived heap once, after its first point, and a point's
garbage stays collectable (run in a fresh interpreter: a freeze is for the whole process)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]

PROBE = """
import gc, hashlib, json, sys
from pathlib import Path
from controller.cosim import load_scenario, override
from controller.sweep.task import run_point

fmu = Path(sys.argv[1]); content = fmu.read_bytes(); sha = hashlib.sha256(content).hexdigest()
source = str(Path(sys.argv[2]) / "scenarios" / "fig11.toml")
scenario = override(load_scenario(source), {"run.duration": 0.05, "run.settling_time": 0.02}).to_dict()
frozen = [gc.get_freeze_count()]
statuses = []
for _ in range(3):
    statuses.append(run_point(scenario, source, content, sha, str(fmu), False)["status"])
    frozen.append(gc.get_freeze_count())
# garbage made after the freeze (a reference cycle) is still found by the collector
cycle = []; cycle.append(cycle); del cycle
print(json.dumps({"frozen": frozen, "statuses": statuses, "collected": gc.collect()}))
"""


def test_first_point_freezes_the_heap_once_and_later_garbage_is_still_collected(fmu2_path):
    proc = subprocess.run([sys.executable, "-c", PROBE, str(fmu2_path), str(REPO)],
                          capture_output=True, text=True, timeout=300, cwd=REPO)
    assert proc.returncode == 0, proc.stderr
    seen = json.loads(proc.stdout.splitlines()[-1])
    assert seen["statuses"] == ["ok"] * 3
    before, *after = seen["frozen"]
    assert before == 0
    assert after[0] > 10_000  # the interpreter, numpy, FMPy, our modules: all of it
    assert after[0] == after[1] == after[2]  # once: what later points leave alive stays collectable
    assert seen["collected"] >= 1
