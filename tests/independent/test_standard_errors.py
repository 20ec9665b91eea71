"""Standard errors that hold: a pitch sweep alone, a worn heave sweep with a little pitch, a
longer log of the same rig, and several tests in one log while the oil warms.

Each test states the truth it is checked against; the values must be right within 3 reported
standard errors (or null with the reason), and a longer log must not have the larger error.
"""

from __future__ import annotations

import warnings

import pytest

from independent.sim import PLANT, bulk_modulus_mean, simulate_log

SWEEP = {"f0_hz": 1.0, "f1_hz": 7.0, "stroke_m": 0.006}


def _analyze(log):
    import rigid

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return rigid.analyze([log], generated=None, output_error=False).report


def _mode(rep: dict, fam: str, dof: str) -> dict:
    return next(m for m in rep["modes"][fam] if m["dof"] == dof)


def test_clean_pitch_sweep_pitch_mode_within_its_error() -> None:
    """A clean pitch sweep alone: its pitch mode is found without the heave direction; it was
    reported uncorrected for the heave-pitch coupling with a 13x too small error (-0.05 % at
    z = -13); now corrected, the correction's size in its error."""
    log, truth = simulate_log("plant", "linear_chirp", fs_hz=500.0, duration_s=30.0, mode="pitch", noise=False,
                              sensor_errors=False, excitation_params={**SWEEP, "stroke_m": 0.002})
    rep = _analyze(log)
    m = _mode(rep, "mechanical", "pitch")
    f = truth["modes"]["mechanical"]["pitch"]
    assert m["freq_hz"] is not None and abs(m["freq_hz"] / f - 1) < 0.01
    assert abs(m["freq_hz"] - f) <= 3 * m["freq_std_hz"], (m["freq_hz"], m["freq_std_hz"], f)
    assert _mode(rep, "mechanical", "heave")["freq_hz"] is None
    assert "not excited" in rep["parameters"]["mass_kg"]["reason"]


def test_worn_heave_sweep_pitch_values_null_with_reason_or_covering() -> None:
    """A worn rig whose left valve delivers half (the left side lags, pitch a few % of heave) and
    a lighter table (J = 2528 kg m^2): the pitch values of its heave sweep are null with the
    reason, or their errors cover the truth."""
    log, truth = simulate_log("plant", "linear_chirp", fs_hz=500.0, duration_s=30.0, seed=1, inertia_kgm2=2528.0,
                              valve_flow_left=0.5 * PLANT["valve_flow_right"], excitation_params=SWEEP)
    rep = _analyze(log)
    for name in ("inertia_kgm2", "stiffness_pitch_Nm_per_rad"):
        p = rep["parameters"][name]
        if p["value"] is None:
            assert "not excited" in p["reason"] and "pitch sweep" in p["reason"]
        else:
            assert abs(p["value"] - truth["parameters"][name]) <= 3 * p["std"], (name, p)
    for fam in ("mechanical", "integrated"):
        m = _mode(rep, fam, "pitch")
        if m["freq_hz"] is None:
            assert "not excited" in m["reason"]
        else:
            assert abs(m["freq_hz"] - truth["modes"][fam]["pitch"]) <= 3 * m["freq_std_hz"], (fam, m)


@pytest.fixture(scope="module")
def warming():
    """Three 15-s sweeps in one log while the oil warms: beta 1.4 -> 1.1 GPa."""
    drift = [(0.0, 1.4e9), (45.0, 1.1e9)]
    log, truth = simulate_log("plant", [("linear_chirp", 15.0, SWEEP)] * 3, fs_hz=500.0, seed=3,
                              bulk_modulus_drift=drift)
    return _analyze(log), truth


