"""What the engine tests share: an engine's run of a scenario is our master's run in the engine's
exchange order and on its clock, file for file."""

import json
from pathlib import Path

# What a real loop has, all at once (docs/fmu.md#the-measurement): noise and quantisation on both angles and
# velocities, a delay of two steps and torque limits the transient reaches; as run-scenario --set items.
REALISM = [item for key, value in (("q_noise_std", "1e-4"), ("dq_noise_std", "1e-3"), ("q_resolution", "1e-5"),
                                   ("dq_resolution", "1e-4"), ("measurement_delay", "2"), ("noise_seed", "11"),
                                   ("tau_max1", "150.0"), ("tau_max2", "40.0"))
           for item in ("--set", f"plant.{key}={value}")]


def assert_same_run(ours: Path, theirs: Path, engine: str) -> None:
    """The two result folders hold the same timeseries.csv and run.mcap byte for byte and the
    same summary (wall times aside); `theirs` was run by `engine`."""
    assert (theirs / "timeseries.csv").read_bytes() == (ours / "timeseries.csv").read_bytes()
    assert (theirs / "run.mcap").read_bytes() == (ours / "run.mcap").read_bytes()
    a, b = (json.loads((f / "summary.json").read_text()) for f in (ours, theirs))
    for key in ("wall_time_s", "us_per_step"):
        a.pop(key), b.pop(key)
    assert a == b
    assert f'engine = "{engine}"' in (theirs / "scenario.toml").read_text()
