"""The dwell scan of :func:`rigid.diagnose.segment._dwells` compiled (numba, private).

The same sequential running mean in the same float64 order (no fast-math), so the same runs
(``tests/diagnose/test_dwell_kernel.py``).
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["dwell_runs"]


@njit(cache=True, nogil=True)
def dwell_runs(fd, vd, tol_abs_hz, tol_rel) -> np.ndarray:  # noqa: ANN001 - numba kernel
    """Runs ``(start, stop)`` (rows of the result) of the decimated frequency ``fd`` where it
    stays within ``max(tol_abs_hz, tol_rel * mean)`` of the run's running mean, ``vd`` valid."""
    m = fd.size
    out = np.empty((m + 1, 2), np.int64)
    k = 0
    start, acc, cnt = -1, 0.0, 0
    for j in range(m):
        if not vd[j]:
            if start >= 0:
                out[k, 0], out[k, 1] = start, j
                k += 1
            start, acc, cnt = -1, 0.0, 0
            continue
        if start >= 0:
            mean = acc / cnt
            if abs(fd[j] - mean) <= max(tol_abs_hz, tol_rel * mean):
                acc, cnt = acc + fd[j], cnt + 1
                continue
            out[k, 0], out[k, 1] = start, j
            k += 1
        start, acc, cnt = j, fd[j], 1
    if start >= 0:
        out[k, 0], out[k, 1] = start, m
        k += 1
    return out[:k]
