"""The estimation stage's least squares reports a rank-deficient design instead of huge numbers;
one BLAS thread inside its blocks, the caller's limit after them; the autocorrelation sums."""

from __future__ import annotations

import threading
import warnings

import numpy as np
import pytest

from rigid.estimate._kinematic import prior_mean_batch
from rigid.estimate._linalg import lstsq_checked, one_blas_thread
from rigid.estimate.whiteness import _lag_products, check_whiteness
from rigid.exceptions import IdentifiabilityWarning


def _design(rng: np.random.Generator, n: int = 500) -> np.ndarray:
    return np.column_stack([np.ones(n), rng.standard_normal(n), np.linspace(0.0, 1.0, n)])


def test_full_rank_is_numpys_least_squares(rng) -> None:
    A = _design(rng)
    B = rng.standard_normal((A.shape[0], 3))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        X, ok = lstsq_checked(A, B, what="test")
    assert ok.all()
    assert np.allclose(X, np.linalg.lstsq(A, B, rcond=None)[0], rtol=1e-12, atol=1e-13)


@pytest.mark.parametrize("case", ["zero", "duplicate", "near_collinear"])
def test_dependent_column_is_reported_not_huge(rng, case) -> None:
    A = _design(rng)
    y = A @ np.array([0.5, 2.0, -1.0]) + 1e-3 * rng.standard_normal(A.shape[0])
    extra = {"zero": np.zeros(A.shape[0]), "duplicate": A[:, 1].copy(),
             "near_collinear": A[:, 1] + 1e-13 * rng.standard_normal(A.shape[0])}[case]
    A2 = np.column_stack([A[:, :2], extra, A[:, 2:]])  # the dependent column third of four
    with pytest.warns(IdentifiabilityWarning, match=r"test fit: design column\(s\) \d of 4 .*\(rank 3\)"):
        X, ok = lstsq_checked(A2, y, what="test fit")
    assert np.all(np.isfinite(X)) and np.max(np.abs(X)) < 10.0
    assert ok.sum() == 3 and X[~ok] == 0.0
    if case == "zero":
        assert not ok[2]
    # the fit itself is the full-rank one on the independent columns
    assert np.allclose(A2 @ X, A @ np.linalg.lstsq(A, y, rcond=None)[0], atol=1e-9)


def test_all_zero_design_gives_zeros() -> None:
    with pytest.warns(IdentifiabilityWarning, match="rank 0"):
        X, ok = lstsq_checked(np.zeros((20, 2)), np.ones(20), what="test")
    assert not ok.any() and np.array_equal(X, np.zeros(2))


def test_prior_mean_of_a_cubic_is_exact() -> None:
    L, m = 400, 4
    k = np.arange(L, dtype=float)
    c = np.array([1.5, -0.02, 3e-4, -2e-7])  # value and derivatives per sample^i / i!
    Y = np.stack([np.polyval(c[::-1], k), -np.polyval(c[::-1], k)])
    x = prior_mean_batch(Y, m)
    from math import factorial

    expect = np.array([c[i] * factorial(i) for i in range(m)])
    assert np.allclose(x[0], expect, rtol=1e-9, atol=1e-12)
    assert np.allclose(x[1], -expect, rtol=1e-9, atol=1e-12)


def test_lag_products_are_the_dot_products(rng) -> None:
    c = rng.standard_normal(5001)
    s = _lag_products(c, 20)
    assert np.allclose(s, [c[: c.size - k] @ c[k:] for k in range(21)], rtol=1e-12, atol=1e-9)
    assert np.array_equal(_lag_products(np.array([1.0, 2.0]), 3), [5.0, 2.0, 0.0, 0.0])
    assert check_whiteness(rng.standard_normal(3)).n == 3


def test_one_blas_thread_restores_the_limit_also_from_threads() -> None:
    from threadpoolctl import threadpool_info

    def blas_threads() -> list[int]:
        return [d["num_threads"] for d in threadpool_info() if d["user_api"] == "blas"]

    before = blas_threads()
    seen: list[list[int]] = []

    def work() -> None:
        with one_blas_thread():
            seen.append(blas_threads())

    work()
    ts = [threading.Thread(target=work) for _ in range(3)]
    for t in ts:
        t.start()
    for t in ts:
        t.join()
    assert all(all(v == 1 for v in s) for s in seen) and len(seen) == 4
    assert blas_threads() == before
