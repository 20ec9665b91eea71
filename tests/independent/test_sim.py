"""The independent simulator itself: closed forms, equilibrium, balances, agreement with rigid's."""

from __future__ import annotations

import math

import numpy as np
import pytest

from independent import _kernels as K
from independent.sim import ONE_DOF, PLANT, _plant_vector, plant_truth, simulate_log, static_state


def _sine_fit(t: np.ndarray, y: np.ndarray, f: float) -> complex:
    """Complex amplitude of the component at ``f`` (least squares with an offset)."""
    X = np.column_stack([np.cos(2 * np.pi * f * t), np.sin(2 * np.pi * f * t), np.ones_like(t)])
    c = np.linalg.lstsq(X, y, rcond=None)[0]
    return complex(c[0], -c[1])


def test_mechanical_modes_are_the_presets_fe_modes() -> None:
    """Spring stiffnesses were solved for 2.499 / 5.446 Hz (the paper's FE modes)."""
    m = plant_truth(PLANT)["modes"]["mechanical"]
    assert m["heave"] == pytest.approx(2.499, rel=2e-4)
    assert m["pitch"] == pytest.approx(5.446, rel=2e-4)


def test_integrated_modes_match_the_linearised_kernel() -> None:
    """M, K + K_h (closed form) against the eigenvalues of the kernel's own Jacobian.

    Valves closed (no flow), no leakage, friction or damping: the linearised plant is then
    undamped and its frequencies are the integrated modes.
    """
    r = {**PLANT, "coulomb_left_N": 0.0, "coulomb_right_N": 0.0,
         "stribeck_left_N": 0.0, "stribeck_right_N": 0.0, "viscous_left_Ns_per_m": 0.0, "viscous_right_Ns_per_m": 0.0,
         "spring_damping_left_Ns_per_m": 0.0, "spring_damping_right_Ns_per_m": 0.0}
    for k in ("leakage_internal_left_m5_per_Ns", "leakage_internal_right_m5_per_Ns",
              "leakage_external_left_m5_per_Ns", "leakage_external_right_m5_per_Ns"):
        r[k] = 0.0
    p = _plant_vector(r)
    p[K.KV_L] = p[K.KV_R] = 0.0  # valves closed
    st = static_state(r)
    x0 = np.zeros(10)
    for i, s in enumerate(("left", "right")):
        dp = st[f"force_{s}_N"] / r[f"piston_area_{s}_m2"]
        x0[4 + 2 * i], x0[5 + 2 * i] = 7e6 - dp / 2, 7e6 + dp / 2
    f0 = np.empty(10)
    K._rhs2(x0, 0.0, 0.0, p, f0)
    assert np.max(np.abs(f0[:4])) < 1e-9  # static equilibrium at z = theta = 0
    scale = np.array([1e-6, 1e-6, 1e-6, 1e-6, 1.0, 1.0, 1.0, 1.0])
    Jm = np.empty((8, 8))
    for j in range(8):
        xp, xm = x0.copy(), x0.copy()
        xp[j] += scale[j]
        xm[j] -= scale[j]
        fp, fm = np.empty(10), np.empty(10)
        K._rhs2(xp, 0.0, 0.0, p, fp)
        K._rhs2(xm, 0.0, 0.0, p, fm)
        Jm[:, j] = (fp[:8] - fm[:8]) / (2 * scale[j])
    lam = np.linalg.eigvals(Jm)
    freqs = sorted({round(abs(v.imag) / (2 * np.pi), 6) for v in lam if abs(v.imag) > 1.0})
    want = sorted(plant_truth(r)["modes"]["integrated"].values())
    assert len(freqs) == 2
    np.testing.assert_allclose(freqs, want, rtol=1e-4)


def test_static_equilibrium_under_the_position_loop() -> None:
    """Idle: the PI loop holds the measured positions at zero, the cylinders carry the lever-rule load."""
    log, tr = simulate_log("plant", "idle", fs_hz=500.0, duration_s=6.0, noise=False, flows=True)
    d = log.data.iloc[-500:]
    st = tr["static"]
    a = PLANT["piston_area_left_m2"]
    for s in ("left", "right"):
        assert abs(d[f"z_{s}"].mean()) < 2e-6        # measured position at the set point
        true_z = tr["clean"][f"z_{s}"].iloc[-500:].mean()
        assert true_z == pytest.approx(-PLANT[f"z_offset_{s}_m"], abs=3e-6)  # the sensor's zero offset
        c = tr["clean"].iloc[-500:]
        force = a * (c[f"p_{s}_b"] - c[f"p_{s}_a"]).mean()
        # spring forces at the small offset position shift the load by k * offset
        assert force == pytest.approx(st[f"force_{s}_N"], rel=0.05)
    spring_share = (PLANT["preload_left_N"] + PLANT["preload_right_N"]) / (PLANT["mass_kg"] * PLANT["gravity_m_s2"])
    assert spring_share == pytest.approx(0.8, abs=0.01)


