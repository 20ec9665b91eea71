"""Time simulation against the paper's case studies (section 4) and the solve_ivp reference.

Where the paper is qualitative the test measures the quantity the paper describes
(amplitude ratios, spectral peaks, pressure-variation extremes) on our model.
"""

from dataclasses import replace

import numpy as np
import pandas as pd
import pytest

from rigid.exceptions import ParameterError
from rigid.model import (
    FixedSine, Friction, LeakageStep, LinearChirp, LogChirp, SensorNoise, SteppedSine, get_preset,
    natural_frequencies_1dof, simulate, simulate_reference,
)
from tests.model._signal import amplitude, dwell_amplitudes
from tests.reference import paper as ref


def _spectrum_peak(x, rate_hz, f_min_hz):
    x = x - x.mean()
    spec = np.abs(np.fft.rfft(x * np.hanning(x.size)))
    f = np.fft.rfftfreq(x.size, 1.0 / rate_hz)
    m = f > f_min_hz
    return f[m][np.argmax(spec[m])]


def test_fft_peak_of_response_is_the_hydraulic_frequency():
    """Paper 4.1: the FFT of the dynamic response peaks at ~23 Hz (omega_h = 22.95 Hz)."""
    res = simulate(get_preset("paper-1dof"), FixedSine(freq_hz=5.0, stroke_m=0.1, duration_s=4.0),
                   rate_hz=1000, start="rest")
    peak = _spectrum_peak(res.table["z"].to_numpy(), 1000.0, 10.0)
    assert abs(peak - ref.OMEGA_H_NUMERICAL_HZ) <= ref.OMEGA_H_NUMERICAL_TOL_HZ


@pytest.mark.parametrize("order, follows", [(1, False), (2, True), (3, True), (4, True)])
def test_taylor_order_at_the_natural_frequency(order, follows):
    """Paper Table 4 / Fig. 3: exciting at omega_h, Taylor order 1 grows a spurious resonance;
    orders >= 2 follow the input.  dt = 0.5 ms (the paper does not give its step)."""
    osc = get_preset("paper-1dof")
    f = natural_frequencies_1dof(osc)["hydraulic_hz"]
    exc = FixedSine(freq_hz=f, stroke_m=0.1, duration_s=2.0)
    try:
        res = simulate(osc, exc, order=order, dt_s=5e-4, rate_hz=2000)
    except ArithmeticError:  # SimulationDiverged: the spurious resonance blew up
        assert not follows
        return
    z, t = res.table["z"].to_numpy(), res.table["t"].to_numpy()
    ratio = amplitude(z, t, f, 1.0, 2.0) / 0.1
    if follows:
        np.testing.assert_allclose(ratio, 1.0, atol=0.03)
    else:
        assert ratio > 3.0


def test_spring_known_vs_unknown_sweep():
    """Paper Figs. 4-5: spring known -> lowest pressure variation at the 10 Hz mechanical mode;
    spring unknown -> resonance and highest pressure variation at the 25 Hz integrated mode."""
    osc = get_preset("paper-1dof-spring")
    freqs = np.arange(1.0, 30.5, 0.5)
    dwell = 1.5
    exc = SteppedSine(freqs_hz=tuple(freqs), dwell_s=dwell, stroke_m=0.1)
    known = simulate(osc, exc, rate_hz=1000)
    unknown = simulate(replace(osc, servo=replace(osc.servo, knows_spring=False)), exc, rate_hz=1000)
    t = known.table["t"].to_numpy()

    def pv(res):
        dp = (res.table["p_b"] - res.table["p_a"]).to_numpy()
        return dwell_amplitudes(dp, t, freqs, dwell, 0.5)

    pv_known, pv_unknown = pv(known), pv(unknown)
    assert abs(freqs[np.argmin(pv_known)] - ref.PRESSURE_MIN_HZ) <= ref.PRESSURE_MIN_TOL_HZ
    assert abs(freqs[np.argmax(pv_unknown)] - ref.RESONANCE_HZ) <= ref.RESONANCE_TOL_HZ
    z_unknown = dwell_amplitudes(unknown.table["z"].to_numpy(), t, freqs, dwell, 0.5)
    z_known = dwell_amplitudes(known.table["z"].to_numpy(), t, freqs, dwell, 0.5)
    assert abs(freqs[np.argmax(z_unknown)] - ref.RESONANCE_HZ) <= ref.RESONANCE_TOL_HZ
    assert z_unknown.max() > 3 * 0.1           # resonance: several times the stroke
    np.testing.assert_allclose(z_known, 0.1, rtol=0.01)  # spring known: follows the input


