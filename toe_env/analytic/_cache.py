"""Where numba keeps its on-disk cache of the compiled walker, and keeping it in step with
all of the walker's sources.

Where (:func:`choose_cache_dir`). numba looks for a cache folder per function, in order:
``NUMBA_CACHE_DIR``; the source file's ``__pycache__`` if it can write there; its user-wide
folder (``$XDG_CACHE_HOME/numba``, else ``~/.cache/numba``). When none can be written (a
system install used by an account whose HOME does not exist, a container run as
non-root), ``njit(cache=True)`` raises ``RuntimeError: cannot cache function ...: no
locator available`` as the function is defined, i.e. at import. So, before the first
compiled function is defined, and only when ``NUMBA_CACHE_DIR`` is unset and the
package's ``__pycache__`` cannot be written, this module picks a writable per-user folder
itself (``$XDG_CACHE_HOME/toe_env/numba``, ``~/.cache/toe_env/numba``, else
``<tempdir>/toe_env-numba-<uid>``, a folder of this user only) and hands it to numba as
``NUMBA_CACHE_DIR``, saying so in one line on stderr when it makes that folder; if none
can be written, the walker is compiled without a cache (:data:`CACHE` is False, said on
stderr at each import: every process then compiles afresh).

The folder goes both into ``os.environ`` and ``numba.config.CACHE_DIR``: numba reads
``config.CACHE_DIR`` when a cached function is defined, but every compilation runs
``numba.core.config.reload_config()``, which re-reads all ``NUMBA_*`` variables from the
environment whenever one of them changed, so a value set in ``numba.config`` alone would be
lost for functions defined after such a change (and worker processes inherit the
environment, so they do not search again).

Staleness (:func:`drop_stale_cache`). numba checks a cached function against its own
file only (a documented limitation): after an edit of ``dynamics.py`` the cached
``walk_step`` of ``integrator.py``, which has the dynamics compiled in, would still run the
old dynamics, and mixing such stale entries with fresh ones can even fail at run time.
:func:`drop_stale_cache` therefore hashes the sources of every module whose compiled
functions are cached, or compiled into cached ones, and deletes those modules' cache files
when the hash differs from the one stored beside them, in whichever folder numba uses for
them (the package's ``__pycache__``, or ``NUMBA_CACHE_DIR``'s subfolder for this package,
the fallback included). ``dynamics.py``, which every compiled module imports, calls
:func:`configure` before its first compiled function is defined.
"""

from __future__ import annotations

import hashlib
import os
import stat
import sys
import tempfile
from pathlib import Path

#: The modules with compiled functions, relative to this package's folder
#: (``toe_env/analytic``: the physics layer knows nothing of the layers above it).
SOURCES = ("_generated.py", "dynamics.py", "integrator.py", "gait.py")
#: The hash of :data:`SOURCES`' contents, in the cache folder beside numba's files.
MARKER_NAME = "numba_sources.sha256"
MARKER = f"__pycache__/{MARKER_NAME}"

#: Whether the compiled functions are cached on disk (:func:`configure` sets it; the
#: compiled modules pass it as ``njit(cache=CACHE)``).
CACHE = True


def _writable_dir(path: Path) -> bool:
    """Whether ``path`` exists or can be made and a file can be written in it (numba's own
    check; it also holds for root on a read-only mount)."""
    try:
        path.mkdir(parents=True, exist_ok=True)
        tempfile.TemporaryFile(dir=path).close()
        return True
    except OSError:
        return False


def _private_dir(path: Path) -> bool:
    """Whether ``path`` (made with mode 0700 if missing) is this user's own and writable by
    no one else: numba's cache files are pickles, which nobody else may plant in a shared
    temporary folder."""
    try:
        path.mkdir(mode=0o700, parents=True, exist_ok=True)
        st = path.lstat()
        return (stat.S_ISDIR(st.st_mode) and st.st_uid == os.getuid()
                and not st.st_mode & (stat.S_IWGRP | stat.S_IWOTH) and _writable_dir(path))
    except OSError:
        return False


