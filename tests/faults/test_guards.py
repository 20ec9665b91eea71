"""No internal error from data: the numerical stages check their inputs (closed-form cases)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from rigid.diagnose.faults import SAMPLES_PER_PERIOD, check_results
from rigid.exceptions import (
    IdentificationError,
    ModalInputError,
    check_pencil,
)
from rigid.identify._regress import fit_wls
from rigid.identify.modal import solve_modes
from rigid.io import SweepLog
from rigid.io.faults import find_signal_faults, repair, split


def _build(p):
    return np.diag([p[0], p[1]]), np.diag([p[2], p[3]])


def test_solve_modes_gives_the_closed_form_on_a_good_pencil():
    p = np.array([100.0, 10.0, 100.0 * (2 * np.pi * 2) ** 2, 10.0 * (2 * np.pi * 5) ** 2])
    modes = solve_modes(p, np.zeros((4, 4)), _build, kind="mechanical", l_ref=1.0, excited_by={})
    assert sorted(m.freq_hz for m in modes) == pytest.approx([2.0, 5.0])


@pytest.mark.parametrize("p, what", [
    (np.array([np.nan, 10.0, 1e4, 1e4]), "not determined"),
    (np.array([-100.0, 10.0, 1e4, 1e4]), "not positive definite"),
    (np.array([100.0, 10.0, np.inf, 1e4]), "not determined"),
])
def test_solve_modes_gives_null_modes_with_the_reason_on_a_bad_pencil(p, what):
    # data, not a bug: no exception (no "internal error"), every mode null and saying why
    modes = solve_modes(p, np.zeros((4, 4)), _build, kind="mechanical", l_ref=1.0, excited_by={})
    assert [m.dof for m in modes] == ["heave", "pitch"]
    assert all(m.freq_hz is None and m.freq_std_hz is None and what in m.reason for m in modes)


def test_check_pencil_refuses_an_asymmetric_mass():
    with pytest.raises(ModalInputError, match="symmetric"):
        check_pencil(np.array([[1.0, 0.5], [0.0, 1.0]]), np.eye(2), "test")


def test_regression_refuses_non_finite_columns_by_name():
    X = np.column_stack([np.ones(50), np.arange(50.0)])
    X[7, 1] = np.nan
    with pytest.raises(IdentificationError, match="slope"):
        fit_wls(X, np.arange(50.0), ["offset", "slope"])


def _modes(f_int: float) -> dict:
    return {"mechanical": [{"freq_hz": 2.5, "dof": "heave"}], "integrated": [{"freq_hz": f_int, "dof": "heave"}]}


def _params(leak: float, std: float) -> dict:
    return {"bulk_modulus_Pa": {"value": 1.1e9, "std": 1e6}, "mass_kg": {"value": 1.2e4, "std": 10.0},
            "leakage_internal_left_m5_per_Ns": {"value": leak, "std": std}}


def test_a_rate_too_low_for_the_integrated_mode_nulls_the_hydraulic_numbers():
    modes, params, found = check_results(_modes(45.0), _params(3e-12, 1e-14), rate_hz=100.0, dof=2, span=(0.0, 20.0))
    assert [f.kind for f in found] == ["low_rate"]
    assert modes["integrated"][0]["freq_hz"] is None and "sample rate" in modes["integrated"][0]["reason"]
    assert params["bulk_modulus_Pa"]["value"] is None and "100 Hz" in params["bulk_modulus_Pa"]["reason"]
    assert params["leakage_internal_left_m5_per_Ns"]["value"] is None
    assert params["mass_kg"]["value"] == 1.2e4  # mechanics untouched
    # at exactly SAMPLES_PER_PERIOD samples per period the numbers stay
    _m, p2, f2 = check_results(_modes(45.0), _params(3e-12, 1e-14), rate_hz=45.0 * SAMPLES_PER_PERIOD, dof=2,
                               span=(0.0, 20.0))
    assert f2 == [] and p2["bulk_modulus_Pa"]["value"] == 1.1e9


def test_negative_leakage_beyond_its_error_is_a_finding_not_a_value():
    _m, params, found = check_results(_modes(45.0), _params(-3e-10, 4e-11), rate_hz=1000.0, dof=2, span=(0.0, 20.0))
    assert [(f.kind, f.channel) for f in found] == [("implausible_value", "q_left_a")]
    p = params["leakage_internal_left_m5_per_Ns"]
    assert p["value"] is None and p["std"] is None and "negative beyond its error" in p["reason"]
    # within its error: kept
    _m, params, found = check_results(_modes(45.0), _params(-1e-14, 2e-14), rate_hz=1000.0, dof=2, span=(0.0, 20.0))
    assert found == [] and params["leakage_internal_left_m5_per_Ns"]["value"] == -1e-14


def _sine_log(n: int = 4000, rate: float = 1000.0, seed: int = 0) -> pd.DataFrame:
    rng = np.random.default_rng(seed)
    t = np.arange(n) / rate
    z = 1e-3 * np.sin(2 * np.pi * 3 * t) + 2e-6 * rng.standard_normal(n)
    pa = 5e6 + 1e5 * np.sin(2 * np.pi * 3 * t + 1) + 2e4 * rng.standard_normal(n)
    pb = 5e6 - 1e5 * np.sin(2 * np.pi * 3 * t + 1) + 2e4 * rng.standard_normal(n)
    return pd.DataFrame({"t": t, "z_ref": 1e-3 * np.sin(2 * np.pi * 3 * t), "z": z, "p_a": pa, "p_b": pb})


def test_signal_checks_find_nothing_on_a_clean_noisy_sine():
    assert find_signal_faults(SweepLog(data=_sine_log())) == []


def test_a_stuck_run_in_mid_range_is_found_and_cut():
    df = _sine_log(8000)
    df.loc[3000:3299, "z"] = df["z"].iloc[3000]  # held, not at an extreme
    log = SweepLog(data=df)
    found = find_signal_faults(log)
    assert [(f.kind, f.channel) for f in found] == [("stuck", "z")]
    assert found[0].t_start_s == pytest.approx(3.0) and found[0].t_end_s == pytest.approx(3.299)
    pieces = split(log, found)  # the span and 20 ms each side left out; pieces under 2 s dropped
    assert [(round(float(p.t[0]), 3), round(float(p.t[-1]), 3)) for p in pieces] == [(0.0, 2.979), (3.32, 7.999)]
    df.loc[:5999, "z"] = df["z"].iloc[0]  # nothing long enough left before 6 s
    assert [round(float(p.t[0]), 2) for p in split(SweepLog(data=df), find_signal_faults(SweepLog(data=df)))] == []


def test_an_outlier_is_interpolated_and_a_sign_flip_negated_back():
    df = _sine_log()
    clean = df["z"].to_numpy().copy()
    df.loc[2000, "z"] = 0.5
    log = SweepLog(data=df)
    found = find_signal_faults(log)
    assert [(f.kind, f.t_start_s) for f in found] == [("outlier", pytest.approx(2.0))]
    fixed = repair(log, found).channel("z")
    assert abs(fixed[2000] - clean[2000]) < 1e-4
    df2 = _sine_log()
    df2["z"] = -df2["z"]
    log2 = SweepLog(data=df2)
    found2 = find_signal_faults(log2)
    assert [(f.kind, f.channel) for f in found2] == [("sign_flip", "z")]
    assert np.allclose(repair(log2, found2).channel("z"), _sine_log()["z"].to_numpy())


def test_an_offset_step_cuts_the_shorter_side():
    df = _sine_log()
    df.loc[1000:, "p_a"] += 2e6  # early step: the part before it is the shorter one
    found = find_signal_faults(SweepLog(data=df))
    assert [(f.kind, f.channel) for f in found] == [("offset_step", "p_a")]
    assert (found[0].t_start_s, found[0].t_end_s) == (pytest.approx(0.0), pytest.approx(1.0))


def test_swapped_positions_of_a_pitch_sweep_are_a_swap_not_two_sign_flips():
    rng = np.random.default_rng(1)
    t = np.arange(6000) / 1000.0
    s = np.sin(2 * np.pi * 3 * t)
    df = pd.DataFrame({"t": t, "z_ref_left": -1e-3 * s, "z_ref_right": 1e-3 * s,
                       "z_left": -1.03e-3 * s + 2e-6 * rng.standard_normal(t.size),
                       "z_right": 0.97e-3 * s + 2e-6 * rng.standard_normal(t.size)})
    for c in ("p_left_a", "p_left_b", "p_right_a", "p_right_b"):
        df[c] = 5e6 + 1e5 * s + 2e4 * rng.standard_normal(t.size)
    assert find_signal_faults(SweepLog(data=df)) == []
    sw = df.rename(columns={"z_left": "z_right", "z_right": "z_left"})
    found = find_signal_faults(SweepLog(data=sw))
    assert [(f.kind, f.channels) for f in found] == [("swapped", ("z_left", "z_right"))]
    back = repair(SweepLog(data=sw), found)
    assert np.array_equal(back.channel("z_left"), df["z_left"].to_numpy())