def test_spring_sweep_as_a_linear_chirp():
    """The same with a continuous 1-30 Hz sweep (pressure-variation envelope per 0.5 s)."""
    osc = get_preset("paper-1dof-spring")
    exc = LinearChirp(f0_hz=1.0, f1_hz=30.0, duration_s=60.0, stroke_m=0.1)
    for knows, target, pick in ((True, ref.PRESSURE_MIN_HZ, np.argmin), (False, ref.RESONANCE_HZ, np.argmax)):
        res = simulate(replace(osc, servo=replace(osc.servo, knows_spring=knows)), exc, rate_hz=500)
        dp = (res.table["p_b"] - res.table["p_a"]).to_numpy()
        t = res.table["t"].to_numpy()
        w = 250
        env = np.array([np.ptp(dp[i:i + w]) / 2 for i in range(0, dp.size - w, w)])
        fc = exc.frequency_hz(t[w // 2:dp.size - w:w][: env.size])
        assert abs(fc[pick(env)] - target) <= ref.RESONANCE_TOL_HZ


def test_friction_distorts_at_reversal_with_odd_harmonics():
    """Paper Fig. 6: friction unknown to the predictor distorts the displacement where the
    velocity reverses; the spectrum shows the excitation's odd harmonics.

    At this 0.1 ms step the 1 mm/s friction smoothing is crossed inside one (unstable) step,
    so the even harmonics here are rounding-sensitive: a 1e-14 relative change of the stroke
    fails this test with either kernel.  It therefore pins the generic kernel (the numbers it
    was written against); tests/model/test_fast_kernel.py asserts the harmonic claim for both
    kernels at a step that resolves the smoothing."""
    base = get_preset("paper-1dof")
    exc = FixedSine(freq_hz=3.0, stroke_m=0.1, duration_s=3.0)
    t = None
    h = {}
    for fc in (0.0, 1000.0, 3000.0):
        osc = replace(base, friction=Friction(coulomb_N=fc), servo=replace(base.servo, knows_friction=False))
        res = simulate(osc, exc, rate_hz=1000, kernel="generic")
        z, t = res.table["z"].to_numpy(), res.table["t"].to_numpy()
        h[fc] = [amplitude(z, t, 3.0 * k, 1.0, 3.0) for k in (1, 2, 3, 4, 5)]
        if fc > 0:
            # the friction force flips where the velocity changes sign: the acceleration jumps
            # there (and only there), which is the distortion at the stroke's ends
            a = res.truth_table["a"].to_numpy()
            v = res.truth_table["v"].to_numpy()
            jumps = np.flatnonzero(np.abs(np.diff(a)) > 0.5 * np.abs(np.diff(a)).max())
            reversals = np.flatnonzero(np.diff(np.sign(v)) != 0)
            assert jumps.size >= 4
            assert np.all(np.min(np.abs(jumps[:, None] - reversals[None, :]), axis=1) <= 3)
    assert h[0.0][2] < 1e-9  # no friction: a clean sine
    for fc in (1000.0, 3000.0):
        odd, even = h[fc][2] + h[fc][4], h[fc][1] + h[fc][3]
        assert odd > 5 * even and h[fc][2] > 10 * h[fc][1]  # odd harmonics dominate
    assert h[3000.0][2] > 2.5 * h[1000.0][2]  # distortion grows with friction


def test_leakage_drops_pressure_near_the_integrated_frequency():
    """Paper Fig. 7: with leakage (unknown to the predictor) the pressure variation drops near
    the integrated frequency and the displacement cannot follow the input."""
    base = get_preset("paper-1dof-spring")
    base = replace(base, servo=replace(base.servo, knows_spring=False, knows_leakage=False))
    freqs = np.arange(22.0, 28.5, 0.5)
    exc = SteppedSine(freqs_hz=tuple(freqs), dwell_s=1.5, stroke_m=0.1)
    peaks, z25 = [], []
    for ci in (0.0, 2e-4, 1e-3):
        osc = replace(base, cylinder=replace(base.cylinder, leakage_internal_m5_per_Ns=ci))
        res = simulate(osc, exc, rate_hz=1000)
        t = res.table["t"].to_numpy()
        pv = dwell_amplitudes((res.table["p_b"] - res.table["p_a"]).to_numpy(), t, freqs, 1.5, 0.5)
        za = dwell_amplitudes(res.table["z"].to_numpy(), t, freqs, 1.5, 0.5)
        peaks.append(pv.max())
        z25.append(za[np.argmin(np.abs(freqs - 25.0))])
    assert peaks[1] < 0.6 * peaks[0] and peaks[2] < 0.5 * peaks[1]
    assert z25[2] < z25[1] < z25[0]


def _dwell_pressures(osc, freqs, dwell=1.0):
    res = simulate(osc, SteppedSine(freqs_hz=tuple(freqs), dwell_s=dwell, stroke_m=0.1), rate_hz=2000, dt_s=5e-5)
    tab = res.table
    t = tab["t"].to_numpy()
    dl = dwell_amplitudes((tab["p_left_b"] - tab["p_left_a"]).to_numpy(), t, freqs, dwell, 0.4)
    dr = dwell_amplitudes((tab["p_right_b"] - tab["p_right_a"]).to_numpy(), t, freqs, dwell, 0.4)
    return dl, dr


def test_paper_2dof_table5_pressure_sides():
    """Paper Table 5: right pressure > left below the 2nd integrated frequency (62.6 Hz), left >
    right above it.  Reproduced with the paper's geometry-blind per-side predictor (preset)."""
    freqs = np.array([5.0, 10.0, 20.0, 40.0, 50.0, 70.0, 80.0, 100.0])
    dl, dr = _dwell_pressures(get_preset("paper-2dof"), freqs)
    below = freqs < 62.6
    assert np.all(dr[below] > dl[below])
    assert np.all(dl[~below] > dr[~below])


def test_paper_2dof_lever_rule_predictor_keeps_right_higher():
    """With the lever-rule predictor of docs/design.md section 2.3 (knows_geometry=True) a heave command is predicted
    exactly, pitch is not excited and the right side (55 % of the mass) stays higher at every
    frequency: Table 5's reversal above 62.6 Hz is then not reproduced (see the preset's notes)."""
    osc = get_preset("paper-2dof")
    osc = replace(osc, servo=replace(osc.servo, knows_geometry=True))
    freqs = np.array([10.0, 40.0, 80.0, 100.0])
    dl, dr = _dwell_pressures(osc, freqs)
    np.testing.assert_allclose(dr / dl, 0.55 / 0.45, rtol=0.02)


def test_taylor3_matches_solve_ivp_on_the_plant_sweep():
    """Order 3 at dt = 0.1 ms against solve_ivp (RK45, rtol 1e-10): relative RMS <= 1e-3."""
    osc = get_preset("plant")
    exc = LinearChirp(f0_hz=1.0, f1_hz=7.0, duration_s=8.0, stroke_m=0.006)
    res = simulate(osc, exc, order=3, dt_s=1e-4, rate_hz=1000)
    refr = simulate_reference(osc, exc, rtol=1e-10, rate_hz=1000)
    for ch in ("z_left", "z_right", "p_left_a", "p_left_b", "p_right_a", "p_right_b", "q_left_b"):
        a, b = res.table[ch].to_numpy(), refr.table[ch].to_numpy()
        rel = np.sqrt(np.mean((a - b) ** 2)) / np.std(b)
        assert rel <= 1e-3, ch
    rk4 = simulate(osc, exc, method="rk4", dt_s=1e-4, rate_hz=1000)
    np.testing.assert_allclose(rk4.table["z_left"], refr.table["z_left"], atol=1e-3 * 0.006)


def test_predictor_that_knows_the_plant_is_followed_exactly():
    osc = get_preset("paper-1dof-spring")
    res = simulate(osc, LogChirp(f0_hz=1.0, f1_hz=20.0, duration_s=3.0, stroke_m=0.1), rate_hz=1000)
    np.testing.assert_allclose(res.table["z"], res.table["z_ref"], atol=1e-6 * 0.1)


def test_plant_heave_and_pitch_sweeps():
    osc = get_preset("plant")
    exc = LinearChirp(f0_hz=1.0, f1_hz=7.0, duration_s=6.0, stroke_m=0.004)
    heave = simulate(osc, exc, mode="heave", rate_hz=500)
    pitch = simulate(osc, exc, mode="pitch", rate_hz=500)
    assert "z_ref" in heave.table and "z_ref_left" not in heave.table
    assert {"z_ref_left", "z_ref_right"} <= set(pitch.table)
    th_h = heave.truth_table["theta"].to_numpy()
    th_p = pitch.truth_table["theta"].to_numpy()
    z_h = heave.truth_table["z_heave"].to_numpy()
    assert np.std(th_p) > 100 * np.std(th_h)  # a heave sweep barely moves pitch
    np.testing.assert_allclose(np.std(th_p) * 1.2, 0.004 / np.sqrt(2), rtol=0.05)
    assert np.std(z_h) > 100 * np.std(pitch.truth_table["z_heave"].to_numpy()) * 0.01
    # the plant's left valve delivers 2 % short: the left cylinder strokes less
    t = heave.table["t"].to_numpy()
    zl = amplitude(heave.table["z_left"].to_numpy(), t, 1.0, 0.0, 1.0)
    gap = [amplitude(heave.table[c].to_numpy(), t, f, a, a + 1.0) for c in ("z_left", "z_right")
           for f, a in ((4.5, 3.5),)]
    assert 0.01 < 1 - gap[0] / gap[1] < 0.03
    assert zl > 0


def test_per_side_commands_and_truth_derivatives():
    osc = get_preset("plant")
    exc_l = FixedSine(freq_hz=3.0, stroke_m=0.002, duration_s=1.0)
    exc_r = FixedSine(freq_hz=3.0, stroke_m=0.003, duration_s=1.0)
    res = simulate(osc, (exc_l, exc_r), rate_hz=10000)
    tab, tr = res.table, res.truth_table
    np.testing.assert_allclose(tab["z_ref_left"].abs().max(), 0.002, rtol=1e-3)
    np.testing.assert_allclose(tab["z_ref_right"].abs().max(), 0.003, rtol=1e-3)
    t = tab["t"].to_numpy()
    v_fd = np.gradient(tab["z_left"].to_numpy(), t)
    np.testing.assert_allclose(v_fd[5:-5], tr["v_left"].to_numpy()[5:-5], atol=2e-3 * np.abs(tr["v_left"]).max())
    dp_fd = np.gradient(tab["p_right_b"].to_numpy(), t)
    scale = np.abs(tr["dp_right_b"]).max()
    np.testing.assert_allclose(dp_fd[5:-5], tr["dp_right_b"].to_numpy()[5:-5], atol=5e-3 * scale)


def test_noise_is_seeded_and_has_the_asked_level():
    osc = get_preset("plant")
    exc = FixedSine(freq_hz=2.0, stroke_m=0.002, duration_s=2.0)
    noise = SensorNoise()
    a = simulate(osc, exc, noise=noise, seed=7, rate_hz=1000)
    b = simulate(osc, exc, noise=noise, seed=7, rate_hz=1000)
    c = simulate(osc, exc, noise=noise, seed=8, rate_hz=1000)
    assert a.table.equals(b.table) and not a.table.equals(c.table)
    e = (a.table["z_left"] - a.truth_table["z_left"]).to_numpy()
    np.testing.assert_allclose(np.std(e), np.hypot(2e-6, 0.5e-6 / np.sqrt(12)), rtol=0.05)
    q = a.table["p_left_a"].to_numpy() / 1e3
    np.testing.assert_allclose(q, np.round(q), atol=1e-6)  # 1 kPa quantisation
    np.testing.assert_array_equal(a.table["z_ref"], a.truth_table["z_ref"])  # commands stay exact


def test_leakage_step_changes_the_leak_flow():
    osc = get_preset("plant")
    exc = FixedSine(freq_hz=2.0, stroke_m=0.002, duration_s=4.0)
    step = LeakageStep(t_s=2.0, side="left", internal_m5_per_Ns=3e-11)
    res = simulate(osc, exc, leakage_step=step, rate_hz=1000)
    tr = res.truth_table
    # continuity residual Q_A + A v - V/beta dP/dt = leak flow: grows 10x after the step
    c = osc.cylinder_left
    leak = (tr["q_left_a"] + c.piston_area_m2 * tr["v_left"]
            - (c.chamber_volume_m3 - c.piston_area_m2 * tr["z_left"]) / c.bulk_modulus_Pa * tr["dp_left_a"]).to_numpy()
    dp = (tr["p_left_a"] - tr["p_left_b"]).to_numpy()
    t = tr["t"].to_numpy()
    before, after = (t > 0.5) & (t < 1.9), (t > 2.1)
    ce = c.leakage_external_m5_per_Ns * tr["p_left_a"].to_numpy()
    ci_before = np.linalg.lstsq(dp[before, None], (leak - ce)[before], rcond=None)[0][0]
    ci_after = np.linalg.lstsq(dp[after, None], (leak - ce)[after], rcond=None)[0][0]
    np.testing.assert_allclose([ci_before, ci_after], [3e-12, 3e-11], rtol=1e-3)


def test_bad_simulation_requests():
    osc = get_preset("plant")
    exc = FixedSine(freq_hz=2.0, stroke_m=0.002, duration_s=1.0)
    with pytest.raises(ParameterError, match="order"):
        simulate(osc, exc, order=5)
    with pytest.raises(ParameterError, match="method"):
        simulate(osc, exc, method="euler")
    with pytest.raises(ParameterError, match="stroke"):
        simulate(osc, FixedSine(freq_hz=2.0, stroke_m=0.05, duration_s=1.0))
    with pytest.raises(ParameterError, match="freq_hz"):
        FixedSine(freq_hz=-1.0, stroke_m=0.002, duration_s=1.0)


def test_position_trim_without_leakage_is_unstable():
    """A flow-proportional position trim acts on the oil column like a negative damper (flow
    ~ -z makes the force ~ -integral of z, which leads z' by 90 degrees).  Leakage and damping
    normally outweigh it; with neither, the 45 Hz mode grows until a piston leaves its
    chamber - reported as SimulationDiverged, not as a log of kilometre strokes."""
    from rigid.model import SimulationDiverged

    osc = get_preset("plant")
    no_damp = replace(
        osc, friction_left=Friction(), friction_right=Friction(),
        cylinder_left=replace(osc.cylinder_left, leakage_internal_m5_per_Ns=0.0, leakage_external_m5_per_Ns=0.0),
        cylinder_right=replace(osc.cylinder_right, leakage_internal_m5_per_Ns=0.0, leakage_external_m5_per_Ns=0.0))
    exc = FixedSine(freq_hz=3.0, stroke_m=0.004, duration_s=20.0)
    with pytest.raises(SimulationDiverged, match="piston left its chamber"):
        simulate(no_damp, exc, rate_hz=500)
    open_loop = replace(no_damp, servo=replace(no_damp.servo, feedback_gain_m2_s=0.0))
    res = simulate(open_loop, exc, rate_hz=500)
    assert res.table["z_left"].abs().max() < 0.005


def test_the_two_tables_share_their_columns_but_not_their_changes():
    """The noise-free table and the truth table hold one array per channel between them (no copy of
    the log), and a change to one table (copy-on-write) leaves the other as it was."""
    from rigid.model import LinearChirp, SensorNoise, simulate
    from rigid.model.presets import get_preset

    res = simulate(get_preset("plant"), LinearChirp(f0_hz=1, f1_hz=2, duration_s=0.5, stroke_m=0.002))
    tab, truth = res.table, res.truth_table
    assert list(truth.columns[:tab.shape[1]]) == list(tab.columns)
    for c in tab.columns:
        assert np.shares_memory(tab[c].to_numpy(), truth[c].to_numpy()), c
        assert tab[c].to_numpy().flags.c_contiguous
    before = truth["z_left"].to_numpy().copy()
    tab.loc[0, "z_left"] = 123.0
    np.testing.assert_array_equal(truth["z_left"].to_numpy(), before)
    assert tab["z_left"].iloc[0] == 123.0
    noisy = simulate(get_preset("plant"), LinearChirp(f0_hz=1, f1_hz=2, duration_s=0.5, stroke_m=0.002),
                     noise=SensorNoise(), seed=3)
    t_before = noisy.truth_table["t"].to_numpy().copy()
    noisy.table.loc[0, "t"] = -1.0  # a column the noise left alone, shared with the truth table
    np.testing.assert_array_equal(noisy.truth_table["t"].to_numpy(), t_before)


def test_the_truth_table_is_built_on_first_use_and_never_sees_a_change_to_the_log():
    """The truth table is made from the recording when first read: a change to the log made
    before that stays out of it, and a noisy log's truth equals the noise-free log's truth."""
    from rigid.model import LinearChirp, SensorNoise, simulate
    from rigid.model.presets import get_preset

    exc = LinearChirp(f0_hz=1, f1_hz=2, duration_s=0.5, stroke_m=0.002)
    ref = simulate(get_preset("plant"), exc).truth_table
    for noise in (None, SensorNoise()):
        res = simulate(get_preset("plant"), exc, noise=noise, seed=3)
        assert "truth" not in res._cache
        res.table.loc[:, "z_left"] = 0.0  # every row, before the truth exists
        res.table.loc[0, "p_left_a"] = -1.0
        res.table["t"] *= 2.0
        truth = res.truth_table
        assert res.truth_table is truth  # built once
        pd.testing.assert_frame_equal(truth, ref, check_exact=True)
        assert truth["z_left"].abs().max() > 1e-3
