"""JSON out of the agents layer: one way to write it, with no bare NaN; and one way to
write a result file (:func:`write_output`).

Python's ``json`` writes ``NaN`` and ``Infinity``, which are not JSON; a mean over no steps
(an episode that fell at once) is NaN. :func:`to_json` is the package's one JSON writer,
:func:`toe_env.jsonio.dumps`: every non-finite float as ``null``, numpy values as numbers
and lists, paths as strings, anything else refused.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from toe_env import jsonio

from .fileio import OutputPathError, write_text_atomic


def to_json(doc, indent: int | None = 2) -> str:
    """One JSON document, non-finite floats as null (:func:`toe_env.jsonio.dumps`)."""
    return jsonio.dumps(doc, indent=indent)


def write_json(path: str | Path, doc, indent: int | None = 2) -> None:
    """Write :func:`to_json` of ``doc`` (and a newline) to ``path`` with
    :func:`write_output`."""
    write_output(path, to_json(doc, indent) + "\n")


def write_output(path: str | Path, text: str) -> None:
    """Write a result file: atomically (:func:`agents.fileio.write_text_atomic`: a kill
    leaves the old file or the new one), creating its folder. When the write fails (the
    folder vanished or turned read-only during the work), ``text`` is kept in the
    system's temporary folder and :class:`agents.fileio.OutputPathError` names ``path``
    and the kept copy, so a failure at the end loses nothing that was computed."""
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        write_text_atomic(path, text)
    except OSError as exc:
        raise OutputPathError(f"could not write {path} ({exc.strerror or exc}); "
                              f"{keep_copy(path, text)}") from None


def keep_copy(path: str | Path, text: str) -> str:
    """Save ``text``, meant for ``path``, in the system's temporary folder; returns the
    sentence that says where (for an error message)."""
    fd, kept = tempfile.mkstemp(prefix=f"toe-walker-{Path(path).stem}-",
                                suffix=Path(path).suffix)
    with os.fdopen(fd, "w") as f:
        f.write(text)
    return f"what was computed is kept in {kept}"
