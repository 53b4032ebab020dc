"""Each FmuPlant hears its own FMU's log messages, and leaves every other logger in the
process alone (FMPy's native logger proxy keeps one logger for the whole process)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from fmpy.fmi1 import FMICallException

from controller.cosim.plant import FmuPlant

REPO = Path(__file__).resolve().parents[2]
WRONG = "{00000000-0000-0000-0000-000000000000}"

# A plant comes and goes, then FMU2Slave with FMPy's default callbacks is refused a wrong
# GUID: FMPy's own logger must print the FMU's message (in a fresh process: if the plant had
# taken over FMPy's proxy, the call would go to a freed callback and may crash).
AFTER_A_PLANT = f"""
import gc, sys
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from controller.cosim.plant import FmuPlant

path, unzipdir = sys.argv[1], sys.argv[2]
with FmuPlant(path, {{}}, stop_time=1.0, fmi=2) as plant:
    plant.read_outputs()
del plant
gc.collect()
fmu = FMU2Slave(guid="{WRONG}", unzipDirectory=extract(path, unzipdir=unzipdir),
                modelIdentifier=read_model_description(path).coSimulation.modelIdentifier)
try:
    fmu.instantiate()
except Exception as exc:
    print("refused:", exc)
"""


def test_fmpy_default_logger_still_works_after_a_plant_is_gone(fmu2_path, tmp_path):
    proc = subprocess.run([sys.executable, "-c", AFTER_A_PLANT, str(fmu2_path), str(tmp_path)],
                          capture_output=True, text=True, timeout=120, cwd=REPO)
    assert proc.returncode == 0, (proc.returncode, proc.stderr[-2000:])
    assert f"[ERROR] wrong GUID {WRONG}" in proc.stdout, proc.stdout
    assert "refused:" in proc.stdout


@pytest.mark.parametrize("version", [2, 3])
def test_two_live_plants_each_keep_their_own_messages(fmu2_path, fmu3_path, version):
    path = fmu2_path if version == 2 else fmu3_path
    with FmuPlant(path, {}, stop_time=1.0, fmi=version) as first, \
            FmuPlant(path, {}, stop_time=1.0, fmi=version) as second:
        before = list(second.messages)
        # Initialisation is over: the FMU refuses to enter it again, and says why.
        with pytest.raises(FMICallException):
            first._fmu.enterInitializationMode()
        assert any("must not be called in the current state" in m for m in first.messages), first.messages
        assert second.messages == before


def test_a_percent_sign_in_a_message_reads_as_one(fmu2_path):
    """FMI 2 messages are printf formats: the FMU doubles a literal '%', the plant reads it once."""
    with FmuPlant(fmu2_path, {}, stop_time=1.0, fmi=2) as plant:
        plant._log(3, b"logStatusError", b"step of 100%% refused")
        assert plant.messages[-1] == "step of 100% refused"


@pytest.mark.parametrize("version", [2, 3])
def test_a_step_refused_inside_the_c_call_still_logs_its_reason(fmu2_path, fmu3_path, version):
    """The stepper calls the FMU without releasing the GIL (ctypes.PYFUNCTYPE); the FMU's
    logger callback, run from inside that call, still reaches the plant, and nothing is
    left raised behind the call (ctypes checks the Python error state after it)."""
    import ctypes

    path = fmu2_path if version == 2 else fmu3_path
    with FmuPlant(path, {}, stop_time=1.0, fmi=version) as plant:
        assert all(f._flags_ & ctypes._FUNCFLAG_PYTHONAPI for f in plant._functions)
        step = plant.stepper()
        assert len(step(0.0, 1e-3, 0.0, 0.0)) == len(plant.read_outputs())
        with pytest.raises(FMICallException):
            step(0.5, 1e-3, 0.0, 0.0)  # not the communication point the FMU is at
        assert "Step" in plant.last_message, plant.messages
