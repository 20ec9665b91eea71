"""Keep the decoding libraries quiet: a damaged file is one line from rigid, not their log lines.

asammdf and npTDMS log ERROR/WARNING lines for damaged files, and asammdf's ``MDF4.__del__``
raises on a half-built object (Python then prints "Exception ignored in ..." with a traceback).
While a log is decoded, their loggers are raised to CRITICAL and such "unraisable" exceptions
from the libraries' finalizers are dropped; the damage itself is reported by the reader as a
:class:`~rigid.exceptions.SweepFormatError`.
"""

from __future__ import annotations

import contextlib
import gc
import logging
import sys
from collections.abc import Iterator

__all__ = ["quiet_decoders"]

_LOGGERS = ("asammdf", "nptdms", "mcap", "canmatrix")


@contextlib.contextmanager
def quiet_decoders(*, collect: bool = True) -> Iterator[None]:
    """Silence the decoders' loggers and finalizer errors while the block runs.

    ``collect``: run the garbage collector at the end, so that half-built asammdf/npTDMS objects
    are finalized under the hook (a full collection is not free in a process holding pandas and
    pyarrow, so the formats without such finalizers - CSV, Parquet, MCAP - pass False).
    """
    names = [n for n in list(logging.root.manager.loggerDict) if n.split(".")[0] in _LOGGERS]
    loggers = [logging.getLogger(name) for name in dict.fromkeys([*_LOGGERS, *names])]
    levels = [lg.level for lg in loggers]
    for lg in loggers:
        lg.setLevel(logging.CRITICAL)
    hook = sys.unraisablehook

    def drop_library_finalizers(info) -> None:  # noqa: ANN001 - sys.unraisablehook's argument
        module = str(getattr(info.object, "__module__", "") or "").split(".")[0]
        if module in ("asammdf", "nptdms"):
            return
        hook(info)

    sys.unraisablehook = drop_library_finalizers
    try:
        yield
    finally:
        if collect:
            gc.collect()  # finalize half-built reader objects now, under the hook
        sys.unraisablehook = hook
        for lg, level in zip(loggers, levels):
            lg.setLevel(level)
