"""Fixtures for rigid.estimate tests: seeded rng, simulator logs."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))

from _estimate_helpers import RATE_HZ


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20240611)


@pytest.fixture(scope="module")
def plant_sim():
    """20 s heave chirp of the plant preset with sensor noise and flows (simulator truth)."""
    model = pytest.importorskip("rigid.model")
    osc = model.get_preset("plant")
    exc = model.LinearChirp(f0_hz=1.0, f1_hz=7.0, duration_s=20.0, stroke_m=0.006)
    return model.simulate(osc, exc, mode="heave", rate_hz=RATE_HZ, noise=model.SensorNoise(),
                          seed=3, flows=True)


