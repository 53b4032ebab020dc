"""Session fixtures shared by every test folder: the plant and controller FMUs, built from fmu_src/
once per pytest(-xdist) worker into that worker's own temporary folder (never into the
repository's build/)."""

import pytest

from fmu_src.build import build_fmus


def _build(tmp_path_factory, version):
    return build_fmus((version,), tmp_path_factory.mktemp(f"fmi{version}"))[version]


@pytest.fixture(scope="session")
def fmu2_path(tmp_path_factory):
    """Path of a freshly built FMI 2.0 Co-Simulation TwoLinkArm.fmu."""
    return _build(tmp_path_factory, 2)


@pytest.fixture(scope="session")
def fmu3_path(tmp_path_factory):
    """Path of a freshly built FMI 3.0 Co-Simulation TwoLinkArm.fmu."""
    return _build(tmp_path_factory, 3)


@pytest.fixture(scope="session")
def plant_fmus(fmu2_path, fmu3_path):
    """{2: path, 3: path} of the plant FMUs."""
    return {2: fmu2_path, 3: fmu3_path}


@pytest.fixture(scope="session")
def controller_fmus(tmp_path_factory):
    """{2: path, 3: path} of freshly built ArmController FMUs, in this worker's own folder."""
    from fmu_src.controller_build import build_controller_fmu

    folder = tmp_path_factory.mktemp("controller")
    return {version: build_controller_fmu(version, folder) for version in (2, 3)}


@pytest.fixture(scope="session", autouse=True)
def scratch_in_the_session_folder(tmp_path_factory):
    """Temporary files of the tests and of the processes they start (Dask's scratch space, a
    killed command's temporary folders) in this session's own folder, which pytest removes,
    never in /tmp for good."""
    import os
    import tempfile

    import dask

    folder = str(tmp_path_factory.mktemp("scratch"))
    saved = {k: os.environ.get(k) for k in ("DASK_TEMPORARY_DIRECTORY", "TMPDIR")}
    os.environ.update(DASK_TEMPORARY_DIRECTORY=folder, TMPDIR=folder)
    tempfile.tempdir = None  # read TMPDIR again
    with dask.config.set({"temporary-directory": folder}):
        yield folder
    for key, value in saved.items():
        if value is None:
            os.environ.pop(key, None)
        else:
            os.environ[key] = value
    tempfile.tempdir = None
