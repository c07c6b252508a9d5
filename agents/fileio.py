"""Files that runs write and share: atomic writes, one lock per run directory, and a check
that an output folder can be written before any work starts.

Atomic writes (:func:`atomic_write`): the data goes to a temporary file in the same folder
(``.NAME.PID.tmp.EXT``: hidden, so no glob of results picks it up), which is fsynced and
then renamed over the final name with ``os.replace``; the folder is fsynced after. A reader
sees the old file or the whole new one, never a truncated one, whatever ends the writer; a
killed write leaves only its temporary file, which :func:`remove_stale_temporaries` clears.

Locks (:class:`RunLock`): ``fcntl.flock`` on ``<folder>.lock`` beside the folder (beside,
not inside: a run dir may be deleted and made again while its lock is held). The lock file
holds the holder's pid, host, start time and command line, for the message of whoever is
refused. The kernel drops a flock when its process ends, SIGKILL included, so a lock that
can be taken means its last owner is gone. The lock file is never deleted (deleting it
would let two processes lock two different files of the same name). flock excludes
processes on one host; on a network file system shared by several hosts it may not.
"""

from __future__ import annotations

import fcntl
import json
import os
import re
import socket
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path


class OutputPathError(ValueError):
    """An output folder that cannot be written; the message names the flag and the path."""


class RunLockedError(ValueError):
    """A run directory held by another live process; the message names the holder."""


# --------------------------------------------------------------------------------------
# Atomic writes.

_TEMPORARY = re.compile(r"\..+\.\d+\.tmp(\.[^.]+)?")


def temporary_path(path: str | Path) -> Path:
    """The temporary file beside ``path`` that :func:`atomic_write` writes first
    (``dir/.NAME.PID.tmp.EXT``, keeping the extension, which SB3's savers look at)."""
    path = Path(path)
    return path.with_name(f".{path.stem}.{os.getpid()}.tmp{path.suffix}")


@contextmanager
def atomic_write(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path beside ``path`` to write the file to; when the block ends
    without an error, that file replaces ``path`` in one rename. On an error the temporary
    file is removed and ``path`` is left as it was."""
    path = Path(path)
    tmp = temporary_path(path)
    try:
        yield tmp
        with open(tmp, "rb+") as f:
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    _fsync_dir(path.parent)


def write_text_atomic(path: str | Path, text: str) -> None:
    """Write ``text`` to ``path`` through :func:`atomic_write`."""
    with atomic_write(path) as tmp:
        tmp.write_text(text)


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


# --------------------------------------------------------------------------------------
# Output folders.

def check_writable_dir(path: str | Path, flag: str) -> Path:
    """Make sure ``path`` is a folder this process can create files in, before any work
    starts: creates it and its missing parents, then writes and deletes a probe file.
    Raises :class:`OutputPathError` naming ``flag`` (e.g. ``"--out"``) and the path when a
    file stands where a folder should be or the folder cannot be made or written."""
    path = Path(path)
    for p in (path, *path.parents):
        if p.exists() or p.is_symlink():
            if not p.is_dir():
                where = "is a file" if p == path else f"lies under the file {p}"
                raise OutputPathError(f"{flag} {path}: {where}, not a folder")
            break
    try:
        path.mkdir(parents=True, exist_ok=True)
        probe = temporary_path(path / "write-probe")
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as exc:
        raise OutputPathError(f"{flag} {path}: cannot write there ({exc.strerror or exc})") \
            from None
    return path


# --------------------------------------------------------------------------------------
# Run-directory locks.

# lock file -> [fd, depth]: the locks this process holds (a RunLock taken again by its own
# process, e.g. compare's lock around train's, only counts up).
_held: dict[Path, list[int]] = {}


class RunLock:
    """An exclusive lock on the folder ``path`` for this process (see the module
    docstring); a context manager. ``acquire`` refuses at once, with
    :class:`RunLockedError` naming the holder, when another live process holds it.
    Re-entrant within one process."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        where = Path(os.path.abspath(self.path))     # "." and "run/" have a name too
        self.lock_file = where.with_name(where.name + ".lock")

    def __enter__(self) -> RunLock:
        self.acquire()
        return self

    def __exit__(self, *exc) -> None:
        self.release()

    def _key(self) -> Path:
        # one key per folder however it is spelled (symlinked parents included)
        return self.lock_file.parent.resolve() / self.lock_file.name

    def acquire(self) -> None:
        self.lock_file.parent.mkdir(parents=True, exist_ok=True)
        key = self._key()
        if key in _held:
            _held[key][1] += 1
            return
        fd = os.open(self.lock_file, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = _describe_holder(os.pread(fd, 65536, 0))
            os.close(fd)
            raise RunLockedError(f"{self.path} is in use by {holder} (lock {self.lock_file}); "
                                 "run again when that process has ended") from None
        from .train import command_line

        info = {"pid": os.getpid(), "host": socket.gethostname(),
                "started": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
                "command": command_line()}
        os.ftruncate(fd, 0)
        os.pwrite(fd, (json.dumps(info) + "\n").encode(), 0)
        os.fsync(fd)
        _held[key] = [fd, 1]

    def release(self) -> None:
        key = self._key()
        entry = _held.get(key)
        if entry is None:
            raise RuntimeError(f"{self.lock_file} is not held by this process")
        entry[1] -= 1
        if entry[1] == 0:
            del _held[key]
            os.ftruncate(entry[0], 0)
            fcntl.flock(entry[0], fcntl.LOCK_UN)
            os.close(entry[0])


def _describe_holder(raw: bytes) -> str:
    try:
        info = json.loads(raw.decode())
        return (f"pid {info['pid']} on {info['host']}, running since {info['started']} "
                f"({info['command']})")
    except (ValueError, KeyError, TypeError):
        # taken but not yet described (the holder is between flock and write)
        return "another process"
