"""The viscous/Coulomb split: the whole-log and the at-speed fit, one kept by evidence."""

from __future__ import annotations

import numpy as np
import pytest

from rigid.identify._regress import LSFit
from rigid.identify.mechanics import AT_SPEED_NOTE, WHOLE_LOG_NOTE, _choose_split

NAMES = ("m", "k", "c", "Fc", "F0_0")


def _fit(values: list[float], std: list[float]) -> LSFit:
    return LSFit(names=NAMES, values=np.array(values, dtype=float), cov=np.diag(np.square(std)), cond=10.0,
                 rms_residual=1.0, n_rows=1000, lag=10)


WHY = AT_SPEED_NOTE + "; the equations are solved on the 40 % of instants ..."


def test_clean_drive_keeps_the_whole_log_fit_and_widens_it_by_the_difference() -> None:
    """A drive with clean reversals: the at-speed fit (a narrow range of speeds) is imprecise and
    agrees with the whole-log fit within its errors; the whole log's reversals separate viscous
    from Coulomb friction: it is kept, and the at-speed difference enters its errors."""
    whole = _fit([95.1, 10.0, 203.0, 20.4, 1.0], [0.3, 5.0, 3.0, 0.3, 0.1])
    fast = _fit([96.1, 11.0, 157.0, 25.5, 1.2], [3.6, 8.0, 34.0, 3.8, 0.5])
    kept, note, at_speed = _choose_split(whole, fast, WHY)
    assert at_speed is False and WHOLE_LOG_NOTE in note and note.startswith(AT_SPEED_NOTE)
    np.testing.assert_array_equal(kept.values, whole.values)
    d = fast.values - whole.values
    np.testing.assert_allclose(kept.cov, whole.cov + np.outer(d, d))
    c, sc = kept.get("c")
    assert c == 203.0 and sc == pytest.approx(np.hypot(3.0, 46.0))


def test_whole_log_fit_refuted_at_speed_keeps_the_at_speed_fit() -> None:
    """Stribeck and sticking pull the whole-log split (damping 12 against 50 at speed, far beyond
    the at-speed errors): the at-speed fit is kept, its errors not widened by that bias."""
    whole = _fit([24.6, 1.5e5, 12.0, 27.4, 1.0], [0.5, 40.0, 56.0, 4.9, 0.1])
    fast = _fit([25.1, 1.5e5, 50.8, 24.9, 1.0], [0.1, 36.0, 1.3, 0.14, 0.1])
    kept, note, at_speed = _choose_split(whole, fast, WHY)
    assert at_speed is True and "refuted" in note and note.startswith(AT_SPEED_NOTE)
    assert kept is fast


def test_agreeing_fits_keep_the_more_precise_one() -> None:
    whole = _fit([25.0, 1.5e5, 48.0, 25.2, 1.0], [0.5, 40.0, 20.0, 2.0, 0.1])
    fast = _fit([25.1, 1.5e5, 50.8, 24.9, 1.0], [0.1, 36.0, 1.3, 0.14, 0.1])
    kept, note, at_speed = _choose_split(whole, fast, WHY)
    assert at_speed is True and "agrees" in note
    np.testing.assert_array_equal(kept.values, fast.values)
    assert kept.get("c")[1] == pytest.approx(np.hypot(1.3, 2.8))


def test_one_frequency_log_keeps_its_default_band_when_the_wider_band_disagrees() -> None:
    """A 6.1-Hz sine at 200 Hz: the instants at speed need a 4x wider low-pass (75 Hz), which
    admits the waveform's harmonics up to the oil column (near 45 Hz); there the at-speed fit gave
    heave damping -44718 +- 1.3e4 against 10000 N s/m and Coulomb friction 3434 and 3853 +- 560 N
    against 1600 and 1300.  It disagrees with the default band's fit (right): that is kept, the
    difference in its errors; every value within 3 std."""
    import warnings

    from independent.sim import simulate_log
    from rigid.identify import identify
    from rigid.identify.bandwidth import BAND_NOTE

    sine = {"stroke_m": 0.002, "freq_hz": 6.102724361801377, "ramp_s": 0.9319113516184399}
    log, truth = simulate_log("plant", "fixed", fs_hz=200.0, duration_s=25.8, seed=10057, excitation_params=sine,
                              mode="heave", flows=False)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        idn = identify(log)
    assert any(n.startswith(BAND_NOTE) for n in idn.notes)
    for name in ("damping_heave_Ns_per_m", "friction_coulomb_left_N", "friction_coulomb_right_N"):
        p, t = idn.parameters[name], truth["parameters"][name]
        assert p.value is not None and abs(p.value - t) <= 3 * p.std, (name, p.value, p.std, t)
