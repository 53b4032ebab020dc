"""The controller's C driver (driver.c) calls every FMI path of both wrappers directly, under
AddressSanitizer (with LeakSanitizer) and UndefinedBehaviorSanitizer, as tests/fmu does for the
plant: the laws, the refusals, the error state, and 100 000 seeded hostile calls."""

import os
import shutil
import subprocess
from pathlib import Path

import pytest

from fmu_src.build import fmi_headers_dir
from fmu_src.controller_build import source_files

HERE = Path(__file__).parent
SANITIZE = ["-fsanitize=address,undefined", "-fsanitize=float-cast-overflow", "-fno-sanitize-recover=all",
            "-fno-omit-frame-pointer"]
ENV = dict(os.environ, ASAN_OPTIONS="detect_leaks=1:abort_on_error=0", UBSAN_OPTIONS="print_stacktrace=1")


@pytest.fixture(scope="module")
def driver(tmp_path_factory):
    folder = tmp_path_factory.mktemp("controller-driver")
    # flat, as in the FMU's sources/: the wrappers' "config.h" and "model.h" are then the controller's
    files = {**source_files(2), **source_files(3)}
    for name, path in files.items():
        shutil.copyfile(path, folder / name)
    exe = folder / "driver"
    command = ["gcc", "-std=c99", "-Wall", "-Wextra", "-Werror", "-g", "-O1", *SANITIZE,
               "-DFMI3_OVERRIDE_FUNCTION_PREFIX=1", f"-I{folder}", f"-I{fmi_headers_dir()}",
               *(str(folder / n) for n in files if n.endswith(".c")), str(HERE / "driver.c"), "-o", str(exe), "-lm"]
    done = subprocess.run(command, capture_output=True, text=True)
    assert done.returncode == 0, f"{' '.join(command)}\n{done.stderr}"
    return exe


def test_driver_runs_every_fmi_path_and_100000_hostile_calls_clean_under_asan_and_ubsan(driver):
    done = subprocess.run([str(driver)], capture_output=True, text=True, env=ENV, timeout=300)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "Sanitizer" not in done.stderr and "runtime error" not in done.stderr, done.stderr
    assert "driver: all" in done.stdout and "checks passed" in done.stdout
    assert "100000 random calls" in done.stdout and ", 0 violations" in done.stdout, done.stdout


def test_leak_detection_is_active_in_this_environment(driver):
    """A deliberate leak must be reported, or the clean run above would prove nothing about leaks."""
    done = subprocess.run([str(driver), "--leak"], capture_output=True, text=True, env=ENV, timeout=60)
    assert done.returncode != 0
    assert "LeakSanitizer: detected memory leaks" in done.stderr
