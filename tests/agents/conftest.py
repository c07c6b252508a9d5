"""Fixtures shared by the agents tests."""

import shutil
from pathlib import Path

import pytest


@pytest.fixture
def run_copy(complete_run, tmp_path) -> Path:
    """A copy of the module's ``complete_run`` fixture (a finished training run folder),
    for a test to damage."""
    rd = tmp_path / "run"
    shutil.copytree(complete_run, rd)
    return rd
