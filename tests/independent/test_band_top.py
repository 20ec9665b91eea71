"""The pressure peak of a chirp without flows: the top end of a harmonic's band (k x the sweep's
top frequency, where the sweep stops) is not the oil column (:func:`rigid.identify.pressure_peak.band_top`).

A 1-7 Hz chirp of the independent simulator's plant: the 5th harmonic's band top stood 12.5 dB
out at 33.6 Hz, beside the column's wide peak (46.3 Hz, 4.8 dB behind it), and was taken for
the column on every log of 60 s or more (beta 0.62-0.64 GPa at z = -44 to -58, truth 1.2 GPa).
"""

from __future__ import annotations

import warnings

from independent.sim import simulate_log

SWEEP = {"f0_hz": 1.0, "f1_hz": 7.0, "stroke_m": 0.006}


def test_band_top_of_the_5th_harmonic_is_not_the_column() -> None:
    """60 s at 500 Hz: the band top is rejected with the reason, the column's peak is found and
    beta is within 3 std of the truth (it was 0.62 GPa at z = -44)."""
    import rigid
    from rigid.identify.pressure_peak import find_peak

    log, truth = simulate_log("plant", "linear_chirp", fs_hz=500.0, duration_s=60.0, flows=False,
                              excitation_params=SWEEP)
    found = find_peak(log, (1.0, 7.0))
    assert found.peak is not None and abs(found.peak.freq_hz / truth["modes"]["integrated"]["heave"] - 1) < 0.05
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        rep = rigid.analyze([log], generated=None, output_error=False).report
    beta, true = rep["parameters"]["bulk_modulus_Pa"], truth["parameters"]["bulk_modulus_Pa"]
    assert beta["value"] is not None and abs(beta["value"] - true) <= 3 * beta["std"]
    # the band top itself, as the spectrum shows it, and why it is not taken
    from rigid.identify.pressure_peak import _excitation_frequency, _pressure_sum, band_top
    from rigid.identify.spectra import spectral_peaks

    y = _pressure_sum(log)
    top = min(spectral_peaks(y, 500.0, f_exc_hz=(1.0, 7.0), n_harmonics=3, f_min_hz=22.4, f_max_hz=225.0),
              key=lambda p: p.freq_hz)
    assert 32.0 < top.freq_hz < 35.5
    why = band_top(y, _excitation_frequency(log.command("left"), 500.0), 500.0, (1.0, 7.0), top, 22.4, 225.0)
    assert why is not None and "5th harmonic" in why


def test_short_chirp_searches_above_its_top_frequency() -> None:
    """10 s at 500 Hz: the command's spectrum put the sweep's top at 5.25 Hz and the search began
    inside the 3rd harmonic's band (a peak at 18.1 Hz, beta 0.18 GPa at z = -74); the top the
    instantaneous frequency reaches is used, beta within 3 std."""
    import rigid

    log, truth = simulate_log("plant", "linear_chirp", fs_hz=500.0, duration_s=10.0, flows=False,
                              excitation_params=SWEEP)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        rep = rigid.analyze([log], generated=None, output_error=False).report
    beta, true = rep["parameters"]["bulk_modulus_Pa"], truth["parameters"]["bulk_modulus_Pa"]
    assert beta["value"] is not None and abs(beta["value"] - true) <= 3 * beta["std"]
