"""Atomic file output: write to a temporary file beside the target, then rename.

A crash or an error never leaves a partial file, and an existing file is replaced only
once the new one is complete.  The temporary file is created with mode 0666 filtered by the
process umask (as ``open`` does), so the result has the usual permissions.
"""

from __future__ import annotations

import os
import secrets
from collections.abc import Callable
from pathlib import Path

__all__ = ["write_text_atomic", "write_atomic"]


def write_atomic(path: Path, writer: Callable[[Path], None]) -> None:
    """Call ``writer(tmp_path)`` then rename the temporary file onto ``path``."""
    path = Path(path)
    directory = path.parent if str(path.parent) else Path(".")
    for _ in range(100):
        tmp = directory / f".tmp-{secrets.token_hex(4)}-{path.name}"  # keeps the suffix (format)
        try:
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
            break
        except FileExistsError:
            continue
    else:  # pragma: no cover
        raise FileExistsError(f"cannot create a temporary file beside {path}")
    os.close(fd)
    try:
        writer(tmp)
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


def write_text_atomic(path: Path, text: str) -> None:
    write_atomic(path, lambda p: p.write_text(text, encoding="utf-8"))

