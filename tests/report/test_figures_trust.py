"""Figures an engineer can trust: an envelope without moiré or offset ripple, the pitch
coordinate for a pitch sweep, FRF bands, smoother residuals with their band, engineering units
and the rig file in the HTML, figures for every log."""

from __future__ import annotations

import warnings

import numpy as np
import pandas as pd
import pytest

from rigid.io import CylinderSpec, RigDescription, check_sweep
from rigid.report._figures import FigureSkipped, demodulated, fig_frf, swept_coordinate

RATE = 500.0


def _chirp(n: int, f0: float = 1.0, f1: float = 7.0) -> np.ndarray:
    t = np.arange(n) / RATE
    return 2 * np.pi * (f0 * t + 0.5 * (f1 - f0) * t**2 / t[-1])


def _rig() -> RigDescription:
    cyl = CylinderSpec(piston_area_m2=0.016, chamber_volume_m3=1.15e-3)
    return RigDescription(name="t", dof=2, cylinder_left=cyl, cylinder_right=cyl, l_h_left_m=1.25, l_h_right_m=1.15)


def _pitch_log(seed: int = 0):
    n = int(20 * RATE)
    rng = np.random.default_rng(seed)
    ph = _chirp(n)
    a = 0.003 * np.sin(ph)
    d = {"t": np.arange(n) / RATE, "z_ref_left": -a, "z_ref_right": a,
         "z_left": -0.98 * a + 2e-6 * rng.standard_normal(n), "z_right": 0.99 * a + 2e-6 * rng.standard_normal(n)}
    for s, sign in (("left", -1), ("right", 1)):
        d[f"p_{s}_a"] = 6e6 - sign * 3e5 * np.sin(ph + 0.2)
        d[f"p_{s}_b"] = 6e6 + sign * 3e5 * np.sin(ph + 0.2)
    return check_sweep(pd.DataFrame(d), rig=_rig())


def test_envelope_of_a_steady_chirp_is_flat_and_follows_an_offset():
    n = int(20 * RATE)
    t = np.arange(n) / RATE
    y = 1.0 + 3.0 * np.sin(_chirp(n))
    tc, centre, lo, hi = demodulated(t, y, RATE)
    assert tc.size > 50
    np.testing.assert_allclose(hi, 4.0, rtol=0.01)
    np.testing.assert_allclose(lo, -2.0, rtol=0.01)
    np.testing.assert_allclose(centre, 1.0, atol=0.02)


def test_envelope_shows_a_real_beating():
    n = int(20 * RATE)
    t = np.arange(n) / RATE
    y = (1 + 0.2 * np.sin(2 * np.pi * 0.25 * t)) * np.sin(_chirp(n, 3.0, 7.0))
    _, _, _, hi = demodulated(t, y, RATE)
    assert hi.max() == pytest.approx(1.2, rel=0.02) and hi.min() == pytest.approx(0.8, rel=0.03)


def test_pitch_sweep_uses_the_pitch_coordinate_in_the_frf():
    log = _pitch_log()
    z, c, name = swept_coordinate(log)
    assert name.startswith("pitch")
    np.testing.assert_allclose(np.std(z) / np.std(c), 0.985, rtol=0.01)
    chart, caption = fig_frf(log, None, [])     # was "not coherent" (it used the mean displacement)
    assert "pitch" in chart.axes[0].get_title(loc="left") and "pitch" in caption and "95 % band" in caption


def test_frf_without_command_is_skipped_with_a_reason():
    log = _pitch_log()
    log = check_sweep(log.data.drop(columns=["z_ref_left", "z_ref_right"]), rig=_rig())
    with pytest.raises(FigureSkipped, match="command"):
        fig_frf(log, None, [])


def test_html_has_engineering_units_rig_residuals_and_every_log(tmp_path):
    from rigid.estimate import estimate_states
    from rigid.report import build_report
    from rigid.report.html import html_document

    logs = [_pitch_log(0), _pitch_log(1)]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        states = [estimate_states(lg, channels=["z_left"]) for lg in logs]
    params = {"leakage_internal_left_m5_per_Ns": {"value": 3e-12, "std": 1e-14, "unit": "m^5/(N s)"},
              "bulk_modulus_Pa": {"value": 1.1e9, "std": 2e6, "unit": "Pa"}}
    rep = build_report(logs, modes={"mechanical": [], "integrated": []}, parameters=params, fit={},
                       diagnosis=None, warnings=[], generated=None,
                       extra={"rig": {"path": "x.rig.toml", "sha256": "ab" * 32, "values_sha256": "cd" * 32,
                                      "values": {"cylinder": {"chamber_volume_m3": 1.2e-3}}}})
    page = html_document(rep, logs, [None, None], states=states)
    assert "0.018 ± 6e-05 l/min/bar" in page                 # 3e-12 m^5/(N s) = 0.018 l/min/bar
    assert "11000 ± 20 bar (1100.0 MPa)" in page or "11000 ± 20 bar (1100 MPa)" in page
    assert "ab" * 32 in page and "1.2 l" in page
    assert 'id="fig-residual-acf"' in page and 'id="fig-residual-acf-2"' in page
    assert page.count("Figures — ") == 2 and 'id="fig-time-2"' in page
    assert "http://" not in page and "https://" not in page
    one = html_document(rep, logs, [None, None], states=states, figures_log=logs[1].name)
    assert one.count('id="fig-time') == 2 and 'id="fig-time-2' not in one      # the figure and its section

