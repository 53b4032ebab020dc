"""The C driver (driver.c) calls every FMI path of both wrappers directly, under AddressSanitizer
(with LeakSanitizer) and UndefinedBehaviorSanitizer. Needs gcc's libasan and libubsan (Debian:
libasan8, libubsan1; both come with gcc-12's libgcc-12-dev)."""

import os
import subprocess
from pathlib import Path

import pytest

from fmu_src.build import SOURCE_DIR, fmi_headers_dir

HERE = Path(__file__).parent
SANITIZE = ["-fsanitize=address,undefined", "-fno-sanitize-recover=all", "-fno-omit-frame-pointer"]
ENV = dict(os.environ, ASAN_OPTIONS="detect_leaks=1:abort_on_error=0", UBSAN_OPTIONS="print_stacktrace=1")


@pytest.fixture(scope="module")
def driver(tmp_path_factory):
    exe = tmp_path_factory.mktemp("driver") / "driver"
    sources = [SOURCE_DIR / n for n in ("model.c", "integrator.c", "fmi2_wrapper.c", "fmi3_wrapper.c")]
    command = ["gcc", "-std=c99", "-Wall", "-Wextra", "-Werror", "-g", "-O1", *SANITIZE,
               "-DFMI3_OVERRIDE_FUNCTION_PREFIX=1", f"-I{SOURCE_DIR}", f"-I{fmi_headers_dir()}",
               *map(str, sources), str(HERE / "driver.c"), "-o", str(exe), "-lm"]
    done = subprocess.run(command, capture_output=True, text=True)
    assert done.returncode == 0, f"{' '.join(command)}\n{done.stderr}"
    return exe


def test_driver_runs_every_fmi_path_clean_under_asan_and_ubsan(driver):
    done = subprocess.run([str(driver)], capture_output=True, text=True, env=ENV, timeout=120)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "Sanitizer" not in done.stderr and "runtime error" not in done.stderr, done.stderr
    assert "driver: all" in done.stdout and "checks passed" in done.stdout
    assert int(done.stdout.split("all ")[1].split()[0]) > 100000


def test_leak_detection_is_active_in_this_environment(driver):
    """A deliberate leak must be reported, or the clean run above would prove nothing about leaks."""
    done = subprocess.run([str(driver), "--leak"], capture_output=True, text=True, env=ENV, timeout=60)
    assert done.returncode != 0
    assert "LeakSanitizer: detected memory leaks" in done.stderr
