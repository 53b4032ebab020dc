"""Fixtures of the co-simulation tests (the FMU fixtures fmu2_path / fmu3_path come from
tests/conftest.py)."""

from __future__ import annotations

import pytest

from cosim_helpers import write_scenario_copy


@pytest.fixture
def scenario_copy(tmp_path):
    """scenario_copy("fig5", {"run.duration": 1.0}) -> path of a validated copy, same stem."""

    def make(name: str, changes: dict | None = None, folder: str = "scenarios"):
        return write_scenario_copy(tmp_path / folder, name, changes)

    return make
