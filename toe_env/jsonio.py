"""JSON for results that hold numpy values and NaN.

:func:`dumps` is the one way results are written as JSON: numpy scalars and arrays become
Python numbers and lists, and non-finite floats (NaN, the "no gait found" of a table row,
or an infinity) become ``null``, so every file is standard JSON that any reader parses
(Python's ``json`` would otherwise write the bare ``NaN`` that JSON does not have).
"""

from __future__ import annotations

import json
import math
import os
from typing import Any

import numpy as np


def numpy_default(o):
    """numpy scalars as Python numbers and arrays as lists; anything else is an error
    (a ``default=`` for :func:`json.dumps`; it does not see floats, so NaN passes it)."""
    if isinstance(o, (np.floating, np.integer, np.bool_)):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(f"{type(o).__name__} is not JSON serialisable")


def jsonable(o: Any) -> Any:
    """``o`` with numpy values as Python ones, non-finite floats as ``None`` and paths as
    strings; dicts, lists and tuples are walked (tuples become lists, as JSON has them)."""
    if isinstance(o, dict):
        return {k: jsonable(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [jsonable(v) for v in o]
    if isinstance(o, np.ndarray):
        return jsonable(o.tolist())
    if isinstance(o, (np.floating, np.integer, np.bool_)):
        o = o.item()
    if isinstance(o, float) and not math.isfinite(o):
        return None
    if isinstance(o, os.PathLike):
        return os.fspath(o)
    return o


def dumps(data: Any, **kwargs: Any) -> str:
    """``json.dumps`` of :func:`jsonable` ``(data)``: standard JSON, NaN written as null."""
    return json.dumps(jsonable(data), allow_nan=False, default=numpy_default, **kwargs)