def fallback_dirs() -> list[Path]:
    """The per-user folders tried, in order, when the package's ``__pycache__`` cannot be
    written: the XDG cache folder (``$XDG_CACHE_HOME``, else ``~/.cache``), then the
    system's temporary folder."""
    out = []
    xdg = os.environ.get("XDG_CACHE_HOME", "")
    if os.path.isabs(xdg):  # (the XDG spec: a relative value is to be ignored)
        out.append(Path(xdg) / "toe_env" / "numba")
    home = os.path.expanduser("~")
    if home != "~" and os.path.isabs(home):
        out.append(Path(home) / ".cache" / "toe_env" / "numba")
    out.append(Path(tempfile.gettempdir()) / f"toe_env-numba-{os.getuid()}")
    return out


def choose_cache_dir(root: Path) -> tuple[Path | None, str | None]:
    """The folder numba will keep ``root``'s compiled functions in (``root`` is the
    ``toe_env/analytic`` folder), and the ``NUMBA_CACHE_DIR`` to set for that (None: keep
    numba's own choice). ``(None, None)``: no folder can be written, compile without a
    cache. Changes no setting (it makes the fallback folder it picks)."""
    from numba.core import config
    from numba.core.caching import UserProvidedCacheLocator

    def subfolder(base: str | Path) -> Path:  # numba's layout under NUMBA_CACHE_DIR
        return Path(base) / UserProvidedCacheLocator.get_suitable_cache_subpath(str(root / SOURCES[0]))

    user_dir = getattr(config, "CACHE_DIR", "")  # (set by numba's config loader)
    if user_dir:  # set by the user (the environment or .numba_config.yaml)
        return subfolder(user_dir), None
    if _writable_dir(root / "__pycache__"):
        return root / "__pycache__", None
    for base in fallback_dirs():
        if _private_dir(base):
            return subfolder(base), str(base)
    return None, None


def configure(root: Path | None = None) -> bool:
    """Pick the cache folder (:func:`choose_cache_dir`), hand a fallback to numba, drop
    stale cache files there (:func:`drop_stale_cache`); sets and returns :data:`CACHE`.
    Call before the first compiled function is defined."""
    global CACHE
    root = Path(__file__).resolve().parent if root is None else Path(root)
    existed = {base for base in fallback_dirs() if base.is_dir()}
    folder, cache_dir = choose_cache_dir(root)
    if cache_dir is not None:
        from numba.core import config

        os.environ["NUMBA_CACHE_DIR"] = cache_dir
        setattr(config, "CACHE_DIR", cache_dir)  # noqa: B010 (numba's config sets it by name)
        if Path(cache_dir) not in existed:  # said once, when the folder is made
            print(f"toe_env: cannot write {root / '__pycache__'}; numba caches the compiled walker "
                  f"in {cache_dir} (set NUMBA_CACHE_DIR to choose)", file=sys.stderr)
    elif folder is None:
        print(f"toe_env: no writable folder for numba's cache (tried {root / '__pycache__'} and "
              f"{', '.join(map(str, fallback_dirs()))}); compiling the walker without a cache "
              "(set NUMBA_CACHE_DIR to keep one)", file=sys.stderr)
    CACHE = folder is not None
    if folder is not None:
        drop_stale_cache(root, folder)
    return CACHE


def drop_stale_cache(root: Path | None = None, cache: Path | None = None) -> bool:
    """Delete the numba cache files of :data:`SOURCES` (under ``root``, the
    ``toe_env/analytic`` folder) from the folder ``cache`` (default: ``root/__pycache__``)
    if the sources changed since the last call; True if it deleted. Never raises for
    file-system trouble (no cache is then kept up to date here)."""
    root = Path(__file__).resolve().parent if root is None else Path(root)
    cache = root / "__pycache__" if cache is None else Path(cache)
    try:
        digest = hashlib.sha256(b"".join((root / s).read_bytes() for s in SOURCES)).hexdigest()
        marker = cache / MARKER_NAME
        if marker.is_file() and marker.read_text().strip() == digest:
            return False
        for source in SOURCES:
            for f in cache.glob(f"{Path(source).stem}.*.nb[ic]"):
                f.unlink(missing_ok=True)
        cache.mkdir(parents=True, exist_ok=True)
        marker.write_text(digest + "\n")
        return True
    except OSError:
        return False
