"""Fixtures for the rigid.io tests: seeded random numbers and synthetic sweep logs."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from rigid.io import CylinderSpec, RigDescription, SweepLog, check_sweep

SEED = 20240611


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(SEED)


def synthetic_frame(rng: np.random.Generator, n: int = 2000, rate_hz: float = 1000.0, dof: int = 2) -> pd.DataFrame:
    """A chirp-like sweep, SI units: sines plus noise."""
    t = np.arange(n) / rate_hz
    f = 1.0 + 6.0 * t / t[-1]
    phase = 2 * np.pi * np.cumsum(f) / rate_hz
    d = {"t": t, "z_ref": 0.005 * np.sin(phase)}
    sides = ("left", "right") if dof == 2 else ("",)
    for s in sides:
        suf = f"_{s}" if s else ""
        d[f"z{suf}"] = 0.005 * np.sin(phase - 0.1) + 1e-6 * rng.standard_normal(n)
        d[f"p{suf}_a"] = 6e6 + 4e5 * np.sin(phase + 0.3) + 2e3 * rng.standard_normal(n)
        d[f"p{suf}_b"] = 6e6 - 4e5 * np.sin(phase + 0.3) + 2e3 * rng.standard_normal(n)
        d[f"q{suf}_a"] = 1e-4 * np.cos(phase) + 1e-7 * rng.standard_normal(n)
    return pd.DataFrame(d)


def synthetic_rig(dof: int = 2, channels: dict | None = None) -> RigDescription:
    cyl = CylinderSpec(piston_area_m2=0.016, chamber_volume_m3=1.15e-3)
    return RigDescription(name="test oscillator", dof=dof, cylinder_left=cyl, cylinder_right=cyl,
                          l_h_left_m=1.25 if dof == 2 else None, l_h_right_m=1.15 if dof == 2 else None,
                          known={"mass_kg": 12000.0}, channels=channels or {})


@pytest.fixture
def frame(rng) -> pd.DataFrame:
    return synthetic_frame(rng)


@pytest.fixture
def log(frame) -> SweepLog:
    return check_sweep(frame, rig=synthetic_rig())
