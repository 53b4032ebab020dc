"""The C driver (driver.c) calls every FMI path of both wrappers directly, under AddressSanitizer
(with LeakSanitizer) and UndefinedBehaviorSanitizer (tests/sanitized_build.py)."""

from pathlib import Path

import pytest
from sanitized_build import assert_a_leak_is_reported, compile_driver, run_clean

from fmu_src.build import SOURCE_DIR

HERE = Path(__file__).parent


@pytest.fixture(scope="module")
def driver(tmp_path_factory):
    sources = [SOURCE_DIR / n for n in ("model.c", "integrator.c", "fmi2_wrapper.c", "fmi3_wrapper.c")]
    return compile_driver(tmp_path_factory.mktemp("driver") / "driver", sources, SOURCE_DIR, HERE / "driver.c")


def test_driver_runs_every_fmi_path_clean_under_asan_and_ubsan(driver):
    out = run_clean(driver, timeout=120)
    assert int(out.split("all ")[1].split()[0]) > 100000


def test_leak_detection_is_active_in_this_environment(driver):
    assert_a_leak_is_reported(driver)
