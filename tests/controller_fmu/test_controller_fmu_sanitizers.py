"""The controller's C driver (driver.c) calls every FMI path of both wrappers directly, under
AddressSanitizer (with LeakSanitizer) and UndefinedBehaviorSanitizer, as tests/fmu does for the
plant: the laws, the refusals, the error state, and 100 000 seeded hostile calls."""

import shutil
from pathlib import Path

import pytest
from sanitized_build import assert_a_leak_is_reported, compile_driver, run_clean

from fmu_src.controller_build import source_files

HERE = Path(__file__).parent


@pytest.fixture(scope="module")
def driver(tmp_path_factory):
    folder = tmp_path_factory.mktemp("controller-driver")
    # flat, as in the FMU's sources/: the wrappers' "config.h" and "model.h" are then the controller's
    files = {**source_files(2), **source_files(3)}
    for name, path in files.items():
        shutil.copyfile(path, folder / name)
    return compile_driver(folder / "driver", [folder / n for n in files if n.endswith(".c")], folder,
                          HERE / "driver.c", sanitize=["-fsanitize=float-cast-overflow"])


def test_driver_runs_every_fmi_path_and_100000_hostile_calls_clean_under_asan_and_ubsan(driver):
    out = run_clean(driver, timeout=300)
    assert "100000 random calls" in out and ", 0 violations" in out, out


def test_leak_detection_is_active_in_this_environment(driver):
    assert_a_leak_is_reported(driver)
