"""Raw smoother output shared by the reference and the fast path (private)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

__all__ = ["CovSequence", "RawSmooth", "CombinedVariance"]

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class CovSequence:
    """A covariance per sample, stored compactly as head, constant middle and tail.

    Sample ``k`` has covariance ``head[k]`` for ``k < len(head)``, ``tail[k - (n - len(tail))]``
    for the last ``len(tail)`` samples and ``steady`` in between.  The reference path stores
    everything in ``head``.

    Attributes
    ----------
    head : (n_head, m, m) array
    steady : (m, m) array
    tail : (n_tail, m, m) array
    n : int
        Number of samples.
    """

    head: FloatArray
    steady: FloatArray
    tail: FloatArray
    n: int

    @property
    def m(self) -> int:
        return int(self.steady.shape[0])

    def __getitem__(self, k: int) -> FloatArray:
        k = int(k)
        if k < 0:
            k += self.n
        if not 0 <= k < self.n:
            raise IndexError(f"sample {k} out of range 0..{self.n - 1}")
        nh, nt = len(self.head), len(self.tail)
        if k < nh:
            return self.head[k]
        if k >= self.n - nt:
            return self.tail[k - (self.n - nt)]
        return self.steady

    def diagonal(self) -> FloatArray:
        """Per-sample diagonal, shape (n, m)."""
        out = np.empty((self.n, self.m))
        nh, nt = len(self.head), len(self.tail)
        out[:] = np.diag(self.steady)
        if nh:
            out[:nh] = np.diagonal(self.head, axis1=1, axis2=2)
        if nt:
            out[self.n - nt:] = np.diagonal(self.tail, axis1=1, axis2=2)
        return out

    def element(self, i: int, j: int) -> FloatArray:
        """Per-sample element ``(i, j)``, shape (n,)."""
        out = np.full(self.n, self.steady[i, j])
        nh, nt = len(self.head), len(self.tail)
        if nh:
            out[:nh] = self.head[:, i, j]
        if nt:
            out[self.n - nt:] = self.tail[:, i, j]
        return out


@dataclass(frozen=True, slots=True)
class RawSmooth:
    """Filter + smoother output in normalised coordinates.

    Attributes
    ----------
    xs : (n, m) array
        Smoothed states.
    Ps : CovSequence
        Smoothed covariances.
    Pf : CovSequence
        Filtered covariances.
    innov : (n,) array
        Innovations ``y_k - H x_{k|k-1}``.
    S : (n,) array
        Innovation variances.
    n_transient : int
        Samples filtered with exact time-varying gains before the steady state (0 for the
        reference path, which is time-varying throughout).
    n_tail : int
        Samples at the end smoothed with the exact time-varying covariance recursion.
    """

    xs: FloatArray
    Ps: CovSequence
    Pf: CovSequence
    innov: FloatArray
    S: FloatArray
    n_transient: int
    n_tail: int


@dataclass(frozen=True, slots=True)
class CombinedVariance:
    """Per-sample variances ``(a v_1 + b v_2) / d`` of a linear combination of two
    independently filtered channels, ``v_j = max(diag Ps_j, 0) * scale2_j``, kept compact.

    Indexing ``[:, i]`` evaluates column ``i`` on demand (as ``ChannelEstimate.std`` does from
    its :class:`CovSequence`); ``np.asarray`` gives the full ``(n, m)`` array.  Heave and
    pitch use it so that no (n, m) variance arrays are allocated up front.
    """

    cov1: CovSequence
    scale2_1: FloatArray
    cov2: CovSequence
    scale2_2: FloatArray
    a: float
    b: float
    d: float

    @property
    def shape(self) -> tuple[int, int]:
        return (self.cov1.n, self.cov1.m)

    def column(self, i: int) -> FloatArray:
        u = np.clip(self.cov1.element(i, i), 0.0, None) * self.scale2_1[i]
        v = np.clip(self.cov2.element(i, i), 0.0, None) * self.scale2_2[i]
        return (self.a * u + self.b * v) / self.d

    def __getitem__(self, key):  # noqa: ANN001 - numpy-style index
        if isinstance(key, tuple) and len(key) == 2 and isinstance(key[0], slice) \
                and key[0] == slice(None) and isinstance(key[1], (int, np.integer)):
            return self.column(int(key[1]))
        return np.asarray(self)[key]

    def __array__(self, dtype=None, copy=None):  # noqa: ANN001 - numpy's ``__array__`` protocol (dtype, copy)
        out = np.column_stack([self.column(i) for i in range(self.shape[1])])
        return out if dtype is None else out.astype(dtype)
