"""A longer log of the same rig has the smaller error and no bias beyond it (rigid's simulator,
plant preset): a 240-s heave sweep against the 60-s one.  The 10-min and 1-h figures are in
docs/identify.md (they take minutes)."""

from __future__ import annotations

import warnings

import pytest

from _identify_truth import make_log
from rigid.model import LinearChirp, SensorNoise, get_preset


def _mass(duration_s: float) -> tuple[float, float]:
    import rigid

    osc = get_preset("plant")
    log = make_log(osc, LinearChirp(f0_hz=1.0, f1_hz=7.0, duration_s=duration_s, stroke_m=0.006), rate_hz=1000.0,
                   noise=SensorNoise(), seed=6, flows=True)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        p = rigid.analyze([log], generated=None, output_error=False).report["parameters"]["mass_kg"]
    return p["value"], p["std"]


@pytest.fixture(scope="module")
def masses():
    return {d: _mass(d) for d in (60.0, 240.0)}


def test_a_longer_log_has_the_smaller_error_and_its_truth_within_3_std(masses) -> None:
    """The 240-s sweep had been sent to the at-speed fit (the block jackknife's coarse
    correlations): 12032 +- 14 kg against 12002 +- 3.1 from 60 s; truth 12000."""
    (m1, s1), (m4, s4) = masses[60.0], masses[240.0]
    assert abs(m1 - 12000.0) <= 3 * s1 and abs(m4 - 12000.0) <= 3 * s4, masses
    assert s4 < s1, masses
