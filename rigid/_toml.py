"""A minimal TOML writer (tables, sub-tables, scalars, flat arrays) for rig and parameter files.

Reading uses :mod:`tomllib`; writing needs only what rigid's own files contain, so a
dependency (tomli-w) is not worth it.  Floats are written with ``repr`` so they read back
bit-exact.
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Mapping
from typing import Any

__all__ = ["dumps_toml"]

_BARE_KEY = re.compile(r"^[A-Za-z0-9_-]+$")


def _key(k: str) -> str:
    return k if _BARE_KEY.match(k) else _string(k)


def _string(s: str) -> str:
    return json.dumps(s, ensure_ascii=False)  # JSON's escapes are valid in TOML basic strings


def _value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return _string(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if hasattr(v, "item"):  # numpy scalar
        return _value(v.item())
    raise TypeError(f"cannot write {type(v).__name__} to TOML")


def dumps_toml(doc: Mapping[str, Any], *, header: str = "") -> str:
    """Serialise a nested mapping to TOML text.

    Parameters
    ----------
    doc : Mapping
        Top-level scalars first, then tables (nested mappings become ``[a.b]`` tables).
        ``None`` values are skipped.
    header : str, optional
        Comment lines put at the top (each prefixed with ``# ``).
    """
    lines: list[str] = [f"# {h}" if h else "#" for h in header.splitlines()] if header else []

    def emit(table: Mapping[str, Any], prefix: tuple[str, ...]) -> None:
        scalars = [(k, v) for k, v in table.items() if not isinstance(v, Mapping) and v is not None]
        subs = [(k, v) for k, v in table.items() if isinstance(v, Mapping)]
        if prefix and (scalars or not subs):
            if lines:
                lines.append("")
            lines.append("[" + ".".join(_key(p) for p in prefix) + "]")
        for k, v in scalars:
            lines.append(f"{_key(k)} = {_value(v)}")
        for k, v in subs:
            emit(v, prefix + (k,))

    emit(doc, ())
    return "\n".join(lines) + "\n"
