"""The guard that drops numba's cache of the compiled walker when any of its sources
changes (numba itself checks a cached function against its own file only)."""

from toe_env.analytic._cache import MARKER, SOURCES, drop_stale_cache


def _tree(tmp_path):
    for source in SOURCES:
        path = tmp_path / source
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(f"# {source}\n")
        cache = path.parent / "__pycache__"
        cache.mkdir(exist_ok=True)
        for suffix in ("nbi", "1.nbc"):
            (cache / f"{path.stem}.f-10.py311.{suffix}").write_bytes(b"x")
        (cache / f"{path.stem}.cpython-311.pyc").write_bytes(b"x")  # not numba's
    return tmp_path


def _numba_files(root):
    return sorted(p.name for p in root.rglob("*.nb[ic]"))


def test_cache_dropped_when_any_source_changes(tmp_path):
    root = _tree(tmp_path)
    assert drop_stale_cache(root)  # no marker yet: whatever is there may be stale
    assert _numba_files(root) == [] and (root / MARKER).is_file()
    assert len(list(root.rglob("*.pyc"))) == len(SOURCES)  # Python's own cache is kept
    _tree(root)  # numba writes its cache again; the sources are as before
    kept = _numba_files(root)
    assert not drop_stale_cache(root) and _numba_files(root) == kept
    (root / "dynamics.py").write_text("# edited\n")  # a dependency of the others
    assert drop_stale_cache(root) and _numba_files(root) == []


def test_missing_sources_never_raise(tmp_path):
    assert drop_stale_cache(tmp_path) is False


def test_sources_are_the_physics_layers_compiled_modules():
    """The guard knows the physics layer only (toe_env/analytic): its sources are files
    there, and every module of the package whose compiled functions numba caches is one
    of them (a cached compiled module elsewhere would escape the guard)."""
    from pathlib import Path

    import toe_env
    import toe_env.analytic

    here = Path(toe_env.analytic.__file__).resolve().parent
    for source in SOURCES:
        assert (here / source).is_file(), source
    package = Path(toe_env.__file__).resolve().parent
    cached = {p.resolve() for p in package.rglob("*.py")
              if "njit(cache=" in p.read_text() and p.name != "_cache.py"}  # (its docstring)
    assert cached <= {(here / s).resolve() for s in SOURCES}
    for path in cached:  # each asks _cache whether a cache folder could be found
        assert "cache=True" not in path.read_text(), path
    assert (here / MARKER).parent.name == "__pycache__"


# A user who can write neither the installed package's folder nor a home folder, with
# NUMBA_CACHE_DIR unset (issue 27): numba's `njit(cache=True)` raised "cannot cache function
# 'eom_terms': no locator available" at import. The package is copied to a folder whose
# __pycache__ cannot be made (a plain file stands in its place: a chmod would not stop root)
# and HOME points below a plain file; a fresh process imports it and compiles one function.
_PROBE = """
import sys, tempfile
if sys.argv[1] == "none":
    tempfile.tempdir = sys.argv[2]  # no writable temporary folder either
import numpy as np
from toe_env.analytic import _cache, gait, integrator
out = np.zeros(1)
gait._clenshaw(np.ones((2, 1)), 0.5, np.zeros(1, dtype=np.int64), out)
print("CACHE", _cache.CACHE, out[0])
"""


def _unwritable_install(tmp_path):
    import shutil
    from pathlib import Path

    import toe_env

    site = tmp_path / "site"
    shutil.copytree(Path(toe_env.__file__).resolve().parent, site / "toe_env",
                    ignore=shutil.ignore_patterns("__pycache__"))
    (site / "toe_env" / "analytic" / "__pycache__").write_text("not a folder\n")
    (tmp_path / "file").write_text("not a folder\n")
    (tmp_path / "tmp").mkdir()


def _probe(tmp_path, mode):
    """Import and compile in a fresh process as that user (``mode`` "none": with no
    writable temporary folder either)."""
    import os
    import subprocess
    import sys

    env = {k: v for k, v in os.environ.items()
           if not k.startswith("NUMBA_") and k not in ("XDG_CACHE_HOME", "PYTHONPATH")}
    env.update(HOME=str(tmp_path / "file" / "home"), PYTHONPATH=str(tmp_path / "site"),
               TMPDIR=str(tmp_path / "tmp"))
    return subprocess.run([sys.executable, "-c", _PROBE, mode, str(tmp_path / "file" / "tmp")],
                          cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600)


def test_unwritable_package_and_home_fall_back_to_a_private_temporary_folder(tmp_path):
    import os

    _unwritable_install(tmp_path)
    run = _probe(tmp_path, "tmp")
    assert run.returncode == 0, run.stderr
    assert "CACHE True 1.5" in run.stdout
    folder = tmp_path / "tmp" / f"toe_env-numba-{os.getuid()}"
    assert f"numba caches the compiled walker in {folder}" in run.stderr
    assert (folder.stat().st_mode & 0o777) == 0o700
    assert list(folder.rglob("gait._clenshaw-*.nbi")), "numba wrote no cache there"
    assert list(folder.rglob(MARKER.split("/")[-1])), "the staleness guard keeps no marker there"
    again = _probe(tmp_path, "tmp")  # the next process finds the folder and says nothing
    assert again.returncode == 0 and "CACHE True" in again.stdout and again.stderr == "", again.stderr


def test_no_writable_folder_at_all_compiles_without_a_cache(tmp_path):
    _unwritable_install(tmp_path)
    run = _probe(tmp_path, "none")
    assert run.returncode == 0, run.stderr
    assert "CACHE False 1.5" in run.stdout
    assert "compiling the walker without a cache" in run.stderr
