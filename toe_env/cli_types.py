"""Argument checks for the command lines, in one place (and how they print heights).

Each helper returns a callable for argparse's ``type=``: it turns the flag's text into a
value or raises :class:`argparse.ArgumentTypeError` with a message that says what was
expected, so a bad value stops the command while it parses, before any work starts.
:class:`CLIParser` prints such an error as one line on stderr (no usage block, no
traceback), exit code 2; sub-parsers made from it inherit it.

Ranges that belong to a model (a parameter's valid range, a slope or a height that
depends on the walker) are the model's to check: :func:`params_field` asks the parameter
dataclass itself, so each range is written once.

Example::

    p.add_argument("--steps", type=int_in(1), default=2, help="... (default %(default)s)")
    p.add_argument("--plot", type=output_file((".png", ".pdf")), ...)
"""

from __future__ import annotations

import argparse
import math
import os
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import NoReturn

from .fileio import name_too_long


class CLIParser(argparse.ArgumentParser):
    """An ``ArgumentParser`` whose errors are one line on stderr:
    ``toe-walker simulate: error: argument --steps: ... (see --help)``, exit code 2."""

    def error(self, message: str) -> NoReturn:
        one_line = " ".join(message.split())
        self.exit(2, f"{self.prog}: error: {one_line} (see {self.prog} --help)\n")


class RenamedFlag(argparse.Action):
    """A flag that was renamed, kept only to refuse it: given (with or without a value), it
    stops the command with an error that names what to use instead (``now``), before
    any work; it is not listed in ``--help``. ``p.add_argument("--model",
    action=RenamedFlag, now="--walker (planar, 3d, both or none)")``."""

    def __init__(self, option_strings: list[str], dest: str, now: str, **kwargs):
        super().__init__(option_strings, dest, nargs="?", help=argparse.SUPPRESS, **kwargs)
        self.now = now

    def __call__(self, parser: argparse.ArgumentParser, namespace: argparse.Namespace,
                 values, option_string: str | None = None) -> NoReturn:
        parser.error(f"argument {option_string}: renamed, use {self.now}")


def _interval(lo: float | None, hi: float | None, lo_open: bool, hi_open: bool) -> str:
    left = "(-inf" if lo is None else ("(" if lo_open else "[") + f"{lo:g}"
    right = "inf)" if hi is None else f"{hi:g}" + (")" if hi_open else "]")
    return f"{left}, {right}"


def _inside(v: float, lo: float | None, hi: float | None, lo_open: bool, hi_open: bool) -> bool:
    if lo is not None and (v <= lo if lo_open else v < lo):
        return False
    return not (hi is not None and (v >= hi if hi_open else v > hi))


def float_in(lo: float | None = None, hi: float | None = None, *, unit: str = "",
             lo_open: bool = False, hi_open: bool = False) -> Callable[[str], float]:
    """A finite float within ``[lo, hi]`` (``None``: unbounded; ``*_open``: that end
    excluded). ``unit`` only goes into the message."""
    where = "" if lo is None and hi is None else (
        " in " + _interval(lo, hi, lo_open, hi_open) + (f" {unit}" if unit else ""))

    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a number{where}, got {text!r}") from None
        if not math.isfinite(v):
            raise argparse.ArgumentTypeError(f"expected a finite number{where}, got {text!r}")
        if not _inside(v, lo, hi, lo_open, hi_open):
            raise argparse.ArgumentTypeError(f"{text!r} is outside{where[3:]}")
        return v

    parse.__name__ = "number"
    return parse


def int_in(lo: int | None = None, hi: int | None = None) -> Callable[[str], int]:
    """An integer within ``[lo, hi]`` (``None``: unbounded)."""
    if hi is None:
        where = "" if lo is None else f" >= {lo}"
    else:
        where = f" <= {hi}" if lo is None else f" in [{lo}, {hi}]"

    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            v = None
        if v is None or not _inside(v, lo, hi, False, False):
            raise argparse.ArgumentTypeError(f"expected an integer{where}, got {text!r}")
        return v

    parse.__name__ = "integer"
    return parse


