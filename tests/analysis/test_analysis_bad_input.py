"""Bad input to the analysis functions is refused with a ValueError that names it."""

import pytest

from controller.analysis import runs
from controller.analysis.loading import load_timeseries
from controller.analysis.persistent import simulate_persistent
from controller.analysis.plant import PlantModel
from controller.cosim import build_law


def _persistent_with(torque_from):
    law = build_law(runs.load_with_overrides("fig11", {"run.duration": 0.01}))
    return simulate_persistent(PlantModel(), law, 0.01, torque_from=torque_from)


@pytest.mark.parametrize("call, named", [
    (lambda tmp: PlantModel.from_parameters({"m3": 1.0}), "m3"),
    (lambda tmp: PlantModel.from_parameters({"fv3": 0.1, "m1": 10.0}), "fv3"),
    (lambda tmp: PlantModel.from_parameters({"dq3_start": 0.0}), "dq3_start"),
    (lambda tmp: load_timeseries(tmp, "parquet"), "parquet"),
    (lambda tmp: _persistent_with("later"), "torque_from"),
], ids=["unknown arm parameter", "unknown per-joint parameter", "unknown start value",
        "unknown time-series source", "unknown torque order"])
def test_bad_input_is_refused_naming_it(tmp_path, call, named):
    with pytest.raises(ValueError, match=named):
        call(tmp_path)
