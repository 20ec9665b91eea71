"""The dwell scan of :func:`rigid.diagnose.segment._dwells` compiled (numba, private).

The very loop of :func:`rigid.diagnose.segment._dwell_runs`, compiled: the same sequential
running mean in the same float64 order (no fast-math), so the same runs
(``tests/diagnose/test_dwell_kernel.py``).
"""

from __future__ import annotations

from numba import njit

from rigid.diagnose.segment import _dwell_runs

__all__ = ["dwell_runs"]

#: runs ``(start, stop)`` (rows) of the decimated frequency within tolerance of their running mean
dwell_runs = njit(cache=True, nogil=True)(_dwell_runs)
