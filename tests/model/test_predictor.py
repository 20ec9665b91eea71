"""The entrance-flow predictor against the continuity equation evaluated by finite differences."""

from dataclasses import replace

import numpy as np
import pytest

from rigid.model import Friction, LinearChirp, get_preset, predict_flows


@pytest.mark.parametrize("knows", [True, False])
def test_flows_satisfy_continuity_and_derivatives_are_exact(knows):
    osc = get_preset("paper-1dof-spring")
    osc = replace(osc, friction=Friction(coulomb_N=50.0, viscous_Ns_per_m=5.0, smoothing_m_s=0.5),
                  cylinder=replace(osc.cylinder, leakage_internal_m5_per_Ns=1e-4, leakage_external_m5_per_Ns=1e-5),
                  servo=replace(osc.servo, knows_spring=knows, knows_friction=knows, knows_leakage=knows))
    exc = LinearChirp(f0_hz=1.0, f1_hz=10.0, duration_s=2.0, stroke_m=0.1)
    t = np.linspace(0.2, 1.8, 160001)
    df = predict_flows(osc, exc, t, derivatives=3)
    h = t[1] - t[0]
    cyl = osc.cylinder
    z, pa, pb = df["z_pre"].to_numpy(), df["p_a_pre"].to_numpy(), df["p_b_pre"].to_numpy()
    v, dpa = np.gradient(z, h), np.gradient(pa, h)
    ci = cyl.leakage_internal_m5_per_Ns if knows else 0.0
    ce = cyl.leakage_external_m5_per_Ns if knows else 0.0
    qa = (-cyl.piston_area_m2 * v + (cyl.chamber_volume_m3 - cyl.piston_area_m2 * z) / cyl.bulk_modulus_Pa * dpa
          + ci * (pa - pb) + ce * pa)
    sl = slice(10, -10)
    np.testing.assert_allclose(df["q_a"].to_numpy()[sl], qa[sl], rtol=0, atol=1e-6 * np.abs(qa).max())
    # the force balance the predictor assumes (paper Table 2)
    a = np.gradient(v, h)
    k = osc.spring.stiffness_N_per_m if knows else 0.0
    c = osc.spring.damping_Ns_per_m if knows else 0.0
    fric = osc.friction.force(v) if knows else 0.0
    dp = (osc.mass_kg * a + c * v + k * z + osc.mass_kg * osc.gravity_m_s2 + fric) / cyl.piston_area_m2
    np.testing.assert_allclose((pb - pa)[sl], dp[sl], atol=1e-5 * np.abs(dp).max())
    for name in ("q_a", "q_b", "z_pre"):
        for order in (1, 2, 3):
            prev = df[name if order == 1 else f"d{order - 1}_{name}"].to_numpy()
            fd = np.gradient(prev, h)
            got = df[f"d{order}_{name}"].to_numpy()
            np.testing.assert_allclose(got[sl], fd[sl], atol=1e-4 * np.abs(got).max() + 1e-12)


def test_predictor_sides_share_mass_by_the_lever_rule():
    osc = get_preset("paper-2dof")
    osc = replace(osc, servo=replace(osc.servo, knows_geometry=True))
    exc = LinearChirp(f0_hz=5.0, f1_hz=5.0 + 1e-9, duration_s=1.0, stroke_m=0.1)
    t = np.linspace(0, 0.2, 11)
    left = predict_flows(osc, exc, t, side="left")
    right = predict_flows(osc, exc, t, side="right")
    dl = (left["p_b_pre"] - left["p_a_pre"]).to_numpy()
    dr = (right["p_b_pre"] - right["p_a_pre"]).to_numpy()
    np.testing.assert_allclose(dr / dl, 1.1 / 0.9, rtol=1e-9)  # right carries l_h1/(l_h1+l_h2) = 55 %
