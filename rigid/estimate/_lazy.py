"""Full-rate smoother output recomputed on demand instead of held (private).

A 1-h log at 2 kHz has 7.2 M samples: the four smoothed states of one channel are 220 MiB, its
innovations and their variances another 110 MiB, and six channels plus heave and pitch would
hold three times the log itself.  Every later stage reads them one channel at a time (the
regressions the displacements' value and derivatives, the output-error replay the states at a
few segment starts), so a long log's :class:`~rigid.estimate.ChannelEstimate` keeps only what
rebuilds them: the channel's samples (a view of the log's column), the normalisation and the
noise levels.  The rebuild runs the very same computation as the first pass (the same compiled
recursions on the same inputs), so it gives the same numbers, bit for bit.

A rebuilt array is remembered only as long as a caller holds it (or a view of it): asking for
``value``, ``d1`` and ``d2`` of a channel while holding the first costs one rebuild, and
nothing stays in memory once the caller lets go.
"""

from __future__ import annotations

import threading
import weakref
from collections.abc import Callable
from typing import Any

import numpy as np
import numpy.typing as npt

__all__ = ["Lazy", "Resmooth", "HeavePitch", "LAZY_MIN_SAMPLES"]

FloatArray = npt.NDArray[np.float64]

#: logs with at least this many samples keep their smoothed states lazily (rebuilt on demand):
#: 2 M samples (33 min at 1 kHz) is 64 MiB of states per channel; shorter logs keep them, so
#: that repeated access costs nothing where memory does not matter
LAZY_MIN_SAMPLES = 2_000_000


class Lazy:
    """Arrays computed by ``run()`` (a tuple of them), remembered weakly.

    ``get(i)`` returns the ``i``-th array, re-running ``run`` when no caller holds it any more.
    Thread-safe (one rebuild at a time).
    """

    __slots__ = ("run", "_refs", "_lock", "__weakref__")

    def __init__(self, run: Callable[[], tuple[FloatArray, ...]]) -> None:
        self.run = run
        self._refs: list[weakref.ref] = []
        self._lock = threading.Lock()

    def get(self, i: int) -> FloatArray:
        with self._lock:
            a = self._refs[i]() if i < len(self._refs) else None
            if a is None:
                out = self.run()
                self._refs = [weakref.ref(x) for x in out]
                a = out[i]
            return a

    def __getstate__(self) -> dict[str, Any]:
        return {"run": self.run}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.run = state["run"]
        self._refs = []
        self._lock = threading.Lock()


class Resmooth:
    """Re-run of :func:`rigid.estimate.smooth_channel`'s filter and smoother on the same inputs:
    returns the SI states ``(n, m)``, the normalised innovations and their variances."""

    __slots__ = ("args",)

    def __init__(self, y: FloatArray, dt_s: float, mu: float, s: float, m: int, r_n: float, q_n: float,
                 fast: bool) -> None:
        self.args = (y, dt_s, mu, s, m, r_n, q_n, fast)

    def __getstate__(self) -> tuple:
        return self.args

    def __setstate__(self, st: tuple) -> None:
        self.args = st

    def __call__(self) -> tuple[FloatArray, FloatArray, FloatArray]:
        from rigid.estimate.states import _smooth_scaled

        raw, x = _smooth_scaled(*self.args)
        assert x is not None  # _smooth_scaled returns the states unless asked not to (states=False)
        return x, raw.innov, raw.S


class HeavePitch:
    """Heave and pitch states ``(xh, xp)`` from the two displacement estimates (one fused pass)."""

    __slots__ = ("zl", "zr", "wl", "wr", "L")

    def __init__(self, zl: Any, zr: Any, wl: float, wr: float, L: float) -> None:
        self.zl, self.zr, self.wl, self.wr, self.L = zl, zr, wl, wr, L

    def __getstate__(self) -> tuple:
        return (self.zl, self.zr, self.wl, self.wr, self.L)

    def __setstate__(self, st: tuple) -> None:
        self.zl, self.zr, self.wl, self.wr, self.L = st

    def __call__(self) -> tuple[FloatArray, FloatArray]:
        from rigid.estimate import _kernels as _k

        xl = np.ascontiguousarray(self.zl.states)
        xr = np.ascontiguousarray(self.zr.states)
        return _k.heave_pitch(xl, xr, self.wl, self.wr, self.L)
