"""Numbers for people: a standard error with 2 significant digits, its value to match."""

from __future__ import annotations

import math

__all__ = ["std_text", "value_text", "value_std_text"]


def std_text(s: float | None) -> str:
    """A standard error with 2 significant digits whatever its size (0.0021, 1.2e-13, 35): never 0.000."""
    if s is None or not math.isfinite(s):
        return "n/a"
    return "0" if s == 0 else f"{s:#.2g}".rstrip(".").replace(".e", "e")


def value_text(v: float | None, s: float | None = None) -> str:
    """``v`` with the digits its standard error supports (down to the std's 2nd digit), else 5 digits."""
    if v is None or not math.isfinite(v):
        return "n/d"
    if not s or not math.isfinite(s) or v == 0:
        return f"{v:.5g}" if 1e-3 <= abs(v) < 1e6 or v == 0 else f"{v:.4g}"
    sig = int(math.floor(math.log10(abs(v))) - math.floor(math.log10(abs(s)))) + 2
    sig = min(max(sig, 2), 12)
    if 1e-3 <= abs(v) < 1e6 and s >= 1e-9:
        dec = max(0, 1 - int(math.floor(math.log10(abs(s)))))
        return f"{v:.{dec}f}"
    return f"{v:#.{sig}g}".rstrip(".").replace(".e", "e")


def value_std_text(v: float | None, s: float | None) -> str:
    """``"2.4991 ± 0.0021"``; ``"n/d"`` for no value; the bare value when there is no std."""
    if v is None or not math.isfinite(v):
        return "n/d"
    return value_text(v, s) + (f" ± {std_text(s)}" if s is not None and math.isfinite(s) else "")
