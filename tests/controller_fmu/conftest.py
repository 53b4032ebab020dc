"""Fixtures of the controller FMU tests: ArmController.fmu of both FMI versions, built once per
pytest(-xdist) worker into its own temporary folder (the plant FMUs come from tests/conftest.py)."""

import pytest

from fmu_src.controller_build import build_controller_fmu


@pytest.fixture(scope="session")
def controller_fmus(tmp_path_factory):
    """{2: path, 3: path} of freshly built ArmController FMUs."""
    folder = tmp_path_factory.mktemp("controller")
    return {version: build_controller_fmu(version, folder) for version in (2, 3)}


@pytest.fixture(scope="session")
def plant_fmus(fmu2_path, fmu3_path):
    return {2: fmu2_path, 3: fmu3_path}
