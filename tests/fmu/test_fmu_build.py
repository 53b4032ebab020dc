"""What build-fmu writes: valid model descriptions, the contract's variables, the archive layout,
sources that `fmpy compile` turns into a working binary, and the rebuild rules of ensure_fmu."""

import os
import subprocess
import sys
import time
import zipfile

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu

from fmu_arm import Arm
from fmu_src import build

CONTRACT_VARIABLES = {
    "input": {"tau1", "tau2", "d_ext1", "d_ext2"},
    "output": {"q1", "q2", "dq1", "dq2", "ddq1", "ddq2", "tau_f1", "tau_f2", "tau_d1", "tau_d2"},
    "parameter": {"m1", "m2", "l1", "l2", "lc1", "lc2", "I1", "I2", "g", "m_load", "fv1", "fv2", "fc1", "fc2",
                  "fs1", "fs2", "v_s", "v_t", "q1_start", "q2_start", "dq1_start", "dq2_start", "h_max"}
                 | {f"{k}{i}" for k in ("d_c", "d_a", "d_w", "d_b", "d_v") for i in (1, 2)},
    "independent": {"time"},
}


@pytest.fixture
def fmu_of(fmu2_path, fmu3_path):
    return {2: fmu2_path, 3: fmu3_path}


@pytest.mark.parametrize("version", [2, 3])
def test_validate_fmu_reports_no_problem(fmu_of, version):
    assert validate_fmu(str(fmu_of[version])) == []


@pytest.mark.parametrize("version", [2, 3])
def test_model_description_declares_exactly_the_contract_variables(fmu_of, version):
    md = read_model_description(str(fmu_of[version]))
    assert md.fmiVersion == f"{version}.0"
    assert md.coSimulation.modelIdentifier == "TwoLinkArm"
    declared = {}
    for v in md.modelVariables:
        declared.setdefault(v.causality, set()).add(v.name)
    assert declared == CONTRACT_VARIABLES
    units = {u.name for u in md.unitDefinitions}
    assert all(v.unit in units for v in md.modelVariables)
    assert [o.variable.name for o in md.outputs] == ["q1", "q2", "dq1", "dq2", "ddq1", "ddq2",
                                                     "tau_f1", "tau_f2", "tau_d1", "tau_d2"]


@pytest.mark.parametrize("version,platform", [(2, "linux64"), (3, "x86_64-linux")])
def test_archive_holds_binary_sources_and_documentation(fmu_of, version, platform):
    with zipfile.ZipFile(fmu_of[version]) as zf:
        names = set(zf.namelist())
        assert {"modelDescription.xml", f"binaries/{platform}/TwoLinkArm.so", "documentation/index.html",
                "sources/model.c", "sources/integrator.c", f"sources/fmi{version}_wrapper.c",
                "sources/config.h", "sources/model.h", "sources/integrator.h"} <= names
        assert not any(n.startswith("sources/fmi2Functions") or n.startswith("sources/fmi3Functions") for n in names)
        if version == 3:
            description = zf.read("sources/buildDescription.xml").decode()
            assert 'name="FMI3_OVERRIDE_FUNCTION_PREFIX"' in description
        assert "@INSTANTIATION_TOKEN@" not in zf.read("modelDescription.xml").decode()


def _strip_binaries(src, dst):
    with zipfile.ZipFile(src) as a, zipfile.ZipFile(dst, "w") as b:
        for info in a.infolist():
            if not info.filename.startswith("binaries/"):
                b.writestr(info, a.read(info))


def _trajectory(path, version):
    plant = dict(m_load=1.0, fc1=1.0, fs1=2.0, d_a2=5.0, d_w2=3.0, q1_start=0.4)
    with Arm(path, version, **plant) as arm:
        rows = []
        for k in range(300):
            arm.set(tau1=10 * np.sin(0.03 * k), tau2=-3.0)
            arm.fmu.doStep(k * 1e-3, 1e-3)
            rows.append(arm.get("q1", "q2", "dq1", "dq2"))
    return np.array(rows)


@pytest.mark.parametrize("version", [2, 3])
def test_fmpy_compile_of_the_sources_gives_a_working_binary(fmu_of, tmp_path, version):
    """Strict warnings included (-Wall -Wextra -Wpedantic as errors); FMI 3 must export plain fmi3* names."""
    source_only = tmp_path / "TwoLinkArm.fmu"
    _strip_binaries(fmu_of[version], source_only)
    done = subprocess.run([sys.executable, "-m", "fmpy", "compile", "--all-warnings", "--warning-as-error",
                           str(source_only)], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    assert any(n.startswith("binaries/") and n.endswith("TwoLinkArm.so") for n in zipfile.ZipFile(source_only).namelist())
    recompiled, shipped = _trajectory(source_only, version), _trajectory(fmu_of[version], version)
    assert np.ptp(shipped[:, 0]) > 1e-2
    np.testing.assert_allclose(recompiled, shipped, rtol=1e-12, atol=1e-12)


def test_build_fmu_command_writes_the_requested_version_only(tmp_path):
    done = subprocess.run([sys.executable, "-c", "import sys; from fmu_src.build import main; sys.exit(main())",
                           "--fmi", "3", "--out", str(tmp_path / "out")], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "out" / "fmi3" / "TwoLinkArm.fmu").is_file()
    assert not (tmp_path / "out" / "fmi2").exists()
    assert [p.name for p in (tmp_path / "out" / "fmi3").iterdir()] == ["TwoLinkArm.fmu"]  # nothing left aside


def test_build_fmu_rejects_an_unknown_version():
    done = subprocess.run([sys.executable, "-c", "import sys; from fmu_src.build import main; sys.exit(main())",
                           "--fmi", "4"], capture_output=True, text=True, timeout=60)
    assert done.returncode == 2
    assert "invalid choice: '4'" in done.stderr and "Traceback" not in done.stderr


def test_builds_are_reproducible_byte_for_byte(tmp_path):
    a = build.build_fmus((2,), tmp_path / "a")[2].read_bytes()
    b = build.build_fmus((2,), tmp_path / "b")[2].read_bytes()
    assert a == b


def test_ensure_fmu_builds_when_missing_keeps_a_fresh_one_and_rebuilds_a_stale_one(tmp_path):
    path = build.ensure_fmu(2, tmp_path)
    assert path == tmp_path / "fmi2" / "TwoLinkArm.fmu" and path.is_file()
    built_at = path.stat().st_mtime_ns
    assert build.ensure_fmu(2, tmp_path).stat().st_mtime_ns == built_at  # fresh: untouched
    stale = time.time() - 10 * 365 * 86400
    os.utime(path, (stale, stale))  # now older than every file in fmu_src/
    assert build.ensure_fmu(2, tmp_path).stat().st_mtime > stale + 1
