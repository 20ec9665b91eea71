"""Names and texts that come from files, made safe where they go: a line printed on a terminal,
a file name under ``--reports DIR``, a column of the history database.

A rig's ``[rig] name`` and a log's file name are data: they may hold a newline, a NUL, a path
separator, ``..``, a bidirectional override, bytes that are not UTF-8.  None of that may forge a
line of output, leave the reports folder or make the database refuse a row.
"""

from __future__ import annotations

import hashlib
import re

__all__ = ["printable", "safe_filename", "db_text", "clip", "digest8"]

_NAMED = {"\n": "\\n", "\r": "\\r", "\t": "\\t"}


def _escape(ch: str) -> str:
    if ch in _NAMED:
        return _NAMED[ch]
    o = ord(ch)
    return f"\\x{o:02x}" if o < 0x100 else f"\\u{o:04x}" if o < 0x10000 else f"\\U{o:08x}"


def printable(text: object) -> str:
    """``text`` on one line: every character that is not printable (control, format, line and
    paragraph separators, lone surrogates of undecodable file names) written as a backslash escape.

    Examples
    --------
    >>> printable("rig A\\nrig B: act")
    'rig A\\\\nrig B: act'
    """
    s = str(text)
    if s.isprintable():
        return s
    return "".join(ch if ch.isprintable() else _escape(ch) for ch in s)


def digest8(text: str) -> str:
    """The first 8 hex digits of the SHA-256 of ``text`` (surrogates kept): a short, stable suffix."""
    return hashlib.sha256(text.encode("utf-8", "surrogatepass")).hexdigest()[:8]


#: characters kept in a file name derived from a name: letters, digits, ``_``, space, ``.+-``
_UNSAFE = re.compile(r"[^\w .+-]|[\x00-\x1f]")


def safe_filename(name: str, max_bytes: int = 120) -> str:
    """One path component derived from ``name``: never ``.``/``..``, no separator, no control
    character, no leading dot, at most ``max_bytes`` UTF-8 bytes; when ``name`` had to change, a
    hash of it is appended so that two names never share a file.

    Examples
    --------
    >>> safe_filename("rig A")
    'rig A'
    >>> safe_filename("..")
    '_-5ec1f7e7'
    """
    s = _UNSAFE.sub("_", name).strip(" .")
    if not s:
        s = "_"
    s = s.encode("utf-8", "surrogatepass")[:max_bytes].decode("utf-8", "ignore")
    if s != name:
        s = s.encode("utf-8")[: max_bytes - 9].decode("utf-8", "ignore").rstrip(" .") + "-" + digest8(name)
    return s


def clip(text: str, limit: int | None) -> str:
    """``text`` cut to ``limit`` characters; a cut text ends in ``~`` and a hash of the whole, so
    that two long names that share their beginning stay two."""
    if limit is None or len(text) <= limit:
        return text
    return text[: limit - 9] + "~" + digest8(text)


_REFUSED = re.compile("[\x00\ud800-\udfff]")


def db_text(text: object, limit: int | None = None) -> str:
    """``text`` as every database stores it: NUL and lone surrogates (which PostgreSQL refuses)
    written as backslash escapes, then cut to the column's size (:func:`clip`)."""
    s = str(text)
    s = _REFUSED.sub(lambda m: _escape(m.group()), s)
    return clip(s, limit)
