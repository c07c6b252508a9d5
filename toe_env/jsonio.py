"""JSON for results that hold numpy values: ``json.dumps(data, default=numpy_default)``."""

from __future__ import annotations

import numpy as np


def numpy_default(o):
    """numpy scalars as Python numbers and arrays as lists; anything else is an error."""
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(f"{type(o).__name__} is not JSON serialisable")
