"""Turn numbers from numpy/pandas into strict JSON values (no NaN, no Infinity)."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

__all__ = ["jsonable", "finite_or_none", "nonfinite_paths"]


def finite_or_none(value: Any) -> float | None:
    """``float(value)`` if it is a finite number, else None (None, NaN, ±inf, non-numbers)."""
    if value is None or isinstance(value, (bool, np.bool_)):
        return None
    try:
        v = float(value)
    except (TypeError, ValueError):
        return None
    return v if math.isfinite(v) else None


def jsonable(obj: Any, nulled: list[str] | None = None, path: str = "") -> Any:
    """A copy of ``obj`` made of dict/list/str/int/float/bool/None only.

    numpy scalars become Python numbers, arrays and tuples lists, non-finite floats None
    (their JSON paths are appended to ``nulled`` when given), mapping keys strings.
    """
    if obj is None or isinstance(obj, (str, bool)):
        return obj
    if isinstance(obj, np.bool_):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        v = float(obj)
        if math.isfinite(v):
            return v
        if nulled is not None:
            nulled.append(path or "/")
        return None
    if isinstance(obj, Mapping):
        return {str(k): jsonable(v, nulled, f"{path}/{k}") for k, v in obj.items()}
    if isinstance(obj, np.ndarray):
        obj = obj.tolist()
    if isinstance(obj, (list, tuple)):
        return [jsonable(v, nulled, f"{path}/{i}") for i, v in enumerate(obj)]
    return str(obj)


def nonfinite_paths(obj: Any, path: str = "") -> list[str]:
    """JSON paths of every NaN/±inf float (or non-JSON value) inside ``obj``."""
    if isinstance(obj, float):
        return [] if math.isfinite(obj) else [path or "/"]
    if isinstance(obj, Mapping):
        return [p for k, v in obj.items() for p in nonfinite_paths(v, f"{path}/{k}")]
    if isinstance(obj, (list, tuple)):
        return [p for i, v in enumerate(obj) for p in nonfinite_paths(v, f"{path}/{i}")]
    return []
