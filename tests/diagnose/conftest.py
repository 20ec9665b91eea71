"""Synthetic 2-DoF sweep logs with known band behaviour, built directly as arrays.

The displacement follows the command (a stiff position loop) with optional left/right scale and
phase errors, odd harmonics (friction), amplitude modulation or a free mode (beating); the
chamber pressures carry the force of a mass-spring-damper whose mechanical mode is ``fn_mech_hz``
(``A Δp = (k − m ω² + i c ω) z`` per side, each side carrying half of m, c, k).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pandas as pd
import pytest

from rigid.io.sweeplog import Source, SweepLog

FS = 1000.0
AREA_M2 = 0.016
P_FIX_PA = 50e5


def _phase(kind: str, t: np.ndarray, f0: float, f1: float, dwell_s: float, dwell_freqs) -> tuple[np.ndarray, np.ndarray]:
    T = t[-1] + 1.0 / FS
    if kind == "chirp":
        f = f0 + (f1 - f0) * t / T
    elif kind == "logchirp":
        f = f0 * (f1 / f0) ** (t / T)
    elif kind == "stepped":
        idx = np.minimum((t // dwell_s).astype(int), len(dwell_freqs) - 1)
        f = np.asarray(dwell_freqs, dtype=float)[idx]
    else:  # pragma: no cover
        raise ValueError(kind)
    return f, 2.0 * np.pi * np.cumsum(f) / FS


def build_log(rng: np.random.Generator, *, kind: str = "chirp", f0: float = 1.0, f1: float = 7.0,
              duration_s: float = 60.0, dwell_s: float = 10.0, dwell_freqs=(2.0, 3.0, 4.0, 5.0, 6.0),
              stroke_m: float = 3e-3, left_scale: float = 1.0, right_scale: float = 1.0,
              left_phase_deg: float = 0.0, harmonics: dict[int, float] | None = None,
              am_depth: float = 0.0, am_freq_hz: float = 0.5, free_mode: tuple[float, float] | None = None,
              fn_mech_hz: float = 2.5, zeta: float = 0.05, mass_kg: float = 12000.0,
              noise_z_m: float = 3e-6, noise_p_pa: float = 5e3, with_command: bool = True) -> SweepLog:
    if kind == "stepped":
        duration_s = dwell_s * len(dwell_freqs)
    t = np.arange(0.0, duration_s, 1.0 / FS)
    f, ph = _phase(kind, t, f0, f1, dwell_s, dwell_freqs)
    w = 2.0 * np.pi * f
    k = mass_kg * (2.0 * np.pi * fn_mech_hz) ** 2
    c = 2.0 * zeta * np.sqrt(k * mass_kg)
    data: dict[str, np.ndarray] = {"t": t}
    if with_command:
        data["z_ref"] = stroke_m * np.cos(ph)
    for side, scale, dphi in (("left", left_scale, np.deg2rad(left_phase_deg)), ("right", right_scale, 0.0)):
        env = scale * stroke_m * (1.0 + am_depth * np.cos(2.0 * np.pi * am_freq_hz * t))
        z = env * np.cos(ph + dphi)
        for h, rel in (harmonics or {}).items():
            z = z + rel * scale * stroke_m * np.cos(h * (ph + dphi))
        if free_mode is not None:
            fn, rel = free_mode
            z = z + rel * stroke_m * np.cos(2.0 * np.pi * fn * t + 0.3)
        # force per side at the instantaneous frequency: half of m, c, k
        Zc = scale * stroke_m * np.exp(1j * (ph + dphi))
        dp = np.real(0.5 * (k - mass_kg * w**2 + 1j * c * w) * Zc) / AREA_M2
        data[f"z_{side}"] = z + noise_z_m * rng.standard_normal(t.size)
        data[f"p_{side}_a"] = P_FIX_PA - 0.5 * dp + noise_p_pa * rng.standard_normal(t.size)
        data[f"p_{side}_b"] = P_FIX_PA + 0.5 * dp + noise_p_pa * rng.standard_normal(t.size)
    return SweepLog(data=pd.DataFrame(data), source=Source(path="synthetic.csv"))


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(61)


@pytest.fixture
def make_log(rng) -> Callable[..., SweepLog]:
    def _make(**kw) -> SweepLog:
        return build_log(rng, **kw)

    return _make
