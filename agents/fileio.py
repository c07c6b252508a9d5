"""Files that runs write and share: result files (written whole, a copy kept when the
write fails), JSON without bare NaN, one lock per run directory, and a check that an
output folder can be written before any work starts.

Atomic writes (:func:`atomic_write`, :func:`write_text_atomic`, ...) live in
:mod:`toe_env.fileio`, the physics layer's writers use them too; they are re-exported here.
Result files: :func:`write_output` (atomic, creating its folder; when the write fails,
the text is kept in the system's temporary folder and :class:`OutputPathError` says
where; when that fails too, as on a full disk, the error carries the text for the command
line to print) and :func:`write_json`.

JSON (:func:`to_json`): Python's ``json`` writes ``NaN`` and ``Infinity``, which are not
JSON; a mean over no steps (an episode that fell at once) is NaN. :func:`to_json` is the
agents' one JSON writer, :func:`toe_env.jsonio.dumps`: every non-finite float as
``null``, numpy values as numbers and lists, paths as strings, anything else refused.

Locks (:class:`RunLock`): ``fcntl.flock`` on ``<folder>.lock`` beside the folder (beside,
not inside: a run dir may be deleted and made again while its lock is held). The lock file
holds the holder's pid, host, start time and command line, for the message of whoever is
refused, or of whoever waits (``RunLock(..., wait=...)``: compare, whose runs another compare
may be training). The kernel drops a flock when its process ends, SIGKILL included, so a
lock that can be taken means its last owner is gone. The lock file is never deleted (deleting it
would let two processes lock two different files of the same name). flock excludes
processes on one host; on a network file system shared by several hosts it may not.
"""

from __future__ import annotations

import fcntl
import json
import os
import socket
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

from toe_env import jsonio
from toe_env.fileio import (  # noqa: F401  (re-exported: agents' writers import them from here)
    atomic_write,
    name_too_long,
    remove_stale_temporaries,
    temporary_path,
    write_failure,
    write_text_atomic,
)

from .rundir import command_line


class OutputPathError(ValueError):
    """An output folder or file that cannot be written; the message names the flag or the
    file, and the path. ``unsaved``: the text meant for the file when not even a copy of it
    could be kept (:func:`write_output`), for the caller to show rather than lose; else
    None."""

    def __init__(self, message: str, unsaved: str | None = None):
        super().__init__(message)
        self.unsaved = unsaved


class RunLockedError(ValueError):
    """A run directory held by another live process; the message names the holder."""


# --------------------------------------------------------------------------------------
# Output folders.

def check_writable_dir(path: str | Path, flag: str) -> Path:
    """Make sure ``path`` is a folder this process can create files in, before any work
    starts: creates it and its missing parents, then writes and deletes a probe file.
    Raises :class:`OutputPathError` naming ``flag`` (e.g. ``"--out"``) and the path when a
    file stands where a folder should be or the folder cannot be made or written."""
    path = Path(path)
    too_long = name_too_long(path)
    if too_long:
        raise OutputPathError(f"{flag} {path}: {too_long}")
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
        raise OutputPathError(f"{flag} {path}: cannot write there ({write_failure(exc)})") \
            from None
    return path


# --------------------------------------------------------------------------------------
# Run-directory locks.

# lock file -> [fd, depth]: the locks this process holds (a RunLock taken again by its own
# process, e.g. compare's lock around train's, only counts up).
_held: dict[Path, list[int]] = {}


#: How often [s] a waiting :class:`RunLock` tries the lock again, and how often [s] it
#: says it is still waiting.
WAIT_POLL = 0.2
WAIT_NOTE_EVERY = 60.0