def params_field(params_class: type, name: str) -> Callable[[str], float]:
    """A value of field ``name`` of a parameter dataclass, checked by the dataclass's own
    ``validate`` (its error names the field and its valid range)."""
    if name not in getattr(params_class, "__dataclass_fields__", {}):
        raise ValueError(f"{params_class.__name__} has no field {name!r}")

    def parse(text: str) -> float:
        value = float_in()(text)
        try:
            params_class(**{name: value})
        except ValueError as exc:  # ParameterError is a ValueError
            raise argparse.ArgumentTypeError(str(exc)) from None
        return value

    parse.__name__ = name
    return parse


def _check_name_length(path: Path, text: str) -> None:
    too_long = name_too_long(path)
    if too_long:
        raise argparse.ArgumentTypeError(f"cannot write {text!r}: {too_long}")


def _check_writable_dir(d: Path, what: str) -> None:
    if not d.is_dir():
        raise argparse.ArgumentTypeError(f"cannot write {what}: {str(d)!r} is not a directory")
    if not os.access(d, os.W_OK | os.X_OK):
        raise argparse.ArgumentTypeError(f"cannot write {what}: directory {str(d)!r} is not writable")


def output_file(suffixes: Iterable[str] | Callable[[], Iterable[str]] | None = None
                ) -> Callable[[str], Path]:
    """A file path that can be written now: its directory exists and is writable, the path
    is not a directory, and (when given) it ends in one of ``suffixes`` (a list, or a
    function that returns one, called only when the flag is given)."""

    def parse(text: str) -> Path:
        path = Path(text)
        _check_name_length(path, text)
        if not text or path.is_dir():
            raise argparse.ArgumentTypeError(f"{text!r} is a directory, not a file name")
        if suffixes is not None:
            allowed = sorted(s.lower() for s in (suffixes() if callable(suffixes) else suffixes))
            if path.suffix.lower() not in allowed:
                raise argparse.ArgumentTypeError(
                    f"{text!r} must end in one of {', '.join(allowed)}")
        _check_writable_dir(path.parent, repr(text))
        if path.exists() and not os.access(path, os.W_OK):
            raise argparse.ArgumentTypeError(f"cannot write {text!r}: the file is read-only")
        return path

    parse.__name__ = "file"
    return parse


def output_dir(text: str) -> Path:
    """A directory that exists and is writable, or that can be created (its nearest
    existing ancestor is a writable directory)."""
    path = Path(text)
    _check_name_length(path, text)
    if path.exists() and not path.is_dir():
        raise argparse.ArgumentTypeError(f"{text!r} exists and is not a directory")
    ancestor = path
    while not ancestor.exists() and ancestor != ancestor.parent:
        ancestor = ancestor.parent
    _check_writable_dir(ancestor if ancestor.exists() else Path("."), f"into {text!r}")
    return path


def matplotlib_formats() -> list[str]:
    """File suffixes matplotlib can save (``.png``, ``.pdf``, ``.svg``, ...)."""
    from matplotlib.backend_bases import FigureCanvasBase

    return [f".{k}" for k in FigureCanvasBase.get_supported_filetypes()]


def format_height(h: float | None) -> str:
    """A toe or arch height [m] for printing: 'none' (retracted) or millimetres, to six
    significant digits so that no float noise shows (8.9395 mm, not 0.0089395000000001)."""
    return "none" if h is None else f"{h * 1000:.6g} mm"


def finite_float(text: str) -> float:
    """A finite float (for ``nargs`` vectors such as a state, whose ranges the model checks)."""
    return float_in()(text)

__all__ = ["CLIParser", "float_in", "int_in", "params_field", "output_file", "output_dir",
           "matplotlib_formats", "finite_float", "format_height"]
