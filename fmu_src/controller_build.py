"""Build the ArmController FMU (FMI 2.0 and 3.0 Co-Simulation) beside the plant.

Its sources are the FMI wrappers and instance logic the plant uses (fmu_src/) with the model of
fmu_src/arm_controller/. They are copied flat into one folder, as they stand in the FMU's
``sources/``, and compiled there: what is shipped is what was compiled.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
import zipfile
from pathlib import Path

from fmu_src.build import (CFLAGS, SOURCE_DIR, VERSIONS, ZIP_DATE, BuildError, _create_aside, binary_dir, check_replaceable,
                           default_build_dir, fmi_headers_dir, instantiation_token, package_version)
from fmu_src.controller_sources import (CONTROLLER_DIR, MODEL_IDENTIFIER, documentation_html,
                                        model_description, variables_h)

SHARED = ("fmi2_wrapper.c", "fmi3_wrapper.c", "instance.h")
MODEL_SOURCES = ("model.c", "law.c")
MODEL_HEADERS = ("config.h", "model.h", "law.h", "variables.h")


def source_files(version: int) -> dict[str, Path]:
    """{name in sources/: file in the repository} of one FMI version."""
    files = {name: CONTROLLER_DIR / name for name in MODEL_SOURCES + MODEL_HEADERS}
    files["instance.h"] = SOURCE_DIR / "instance.h"
    files[f"fmi{version}_wrapper.c"] = SOURCE_DIR / f"fmi{version}_wrapper.c"
    return files


def build_description() -> str:
    sources = "\n".join(f'      <SourceFile name="{n}"/>' for n in MODEL_SOURCES + ("fmi3_wrapper.c",))
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<fmiBuildDescription fmiVersion="3.0">
  <BuildConfiguration modelIdentifier="{MODEL_IDENTIFIER}" description="Shared library of the FMI 3.0 Co-Simulation interface">
    <SourceFileSet language="C99">
{sources}
      <PreprocessorDefinition name="FMI3_OVERRIDE_FUNCTION_PREFIX" value="1"/>
    </SourceFileSet>
    <Library name="m" description="the C maths library, on platforms that have it separately"/>
  </BuildConfiguration>
</fmiBuildDescription>
"""


def fmu_path(version: int, build_dir: Path | str | None = None) -> Path:
    """``build_dir/fmi{version}/ArmController.fmu``, beside the plant (default: `default_build_dir()`)."""
    return Path(default_build_dir() if build_dir is None else build_dir) / f"fmi{version}" / f"{MODEL_IDENTIFIER}.fmu"


def build_controller_fmu(version: int, build_dir: Path | str | None = None) -> Path:
    """Build ``build_dir/fmi{version}/ArmController.fmu``; return its path."""
    if version not in VERSIONS:
        raise ValueError(f"FMI version must be one of {VERSIONS}, not {version!r}")
    if shutil.which("gcc") is None:
        raise BuildError("C compiler 'gcc' not found on PATH")
    if (CONTROLLER_DIR / "variables.h").read_text() != variables_h():
        raise BuildError(f"{CONTROLLER_DIR / 'variables.h'}: out of date with controller/controller_fmu.py; "
                         "run python -m fmu_src.controller_sources")
    target = fmu_path(version, build_dir)
    check_replaceable(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    files = source_files(version)
    with tempfile.TemporaryDirectory(prefix="armcontroller-") as tmp:
        src = Path(tmp) / "sources"
        src.mkdir()
        for name, path in files.items():
            shutil.copyfile(path, src / name)
        binary = Path(tmp) / f"{MODEL_IDENTIFIER}.so"
        defines = ("-DFMI3_OVERRIDE_FUNCTION_PREFIX=1",) if version == 3 else ()
        command = ["gcc", *CFLAGS, *defines, f"-I{src}", f"-I{fmi_headers_dir()}",
                   *(str(src / n) for n in files if n.endswith(".c")), "-o", str(binary), "-lm"]
        done = subprocess.run(command, capture_output=True, text=True)
        if done.returncode != 0:
            raise BuildError(f"compiling the {MODEL_IDENTIFIER} FMI {version} binary failed:\n"
                             f"{' '.join(command)}\n{done.stderr}")
        aside = _create_aside(target.parent)
        try:
            with zipfile.ZipFile(aside, "w") as zf:
                def add(name: str, data: bytes, executable: bool = False) -> None:
                    info = zipfile.ZipInfo(name, date_time=ZIP_DATE)
                    info.compress_type = zipfile.ZIP_DEFLATED
                    info.external_attr = (0o755 if executable else 0o644) << 16
                    zf.writestr(info, data)

                add("modelDescription.xml", model_description(version, package_version(), instantiation_token(CONTROLLER_DIR / "config.h")).encode())
                add(f"binaries/{binary_dir(version)}/{MODEL_IDENTIFIER}.so", binary.read_bytes(), executable=True)
                for name in files:
                    add(f"sources/{name}", (src / name).read_bytes())
                if version == 3:
                    add("sources/buildDescription.xml", build_description().encode())
                add("documentation/index.html", documentation_html().encode())
            os.replace(aside, target)
        finally:
            if os.path.exists(aside):
                os.unlink(aside)
    return target
