"""Atomic file writes, for every layer (the physics and analysis writers as well as the
agents' runs).

:func:`atomic_write`: the data goes to a temporary file in the same folder
(``.NAME.PID.tmp.EXT``: hidden, so no glob of results picks it up; NAME cut short where the
whole would be too long for the file system), which is fsynced and
then renamed over the final name with ``os.replace``; the folder is fsynced after. A reader
sees the old file or the whole new one, never a truncated one, whatever ends the writer; a
killed write leaves only its temporary file, which :func:`remove_stale_temporaries` clears.
A write that fails (a full disk, a folder that takes no new file) leaves the same: the old
file, and no temporary file; its OSError names the target as its ``filename`` (where it
named the temporary file, or none), and :func:`write_failure` says why, for the caller's
message.
"""

from __future__ import annotations

import errno
import os
import re
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

_TEMPORARY = re.compile(r"\..+\.\d+\.tmp(\.[^.]+)?")


#: The longest file name [bytes] assumed where the file system cannot say (Linux's, macOS's).
NAME_MAX = 255


def name_limit(folder: str | Path) -> int:
    """The longest file name [bytes] the file system of ``folder`` (or of its nearest
    existing ancestor) takes: ``os.pathconf(..., "PC_NAME_MAX")``, else :data:`NAME_MAX`."""
    folder = Path(os.path.abspath(folder))
    for p in (folder, *folder.parents):
        try:
            return int(os.pathconf(p, "PC_NAME_MAX"))
        except (OSError, ValueError, AttributeError):  # missing, too long, not POSIX
            continue
    return NAME_MAX


def name_too_long(path: str | Path) -> str | None:
    """None when every part of ``path`` is a name its file system takes; else, for an error
    message, which part is too long and the limit (:func:`name_limit`)."""
    path = Path(path)
    for part in (path, *path.parents):
        size, limit = len(os.fsencode(part.name)), name_limit(part.parent)
        if size > limit:
            shown = part.name if len(part.name) <= 40 else part.name[:40] + "..."
            return f"the name {shown!r} is {size} bytes long, more than the {limit} allowed"
    return None


def temporary_path(path: str | Path) -> Path:
    """The temporary file beside ``path`` that :func:`atomic_write` writes first
    (``dir/.NAME.PID.tmp.EXT``, keeping the extension, which SB3's savers look at). NAME is
    cut short where the whole would be longer than the folder's file system takes
    (:func:`name_limit`), so any name the target may have, its temporary file may too."""
    path = Path(path)
    suffix = path.suffix if len(path.suffix) <= 16 else ""  # (a dot in a long name)
    tail = f".{os.getpid()}.tmp{suffix}"
    room = name_limit(path.parent) - len(os.fsencode("." + tail))
    stem = path.stem
    while len(os.fsencode(stem)) > room and stem:
        stem = stem[:-1]
    return path.with_name(f".{stem}{tail}")


@contextmanager
def atomic_write(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path beside ``path`` to write the file to; when the block ends
    without an error, that file replaces ``path`` in one rename. On an error the temporary
    file is removed and ``path`` is left as it was; an OSError that named the temporary
    file, or no file, names ``path`` instead."""
    path = Path(path)
    too_long = name_too_long(path)
    if too_long:
        raise OSError(errno.ENAMETOOLONG, too_long, str(path))
    tmp = temporary_path(path)
    try:
        yield tmp
        with open(tmp, "rb+") as f:
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException as exc:
        tmp.unlink(missing_ok=True)
        if isinstance(exc, OSError) and exc.filename in (None, str(tmp), tmp):
            exc.filename = str(path)
        raise
    _fsync_dir(path.parent)


def write_text_atomic(path: str | Path, text: str) -> None:
    """Write ``text`` to ``path`` through :func:`atomic_write`."""
    with atomic_write(path) as tmp:
        tmp.write_text(text)


def write_failure(exc: OSError) -> str:
    """Why a write failed, for an error message that names the file: ``"the disk is full"``
    (ENOSPC), ``"the disk quota is used up"`` (EDQUOT), else the system's words
    (``exc.strerror``, e.g. ``"Permission denied"``) or, without them, ``str(exc)``."""
    if exc.errno == errno.ENOSPC:
        return "the disk is full"
    if exc.errno == errno.EDQUOT:
        return "the disk quota is used up"
    return exc.strerror or str(exc)


def remove_stale_temporaries(folder: str | Path) -> list[Path]:
    """Delete the temporary files that killed :func:`atomic_write` calls left in ``folder``
    (call it only while holding the folder's :class:`RunLock`: a live writer's temporary
    file looks the same). Returns what was deleted."""
    folder = Path(folder)
    if not folder.is_dir():
        return []
    stale = [p for p in folder.iterdir() if _TEMPORARY.fullmatch(p.name) and p.is_file()]
    for p in stale:
        p.unlink(missing_ok=True)
    return stale


def _fsync_dir(folder: Path) -> None:
    fd = os.open(folder, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def savefig_atomic(fig: Any, path: str | Path, **kwargs: Any) -> None:
    """``fig.savefig(path, **kwargs)`` (a matplotlib figure) through :func:`atomic_write`:
    the format follows ``path``'s extension, which the temporary file keeps."""
    with atomic_write(path) as tmp:
        fig.savefig(tmp, **kwargs)
