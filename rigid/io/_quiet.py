"""Keep the decoding libraries quiet: a damaged file is one line from rigid, not their log lines.

asammdf and npTDMS log ERROR/WARNING lines for damaged files (npTDMS through loggers of its own,
each with its own level and console handler, created when a module is first imported - possibly
inside the block), issue Python warnings, and asammdf's ``MDF4.__del__`` raises on a half-built
object (Python then prints "Exception ignored in ..." with a traceback).  While a log is
decoded, the libraries' log records go to no handler (nor does any other record below
CRITICAL), their warnings are caught, what they print on ``sys.stdout``/``sys.stderr`` is
swallowed, and such "unraisable" exceptions from their finalizers are dropped; the damage itself
is reported by the reader as a :class:`~rigid.exceptions.SweepFormatError`.  What the libraries
logged, warned or printed is kept (first lines, cut) in the list the context manager yields:
:func:`rigid.io.load_sweep` puts it among the log's validation notes (a TDMS file whose last
segment is cut loads without it, and says so).
"""

from __future__ import annotations

import contextlib
import gc
import io
import logging
import sys
import warnings
from collections.abc import Iterator
from typing import Any

__all__ = ["quiet_decoders", "hear_library", "LIBRARIES"]

#: the decoding libraries (top-level module names) whose output is silenced
LIBRARIES = ("asammdf", "nptdms", "mcap", "canmatrix")
#: what is kept of the libraries' messages: this many, each cut to this many characters
_KEEP, _WIDTH = 20, 200


#: per open block (innermost last): logger name -> the level it had before the block lowered it
_LOWERED: list[dict[str, int]] = []


def hear_library(name: str) -> None:
    """Let the open block hear library logger ``name``'s warnings: asammdf sets its logger to
    ERROR when it is imported, which would drop its warnings about a damaged file before they
    reach the block.  The level is put back when the block ends; outside a block, nothing."""
    if not _LOWERED:
        return
    logger = logging.getLogger(name)
    if logger.level > logging.WARNING or logger.level == logging.NOTSET:
        _LOWERED[-1].setdefault(name, logger.level)
        logger.setLevel(logging.WARNING)


def _from_library(module_or_file: str) -> bool:
    text = module_or_file.replace("\\", "/")
    return any(text.split(".")[0] == lib or f"/{lib}/" in text for lib in LIBRARIES)


@contextlib.contextmanager
def quiet_decoders(*, collect: bool = True) -> Iterator[list[str]]:
    """Silence the decoders' logging, warnings, prints and finalizer errors while the block runs.

    ``collect``: run the garbage collector at the end, so that half-built asammdf/npTDMS objects
    are finalized under the hook (a full collection is not free in a process holding pandas and
    pyarrow, so the formats without such finalizers - CSV, Parquet, MCAP - pass False).

    Yields a list that holds what the libraries logged (as it happens) and, once the block is
    left without an error, what they warned or printed (at most 20 entries, 200 characters each).
    """
    said: list[str] = []
    handle = logging.Logger.handle

    def keep_library_records(self: logging.Logger, record: logging.LogRecord) -> None:
        # every logger, also those a library creates inside the block (with handlers of its own)
        if _from_library(record.name):
            if len(said) < _KEEP:
                try:
                    text = record.getMessage()
                except Exception:  # noqa: BLE001 - a library's malformed log call: its format string kept
                    text = str(record.msg)
                said.append(f"{record.levelname}: {text.strip()[:_WIDTH]}")
        elif record.levelno >= logging.CRITICAL:
            handle(self, record)

    logging.Logger.handle = keep_library_records  # type: ignore[method-assign]
    _LOWERED.append({})
    for lib in LIBRARIES:
        if lib in sys.modules:
            hear_library(lib)
    hook = sys.unraisablehook

    def drop_library_finalizers(info: Any) -> None:
        module = str(getattr(info.object, "__module__", "") or "")
        if _from_library(module):
            return
        hook(info)

    sys.unraisablehook = drop_library_finalizers
    out, err = sys.stdout, sys.stderr
    sink = io.StringIO()
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            sys.stdout = sys.stderr = sink  # what a library prints (1 MB dumps of a damaged block)
            try:
                yield said
            finally:
                sys.stdout, sys.stderr = out, err
        for w in caught:  # the libraries' warnings kept; any other warning goes on as usual
            if _from_library(w.filename) or _from_library(getattr(w.category, "__module__", "")):
                if len(said) < _KEEP:
                    said.append(f"{w.category.__name__}: {str(w.message).strip()[:_WIDTH]}")
            else:
                warnings.warn_explicit(w.message, w.category, w.filename, w.lineno, source=w.source)
        printed = sink.getvalue().strip()
        if printed and len(said) < _KEEP:
            said.append(f"printed: {printed.splitlines()[0][:_WIDTH]}")
    finally:
        if collect:
            gc.collect()  # finalize half-built reader objects now, under the hook
        sys.unraisablehook = hook
        logging.Logger.handle = handle  # type: ignore[method-assign]
        for name, level in _LOWERED.pop().items():
            logging.getLogger(name).setLevel(level)
