"""The model's FRF over the measured FRF, as MATLAB's ``bode(data, model)``: the linearised
model's response (rigid.model.modes), the measured response of the swept coordinate to the net
entrance flow (rigid.identify.response), computed by the analysis on first use and drawn in the
HTML report."""

from __future__ import annotations

import re

import numpy as np
import pytest

from rigid.identify.response import flow_frf, model_frf
from rigid.model import LinearChirp, SensorNoise, get_preset, simulate
from rigid.model.modes import frequency_response, swept_flow_response


def _log(preset: str, *, duration_s: float, rate_hz: float, noise: bool, flows: bool = True, seed: int = 0):
    from rigid.cli import rig_for
    from rigid.io import SweepLog, rig_from_dict
    from rigid.io.sweeplog import Source

    osc = get_preset(preset)
    kw = {"mode": "heave"} if osc.dof == 2 else {}
    res = simulate(osc, LinearChirp(f0_hz=1.0, f1_hz=7.0, duration_s=duration_s, stroke_m=0.004), rate_hz=rate_hz,
                   noise=SensorNoise() if noise else None, seed=seed, flows=flows, **kw)
    return osc, SweepLog(data=res.table, rig=rig_from_dict(rig_for(osc)),
                         source=Source(path=f"{preset}.csv", sha256="ab" * 32, format="csv"))


def test_the_frequency_response_is_the_closed_form_of_a_mass_on_a_spring():
    osc = get_preset("paper-1dof-spring")
    f = np.array([0.5, 2.0, 5.0, 11.0])
    m, k = osc.mass_kg, osc.spring.stiffness_N_per_m
    c = osc.spring.damping_Ns_per_m + osc.friction.viscous_Ns_per_m
    w = 2 * np.pi * f
    H = frequency_response(osc, f, kind="mechanical")
    assert H.shape == (4, 1, 1)
    np.testing.assert_allclose(H[:, 0, 0], 1.0 / (k - m * w**2 + 1j * c * w), rtol=1e-10)


@pytest.mark.parametrize("preset", ["plant", "paper-1dof-spring"])
def test_the_measured_flow_response_of_a_simulated_sweep_is_its_models(preset):
    """The true model's linear response and the H1 estimate of the sweep it simulated agree in
    the swept band (Coulomb friction, left out of the linear model, is small here)."""
    osc, log = _log(preset, duration_s=60.0, rate_hz=1000.0, noise=False)
    m, coord, why = flow_frf(log)
    assert why == "" and m is not None
    band = (m.freq_hz > 1.5) & (m.freq_hz < 6.5)
    ratio = m.H[band] / swept_flow_response(osc, m.freq_hz[band])
    assert np.all(m.coherence[band] > 0.98)
    assert np.max(np.abs(np.abs(ratio) - 1.0)) < 0.02           # measured 0.7 %
    assert np.max(np.abs(np.degrees(np.angle(ratio)))) < 1.0    # measured 0.1 deg


def test_no_flows_no_model_frf_and_the_reason():
    osc, log = _log("plant", duration_s=10.0, rate_hz=500.0, noise=True, flows=False)
    mf = model_frf(log, osc)
    assert mf.measured is None and mf.model is None and "log the flows" in mf.reason
    _, log = _log("plant", duration_s=10.0, rate_hz=500.0, noise=True)
    mf = model_frf(log, None, "no model from these logs: x")
    assert mf.measured is not None and mf.model is None and mf.reason == "no model from these logs: x"


def test_the_report_draws_the_identified_model_over_the_measurement(tmp_path):
    from rigid.pipeline import analyze
    from rigid.report import render_html

    _, log = _log("plant", duration_s=10.0, rate_hz=500.0, noise=True, seed=4)
    a = analyze(log, generated=None)
    assert "model_frf" not in a.timings                         # not computed for the JSON report
    (mf,) = a.model_frfs
    assert mf.model is not None and mf.measured is not None and "model_frf" in a.timings
    band = (mf.measured.freq_hz > 2.0) & (mf.measured.freq_hz < 6.0)
    err = np.abs(mf.model[band] / mf.measured.H[band] - 1.0)
    assert np.median(err) < 0.15                                # the identified model follows the sweep
    path = render_html(a.report, list(a.logs), list(a.diagnoses), path=tmp_path / "r.html", frfs=list(a.frfs),
                       model_frfs=list(a.model_frfs))
    text = path.read_text(encoding="utf-8")
    sec = re.search(r'<details class="fig" id="fig-model-frf-section"><summary>Model against measured FRF</summary>'
                    r"(.*?)</details>", text, flags=re.S)
    assert sec is not None and 'href="#fig-model-frf-section"' in text
    body = sec.group(1)
    assert re.search(r"stroke-dasharray: [0-9.,]+; stroke-dashoffset: 0; stroke: #d62728", body)  # the model, dashed red
    assert "identified model, linearised" in body and "bode(data, model)" in body
    assert text.count('class="figure"') == 5 + 1                 # the five figures and the model's
