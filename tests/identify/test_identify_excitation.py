"""identify() on logs that are not clean linear chirps: no pressures, stepped sines whose
forced lines crowd the pressure spectrum, a single frequency, friction-free rigs.

Every reported value is checked against the simulated truth within its tolerance and 3 std;
what a log cannot determine must be null with the reason.  Logs are 20-26 s at 500 Hz-1 kHz.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import replace

import numpy as np
import pytest

from _identify_truth import compare, make_log, plant_1dof, truth_modes
from rigid.identify import ParameterEstimate, identify
from rigid.identify._forced import excitation_steps, harmonic_free, is_harmonic
from rigid.identify.params import physical_friction
from rigid.identify.pressure_peak import find_peak
from rigid.model import FixedSine, Friction, LinearChirp, SensorNoise, SteppedSine, get_preset

K_STD = 3.0
RTOL = {"mechanical_heave_hz": 0.01, "integrated_heave_hz": 0.02, "mass_kg": 0.02, "bulk_modulus_Pa": 0.05,
        "friction_coulomb_N": 0.10, "friction_coulomb_left_N": 0.10, "friction_coulomb_right_N": 0.10,
        "damping_heave_Ns_per_m": 0.10}
STEPS = SteppedSine(freqs_hz=tuple(np.arange(1.0, 7.01, 0.5)), dwell_s=2.0, stroke_m=0.006)


def _identify(logs):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return identify(logs)


def _check(idn, osc, names):
    rows = {r["name"]: r for r in compare(idn, osc)}
    for n in names:
        assert n in rows, f"{n} not reported: {sorted(rows)}"
        r = rows[n]
        assert abs(r["rel"]) <= RTOL[n], f"{n}: {100 * r['rel']:+.3f} % beyond {100 * RTOL[n]} %"
        assert abs(r["z"]) <= K_STD, f"{n}: truth {r['truth']:.6g}, {r['value']:.6g} +- {r['std']:.3g} (z {r['z']:+.1f})"
    return rows


def _plant_beta(beta: float = 1.2e9):
    osc = get_preset("plant")
    return replace(osc, cylinder_left=replace(osc.cylinder_left, bulk_modulus_Pa=beta),
                   cylinder_right=replace(osc.cylinder_right, bulk_modulus_Pa=beta))


def _comb(log, exc: SteppedSine, band_hz: tuple[float, float], amp_pa: float) -> np.ndarray:
    """Odd harmonics of each step frequency inside ``band_hz``: the lines Coulomb friction makes."""
    t = log.t
    ph = exc.phase(t)
    f = exc.frequency_hz(t)
    out = np.zeros_like(t)
    for fi in exc.freqs_hz:
        sel = f == fi
        for k in range(1, int(band_hz[1] / fi) + 1, 2):
            if band_hz[0] <= k * fi <= band_hz[1]:
                out[sel] += amp_pa * np.cos(k * ph[sel])
    return out


def _with_channels(log, **channels):
    from rigid.io import SweepLog

    data = log.data.copy()
    for k, v in channels.items():
        data[k] = v
    return SweepLog(data=data, rig=log.rig, source=log.source)


@pytest.fixture(scope="module")
def stepped():
    """A stepped-sine heave sweep without flows, 500 Hz, 0.5 Hz steps, with forced lines added
    at the odd harmonics of every step between 40 and 52 Hz (the resonance is at 46.9 Hz)."""
    osc = _plant_beta()
    log = make_log(osc, STEPS, rate_hz=500.0, noise=SensorNoise(), seed=5, flows=False, name="stepped.csv")
    comb = _comb(log, STEPS, (40.0, 52.0), 3.0e4)
    log = _with_channels(log, p_left_b=log.channel("p_left_b") + comb, p_right_b=log.channel("p_right_b") + comb)
    return osc, log


def test_no_pressures_no_oil_column() -> None:
    """A load-cell log (``force``, no chamber pressures): mechanics yes; no bulk modulus, no
    hydraulic stiffness, no integrated mode - each null with the reason."""
    osc = plant_1dof()
    exc = LinearChirp(f0_hz=1.0, f1_hz=7.0, duration_s=20.0, stroke_m=0.006)
    log = make_log(osc, exc, noise=SensorNoise(), seed=43, force=True, flows=False, drop=("p_a", "p_b"))
    idn = _identify(log)
    _check(idn, osc, ["mass_kg", "friction_coulomb_N"])
    pj = idn.parameters_json()
    for n in ("bulk_modulus_Pa", "hydraulic_stiffness_N_per_m"):
        assert pj[n]["value"] is None and "no chamber pressures" in pj[n]["reason"], pj[n]
    (m,) = idn.modes.integrated
    assert m.freq_hz is None and "no chamber pressures" in m.reason
    assert idn.modes["mechanical"][0].freq_hz is not None
    assert idn.peaks == ()


def test_no_pressures_need_no_piston_area() -> None:
    """A positioning drive with a load cell has no cylinder: the rig file gives no piston area."""
    from rigid.io import SweepLog, rig_from_dict

    osc = plant_1dof()
    exc = LinearChirp(f0_hz=1.0, f1_hz=7.0, duration_s=20.0, stroke_m=0.006)
    log = make_log(osc, exc, noise=SensorNoise(), seed=44, force=True, flows=False, drop=("p_a", "p_b"))
    log = SweepLog(data=log.data, rig=rig_from_dict({"rig": {"name": "drive", "dof": 1}}), source=log.source)
    idn = _identify(log)
    _check(idn, osc, ["mass_kg", "friction_coulomb_N"])
    assert idn.parameters["bulk_modulus_Pa"].value is None


def test_steps_are_found_and_their_harmonics_removed() -> None:
    rate = 500.0
    t = np.arange(int(26 * rate)) / rate
    cmd = 0.006 * np.sin(STEPS.phase(t))
    steps, _ = excitation_steps(cmd, rate)
    freqs = [s.freq_hz for s in steps]
    assert len(steps) >= 11 and np.allclose(freqs, np.round(np.array(freqs) * 2) / 2, atol=0.02)
    comb = _comb(type("L", (), {"t": t})(), STEPS, (20.0, 100.0), 1.0)
    r = harmonic_free(comb, cmd, steps, rate, 0.45 * rate)
    assert r.size > 0 and np.std(r) < 1e-3 * np.std(comb)
    chirp = 0.006 * np.sin(2 * np.pi * (1.0 * t + 0.5 * 6.0 / 26.0 * t**2))
    assert excitation_steps(chirp, rate) == ([], None)
    assert is_harmonic(45.0, [5.0, 6.5], 0.1) and is_harmonic(11.5, [5.0, 6.5], 0.1)  # 9 x 5; 5 + 6.5
    assert not is_harmonic(47.2, [5.0, 7.0], 0.1, intermod=False)


def test_forced_lines_are_not_the_integrated_mode(stepped) -> None:
    """Odd harmonics of the steps (9 x 5 Hz, 7 x 6.5 Hz, ...) crowd the pressure spectrum near
    the oil column's resonance: the integrated mode and beta come out right, from the
    harmonic-free residual."""
    osc, log = stepped
    idn = _identify(log)
    _check(idn, osc, ["integrated_heave_hz", "bulk_modulus_Pa", "mass_kg", "mechanical_heave_hz"])
    assert "harmonic" not in (idn.modes.integrated[0].reason or "")
    assert idn.peaks and abs(idn.peaks[0].freq_hz - truth_modes(osc)["integrated"]["heave"]) <= 3 * idn.peaks[0].freq_std_hz


def test_only_forced_lines_give_no_integrated_mode(stepped) -> None:
    """Pressures made of forced lines alone (no resonance at all): null with the reason (the
    spectral peak finder alone takes one of the lines, at 115.4 +- 0.16 Hz, for a resonance)."""
    _, log = stepped
    comb = _comb(log, STEPS, (22.0, 220.0), 3.0e4)
    rng = np.random.default_rng(0)
    quiet = {n: float(np.mean(log.channel(n))) + 1e3 * rng.standard_normal(log.t.size)
             for n in ("p_left_a", "p_left_b", "p_right_a", "p_right_b")}
    quiet["p_left_b"] = quiet["p_left_b"] + comb
    found = find_peak(_with_channels(log, **quiet), (1.0, 7.0))
    assert found.peak is None and found.why is not None
    assert "harmonics" in found.why and "step frequencies" in found.why


def test_one_frequency_gives_friction_not_stiffness_and_mass() -> None:
    """A fixed-frequency production run: k and m cannot be separated (null + reason); friction
    and damping still come out (damping and friction are correlated at one frequency: 10 %)."""
    osc = plant_1dof()
    log = make_log(osc, FixedSine(freq_hz=3.2, stroke_m=0.005, duration_s=20.0), noise=SensorNoise(), seed=45,
                   flows=False)
    idn = _identify(log)
    _check(idn, osc, ["friction_coulomb_N", "damping_heave_Ns_per_m"])
    for n in ("mass_kg", "stiffness_heave_N_per_m"):
        p = idn.parameters[n]
        assert p.value is None and "one excitation frequency" in p.reason
    assert idn.modes.mechanical[0].freq_hz is None and "one excitation frequency" in idn.modes.mechanical[0].reason
    assert idn.modes.integrated[0].freq_hz is None


def test_negative_coulomb_friction_is_a_finding_not_a_number() -> None:
    neg = ParameterEstimate(name="friction_coulomb_N", value=-3.2e-4, std=1e-5, unit="N")
    small = ParameterEstimate(name="friction_coulomb_N", value=-1e-5, std=1e-5, unit="N")
    checked = physical_friction({"friction_coulomb_N": neg, "x": small})
    out, notes = checked.parameters, checked.notes
    assert out["friction_coulomb_N"].value is None and "negative" in out["friction_coulomb_N"].reason
    assert out["x"] is small and len(notes) == 1
    out = physical_friction({"friction_coulomb_N": small}).parameters
    assert out["friction_coulomb_N"].value == -1e-5  # within its error of zero: kept


def test_friction_free_rig_reports_no_negative_friction() -> None:
    osc = plant_1dof()
    osc = replace(osc, friction=Friction(coulomb_N=0.0, viscous_Ns_per_m=3000.0))
    log = make_log(osc, LinearChirp(f0_hz=1.0, f1_hz=7.0, duration_s=20.0, stroke_m=0.006), noise=SensorNoise(),
                   seed=46)
    idn = _identify(log)
    p = idn.parameters["friction_coulomb_N"]
    assert p.value is None or p.value + 3 * p.std >= 0.0
    if p.value is not None:  # within its error of zero, or below 20 N (about 1 % of the plant's friction)
        assert abs(p.value) <= max(3 * p.std, 20.0)
    assert math.isfinite(idn.modes.mechanical[0].freq_hz)


def _slow_sweep(rate: float, dur: float, f0: float, f1: float) -> tuple[np.ndarray, np.ndarray]:
    """A slow linear sweep f0 -> f1: its phase and instantaneous frequency."""
    t = np.arange(int(dur * rate)) / rate
    f = f0 + (f1 - f0) * t / dur
    return 2 * np.pi * np.cumsum(f) / rate, f


def test_a_line_that_moves_with_a_sweep_is_a_harmonic() -> None:
    from rigid.identify._forced import forced_line

    rate = 500.0
    ph, f = _slow_sweep(rate, 48.0, 4.0, 4.6)
    rng = np.random.default_rng(3)
    y = np.sin(10 * ph) + 0.05 * rng.standard_normal(ph.size)  # the 10th harmonic: 40 -> 46 Hz
    why = forced_line(y, f, rate, 43.0, None)
    assert why is not None and "moves with the excitation" in why and "10 times" in why


def test_a_tone_that_stays_put_is_not_a_resonance_but_a_resonance_is() -> None:
    from scipy.signal import lfilter

    from rigid.identify._forced import forced_line

    rate = 500.0
    ph, f = _slow_sweep(rate, 48.0, 1.0, 7.0)
    rng = np.random.default_rng(4)
    tone = np.sin(2 * np.pi * 50.0 * np.arange(ph.size) / rate) + 0.05 * rng.standard_normal(ph.size)
    why = forced_line(tone, f, rate, 50.0, None)
    assert why is not None and "stays put" in why
    # a resonance at 46 Hz (zeta 0.05) driven by noise: stays put, has a width, is kept
    w, z = 2 * np.pi * 46.0 / rate, 0.05
    r = np.exp(-z * w)
    res = lfilter([1.0], [1.0, -2 * r * np.cos(w * np.sqrt(1 - z**2)), r**2], rng.standard_normal(ph.size))
    assert forced_line(res, f, rate, 46.0, 0.05) is None


def test_a_repeated_multisine_is_periodic_a_chirp_is_not() -> None:
    from rigid.identify._forced import excitation_period

    rate = 500.0
    t = np.arange(int(30 * rate) + 1) / rate
    rng = np.random.default_rng(5)
    freqs = np.arange(1.0, 7.01, 0.1)
    ph = rng.uniform(0, 2 * np.pi, freqs.size)
    env = np.clip(np.minimum(t, t[-1] - t), 0.0, 1.0)  # 1-s ramps in and out
    ms = env * np.sum(np.sin(2 * np.pi * freqs[:, None] * t[None, :] + ph[:, None]), axis=0)
    assert excitation_period(ms, rate) == pytest.approx(10.0, abs=2 / rate)
    ph_c, _ = _slow_sweep(rate, 30.0, 1.0, 7.0)
    assert excitation_period(np.sin(ph_c), rate) is None
    assert excitation_period(rng.standard_normal(t.size), rate) is None
