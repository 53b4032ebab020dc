"""Session fixtures shared by every test folder: the plant FMUs, built from fmu_src/ once per
pytest(-xdist) worker into that worker's own temporary folder (never into the repository's build/)."""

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
