"""TOML text of rig and parameter files, written by tomli-w (read back with :mod:`tomllib`).

Everything TOML holds is written: tables, arrays of tables (``[[sensor]]``), dates, times and
datetimes, inline arrays; floats are written exactly (``str(float)`` reads back bit-exact).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import tomli_w

__all__ = ["dumps_toml"]


def _plain(value: Any) -> Any:
    """``value`` as tomli-w takes it: mappings as dicts without their ``None`` entries, tuples
    as lists, numpy scalars as Python numbers."""
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items() if v is not None}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if type(value).__module__ == "numpy" and hasattr(value, "item"):
        return value.item()
    return value


def dumps_toml(doc: Mapping[str, Any], *, header: str = "") -> str:
    """Serialise a nested mapping to TOML text.

    Parameters
    ----------
    doc : Mapping
        Scalars, arrays and tables (nested mappings; a list of mappings is an array of
        tables); ``None`` values are skipped.
    header : str, optional
        Comment lines put at the top (each prefixed with ``# ``).

    Raises
    ------
    TypeError
        A value TOML cannot hold (``None`` inside an array, an arbitrary object, a time of day
        with a UTC offset).
    """
    try:
        body = tomli_w.dumps(_plain(doc))
    except (TypeError, ValueError) as e:
        raise TypeError(f"cannot write to TOML: {e}") from None
    if not header:
        return body
    comments = "\n".join(f"# {h}" if h else "#" for h in header.splitlines())
    return f"{comments}\n\n{body}"