def test_three_tests_while_the_oil_warms_get_per_test_bulk_moduli(warming) -> None:
    rep, truth = warming
    p = rep["parameters"]["bulk_modulus_Pa"]
    assert p["value"] is not None
    assert "an average over the 3 tests" in p["note"] and "differ beyond their errors" in p["note"]
    tests = p["per_test"]
    assert [x["test"] for x in tests] == [0, 1, 2]
    drift = truth["bulk_modulus_drift"]
    for x in tests:
        # the true beta sweeps over a range within each test: the value lies in it (3 std)
        hi, lo = (bulk_modulus_mean(drift, t, t) for t in (x["t_start_s"], x["t_stop_s"]))
        assert lo - 3 * x["std"] <= x["value"] <= hi + 3 * x["std"], (x, lo, hi)
    assert tests[0]["value"] > tests[1]["value"] > tests[2]["value"]
    assert any("bulk modulus differs between the tests of one log" in w for w in rep["warnings"])
    assert "per_test" in _mode(rep, "integrated", "heave")
    from rigid.report import validate_report

    validate_report(rep)
    bad = {**rep, "parameters": {**rep["parameters"], "bulk_modulus_Pa": {**p, "per_test": [{"test": 0}]}}}
    with pytest.raises(Exception, match="per_test|required|log"):
        validate_report(bad)


def test_three_tests_while_the_oil_warms_without_flows_get_per_test_bulk_moduli() -> None:
    """No flow channels: the whole log of three identical sweeps is periodic (its pressure
    spectrum forced lines only) and gives no bulk modulus; each test's pressure peak does, within
    3 std of the range the true one sweeps over in it.  A test's cut must stay inside the test:
    the segmentation's boundaries are 0.5 s early here, and the previous sweep's top end in the
    cut had given tests 2 and 3 a beta 85 % low (0.17 +- 0.03 GPa against 1.2-1.3)."""
    drift = [(0.0, 1.4e9), (45.0, 1.1e9)]
    log, truth = simulate_log("plant", [("linear_chirp", 15.0, SWEEP)] * 3, fs_hz=500.0, flows=False, seed=0,
                              bulk_modulus_drift=drift)
    rep = _analyze(log)
    p = rep["parameters"]["bulk_modulus_Pa"]
    assert p["value"] is None and "repeats every 15 s" in p["reason"]
    tests = p["per_test"]
    assert [x["test"] for x in tests] == [0, 1, 2]
    for x in tests:
        assert x["t_stop_s"] - x["t_start_s"] >= 8.0
        hi, lo = (bulk_modulus_mean(drift, t, t) for t in (x["t_start_s"], x["t_stop_s"]))
        assert lo - 3 * x["std"] <= x["value"] <= hi + 3 * x["std"], (x, lo, hi)
        assert x["std"] < 0.25 * x["value"]
    assert "the whole log gives none, 3 of its tests" in p["note"]
    assert any(w.startswith("bulk modulus: none from the whole log") for w in rep["warnings"]), rep["warnings"]
    from rigid.report import validate_report

    validate_report(rep)


def test_three_tests_at_one_bulk_modulus_get_no_per_test_value() -> None:
    """The same three sweeps with constant oil: nothing is split per test (no false note)."""
    log, _ = simulate_log("plant", [("linear_chirp", 15.0, SWEEP)] * 3, fs_hz=500.0, seed=3)
    rep = _analyze(log)
    assert len(rep["tests"]) == 3
    assert not [k for k, p in rep["parameters"].items() if "per_test" in p]
    assert not [m for ms in rep["modes"].values() for m in ms if "per_test" in m]


def test_bulk_modulus_drift_default_is_the_constant_log() -> None:
    a, _ = simulate_log("plant", "linear_chirp", fs_hz=500.0, duration_s=3.0, seed=2)
    b, _ = simulate_log("plant", "linear_chirp", fs_hz=500.0, duration_s=3.0, seed=2,
                        bulk_modulus_drift=[(0.0, PLANT["bulk_modulus_Pa"])])
    assert a.data.equals(b.data)
    c, _ = simulate_log("plant", "linear_chirp", fs_hz=500.0, duration_s=3.0, seed=2,
                        bulk_modulus_drift=[(0.0, 1.4e9), (3.0, 1.1e9)])
    assert not a.data.equals(c.data)
