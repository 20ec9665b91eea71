# ruff: noqa: ANN001, ANN202  (numba kernels: argument types are numba's)
"""Compiled likelihood evaluation of the noise fit (numba, private to :mod:`rigid.estimate.noise`).

:func:`prior_mse` is one likelihood evaluation once the steady filter is known: the polynomial
prior mean of each block (the Householder least squares of
:func:`rigid.estimate._kinematic.prior_mean_batch`, operation for operation, without its
``(L, p)`` Vandermonde matrix and transposed copy: a 40 000-sample prior window, which the
search meets far below its optimum, took ~10 ms in numpy, measured) and the innovation
recursion (:func:`rigid.estimate._kernels.steady_mse`), in one call.  Same arithmetic as the
numpy formulation, so the same numbers (``tests/estimate/test_speed_kernels.py``).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from rigid.estimate._kernels import householder_cm, steady_mse

__all__: list[str] = []


@njit(cache=True, nogil=True)
def _prior_coef(Y, L, p):
    """Least-squares coefficients (p, b) of ``sum_j c_j u^j ~ Y[:, :L]``, ``u = k / L``.

    :func:`rigid.estimate._kinematic.prior_mean_batch` without the ``(L, p)`` Vandermonde
    matrix and the transposed copy of the samples: the Vandermonde rows are built here straight
    into the transposed layout of :func:`rigid.estimate._kernels.householder_cm`, the QR that
    :func:`~rigid.estimate._kernels.lstsq_householder` runs too, so the coefficients are the
    same to the last bit.  The likelihood search fits windows of
    up to tens of thousands of samples (far below its optimum, where the filter is slow);
    there the numpy form took ~10 ms a window (measured).
    """
    b = Y.shape[0]
    R = np.empty((p, L))  # R[j, i] = V[i, j] = u_i^j (as np.vander(u, p, increasing=True))
    for i in range(L):
        u = i / L
        v = 1.0
        R[0, i] = 1.0
        for j in range(1, p):
            v = v * u
            R[j, i] = v
    Z = np.empty((b, L))
    for c in range(b):
        for i in range(L):
            Z[c, i] = Y[c, i]
    return householder_cm(R, Z)


@njit(cache=True, nogil=True)
def prior_mse(blocks, d, K, F, den, n_fit, n_total):
    """Mean squared innovation of the steady filter (gain ``K``, all-pole polynomial ``den``)
    over the blocks, each started from its least-squares polynomial prior over the first
    ``n_fit`` samples: :func:`rigid.estimate._kinematic.prior_mean_batch` then
    :func:`rigid.estimate._kernels.steady_mse`, the same numbers in one call."""
    m = F.shape[0]
    coef = _prior_coef(blocks, n_fit, m)
    b = blocks.shape[0]
    x = np.empty((b, m))
    fact = 1.0
    for i in range(m):
        if i > 0:
            fact *= i
        sc = fact / float(n_fit**i)  # factorial(i) / n_fit**i: both exact in float64
        for r_ in range(b):
            x[r_, i] = coef[i, r_] * sc
    return steady_mse(blocks, d, x, K, F, den, n_total)
