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
    cached = {p.resolve() for p in package.rglob("*.py") if "cache=True" in p.read_text()}
    assert cached <= {(here / s).resolve() for s in SOURCES}
    assert (here / MARKER).parent.name == "__pycache__"
