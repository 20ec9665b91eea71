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

__all__ = ["RCOND", "lstsq_checked", "one_blas_thread"]

FloatArray = npt.NDArray[np.float64]

#: a pivoted-QR diagonal below this fraction of the largest marks a dependent column
RCOND = 1e-10

_LOCK = threading.Lock()
_CONTROLLER: list[Any] = []


def _controller() -> Any:  # noqa: ANN401 - threadpoolctl's controller (untyped package)
    """One :class:`threadpoolctl.ThreadpoolController`, made on first use (inspecting the loaded
    libraries costs about a millisecond; its ``limit`` a few microseconds)."""
    if not _CONTROLLER:
        from threadpoolctl import ThreadpoolController

        _CONTROLLER.append(ThreadpoolController())
    return _CONTROLLER[0]


@contextmanager
def one_blas_thread() -> Iterator[None]:
    """Run the block with one BLAS thread.

    The BLAS thread pool is one per process: the blocks of concurrent Python threads take turns
    (a lock), so that each one sets and restores the limit itself; keep the blocks small.
    """
    with _LOCK, _controller().limit(limits=1, user_api="blas"):
        yield


def lstsq_checked(A: FloatArray, B: FloatArray, *, what: str, rcond: float = RCOND
                  ) -> tuple[FloatArray, npt.NDArray[np.bool_]]:
    """Least-squares ``X`` of ``A X ~ B`` (``A`` (L, p), ``B`` (L,) or (L, b)) with a rank check.

    QR with column pivoting: the columns whose pivot falls below ``rcond`` times the largest are
    linearly dependent on the others (a zero column, a duplicated or near-collinear one).  Their
    coefficients are not determined: they are set to 0 (the others are the least-squares fit on
    the independent columns alone) and an :class:`~rigid.exceptions.IdentifiabilityWarning` names
    them.  Returns ``X`` and the mask of the determined coefficients.
    """
    from scipy.linalg import qr, solve_triangular

    A = np.asarray(A, dtype=np.float64)
    B = np.asarray(B, dtype=np.float64)
    p = A.shape[1]
    Q, R, piv = qr(A, mode="economic", pivoting=True)
    d = np.abs(np.diag(R))
    rank = int(np.count_nonzero(d > rcond * d[0])) if p and d[0] > 0 else 0
    X = np.zeros((p, *B.shape[1:]))
    if rank:
        X[piv[:rank]] = solve_triangular(R[:rank, :rank], Q[:, :rank].T @ B)
    determined = np.zeros(p, dtype=bool)
    determined[piv[:rank]] = True
    if rank < p:
        cols = ", ".join(str(int(j)) for j in np.flatnonzero(~determined))
        warnings.warn(f"{what}: design column(s) {cols} of {p} are zero or linearly dependent on the others "
                      f"(rank {rank}); their coefficients are not determined and are set to 0",
                      IdentifiabilityWarning, stacklevel=2)
    return X, determined
