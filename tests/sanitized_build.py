"""Building and running the C drivers of tests/fmu and tests/controller_fmu under AddressSanitizer
(with LeakSanitizer) and UndefinedBehaviorSanitizer. Needs gcc's libasan and libubsan (Debian:
libasan8, libubsan1; both come with gcc-12's libgcc-12-dev)."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

from fmu_src.build import fmi_headers_dir

SANITIZE = ["-fsanitize=address,undefined", "-fno-sanitize-recover=all", "-fno-omit-frame-pointer"]
ENV = dict(os.environ, ASAN_OPTIONS="detect_leaks=1:abort_on_error=0", UBSAN_OPTIONS="print_stacktrace=1")


def compile_driver(exe: Path, sources, include_dir: Path, driver: Path, sanitize=()) -> Path:
    """gcc: the FMU's C sources and a driver into `exe`, with the sanitizers (and `sanitize`'s
    own flags besides)."""
    command = ["gcc", "-std=c99", "-Wall", "-Wextra", "-Werror", "-g", "-O1", *SANITIZE, *sanitize,
               "-DFMI3_OVERRIDE_FUNCTION_PREFIX=1", f"-I{include_dir}", f"-I{fmi_headers_dir()}",
               *map(str, sources), str(driver), "-o", str(exe), "-lm"]
    done = subprocess.run(command, capture_output=True, text=True)
    assert done.returncode == 0, f"{' '.join(command)}\n{done.stderr}"
    return exe


def run_clean(driver: Path, timeout: float) -> str:
    """The driver's output, after checking it ended well with no sanitizer's report."""
    done = subprocess.run([str(driver)], capture_output=True, text=True, env=ENV, timeout=timeout)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "Sanitizer" not in done.stderr and "runtime error" not in done.stderr, done.stderr
    assert "driver: all" in done.stdout and "checks passed" in done.stdout
    return done.stdout


def assert_a_leak_is_reported(driver: Path) -> None:
    """A deliberate leak must be reported, or a clean run would prove nothing about leaks."""
    done = subprocess.run([str(driver), "--leak"], capture_output=True, text=True, env=ENV, timeout=60)
    assert done.returncode != 0
    assert "LeakSanitizer: detected memory leaks" in done.stderr
