"""Plain data: numpy scalars and arrays, tuples and paths as the Python types that
TOML, JSON and msgpack take (one helper for the writers of the project)."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import PurePath

import numpy as np


def plain(obj):
    """``obj`` with mappings as dicts (str keys), sequences and arrays as lists, numpy
    scalars as Python numbers and paths as strings."""
    if isinstance(obj, Mapping):
        return {str(k): plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [plain(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, PurePath):
        return str(obj)
    return obj
