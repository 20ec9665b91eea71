"""Compiled scans of the signal-fault search (numba, private; :mod:`rigid.io.faults`).

Each kernel is one pass over a channel that gives exactly what the numpy expression named in
its docstring gives (same arithmetic), without the full-length temporaries (``tests/faults/test_faults_fast.py``).
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["longest_equal_run", "hits_beyond"]


@njit(cache=True, nogil=True)
def longest_equal_run(x) -> int:  # noqa: ANN001 - numba kernel
    """The longest run of equal consecutive samples (1 when none are equal): ``max(lengths) + 1``
    of the runs of ``np.diff(x) == 0``."""
    best = 0
    cur = 0
    for i in range(1, x.size):
        if x[i] - x[i - 1] == 0:
            cur += 1
            if cur > best:
                best = cur
        else:
            cur = 0
    return best + 1


@njit(cache=True, nogil=True)
def hits_beyond(r, skip, limit, block) -> np.ndarray:  # noqa: ANN001 - numba kernel
    """``np.flatnonzero((np.abs(r) > np.repeat(limit, block)[:n]) & ~skip)``."""
    n = r.size
    count = 0
    for i in range(n):
        if not skip[i] and abs(r[i]) > limit[i // block]:
            count += 1
    out = np.empty(count, np.int64)
    j = 0
    for i in range(n):
        if not skip[i] and abs(r[i]) > limit[i // block]:
            out[j] = i
            j += 1
    return out
