"""The fast statistics of the signal-fault scan equal their plain definitions exactly.

:func:`rigid.io.faults._robust_scale` takes its block medians by one sort of all the blocks and
its global median by a bracketed selection; both must give bit for bit what the plain
:func:`numpy.nanmedian` per block and :func:`numpy.median` give (the findings, their spans and
the numbers in their text depend on them), on random data with ties, zeros and skipped samples.
"""

from __future__ import annotations

import numpy as np
import pytest

from rigid.io.faults import _BLOCK, REL_FLOOR, _block_medians, _median, _robust_scale


def _reference_scale(r: np.ndarray, skip: np.ndarray, span: float) -> np.ndarray:
    """The local robust scale written plainly (nanmedian per block, full median, masks)."""
    a = np.where(skip, np.nan, np.abs(r))
    n = a.size
    nb = -(-n // _BLOCK)
    pad = np.full(nb * _BLOCK, np.nan)
    pad[:n] = a
    med = np.full(nb, np.nan)
    for i, row in enumerate(pad.reshape(nb, _BLOCK)):
        if np.any(~np.isnan(row)):
            med[i] = np.nanmedian(row)
    good = np.abs(r)[~skip]
    glob = float(np.median(good)) if good.size else 0.0
    med = np.where(np.isnan(med), glob, med)
    if nb > 2:
        med = np.maximum(med, np.maximum(np.roll(med, 1), np.roll(med, -1)))
    loc = np.repeat(med, _BLOCK)[:n]
    nz = good[good > 0]
    floor = max(0.1 * glob, float(nz.min()) if nz.size else 0.0, REL_FLOOR * span, 1e-300)
    return 1.4826 * np.maximum(loc, floor)


def _data(rng: np.random.Generator, n: int, case: int) -> tuple[np.ndarray, np.ndarray]:
    r = rng.standard_normal(n) * 10.0 ** rng.uniform(-8, 3)
    if case == 1:
        r = np.round(r, 1)  # quantised: many ties, even medians of equal values
    if case == 2:
        r[rng.random(n) < 0.3] = 0.0
    skip = rng.random(n) < (0.0, 0.05, 0.5, 0.99)[case]
    if case == 3:
        skip[: min(n, 3 * _BLOCK)] = True  # whole blocks skipped
    return r, skip


@pytest.mark.parametrize("case", range(4))
def test_robust_scale_equals_the_plain_definition(case: int) -> None:
    rng = np.random.default_rng(case)
    for n in (5, 249, 250, 251, 1000, 2 * _BLOCK + 17, 12_345):
        r, skip = _data(rng, n, case)
        span = float(rng.uniform(0.0, 1.0))
        assert np.array_equal(_robust_scale(r, skip, span), _reference_scale(r, skip, span)), (case, n)


def test_block_medians_of_a_fully_skipped_block_are_nan() -> None:
    a = np.arange(3 * _BLOCK, dtype=float)
    skip = np.zeros(a.size, bool)
    skip[_BLOCK:2 * _BLOCK] = True
    med = _block_medians(a, skip)
    assert np.isnan(med[1])
    assert med[0] == np.median(a[:_BLOCK]) and med[2] == np.median(a[2 * _BLOCK:])


@pytest.mark.parametrize("case", range(4))
def test_bracketed_median_equals_numpy_median(case: int) -> None:
    rng = np.random.default_rng(10 + case)
    for n in (19_999, 20_000, 20_001, 77_777, 200_000):
        v = np.abs(rng.standard_normal(n))
        if case == 1:
            v = np.round(v, 1)
        if case == 2:
            v[rng.random(n) < 0.6] = 0.0  # the median among many equal values
        if case == 3:
            v = np.sort(v)  # ordered data: the strided sample sees a structured array
        assert _median(v) == float(np.median(v)), (case, n)


@pytest.mark.parametrize("case", range(4))
def test_compiled_scans_equal_the_numpy_expressions(case: int) -> None:
    """The compiled hit list and longest run of equal samples are the numpy expressions they
    replace, exactly."""
    from rigid.io._faults_kernels import hits_beyond, longest_equal_run

    rng = np.random.default_rng(10 + case)
    for n in (5, 249, 250, 251, 1000, 2 * _BLOCK + 17, 12_345):
        r, skip = _data(rng, n, case)
        limit = rng.uniform(0.0, 2.0, -(-n // _BLOCK)) * np.median(np.abs(r))
        want = np.flatnonzero((np.abs(r) > np.repeat(limit, _BLOCK)[:n]) & ~skip)
        assert np.array_equal(hits_beyond(r, skip, limit, _BLOCK), want), (case, n)
        x = np.round(np.cumsum(rng.standard_normal(n)), 0 if case == 1 else 6)
        x[n // 3: n // 3 + case * 7] = x[n // 3]  # a run of equal samples
        _, lengths = (lambda d: (None, np.flatnonzero(d == -1) - np.flatnonzero(d == 1)))(
            np.diff(np.concatenate(([0], (np.diff(x) == 0).astype(np.int8), [0]))))
        assert longest_equal_run(x) == (int(lengths.max()) + 1 if lengths.size else 1), (case, n)
