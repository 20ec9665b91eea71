"""Terminal hygiene: control characters in file and channel names are shown escaped.

A file or channel name may carry terminal escape sequences (``ESC [ 2 J`` clears the screen,
``ESC ] 52`` writes the clipboard, ``\\r`` overwrites the line).  The command line writes all
its text through :class:`EscapingStream`, which replaces every C0/C1 control character except
newline and tab by a visible escape (``\\x1b``), so what the terminal shows is what the name is.
"""

from __future__ import annotations

import re
from typing import TextIO

__all__ = ["escape_controls", "EscapingStream"]

_CONTROL = re.compile("[\x00-\x08\x0b-\x1f\x7f-\x9f\u2028\u2029\u202a-\u202e\u2066-\u2069]")


def _escape(m: re.Match[str]) -> str:
    c = ord(m.group(0))
    return f"\\x{c:02x}" if c < 0x100 else f"\\u{c:04x}"


def escape_controls(text: str) -> str:
    """``text`` with control characters (and bidirectional overrides) written as ``\\xNN``.

    Newline and tab are kept.

    Examples
    --------
    >>> escape_controls("a\\x1b[2Jb\\n")
    'a\\\\x1b[2Jb\\n'
    """
    return _CONTROL.sub(_escape, text)


class EscapingStream:
    """A text stream that writes through ``escape_controls`` to ``stream``."""

    def __init__(self, stream: TextIO) -> None:
        self._stream = stream

    def write(self, text: str) -> int:
        """Write ``text`` escaped; returns ``len(text)`` (as a text stream does)."""
        self._stream.write(escape_controls(text))
        return len(text)

    def __getattr__(self, name: str):
        return getattr(self._stream, name)
