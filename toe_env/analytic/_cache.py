"""Keep numba's on-disk cache of the compiled walker in step with all of its sources.

numba checks a cached function against its own file only (a documented limitation): after
an edit of ``dynamics.py`` the cached ``walk_step`` of ``integrator.py``, which has the
dynamics compiled in, would still run the old dynamics, and mixing such stale entries
with fresh ones can even fail at run time. :func:`drop_stale_cache` therefore hashes the
sources of every module whose compiled functions are cached, or compiled into cached
ones, and deletes those modules' cache files when the hash differs from the one stored
beside them. ``dynamics.py``, which every compiled module imports, calls it before its
first compiled function is defined.

It covers the cache numba keeps in the package's ``__pycache__`` folders (an editable or
a writable install). Where numba keeps its cache elsewhere (``NUMBA_CACHE_DIR``, or a
read-only install) delete that cache after editing these files.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

#: The modules with compiled functions, relative to this package's folder
#: (``toe_env/analytic``: the physics layer knows nothing of the layers above it).
SOURCES = ("_generated.py", "dynamics.py", "integrator.py", "gait.py")
MARKER = "__pycache__/numba_sources.sha256"


def drop_stale_cache(root: Path | None = None) -> bool:
    """Delete the numba cache files of :data:`SOURCES` under ``root`` (the
    ``toe_env/analytic`` folder) if the sources changed since the last call; True if it
    deleted. Never raises for file-system trouble (no cache is then kept up to date
    here)."""
    root = Path(__file__).resolve().parent if root is None else Path(root)
    try:
        digest = hashlib.sha256(b"".join((root / s).read_bytes() for s in SOURCES)).hexdigest()
        marker = root / MARKER
        if marker.is_file() and marker.read_text().strip() == digest:
            return False
        for source in SOURCES:
            path = root / source
            for f in (path.parent / "__pycache__").glob(f"{path.stem}.*.nb[ic]"):
                f.unlink(missing_ok=True)
        marker.parent.mkdir(parents=True, exist_ok=True)
        marker.write_text(digest + "\n")
        return True
    except OSError:
        return False
