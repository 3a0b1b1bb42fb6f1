"""JSON-safe values of numpy results (a leaf: every layer that writes JSON uses it)."""

from __future__ import annotations

import math

import numpy as np


def json_safe(obj):
    """JSON-safe values (numpy scalars and arrays as Python numbers and lists, inf / nan as strings)."""
    if isinstance(obj, dict):
        return {str(k): json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_safe(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return json_safe(obj.tolist())
    if isinstance(obj, (np.floating, float)):
        v = float(obj)
        return v if math.isfinite(v) else str(v)
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (np.bool_,)):
        return bool(obj)
    return obj