class RunLock:
    """An exclusive lock on the folder ``path`` for this process (see the module
    docstring); a context manager. Re-entrant within one process. When another live process
    holds it, ``acquire`` refuses at once with :class:`RunLockedError` naming the holder;
    with ``wait`` (a function that prints a line, e.g. compare's ``say``) it waits instead,
    for as long as the holder's pid is alive, telling ``wait`` once what it waits for (the
    folder, the holder's pid and command line from the lock file) and every
    :data:`WAIT_NOTE_EVERY` seconds how long it has waited. A lock still held after the
    pid in its file has ended (a child that inherited it holds it) is a
    :class:`RunLockedError`: nothing would wake the wait. With ``flag`` (the option that
    named the folder, e.g. ``"--run-dir"``), a lock file that cannot be created (a
    read-only parent) is an :class:`OutputPathError` naming ``flag``, the folder and the
    lock file, not an OSError."""

    def __init__(self, path: str | Path, flag: str | None = None,
                 wait: Callable[[str], None] | None = None):
        self.path = Path(path)
        self.flag = flag
        self.wait = wait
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
        try:
            self.lock_file.parent.mkdir(parents=True, exist_ok=True)
            key = self._key()
            if key in _held:
                _held[key][1] += 1
                return
            fd = os.open(self.lock_file, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as exc:
            if self.flag is None:
                raise
            raise OutputPathError(f"{self.flag} {self.path}: cannot create its lock file "
                                  f"{self.lock_file} ({write_failure(exc)})") from None
        try:
            self._take(fd)
        except BaseException:
            os.close(fd)
            raise
        info = {"pid": os.getpid(), "host": socket.gethostname(),
                "started": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
                "command": command_line()}
        os.ftruncate(fd, 0)
        os.pwrite(fd, (json.dumps(info) + "\n").encode(), 0)
        os.fsync(fd)
        _held[key] = [fd, 1]

    def _take(self, fd: int) -> None:
        """flock ``fd``: at once, or (with ``wait``) once the live holder lets go."""
        start: float | None = None      # (time.monotonic() of the first refusal)
        noted = 0.0
        while True:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                return
            except BlockingIOError:
                info = _holder_info(os.pread(fd, 65536, 0))
            holder = _describe_holder(info)
            in_use = f"{self.path} is in use by {holder} (lock {self.lock_file})"
            if self.wait is None:
                raise RunLockedError(f"{in_use}; run again when that process has ended") \
                    from None
            if info is not None and not _alive(info):
                raise RunLockedError(f"{self.path}: its holder, {holder}, has ended, yet its "
                                     f"lock {self.lock_file} is still held (by a process it "
                                     "started?); run again when that process has ended") \
                    from None
            now = time.monotonic()
            if start is None:
                start = noted = now
                self.wait(f"waiting for {in_use} to let go of it")
            elif now - noted >= WAIT_NOTE_EVERY:
                noted = now
                self.wait(f"still waiting for {self.path} ({now - start:.0f} s so far; "
                          f"{holder})")
            time.sleep(WAIT_POLL)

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


def _holder_info(raw: bytes) -> dict | None:
    """The lock file's description of its holder, or None while there is none (the holder
    is between flock and write)."""
    try:
        info = json.loads(raw.decode())
        return {k: info[k] for k in ("pid", "host", "started", "command")}
    except (ValueError, KeyError, TypeError):
        return None


def _describe_holder(info: dict | None) -> str:
    if info is None:
        return "another process"
    return (f"pid {info['pid']} on {info['host']}, running since {info['started']} "
            f"({info['command']})")


def _alive(info: dict) -> bool:
    """Whether the holder's pid is running; True when that cannot be known (another host,
    a pid that is not a number)."""
    if info["host"] != socket.gethostname() or not isinstance(info["pid"], int):
        return True
    try:
        os.kill(info["pid"], 0)
    except ProcessLookupError:
        return False
    except PermissionError:      # alive, another user's
        return True
    return True


# --------------------------------------------------------------------------------------
# Result files and JSON.

def to_json(doc, indent: int | None = 2) -> str:
    """One JSON document, non-finite floats as null (:func:`toe_env.jsonio.dumps`)."""
    return jsonio.dumps(doc, indent=indent)


def write_json(path: str | Path, doc, indent: int | None = 2) -> None:
    """Write :func:`to_json` of ``doc`` (and a newline) to ``path`` with
    :func:`write_output`."""
    write_output(path, to_json(doc, indent) + "\n")


def write_output(path: str | Path, text: str) -> None:
    """Write a result file: atomically (:func:`write_text_atomic`: a kill or a failed
    write, a full disk included, leaves the old file or the new one), creating its folder.
    When the write fails (the folder vanished or turned read-only during the work, the
    disk is full), ``text`` is kept in the system's temporary folder and
    :class:`OutputPathError` names ``path``, why (:func:`write_failure`) and the kept
    copy, so a failure at the end loses nothing that was computed. When the copy cannot be
    written either, the error says so and carries ``text`` as its ``unsaved``."""
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        write_text_atomic(path, text)
    except OSError as exc:
        failed = f"could not write {path} ({write_failure(exc)})"
        try:
            kept = keep_copy(path, text)
        except OSError as copy_exc:
            raise OutputPathError(f"{failed}, nor its copy in the system's temporary folder "
                                  f"({write_failure(copy_exc)}): neither file could be "
                                  "written", unsaved=text) from None
        raise OutputPathError(f"{failed}; {kept}") from None


def keep_copy(path: str | Path, text: str) -> str:
    """Save ``text``, meant for ``path``, in the system's temporary folder; returns the
    sentence that says where (for an error message). An OSError when it cannot be saved
    (a copy cut short is removed)."""
    # (the name cut short: the file is kept whatever the length of the one it stands for)
    fd, kept = tempfile.mkstemp(prefix=f"toe-walker-{Path(path).stem[:100]}-",
                                suffix=Path(path).suffix[:16])
    try:
        with os.fdopen(fd, "w") as f:
            f.write(text)
    except BaseException:
        os.unlink(kept)
        raise
    return f"what was computed is kept in {kept}"
