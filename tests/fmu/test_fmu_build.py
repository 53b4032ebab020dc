"""What build-fmu writes: valid model descriptions, the contract's variables, the archive layout,
sources that `fmpy compile` turns into a working binary, and the rebuild rules of ensure_fmu."""

import os
import shutil
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu

from fmu_arm import Arm
from fmu_src import build

CONTRACT_VARIABLES = {
    "input": {"tau1", "tau2", "d_ext1", "d_ext2"},
    "output": {"q1", "q2", "dq1", "dq2", "ddq1", "ddq2", "tau_f1", "tau_f2", "tau_d1", "tau_d2",
               "q1_measured", "q2_measured", "dq1_measured", "dq2_measured"},
    "parameter": {"m1", "m2", "l1", "l2", "lc1", "lc2", "I1", "I2", "g", "m_load", "fv1", "fv2", "fc1", "fc2",
                  "fs1", "fs2", "v_s", "v_t", "q1_start", "q2_start", "dq1_start", "dq2_start", "h_max",
                  "q_noise_std", "dq_noise_std", "q_resolution", "dq_resolution", "noise_seed", "measurement_delay",
                  "tau_max1", "tau_max2"}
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
    assert all(v.unit in units for v in md.modelVariables if v.unit is not None)
    assert [o.variable.name for o in md.outputs] == ["q1", "q2", "dq1", "dq2", "ddq1", "ddq2",
                                                     "tau_f1", "tau_f2", "tau_d1", "tau_d2",
                                                     "q1_measured", "q2_measured", "dq1_measured", "dq2_measured"]


@pytest.mark.parametrize("version,platform", [(2, "linux64"), (3, "x86_64-linux")])
def test_archive_holds_binary_sources_and_documentation(fmu_of, version, platform):
    with zipfile.ZipFile(fmu_of[version]) as zf:
        names = set(zf.namelist())
        assert {"modelDescription.xml", f"binaries/{platform}/TwoLinkArm.so", "documentation/index.html",
                "sources/model.c", "sources/integrator.c", f"sources/fmi{version}_wrapper.c",
                "sources/config.h", "sources/variables.h", "sources/variable_table.h", "sources/model.h",
                "sources/integrator.h", "sources/instance.h"} <= names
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


BUILD_FMU = [sys.executable, "-c", "import sys; from fmu_src.build import main; sys.exit(main())"]


def test_build_fmu_command_writes_the_requested_version_only(tmp_path):
    done = subprocess.run([*BUILD_FMU, "--fmi", "3", "--out", str(tmp_path / "out")], capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "out" / "fmi3" / "TwoLinkArm.fmu").is_file()
    assert not (tmp_path / "out" / "fmi2").exists()
    # the plant and the controller, nothing left aside
    assert sorted(p.name for p in (tmp_path / "out" / "fmi3").iterdir()) == ["ArmController.fmu", "TwoLinkArm.fmu"]


def test_build_fmu_answers_version_and_lists_its_exit_codes():
    from controller import __version__

    version = subprocess.run([*BUILD_FMU, "--version"], capture_output=True, text=True, timeout=60)
    assert (version.returncode, version.stdout.strip()) == (0, f"build-fmu {__version__}")
    usage = subprocess.run([*BUILD_FMU, "--help"], capture_output=True, text=True, timeout=60).stdout
    exit_status = usage.split("exit status:")[1]
    assert [line.split()[0] for line in exit_status.strip().splitlines()] == ["0", "1", "2", "3"]


BAD_COMMAND_LINES = [
    (["--fmi", "4"], "invalid choice: '4'"),
    (["--fmi", "two"], "invalid choice: 'two'"),
    (["--bogus"], "unrecognized arguments: --bogus"),
    (["--out", "{file}"], "--out: "),  # a regular file where the build folder should be
]


@pytest.mark.parametrize("args,message", BAD_COMMAND_LINES, ids=[" ".join(a) for a, _ in BAD_COMMAND_LINES])
def test_build_fmu_refuses_a_bad_command_line_with_one_line_and_exit_2(tmp_path, args, message):
    a_file = tmp_path / "not-a-folder"
    a_file.write_text("keep me")
    done = subprocess.run([*BUILD_FMU, *(x.format(file=a_file) for x in args)], capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 2, done.stderr
    assert message in done.stderr and "Traceback" not in done.stderr
    assert a_file.read_text() == "keep me"


@pytest.mark.parametrize("umask", [0o022, 0o077], ids=oct)
def test_the_fmu_gets_the_permissions_of_the_users_umask(tmp_path, umask):
    """As any file the user creates: 0666 less the umask (a temporary file aside would be 0600)."""
    script = (f"import os; os.umask({umask}); from fmu_src.build import build_fmus; "
              f"print(oct(os.stat(build_fmus((2,), {str(tmp_path)!r})[2]).st_mode & 0o777))")
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert int(done.stdout.strip(), 8) == 0o666 & ~umask


def _where_ensure_fmu_builds(python_path, cwd, cache):
    """ensure_fmu(2) without a build folder, run from `cwd` with `python_path` first on the path."""
    env = dict(os.environ, PYTHONPATH=str(python_path), XDG_CACHE_HOME=str(cache))
    script = ("import fmu_src, fmu_src.build as b; p = b.ensure_fmu(2); "
              "print(fmu_src.__file__); print(p); print(p.stat().st_mtime_ns)")
    done = subprocess.run([sys.executable, "-c", script], cwd=cwd, env=env, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    module, path, mtime = done.stdout.split()
    assert Path(module).parent == Path(python_path) / "fmu_src"  # the copy under test was imported
    return Path(path), int(mtime)


def _copy_sources(to):
    shutil.copytree(build.SOURCE_DIR, to / "fmu_src", ignore=shutil.ignore_patterns("__pycache__"))


def test_ensure_fmu_in_a_checkout_builds_into_its_build_folder_from_any_directory(tmp_path):
    checkout = tmp_path / "checkout"
    _copy_sources(checkout)
    shutil.copy(build.SOURCE_DIR.parent / "pyproject.toml", checkout)
    (tmp_path / "elsewhere" / "deeper").mkdir(parents=True)
    first = _where_ensure_fmu_builds(checkout, tmp_path / "elsewhere", tmp_path / "cache")
    again = _where_ensure_fmu_builds(checkout, tmp_path / "elsewhere" / "deeper", tmp_path / "cache")
    assert first[0] == checkout / "build" / "fmi2" / "TwoLinkArm.fmu"
    assert again == first  # found, not rebuilt
    assert not (tmp_path / "elsewhere" / "build").exists() and not (tmp_path / "cache").exists()


def test_ensure_fmu_of_an_installed_copy_builds_into_a_per_user_cache_from_any_directory(tmp_path):
    site = tmp_path / "site-packages"
    _copy_sources(site)
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    first = _where_ensure_fmu_builds(site, tmp_path / "a", tmp_path / "cache")
    again = _where_ensure_fmu_builds(site, tmp_path / "b", tmp_path / "cache")
    assert first[0].is_relative_to(tmp_path / "cache" / "twolink-robust-fuzzy")
    assert first[0].parts[-2:] == ("fmi2", "TwoLinkArm.fmu")
    assert again == first
    assert not (tmp_path / "a" / "build").exists() and not (site / "build").exists()


def test_this_checkout_builds_into_its_own_build_folder():
    assert build.default_build_dir() == build.SOURCE_DIR.parent / "build"
    assert build.fmu_path(3) == build.SOURCE_DIR.parent / "build" / "fmi3" / "TwoLinkArm.fmu"


def test_build_refuses_generated_files_that_disagree_with_the_table(tmp_path):
    site = tmp_path / "site"
    _copy_sources(site)
    header = site / "fmu_src" / "variable_table.h"
    text = header.read_text()
    assert "{ VR_m1, POSITIVE, HUGE_VAL }" in text
    header.write_text(text.replace("{ VR_m1, POSITIVE, HUGE_VAL }", "{ VR_m1, ANY_FINITE, HUGE_VAL }"))
    done = subprocess.run([*BUILD_FMU, "--out", str(tmp_path / "out")], env=dict(os.environ, PYTHONPATH=str(site)),
                          cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert done.returncode == 1
    assert "variable_table.h: out of date with fmu_src/variables.py" in done.stderr
    assert not (tmp_path / "out").exists()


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
