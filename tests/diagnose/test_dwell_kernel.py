"""The dwell scan (compiled, or the Python loop when numba is not loaded) gives the runs of the
plain loop it replaced, exactly."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import pytest

from rigid.diagnose._dwell_kernel import dwell_runs
from rigid.diagnose.segment import _dwell_runs, _dwells

FloatArray = npt.NDArray[np.float64]


def _reference(f: FloatArray, valid: npt.NDArray[np.bool_], rate_hz: float, tol_rel: float,
            tol_abs_hz: float, min_dwell_s: float) -> list[tuple[int, int]]:
    """Runs (start, stop) where the frequency stays within tolerance for at least ``min_dwell_s``."""
    stride = max(int(round(0.01 * rate_hz)), 1)
    idx = np.arange(0, f.size, stride)
    fd, vd = f[idx], valid[idx]
    runs: list[tuple[int, int]] = []
    start, acc, cnt = -1, 0.0, 0
    for j in range(idx.size):
        if not vd[j]:
            if start >= 0:
                runs.append((start, j))
            start, acc, cnt = -1, 0.0, 0
            continue
        if start >= 0:
            mean = acc / cnt
            if abs(fd[j] - mean) <= max(tol_abs_hz, tol_rel * mean):
                acc, cnt = acc + fd[j], cnt + 1
                continue
            runs.append((start, j))
        start, acc, cnt = j, float(fd[j]), 1
    if start >= 0:
        runs.append((start, idx.size))
    min_len = min_dwell_s * rate_hz / stride
    return [(int(idx[a]), int(idx[b - 1]) + stride) for a, b in runs if b - a >= min_len]



@pytest.mark.parametrize("seed", range(4))
def test_dwell_runs_equal_the_python_loop(seed: int) -> None:
    rng = np.random.default_rng(seed)
    fs = 500.0
    n = 40_000
    # stepped frequencies with jitter, a slow drift and invalid stretches
    steps = np.repeat(rng.uniform(1.0, 8.0, 20), n // 20)
    f = steps * (1 + 0.004 * rng.standard_normal(n)) + np.linspace(0, 0.05 * seed, n)
    valid = rng.random(n) > 0.002
    valid[n // 3: n // 3 + 700] = False
    for tol_rel, tol_abs, min_s in ((0.01, 0.02, 2.0), (0.002, 0.0, 0.5), (0.05, 0.1, 0.0)):
        assert _dwells(f, valid, fs, tol_rel, tol_abs, min_s) == _reference(f, valid, fs, tol_rel, tol_abs, min_s)
        fd, vd = f[::5].copy(), valid[::5].copy()
        assert dwell_runs(fd, vd, tol_abs, tol_rel).tolist() == _dwell_runs(fd, vd, tol_abs, tol_rel).tolist()
    assert _dwells(f, np.zeros(n, bool), fs, 0.01, 0.02, 2.0) == []
    assert _dwells(np.full(n, 3.0), np.ones(n, bool), fs, 0.01, 0.02, 2.0) == [(0, n)]
