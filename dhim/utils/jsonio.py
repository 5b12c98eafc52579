"""JSON that every reader accepts: Python's ``json`` writes a non-finite float as a bare ``NaN`` /
``Infinity``, which is not JSON (``jq``, JavaScript and most parsers refuse it). ``dumps`` writes
``null`` for them instead (a metric with nothing to measure, e.g. the landing success of a replay
without a jump), and numpy / torch scalars as plain numbers."""

from __future__ import annotations

import json
import math
from typing import Any


def finite_or_none(obj: Any) -> Any:
    """``obj`` with every non-finite float replaced by None, recursively (dicts, lists, tuples);
    numpy / torch scalars become Python numbers."""
    if isinstance(obj, dict):
        return {k: finite_or_none(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [finite_or_none(v) for v in obj]
    if hasattr(obj, "item") and callable(obj.item) and getattr(obj, "ndim", 0) == 0:
        obj = obj.item()  # numpy scalar, 0-d array or tensor
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def dumps(obj: Any, **kw: Any) -> str:
    """``json.dumps`` with non-finite floats as ``null`` (and refusing any left, allow_nan=False)."""
    return json.dumps(finite_or_none(obj), allow_nan=False, **kw)
