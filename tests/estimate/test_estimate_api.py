"""Public API of estimate_states: options, overrides, errors, warnings, result accessors."""

from __future__ import annotations

import warnings

import numpy as np
import pandas as pd
import pytest

from rigid.estimate import (
    ChannelEstimate, StateEstimate, WhitenessWarning, check_whiteness, estimate_states,
)
from rigid.exceptions import MissingChannelError, ParameterError
from rigid.io import SweepLog
from _estimate_helpers import P_NOISE_PA, Z_NOISE_M, chirp_log, make_chirp


@pytest.fixture
def small_log(rng):
    return chirp_log(make_chirp(6000), rng)


def test_result_accessors(small_log):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        est = estimate_states(small_log)
    assert isinstance(est, StateEstimate)
    assert est.channels == ("z", "p_a", "p_b")
    z = est["z"]
    assert isinstance(z, ChannelEstimate)
    assert z.value.shape == z.d1.shape == z.d2.shape == (6000,)
    assert z.unit_of(2) == "m/s^2"
    ci = z.conf_int(1, alpha=0.05)
    np.testing.assert_allclose(ci[:, 1] - ci[:, 0], 2 * 1.959964 * z.std(1), rtol=1e-6)
    np.testing.assert_allclose(np.sqrt(np.diag(z.cov(3000))), [z.std(i)[3000] for i in range(4)], rtol=1e-12)
    assert np.all(z.std(1) <= z.filtered_std(1) * (1 + 1e-9))
    frame = est.to_frame(std=True)
    assert {"z", "z_d1", "z_d2", "z_d1_std", "p_a_d1"} <= set(frame.columns)
    table = est.noise_table()
    assert table.loc["z", "sigma"] == pytest.approx(Z_NOISE_M, rel=0.2)
    assert "model constant_jerk" in est.summary()
    assert "heave" not in est  # 1-DoF log


def test_noise_override_is_used(small_log):
    r, q = (3e-6) ** 2, 1e5
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        est = estimate_states(small_log, noise={"z": (r, q)}, channels=["z"])
    assert est["z"].noise.source == "user"
    assert est["z"].noise.r == r and est["z"].noise.q == q
    # the stationary innovation variance follows the given r, not the data
    assert est["z"].innovation_std[-1] > 3e-6


def test_option_errors(small_log):
    with pytest.raises(ParameterError, match="constant_jerk"):
        estimate_states(small_log, model="constant_velocity")
    with pytest.raises(MissingChannelError, match="z_left"):
        estimate_states(small_log, channels=["z_left"])
    with pytest.raises(ParameterError, match="noise"):
        estimate_states(small_log, noise={"q_a": (1.0, 1.0)}, channels=["z"])
    with pytest.raises(ParameterError, match="positive"):
        estimate_states(small_log, noise={"z": (-1.0, 1.0)}, channels=["z"])


def test_whiteness_statistics(rng):
    white = check_whiteness(rng.standard_normal(20000))
    assert white.white and white.p_value > 1e-3 and white.max_abs_acf < 0.05
    e = rng.standard_normal(20000)
    ar = np.empty_like(e)
    ar[0] = e[0]
    for k in range(1, e.size):
        ar[k] = 0.5 * ar[k - 1] + e[k]
    colored = check_whiteness(ar)
    assert not colored.white
    assert colored.acf[0] == pytest.approx(0.5, abs=0.03)
    assert colored.p_value < 1e-10


def test_wrong_noise_gives_whiteness_warning(small_log):
    with pytest.warns(WhitenessWarning, match="z"):
        est = estimate_states(small_log, noise={"z": (1e-6, 1e-2)}, channels=["z"])
    assert not est["z"].whiteness.white
    assert any("not noise-like" in n and "Ljung" not in n for n in est.notes)


def test_fast_and_reference_paths_agree_through_public_api(small_log):
    noise = {"z": (Z_NOISE_M**2, 1e5), "p_a": (P_NOISE_PA**2, 1e17), "p_b": (P_NOISE_PA**2, 1e17)}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        a = estimate_states(small_log, noise=noise, fast=True)
        b = estimate_states(small_log, noise=noise, fast=False)
    assert b["z"].path == "reference"
    for ch in a.channels:
        for i in range(4):
            xa, xb = a[ch].derivative(i), b[ch].derivative(i)
            scale = np.max(np.abs(xb - xb.mean())) if i == 0 else np.max(np.abs(xb))
            assert np.max(np.abs(xa - xb)) <= 1e-9 * scale
            np.testing.assert_allclose(a[ch].std(i), b[ch].std(i), rtol=1e-9)


def test_two_dof_without_rig_uses_unit_arms(rng):
    c = make_chirp(4000)
    df = pd.DataFrame({"t": c.t, "z_left": c.z + 2e-6 * rng.standard_normal(c.t.size),
                       "z_right": 1.01 * c.z + 2e-6 * rng.standard_normal(c.t.size)})
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        est = estimate_states(SweepLog(data=df))
    assert est.l_h_left_m == 1.0 and est.l_h_right_m == 1.0
    assert any("l_h1 = l_h2 = 1" in n for n in est.notes)
    np.testing.assert_allclose(est["heave"].value, 0.5 * (est["z_left"].value + est["z_right"].value), rtol=1e-12)
    np.testing.assert_allclose(est["heave"].std(0) ** 2,
                               0.25 * (est["z_left"].std(0) ** 2 + est["z_right"].std(0) ** 2), rtol=1e-12)
