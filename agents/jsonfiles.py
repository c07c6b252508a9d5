"""JSON out of the agents layer: one way to write it, with no bare NaN.

Python's ``json`` writes ``NaN`` and ``Infinity``, which are not JSON; a mean over no steps
(an episode that fell at once) is NaN. :func:`to_json` writes every non-finite float as
``null`` and numpy values as numbers and lists, and refuses anything else.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np


def finite(o):
    """``o`` with every non-finite float replaced by None, numpy values as Python values,
    tuples as lists (recursively)."""
    if isinstance(o, dict):
        return {k: finite(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [finite(v) for v in o]
    if isinstance(o, np.ndarray):
        return finite(o.tolist())
    if isinstance(o, np.generic):
        o = o.item()
    if isinstance(o, float) and not math.isfinite(o):
        return None
    if isinstance(o, Path):
        return str(o)
    return o


def to_json(doc, indent: int | None = 2) -> str:
    """One JSON document, non-finite floats as null."""
    return json.dumps(finite(doc), indent=indent, allow_nan=False)


def write_json(path: str | Path, doc, indent: int | None = 2) -> None:
    """Write :func:`to_json` of ``doc`` (and a newline) to ``path``, creating its folder."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(to_json(doc, indent) + "\n")
