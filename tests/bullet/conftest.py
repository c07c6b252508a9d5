"""Shared fixtures of the PyBullet tests: every test here is marked ``bullet``."""

import pytest


def pytest_collection_modifyitems(config, items):
    for item in items:
        if "tests/bullet/" in str(item.fspath).replace("\\", "/"):
            item.add_marker(pytest.mark.bullet)
