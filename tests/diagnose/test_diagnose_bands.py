"""diagnose() on synthetic 2-DoF logs with known band behaviour (see conftest.build_log)."""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest

from rigid.diagnose import Thresholds, band_metrics, diagnose, segment_sweep
from rigid.exceptions import ParameterError

MODES = {"mechanical": [{"freq_hz": 2.5, "dof": "heave"}, {"freq_hz": 5.446, "dof": "pitch"}],
         "integrated": [{"freq_hz": None, "reason": "not excited"}]}
CONTRACT_KEYS = {"kind", "f_lo_hz", "f_hi_hz", "severity", "side", "metric", "note"}


def _bad(d):
    return [f for f in d.flags if f.severity in ("warning", "danger")]


def _check_json(d):
    out = d.to_json()
    json.dumps(out, allow_nan=False)  # no NaN / Infinity
    for b in out["bands"]:
        assert set(b) == CONTRACT_KEYS
        assert set(b["metric"]) == {"name", "value"}
        assert b["side"] in ("left", "right", "both")
        assert b["severity"] in ("info", "warning", "danger")
    return out


def test_healthy_symmetric_log_raises_no_warning(make_log):
    log = make_log()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        d = diagnose(log, modes=MODES)
    assert d.segmentation.kind == "linear_chirp"
    assert _bad(d) == []
    out = _check_json(d)
    assert [b["kind"] for b in out["bands"]] == ["pressure_minimum"]
    tab = d.table
    np.testing.assert_allclose(tab["gain_left"], 1.0, atol=0.005)
    assert tab["stroke_gap_pct"].max() < 0.05
    lo, hi = out["operating_window_hz"]
    assert lo <= 2.5 <= hi and hi <= 5.446 * 0.9 + 0.5  # stops before the 2nd mechanical mode
    assert "2nd mechanical" in out["operating_window_reason"]


def test_left_stroke_short_is_imbalance_left_across_sweep(make_log):
    d = diagnose(make_log(left_scale=0.97))
    imb = [f for f in d.flags if f.kind == "imbalance"]
    assert len(imb) == 1
    f = imb[0]
    assert (f.side, f.severity, f.metric_name) == ("left", "warning", "stroke_gap_pct")
    np.testing.assert_allclose(f.metric_value, 3.05, atol=0.05)  # (1 - 0.97) / 0.985
    assert f.f_lo_hz <= d.table["f_lo_hz"].min() and f.f_hi_hz >= d.table["f_hi_hz"].max()
    np.testing.assert_allclose(d.table["stroke_gap_pct"], 3.046, atol=0.03)
    assert "least severe" in d.operating_window_reason
    _check_json(d)


def test_left_phase_lag_is_imbalance(make_log):
    d = diagnose(make_log(left_phase_deg=-5.0))
    imb = [f for f in d.flags if f.kind == "imbalance"]
    assert len(imb) == 1 and imb[0].side == "left" and imb[0].metric_name == "phase_gap_deg"
    np.testing.assert_allclose(imb[0].metric_value, 5.0, atol=0.05)


def test_amplitude_modulation_is_beating_with_beat_frequency(make_log):
    d = diagnose(make_log(kind="stepped", dwell_freqs=(3.0, 4.0, 5.0), am_depth=0.2, am_freq_hz=0.4))
    assert d.segmentation.kind == "stepped" and len(d.segmentation.bands) == 3
    np.testing.assert_allclose(d.table["f_center_hz"], [3.0, 4.0, 5.0], atol=0.01)
    beat = [f for f in d.flags if f.kind == "beating"]
    assert len(beat) == 1 and beat[0].severity == "warning" and beat[0].side == "both"
    np.testing.assert_allclose(d.table["mod_depth_left"], 0.20, atol=0.01)
    np.testing.assert_allclose(d.table["beat_freq_left_hz"], 0.4, rtol=0.10)
    np.testing.assert_allclose(beat[0].details["beat_freq_hz"], 0.4, rtol=0.10)


def test_free_mode_beating_at_difference_frequency(make_log):
    # forced response at 5.0 Hz plus a lightly damped 5.4 Hz free mode (20 % of the stroke)
    d = diagnose(make_log(kind="stepped", dwell_freqs=(2.0, 2.5, 3.0, 5.0), free_mode=(5.4, 0.2)), modes=MODES)
    tab = d.table.set_index("band")
    row = tab.iloc[int(np.argmin(np.abs(tab["f_center_hz"] - 5.0)))]
    np.testing.assert_allclose(row["beat_freq_left_hz"], 0.4, rtol=0.10)
    np.testing.assert_allclose(row["mod_depth_left"], 0.20, atol=0.02)
    beat = [f for f in d.flags if f.kind == "beating"]
    assert len(beat) == 1 and beat[0].f_lo_hz > 4.9
    assert row["region"] == "near 2nd mechanical"
    lo, hi = d.operating_window_hz
    assert lo <= 2.5 <= hi < 5.0


def test_pressure_minimum_contains_mechanical_mode(make_log):
    d = diagnose(make_log(fn_mech_hz=2.5))
    pm = [f for f in d.flags if f.kind == "pressure_minimum"]
    assert len(pm) == 1
    assert pm[0].f_lo_hz <= 2.5 <= pm[0].f_hi_hz and pm[0].severity == "info"
    np.testing.assert_allclose(pm[0].details["f_min_hz"], 2.5, atol=0.15)
    d4 = diagnose(make_log(fn_mech_hz=4.0))
    pm4 = [f for f in d4.flags if f.kind == "pressure_minimum"][0]
    assert pm4.f_lo_hz <= 4.0 <= pm4.f_hi_hz


def test_odd_harmonics_are_distortion(make_log):
    d = diagnose(make_log(harmonics={3: 0.04, 5: 0.02}))
    dist = [f for f in d.flags if f.kind == "distortion"]
    assert len(dist) == 1 and dist[0].side == "both" and dist[0].severity == "warning"
    np.testing.assert_allclose(d.table["thd_left"], np.hypot(0.04, 0.02), rtol=0.02)
    assert [f.kind for f in _bad(d)] == ["distortion"]


def test_resonance_gain(make_log):
    d = diagnose(make_log(left_scale=1.3, right_scale=1.3))
    res = [f for f in d.flags if f.kind == "resonance"]
    assert len(res) == 1 and res[0].side == "both"
    np.testing.assert_allclose(res[0].metric_value, 1.3, rtol=0.01)


def test_log_chirp_and_no_command(make_log):
    seg = segment_sweep(make_log(kind="logchirp"))
    assert seg.kind == "log_chirp"
    log = make_log(with_command=False, left_scale=0.97)
    d = diagnose(log)
    assert d.segmentation.reference == "displacement"
    assert d.table["gain_left"].isna().all()
    imb = [f for f in d.flags if f.kind == "imbalance"]
    assert len(imb) == 1 and imb[0].side == "left"
    _check_json(d)


def test_thresholds_are_validated_and_configurable(make_log):
    with pytest.raises(ParameterError):
        Thresholds(gap_warning=0.1, gap_danger=0.05)
    log = make_log(left_scale=0.97)
    d = diagnose(log, thresholds=Thresholds(gap_warning=0.04, gap_danger=0.08))
    assert not [f for f in d.flags if f.kind == "imbalance"]
    m = band_metrics(log)
    assert {"stroke_left_m", "dp_left_Pa", "dp_higher_side", "mod_depth_right"} <= set(m.table.columns)