def test_exact_sensors_hold_the_true_position_at_the_set_point() -> None:
    _, tr = simulate_log("plant", "idle", fs_hz=500.0, duration_s=6.0, noise=False, sensor_errors=False)
    c = tr["clean"].iloc[-500:]
    assert abs(c["z_left"].mean()) < 2e-6 and abs(c["z_right"].mean()) < 2e-6


def test_flow_balance_of_every_chamber() -> None:
    """Continuity: q + A v - C_int (pa - pb) - C_ext p = V / beta dp/dt, on the noise-free channels."""
    _, tr = simulate_log("plant", "linear_chirp", fs_hz=1000.0, duration_s=8.0, noise=False,
                         excitation_params={"f0_hz": 1.0, "f1_hz": 4.0})
    c = tr["clean"]
    dt = 1e-3
    sl = slice(500, -500)
    for s in ("left", "right"):
        a, v0, beta = PLANT[f"piston_area_{s}_m2"], PLANT[f"chamber_volume_{s}_m3"], PLANT["bulk_modulus_Pa"]
        z, v = c[f"z_{s}"].to_numpy(), c[f"v_{s}"].to_numpy()
        pa, pb = c[f"p_{s}_a"].to_numpy(), c[f"p_{s}_b"].to_numpy()
        qi = PLANT[f"leakage_internal_{s}_m5_per_Ns"] * (pa - pb)
        ce = PLANT[f"leakage_external_{s}_m5_per_Ns"]
        lhs_a = c[f"q_{s}_a"].to_numpy() + a * v - qi - ce * pa
        rhs_a = (v0 - a * z) / beta * np.gradient(pa, dt)
        lhs_b = c[f"q_{s}_b"].to_numpy() - a * v + qi - ce * pb
        rhs_b = (v0 + a * z) / beta * np.gradient(pb, dt)
        scale = np.std(c[f"q_{s}_a"].to_numpy()[sl])
        assert np.sqrt(np.mean((lhs_a - rhs_a)[sl] ** 2)) < 0.01 * scale
        assert np.sqrt(np.mean((lhs_b - rhs_b)[sl] ** 2)) < 0.01 * scale


def test_energy_balance_of_the_mechanics() -> None:
    """Work of the cylinders = change of kinetic + potential energy + dissipation."""
    r = PLANT
    _, tr = simulate_log("plant", "linear_chirp", fs_hz=1000.0, duration_s=8.0, noise=False,
                         excitation_params={"f0_hz": 1.0, "f1_hz": 3.0})
    c = tr["clean"].iloc[500:-500]
    dt = 1e-3
    z, th, v, w = (c[k].to_numpy() for k in ("z_heave", "theta", "v_heave", "omega_pitch"))
    s1, s2 = r["spring_arm_left_m"], r["spring_arm_right_m"]
    d1, d2 = z - s1 * th, z + s2 * th
    e1, e2 = v - s1 * w, v + s2 * w
    ke = 0.5 * r["mass_kg"] * v**2 + 0.5 * r["inertia_kgm2"] * w**2
    pe = (0.5 * r["spring_left_N_per_m"] * d1**2 + 0.5 * r["spring_right_N_per_m"] * d2**2
          - r["preload_left_N"] * d1 - r["preload_right_N"] * d2 + r["mass_kg"] * r["gravity_m_s2"] * z)
    power = -r["spring_damping_left_Ns_per_m"] * e1**2 - r["spring_damping_right_Ns_per_m"] * e2**2
    gross = 0.0
    for s in ("left", "right"):
        vs = c[f"v_{s}"].to_numpy()
        fc, fs_, cv = r[f"coulomb_{s}_N"], r[f"stribeck_{s}_N"], r[f"viscous_{s}_Ns_per_m"]
        fr = (fc + fs_ * np.exp(-(vs / r["stribeck_velocity_m_s"]) ** 2)) * vs / np.sqrt(
            vs**2 + r["friction_smoothing_m_s"] ** 2) + cv * vs
        pc = r[f"piston_area_{s}_m2"] * (c[f"p_{s}_b"] - c[f"p_{s}_a"]).to_numpy() * vs
        power = power + pc - fr * vs
        gross += float(np.sum(np.abs(pc)) * dt)
    de = (ke[-1] + pe[-1]) - (ke[0] + pe[0])
    work = float(np.trapezoid(power, dx=dt))
    assert abs(de - work) < 0.01 * gross


