"""The command's instantaneous frequency is computed once per piece by ``analyze`` and handed to
the stages that need it (preparation, pressure-peak search, per-log check, band segmentation)
as an argument: each stage given it finds what it finds computing its own, and no module keeps
a result between calls."""

from __future__ import annotations

import numpy as np
import pytest

import rigid.diagnose.segment as seg
import rigid.identify.spectra as sp
from rigid.identify._forced import excitation_steps

def _chirp(n: int = 20_000, rate: float = 1000.0) -> np.ndarray:
    t = np.arange(n) / rate
    return 0.003 * np.sin(2 * np.pi * (1.0 * t + 0.1 * t**2))


def _steps(n: int = 20_000, rate: float = 1000.0) -> np.ndarray:
    f = np.repeat([2.0, 3.0, 4.0, 5.0], n // 4)
    return 0.003 * np.sin(2 * np.pi * np.cumsum(f) / rate)


@pytest.fixture(scope="module")
def sweep():
    import warnings

    from rigid.cli import demo_sample
    from rigid.io import load_sweep

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return load_sweep(demo_sample())  # with its rig file beside it


def test_no_module_level_result_is_kept():
    assert not hasattr(sp, "_REUSE") and not hasattr(sp, "reuse_instantaneous_frequency")
    x = _chirp()
    a = sp.instantaneous_frequency(x, 1000.0)
    a.f_hz[:] = -1.0  # a caller that scribbles on its arrays does not reach the next one
    b = sp.instantaneous_frequency(x, 1000.0)
    assert np.all(b.f_hz[b.valid] > 0)


def test_steps_from_a_given_frequency_are_the_steps_computed():
    x = _steps()
    inst = sp.instantaneous_frequency(x, 1000.0)
    given, ph_given = excitation_steps(x, 1000.0, inst=inst)
    own, ph_own = excitation_steps(x, 1000.0)
    assert given == own and len(own) == 4
    np.testing.assert_array_equal(ph_given, ph_own)


def test_segmentation_from_a_given_frequency_is_the_segmentation_computed(sweep):
    ref, _ = seg.excitation_reference(sweep)
    given = seg.segment_sweep(sweep, reference_frequency=sp.instantaneous_frequency(ref, sweep.rate_hz))
    own = seg.segment_sweep(sweep)
    assert given.bands.equals(own.bands) and given.kind == own.kind
    np.testing.assert_array_equal(given.f_exc_hz, own.f_exc_hz)
    np.testing.assert_array_equal(given.phase_rad, own.phase_rad)


def test_analyze_analyses_the_command_once(sweep, monkeypatch: pytest.MonkeyPatch):
    import warnings

    from rigid.pipeline import analyze

    n_full: list[int] = []
    compute = sp.instantaneous_frequency

    def counted(x, *a, **k):
        if np.size(x) == sweep.n_samples:
            n_full.append(1)
        return compute(x, *a, **k)

    monkeypatch.setattr(sp, "instantaneous_frequency", counted)
    monkeypatch.setattr(seg, "instantaneous_frequency", counted)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        a = analyze(sweep, output_error=False, generated=None)
    assert a.identification is not None and a.diagnoses and len(a.pieces) == 1
    assert len(n_full) == 1  # the preparation, the peak search and the segmentation share one
