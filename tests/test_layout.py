"""The repository's layout (pyproject.toml, toe_env/, agents/, urdf/, tests/) works both from
a plain checkout (``python -m pytest`` with the repository on ``sys.path``, nothing
installed) and from an installed wheel, which carries ``urdf/`` as ``toe_env/urdf/``."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

import toe_env
from toe_env.bullet import urdf_gen

ROOT = Path(__file__).resolve().parents[1]
URDF_FILES = (urdf_gen.WALKER_FILE, urdf_gen.TREADMILL_FILE, urdf_gen.PARAMS_FILE)

# Run in a subprocess: where the imported toe_env finds its URDF folder, and that the
# simulator loads the walker from it.
PROBE = """
import json, toe_env
from toe_env.bullet.sim import BulletSim, urdf_path
from toe_env.bullet.urdf_gen import urdf_dir
from toe_env.bullet.walker import BulletWalker
sim = BulletSim()
try:
    joints = len(BulletWalker(sim).body.joints)
finally:
    sim.close()
print(json.dumps({"package": toe_env.__file__, "urdf_dir": str(urdf_dir()),
                  "walker": urdf_path("walker.urdf"), "joints": joints}))
"""


def _probe(cwd: Path, pythonpath: Path | None = None) -> dict:
    """Run :data:`PROBE` with ``cwd`` first on ``sys.path`` (``python -c``) and, when given,
    ``pythonpath`` next; any PYTHONPATH of the test run is dropped."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    if pythonpath is not None:
        env["PYTHONPATH"] = str(pythonpath)
    out = subprocess.run([sys.executable, "-c", PROBE], cwd=cwd, env=env, capture_output=True,
                         text=True, timeout=120, check=False)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.splitlines()[-1])


def test_the_imported_package_finds_its_urdf_files():
    """Wherever this run imported toe_env from (the checkout, or an install as `pytest`
    after `pip install .` does), the resolver's folder holds the generated files."""
    folder = urdf_gen.urdf_dir()
    here = Path(toe_env.__file__).resolve().parent
    assert folder in (here.parent / "urdf", here / "urdf")
    for name in URDF_FILES:
        assert (folder / name).is_file(), name


@pytest.mark.bullet
def test_a_plain_checkout_finds_urdf_at_the_top_of_the_repository():
    """`python` started in the checkout, nothing installed needed: urdf/ beside
    pyproject.toml is the folder, and the walker loads from it."""
    found = _probe(ROOT)
    assert Path(found["package"]).resolve().parent == ROOT / "toe_env"
    assert Path(found["urdf_dir"]) == ROOT / "urdf"
    assert Path(found["walker"]) == ROOT / "urdf" / urdf_gen.WALKER_FILE
    assert found["joints"] > 0
    assert not (ROOT / "urdf" / "__init__.py").exists()  # data, not a package


def test_pyproject_ships_every_package_and_maps_urdf_into_toe_env():
    """Every directory with an ``__init__.py`` under toe_env/ and agents/ is listed as a
    package (setuptools is told the list), and urdf/ is the package ``toe_env.urdf``
    whose package data are the generated files."""
    tomllib = pytest.importorskip("tomllib")  # Python >= 3.11
    conf = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    found = {".".join(p.parent.relative_to(ROOT).parts)
             for top in ("toe_env", "agents") for p in (ROOT / top).rglob("__init__.py")}
    assert set(conf["packages"]) == found | {"toe_env.urdf"}
    assert conf["package-dir"] == {"toe_env.urdf": "urdf"}
    assert {"*.urdf", "*.json"} <= set(conf["package-data"]["toe_env.urdf"])
    # one copy in the tree (a checkout of the old layout may keep an untracked __pycache__)
    old = ROOT / "toe_env" / "urdf"
    assert not old.exists() or [p.name for p in old.iterdir()] == ["__pycache__"]


@pytest.mark.bullet
def test_the_wheel_carries_the_urdf_files_and_an_install_finds_them(tmp_path):
    """Build the wheel from a copy of the sources (no build/ or egg-info left in the
    checkout; no network: this environment's setuptools builds it), check that it lists
    the files as toe_env/urdf/..., install it into a target folder and probe from outside
    the checkout: that install's own copy is found and loaded."""
    setuptools = pytest.importorskip("setuptools")
    if tuple(int(p) for p in setuptools.__version__.split(".")[:2]) < (70, 1):
        pytest.skip("building the wheel offline needs setuptools >= 70.1 (bdist_wheel built in)")
    src = tmp_path / "src"
    skip = shutil.ignore_patterns("__pycache__", "*.egg-info", "build", "dist")
    for name in ("toe_env", "agents", "urdf"):
        shutil.copytree(ROOT / name, src / name, ignore=skip)
    for name in ("pyproject.toml", "README.md"):
        shutil.copy2(ROOT / name, src / name)
    pip = [sys.executable, "-m", "pip", "--disable-pip-version-check", "-q"]
    subprocess.run([*pip, "wheel", str(src), "--no-deps", "--no-build-isolation", "--no-index",
                    "-w", str(tmp_path / "dist")], check=True, capture_output=True, timeout=300)
    (wheel,) = (tmp_path / "dist").glob("toe_env-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    for name in URDF_FILES:
        assert f"toe_env/urdf/{name}" in names, name
    assert not any(n.startswith("urdf/") for n in names)  # no top-level `urdf` package

    site = tmp_path / "site"
    subprocess.run([*pip, "install", "--no-deps", "--no-index", "--target", str(site), str(wheel)],
                   check=True, capture_output=True, timeout=300)
    outside = tmp_path / "elsewhere"
    outside.mkdir()
    found = _probe(outside, pythonpath=site)
    assert Path(found["package"]).resolve().parent == site.resolve() / "toe_env"
    assert Path(found["urdf_dir"]) == site.resolve() / "toe_env" / "urdf"
    assert Path(found["walker"]).read_text() == (ROOT / "urdf" / urdf_gen.WALKER_FILE).read_text()
    assert found["joints"] > 0