def test_one_dof_forced_response_closed_form() -> None:
    """Open-loop sine force on the linear 1-DoF drive: |X| = |F / (1 + i w tau)| / |k - m w^2 + i c w|."""
    f = 8.0
    log, _ = simulate_log("1dof", "fixed", fs_hz=1000.0, duration_s=6.0, noise=False, sensor_errors=False,
                          closed_loop=0.0, coulomb_N=0.0, stribeck_N=0.0,
                          excitation_params={"freq_hz": f, "ramp_s": 0.5})
    r = ONE_DOF
    d = log.data.iloc[3000:5400]  # steady state, before the command ramps out
    t = d["t"].to_numpy()
    X = _sine_fit(t, d["z"].to_numpy(), f)
    w = 2 * np.pi * f
    c = r["spring_damping_Ns_per_m"] + r["viscous_Ns_per_m"]
    F = r["force_amplitude_N"] / (1 + 1j * w * r["actuator_time_s"])
    want = F / (r["stiffness_N_per_m"] - r["mass_kg"] * w**2 + 1j * c * w)
    assert abs(X) == pytest.approx(abs(want), rel=5e-3)
    # the load cell reads the actuator force
    assert abs(_sine_fit(t, d["force"].to_numpy(), f)) == pytest.approx(abs(F), rel=5e-3)


@pytest.mark.parametrize("f_hz", [2.0, 4.0])
def test_agrees_with_rigids_simulator_on_a_linear_case(f_hz: float) -> None:
    """No friction, same mechanics and oil: load pressure per stroke agrees within 3 %.

    The two simulators share no code and drive the plant differently (rigid: a flow
    predictor; here: valves under a position loop); what the mechanics demand from the
    cylinders at a given stroke is the same.
    """
    from dataclasses import replace

    from rigid.model import FixedSine, Friction, get_preset, simulate

    plant = get_preset("plant")
    # leakage stays (linear, and rigid's open oil columns need it to stay stable)
    osc = replace(plant, friction_left=Friction(), friction_right=Friction())
    # 20 s: the lightly damped 1st mechanical mode (2.5 Hz, 2.7 %) rings out of rigid's start
    theirs = simulate(osc, FixedSine(freq_hz=f_hz, stroke_m=0.005, duration_s=20.0), rate_hz=1000.0).table
    zero = {k: 0.0 for k in PLANT if k.startswith(("coulomb_", "stribeck_", "viscous_"))
            and not k.endswith("velocity_m_s")}
    ours, _ = simulate_log("plant", "fixed", fs_hz=1000.0, duration_s=20.0, noise=False, sensor_errors=False,
                           bulk_modulus_Pa=1.1e9, excitation_params={"freq_hz": f_hz, "stroke_m": 0.005}, **zero)
    for s in ("left", "right"):
        ratio = []
        for tab in (theirs, ours.data):
            d = tab.iloc[12000:18000]  # steady state, before the command ramps out
            t = d["t"].to_numpy()
            dp = _sine_fit(t, (d[f"p_{s}_b"] - d[f"p_{s}_a"]).to_numpy(), f_hz)
            zz = _sine_fit(t, d[f"z_{s}"].to_numpy(), f_hz)
            ratio.append(dp / zz)
        assert abs(ratio[1]) == pytest.approx(abs(ratio[0]), rel=0.03)
        assert math.degrees(abs(np.angle(ratio[1] / ratio[0]))) < 3.0


@pytest.mark.parametrize("kind", ["log_chirp", "stepped", "multisine", "random", "prbs", "pulses", "steps"])
def test_every_excitation_runs_and_tracks(kind: str) -> None:
    """Each command is followed by the loop (stroke within 30 % of the command's, no divergence)."""
    log, _ = simulate_log("plant", kind, fs_hz=500.0, duration_s=8.0, noise=False, sensor_errors=False,
                          excitation_params={"f0_hz": 1.0, "f1_hz": 5.0, "hold_s": 1.0, "move_s": 0.3})
    d = log.data.iloc[1000:]
    cmd, z = d["z_ref"].to_numpy(), d["z_left"].to_numpy()
    assert np.std(cmd) > 1e-4
    assert np.std(z - cmd) < 0.3 * np.std(cmd)


def test_pitch_mode_commands_anti_phase_and_composite_tests() -> None:
    log, _ = simulate_log("plant", [("idle", 2.0, {}), ("fixed", 4.0, {"freq_hz": 3.0}), ("idle", 2.0, {})],
                          fs_hz=500.0, mode="pitch", noise=False, sensor_errors=False)
    d = log.data
    assert "z_ref_left" in d and "z_ref_right" in d
    np.testing.assert_allclose(d["z_ref_left"], -d["z_ref_right"])
    mid = d[(d.t > 3.0) & (d.t < 5.0)]
    assert np.corrcoef(mid["z_left"], mid["z_right"])[0, 1] < -0.9
    assert np.abs(d[d.t < 1.9]["z_ref_right"]).max() == 0.0
    assert log.duration_s == pytest.approx(8.0, abs=0.01)
