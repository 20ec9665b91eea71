"""Large arrays written once, on small pages (private).

numpy asks Linux to back every array of 4 MiB or more with transparent huge pages.  For the
columns of a log being loaded (written once, front to back, then read a few times) huge pages
save nothing measurable, and zeroing a fresh 2 MiB page on first touch is erratic in virtual
machines: on the 2-core reference VM a 30-min CSV load took 0.58-0.67 s with its columns on small
pages against 0.72-2.0 s on huge pages, five loads each in a process holding a simulation
(``benchmarks/README.md``).  :func:`small_pages` undoes numpy's advice for one array, before it
is written; elsewhere than Linux it does nothing.
"""

from __future__ import annotations

import ctypes
import mmap
import sys

import numpy as np

__all__ = ["small_pages"]

_MADV_NOHUGEPAGE = getattr(mmap, "MADV_NOHUGEPAGE", None)
_LIBC: list[ctypes.CDLL | None] = []


def _libc() -> ctypes.CDLL | None:
    if not _LIBC:
        lib = None
        if sys.platform.startswith("linux") and _MADV_NOHUGEPAGE is not None:
            try:
                lib = ctypes.CDLL(None, use_errno=True)
                lib.madvise.argtypes = [ctypes.c_void_p, ctypes.c_size_t, ctypes.c_int]
                lib.madvise.restype = ctypes.c_int
            except (OSError, AttributeError):
                lib = None
        _LIBC.append(lib)
    return _LIBC[0]


def small_pages(a: np.ndarray) -> np.ndarray:
    """``a`` (a fresh C-contiguous array not yet written), its whole pages advised not to be huge
    pages (``madvise(MADV_NOHUGEPAGE)``; a failure is ignored: the advice is only about speed)."""
    lib = _libc()
    if lib is None or a.nbytes < 4 << 20 or not a.flags.c_contiguous:
        return a
    page = mmap.PAGESIZE
    start = -(-a.ctypes.data // page) * page
    end = (a.ctypes.data + a.nbytes) // page * page
    if end > start:
        lib.madvise(start, end - start, _MADV_NOHUGEPAGE)
    return a
