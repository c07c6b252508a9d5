"""The repository's layout works both from a plain checkout (``python -m pytest`` with the
repository on ``sys.path``, nothing installed) and from an install."""

from __future__ import annotations

import importlib.resources
from pathlib import Path

import pytest

import toe_env

ROOT = Path(__file__).resolve().parents[1]


def test_urdf_data_package_is_the_one_beside_the_imported_code():
    """``toe_env.urdf`` resolves inside the ``toe_env`` package that was imported, so a
    plain checkout does not need it installed and an editable install of another tree
    cannot hand back that tree's files."""
    files = Path(str(importlib.resources.files("toe_env.urdf")))
    assert files.parent == Path(toe_env.__file__).parent
    for name in ("walker.urdf", "treadmill.urdf", "params.json"):
        assert (files / name).is_file(), name


def test_pyproject_ships_every_package_and_the_urdf_files():
    """Every directory with an ``__init__.py`` under toe_env/ and agents/ is listed as a
    package (setuptools is told the list), and the URDF files are its package data."""
    tomllib = pytest.importorskip("tomllib")  # Python >= 3.11
    conf = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    found = {".".join(p.parent.relative_to(ROOT).parts)
             for top in ("toe_env", "agents") for p in (ROOT / top).rglob("__init__.py")}
    assert set(conf["packages"]) == found
    assert "package-dir" not in conf  # the layout is the package tree itself
    assert {"*.urdf", "*.json"} <= set(conf["package-data"]["toe_env.urdf"])
