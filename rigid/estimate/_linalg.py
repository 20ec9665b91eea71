"""Least squares with a rank check, and BLAS held to one thread for small calls (private).

:func:`lstsq_checked` solves ``A x ~ B`` by QR with column pivoting (:func:`scipy.linalg.qr`) and
reports a design whose columns are (nearly) linearly dependent instead of turning it into huge
coefficients: an exactly zero column, a duplicated one, or one within ``rcond`` of the span of
the others.

:func:`one_blas_thread` runs a block with the BLAS thread pool limited to one thread
(:mod:`threadpoolctl`): a threaded BLAS woken by a tall product or least squares on a machine
with few cores spins its threads against the compiled recursions running beside it, for work
that takes a single thread well under a millisecond.
"""

from __future__ import annotations

import threading
import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import numpy as np
import numpy.typing as npt

from rigid.exceptions import IdentifiabilityWarning

__all__ = ["RCOND", "SMALL_WORK", "lstsq_checked", "lstsq_operator", "one_blas_thread"]

FloatArray = npt.NDArray[np.float64]

#: a pivoted-QR diagonal below this fraction of the largest marks a dependent column
RCOND = 1e-10

#: products of at least this many multiply-adds are run with one BLAS thread (smaller ones do
#: not wake the threads)
SMALL_WORK = 1 << 16

_LOCK = threading.Lock()
_STATE: dict[str, Any] = {"depth": 0, "limiter": None, "controller": None}


def _controller() -> Any:
    """One :class:`threadpoolctl.ThreadpoolController`, made on first use (inspecting the loaded
    libraries costs about a millisecond; its ``limit`` a few microseconds)."""
    if _STATE["controller"] is None:
        from threadpoolctl import ThreadpoolController

        _STATE["controller"] = ThreadpoolController()
    return _STATE["controller"]


def _release_control() -> None:
    """Let the next thread set the OpenBLAS limit (threadpoolctl >= 3.8 lets only one thread at a
    time set it; older versions have no such rule)."""
    import threadpoolctl

    clear = getattr(getattr(threadpoolctl, "OpenBLASController", None), "clear_controlling_thread", None)
    if clear is not None:
        clear(force=True)


@contextmanager
def one_blas_thread() -> Iterator[None]:
    """Run the block with one BLAS thread.

    The BLAS thread pool is one per process: the first of overlapping blocks (of any Python
    threads) sets the limit, the last one to end restores it; the blocks themselves run
    concurrently.
    """
    with _LOCK:
        if _STATE["depth"] == 0:
            _release_control()
            _STATE["limiter"] = _controller().limit(limits=1, user_api="blas")
        _STATE["depth"] += 1
    try:
        yield
    finally:
        with _LOCK:
            _STATE["depth"] -= 1
            if _STATE["depth"] == 0:
                _release_control()
                _STATE["limiter"].restore_original_limits()
                _STATE["limiter"] = None
                _release_control()


def lstsq_operator(A: FloatArray, *, what: str, rcond: float = RCOND
                   ) -> tuple[FloatArray, npt.NDArray[np.bool_]]:
    """The ``(p, L)`` matrix ``P`` whose product ``P @ B`` is the least-squares ``X`` of ``A X ~ B``
    (``A`` (L, p)), with a rank check; see :func:`lstsq_checked`.  For one design and many
    right-hand sides (the same prior window of every block)."""
    from scipy.linalg import qr, solve_triangular

    A = np.asarray(A, dtype=np.float64)
    L, p = A.shape
    Q, R, piv = qr(A, mode="economic", pivoting=True, check_finite=False)
    d = np.abs(np.diag(R))
    rank = int(np.count_nonzero(d > rcond * d[0])) if p and L and d[0] > 0 else 0
    P = np.zeros((p, L))
    if rank:
        P[piv[:rank]] = solve_triangular(R[:rank, :rank], Q[:, :rank].T, check_finite=False)
    determined = np.zeros(p, dtype=bool)
    determined[piv[:rank]] = True
    if rank < p:
        cols = ", ".join(str(int(j)) for j in np.flatnonzero(~determined))
        warnings.warn(f"{what}: design column(s) {cols} of {p} are zero or linearly dependent on the others "
                      f"(rank {rank}); their coefficients are not determined and are set to 0",
                      IdentifiabilityWarning, stacklevel=3)
    return P, determined


def lstsq_checked(A: FloatArray, B: FloatArray, *, what: str, rcond: float = RCOND
                  ) -> tuple[FloatArray, npt.NDArray[np.bool_]]:
    """Least-squares ``X`` of ``A X ~ B`` (``A`` (L, p), ``B`` (L,) or (L, b)) with a rank check.

    QR with column pivoting: the columns whose pivot falls below ``rcond`` times the largest are
    linearly dependent on the others (a zero column, a duplicated or near-collinear one).  Their
    coefficients are not determined: they are set to 0 (the others are the least-squares fit on
    the independent columns alone) and an :class:`~rigid.exceptions.IdentifiabilityWarning` names
    them (``what`` says which fit).  Returns ``X`` and the mask of the determined coefficients.
    """
    P, determined = lstsq_operator(A, what=what, rcond=rcond)
    return P @ np.asarray(B, dtype=np.float64), determined
