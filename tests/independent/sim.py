"""An independent simulator of hydraulic oscillator test rigs, written from the physics.

It shares no code with :mod:`rigid.model` (rigid's own simulator): logs made here test rigid on
data it did not make.  Only :mod:`rigid.io` is used, to wrap the result as a ``SweepLog`` or
write a log file with its rig file.

Effects that rigid's simulator lacks:

- 4-way underlapped servo valves with first-order spool dynamics and the orifice law
  (flow ~ spool x sqrt(pressure drop)) between a supply and a tank pressure; the mean chamber
  pressure is whatever the valve holds, not a prescribed value;
- a digital position loop (PI + velocity feed-forward, zero-order hold at 4x the log rate)
  closed around each cylinder's *measured* position;
- sensor zero offsets and gain errors (displacement, pressure, flow, force), white noise,
  quantisation; the logged command is the digital set point;
- Coulomb + Stribeck + viscous friction per cylinder (algebraic regularisation, not tanh);
- internal and external leakage; optional flow meters;
- an anti-alias chain (boxcar over a controller tick, then a zero-phase polyphase FIR) from
  the RK4 step (20 kHz at a 1 kHz log) down to the log rate.

Rigs
----
``"plant"``: the slab-caster mold oscillator (heave + pitch, two cylinders, spring packs at
their arms), with the mechanical numbers of rigid's ``plant`` preset written out as plain
numbers (:data:`PLANT`); bulk modulus 1.2 GPa.  ``"1dof"``: a mass on a spring driven by a
force actuator (a positioning drive) with a load cell (``force`` channel), no pressures
(:data:`ONE_DOF`); a PID position loop with mass feed-forward, or an open-loop force.
Force logs the 1-DoF model does not describe: ``"1dof-damper"``, a damper between the load
cell and a press's rod, no mass on the load-cell side (:data:`DAMPER`; the press's displacement
loop follows the command); ``"1dof-2mass"``, a two-mass structure shaken by a force actuator
(:data:`TWO_MASS`; an open-loop force, two modes; ``truth["mode_names"]`` holds both).

Public API
----------
``simulate_log(rig="plant", excitation="linear_chirp", fs_hz=1000.0, duration_s=30.0,
flows=True, seed=0, mode="heave", noise=True, sensor_errors=True, name=None, **overrides)``
returns ``(log, truth)``: a :class:`rigid.io.SweepLog` and a dict

- ``truth["parameters"]``: true values under rigid's report names (``mass_kg``,
  ``inertia_kgm2``, ``stiffness_heave_N_per_m``, ``damping_heave_Ns_per_m``,
  ``friction_coulomb_left_N``, ``bulk_modulus_Pa``, ``hydraulic_stiffness_left_N_per_m``,
  ``leakage_internal_left_m5_per_Ns``, ... ; a 1-DoF rig drops ``_left``/``_right``);
- ``truth["modes"]``: ``{"mechanical": {"heave": f, "pitch": f}, "integrated": {...}}`` [Hz]
  (mechanical from M, K; integrated from M, K + K_h, K_h from the linearised oil columns at
  the static position), and ``truth["mode_names"]``: ``{"mechanical_1_hz": f, ...}`` in
  ascending order;
- ``truth["rig"]``: the rig file as a dict; ``truth["clean"]``: the noise-free, offset-free
  channels at the log rate plus true velocities (``v_left``, ``v_right``, ``v_heave``,
  ``omega_pitch``, ``z_heave``, ``theta``, 1-DoF ``v``, ``a``); ``truth["settings"]``: the
  excitation and options; for a multisine on a stiffening spring ``truth["bla"]``: the best
  linear approximation's stiffness and mode.

``noise=False`` leaves out white noise and quantisation; ``sensor_errors=False`` removes the
zero offsets and gain errors, from the log and from the sensors the position loop reads.

``excitation`` is a name of :data:`independent.excitations.KINDS` (parameters such as
``f0_hz``, ``f1_hz``, ``stroke_m``, ``freq_hz``, ``step_hz``, ``dwell_s`` go in
``excitation_params``) or a list of ``(kind, duration_s, params)`` segments (several tests in
one log, e.g. an idle head, a sweep, then a hold).  ``mode="pitch"`` commands the cylinders
in anti-phase.  ``overrides`` replace entries of :data:`PLANT` / :data:`ONE_DOF` (e.g.
``bulk_modulus_Pa=1.5e9``, ``coulomb_left_N=0``).

**Acquisition** (each a mapping from a channel group of :data:`ACQ_GROUPS` -- ``displacement``,
``pressure``, ``flow``, ``force``, ``command`` -- to a value; none by default):
``delays_s`` samples a group that much late (a second acquisition card; the position loop
still reads the true position), ``transducer_hz`` passes it through a first-order transducer
of that corner frequency, ``adc_bits`` quantises it to :data:`FULL_SCALE` / 2**bits instead of
the rig's quantum.  Applied in the sensor stage, before gain, offset and noise.
``bulk_modulus_drift=[(t_s, beta_Pa), ...]`` (plant only) lets the bulk modulus of both
cylinders move with time (linear between the knots, held beyond; stepped every
:data:`DRIFT_CHUNK_S`), e.g. oil warming over several tests in one log; ``truth`` then gives the
whole log's values at its mean bulk modulus and ``truth["bulk_modulus_drift"]`` the knots
(:func:`bulk_modulus_mean` the mean over a span).  Default: constant.

``write_log(path, ...)`` writes the log (any rigid format, by suffix) and its rig file
beside it and returns the truth.

Example
-------
>>> log, truth = simulate_log("plant", "stepped", fs_hz=500, duration_s=20, flows=False)  # doctest: +SKIP
>>> truth["modes"]["integrated"]["heave"]                                                 # doctest: +SKIP
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from typing import Any

import numpy as np
import pandas as pd
from scipy.signal import resample_poly

from independent import _kernels as K
from independent.excitations import composite, signal

__all__ = ["PLANT", "ONE_DOF", "DAMPER", "TWO_MASS", "ACQ_GROUPS", "FULL_SCALE", "simulate_log", "write_log", "plant_truth",
           "one_dof_truth", "bulk_modulus_mean"]

_AREA = math.pi / 4 * (0.18**2 - 0.11**2)

#: the 2-DoF plant (SI); mechanics as rigid's ``plant`` preset, hydraulics and servo our own
PLANT: dict[str, float] = {
    "mass_kg": 12000.0, "inertia_kgm2": 5000.0, "arm_left_m": 1.25, "arm_right_m": 1.15,
    "spring_arm_left_m": 1.45, "spring_arm_right_m": 1.35,
    "spring_left_N_per_m": 1528981.3236878314, "spring_right_N_per_m": 1444908.2367848202,
    "spring_damping_left_Ns_per_m": 2000.0, "spring_damping_right_Ns_per_m": 2000.0,
    "preload_left_N": 47000.0, "preload_right_N": 47000.0, "gravity_m_s2": 9.81,
    "piston_area_left_m2": _AREA, "piston_area_right_m2": _AREA,
    "chamber_volume_left_m3": 1.20e-3, "chamber_volume_right_m3": 1.15e-3, "bulk_modulus_Pa": 1.2e9,
    "leakage_internal_left_m5_per_Ns": 3e-12, "leakage_internal_right_m5_per_Ns": 2e-12,
    "leakage_external_left_m5_per_Ns": 1e-13, "leakage_external_right_m5_per_Ns": 1e-13,
    "coulomb_left_N": 1600.0, "coulomb_right_N": 1300.0, "stribeck_left_N": 300.0, "stribeck_right_N": 250.0,
    "stribeck_velocity_m_s": 5e-3, "friction_smoothing_m_s": 1e-4,
    "viscous_left_Ns_per_m": 3000.0, "viscous_right_Ns_per_m": 3000.0,
    # valves: 600 l/min at 3.5 MPa per land and full spool; the left one delivers 2 % short
    "valve_flow_left": 0.98 * 1e-2 / math.sqrt(3.5e6), "valve_flow_right": 1e-2 / math.sqrt(3.5e6),
    "valve_underlap": 0.005, "supply_Pa": 14e6, "tank_Pa": 0.2e6, "orifice_smoothing_Pa": 2e5,
    "spool_time_s": 1.0 / (2 * math.pi * 60.0),
    # position loop: crossover 1.5 Hz, integral corner 0.2 Hz, velocity feed-forward
    "loop_crossover_hz": 1.5, "loop_integral_hz": 0.2, "feedforward": 1.0, "spool_max": 1.0,
    # sensors: zero offsets, gain errors (1 = exact), noise, quantisation
    "z_offset_left_m": 2e-4, "z_offset_right_m": -1.5e-4, "z_gain_left": 1.0, "z_gain_right": 1.0,
    "p_offset_left_a_Pa": 3e4, "p_offset_left_b_Pa": -2e4, "p_offset_right_a_Pa": 1.5e4,
    "p_offset_right_b_Pa": -2.5e4, "p_gain": 1.0, "q_offset_m3_s": 0.0, "q_gain": 1.0,
    "z_noise_m": 2e-6, "z_quantum_m": 0.5e-6, "p_noise_Pa": 2e4, "p_quantum_Pa": 1e3,
    "q_noise_m3_s": 2e-6, "q_quantum_m3_s": 1e-7,
    # -- single-rod (differential) cylinders: each chamber's own piston area and mid-stroke volume;
    #    0 = the side's piston_area_<side>_m2 / chamber_volume_<side>_m3 (a symmetric cylinder)
    "piston_area_left_a_m2": 0.0, "piston_area_left_b_m2": 0.0,
    "piston_area_right_a_m2": 0.0, "piston_area_right_b_m2": 0.0,
    "chamber_volume_left_a_m3": 0.0, "chamber_volume_left_b_m3": 0.0,
    "chamber_volume_right_a_m3": 0.0, "chamber_volume_right_b_m3": 0.0,
}


def chambers(r: dict[str, float], side: str) -> tuple[float, float, float, float]:
    """Chamber A's and B's piston area and mid-stroke volume of ``side``: ``(A_a, A_b, V_a, V_b)``."""
    def one(key: str, both: str) -> float:
        return r[key] if r[key] > 0 else r[both]
    a, v = f"piston_area_{side}_m2", f"chamber_volume_{side}_m3"
    return (one(f"piston_area_{side}_a_m2", a), one(f"piston_area_{side}_b_m2", a),
            one(f"chamber_volume_{side}_a_m3", v), one(f"chamber_volume_{side}_b_m3", v))

#: the 1-DoF positioning drive (SI)
ONE_DOF: dict[str, float] = {
    "mass_kg": 25.0, "stiffness_N_per_m": 1.5e5, "stiffness_cubic_N_per_m3": 0.0,
    "spring_damping_Ns_per_m": 30.0, "viscous_Ns_per_m": 20.0,
    "coulomb_N": 25.0, "stribeck_N": 5.0, "stribeck_velocity_m_s": 1e-2, "friction_smoothing_m_s": 1e-4,
    "static_force_N": 0.0, "actuator_time_s": 1e-3, "force_max_N": 5000.0,
    # PID position loop (crossover ~20 Hz) with 90 % of the mass as acceleration feed-forward
    "loop_crossover_hz": 20.0, "loop_damping": 0.7, "loop_integral_hz": 2.0, "mass_feedforward": 0.9,
    "closed_loop": 1.0, "force_amplitude_N": 100.0,
    "z_offset_m": 1e-4, "z_gain": 1.0, "force_offset_N": 0.8, "force_gain": 1.0,
    "z_noise_m": 1e-6, "z_quantum_m": 0.1e-6, "force_noise_N": 0.2, "force_quantum_N": 0.05,
}


# --------------------------------------------------------------------------------------------
# 1-DoF force-log variants that the 1-DoF model does not describe (rig="1dof-damper", "1dof-2mass")
# --------------------------------------------------------------------------------------------
#: a damper between the load cell and a press's rod (no mass on the load-cell side, no spring):
#: the press moves the rod (displacement loop, second order), the load cell reads
#: c v + F_y tanh(v / v_0) (a Bingham magnetorheological damper at a fixed coil current)
DAMPER: dict[str, float] = {
    "damping_Ns_per_m": 1500.0, "yield_N": 800.0, "yield_velocity_m_s": 0.01,
    "servo_hz": 40.0, "servo_damping": 0.7,
    "z_offset_m": 5e-5, "force_offset_N": 3.0, "z_noise_m": 1e-6, "z_quantum_m": 0.1e-6,
    "force_noise_N": 2.0, "force_quantum_N": 0.5,
}
#: a two-mass structure shaken by a force actuator with a load cell: the force acts on mass 1
#: (displacement logged), tied to the ground by spring 1 and to mass 2 by spring 2; two modes
TWO_MASS: dict[str, float] = {
    "mass_1_kg": 20.0, "mass_2_kg": 10.0, "stiffness_1_N_per_m": 2.0e5, "stiffness_2_N_per_m": 1.0e5,
    "damping_1_Ns_per_m": 40.0, "damping_2_Ns_per_m": 20.0, "force_amplitude_N": 200.0,
    "z_offset_m": 5e-5, "force_offset_N": 0.5, "z_noise_m": 1e-6, "z_quantum_m": 0.1e-6,
    "force_noise_N": 0.2, "force_quantum_N": 0.05,
}


def _lti_response(A: np.ndarray, B: np.ndarray, u: np.ndarray, dt: float) -> np.ndarray:
    """States of dx/dt = A x + B u under a zero-order hold of ``u`` (exact discretisation)."""
    from scipy.linalg import expm

    n = A.shape[0]
    E = expm(np.block([[A, B[:, None]], [np.zeros((1, n + 1))]]) * dt)
    Ad, Bd = E[:n, :n], E[:n, n]
    x = np.zeros((u.size, n))
    for j in range(1, u.size):
        x[j] = Ad @ x[j - 1] + Bd * u[j - 1]
    return x


def _damper_log(r: dict[str, float], excitation: Any, params: dict[str, Any], fs_hz: float, duration_s: float,
                rng: np.random.Generator, noise: bool, errors: bool) -> tuple[pd.DataFrame, pd.DataFrame]:
    q = 4
    n_out = int(round(duration_s * fs_hz)) + 1
    tc = np.arange(n_out * q) / (q * fs_hz)
    ref, _ = _command(excitation, tc, params)
    w, zeta = 2 * math.pi * r["servo_hz"], r["servo_damping"]
    A = np.array([[0.0, 1.0], [-w * w, -2 * zeta * w]])
    x = _lti_response(A, np.array([0.0, w * w]), ref, 1.0 / (q * fs_hz))
    z, v = x[:, 0], x[:, 1]
    force = r["damping_Ns_per_m"] * v + r["yield_N"] * np.tanh(v / r["yield_velocity_m_s"])
    z_d, v_d, f_d = (_decimate(a, q)[:n_out] for a in (z, v, force))
    t = np.arange(n_out) / fs_hz
    clean = pd.DataFrame({"t": t, "z": z_d, "v": v_d, "force": f_d})
    cols = {"t": t, "z_ref": ref[::q][:n_out],
            "z": _sensor(z_d, 1.0, r["z_offset_m"], r["z_noise_m"], r["z_quantum_m"], rng, errors, noise),
            "force": _sensor(f_d, 1.0, r["force_offset_N"], r["force_noise_N"], r["force_quantum_N"], rng, errors,
                             noise)}
    return pd.DataFrame(cols), clean


def _two_mass_matrices(r: dict[str, float]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    m1, m2 = r["mass_1_kg"], r["mass_2_kg"]
    k1, k2 = r["stiffness_1_N_per_m"], r["stiffness_2_N_per_m"]
    c1, c2 = r["damping_1_Ns_per_m"], r["damping_2_Ns_per_m"]
    return (np.diag([m1, m2]), np.array([[k1 + k2, -k2], [-k2, k2]]), np.array([[c1 + c2, -c2], [-c2, c2]]))


def _two_mass_log(r: dict[str, float], excitation: Any, params: dict[str, Any], fs_hz: float, duration_s: float,
                  rng: np.random.Generator, noise: bool, errors: bool) -> tuple[pd.DataFrame, pd.DataFrame]:
    q = 4
    n_out = int(round(duration_s * fs_hz)) + 1
    tc = np.arange(n_out * q) / (q * fs_hz)
    f, _ = _command(excitation, tc, {**params, "stroke_m": r["force_amplitude_N"]})
    Mm, Km, Cm = _two_mass_matrices(r)
    Mi = np.linalg.inv(Mm)
    A = np.block([[np.zeros((2, 2)), np.eye(2)], [-Mi @ Km, -Mi @ Cm]])
    x = _lti_response(A, np.concatenate([[0.0, 0.0], Mi @ np.array([1.0, 0.0])]), f, 1.0 / (q * fs_hz))
    z_d, v_d, f_d = (_decimate(a, q)[:n_out] for a in (x[:, 0], x[:, 2], f))
    t = np.arange(n_out) / fs_hz
    clean = pd.DataFrame({"t": t, "z": z_d, "v": v_d, "force": f_d, "z_2": _decimate(x[:, 1], q)[:n_out]})
    cols = {"t": t,
            "z": _sensor(z_d, 1.0, r["z_offset_m"], r["z_noise_m"], r["z_quantum_m"], rng, errors, noise),
            "force": _sensor(f_d, 1.0, r["force_offset_N"], r["force_noise_N"], r["force_quantum_N"], rng, errors,
                             noise)}
    return pd.DataFrame(cols), clean


def _variant_truth(rig: str, r: dict[str, float]) -> dict[str, Any]:
    """Truth of a 1-DoF variant: what a 1-DoF model cannot give is absent (no mass on a damper;
    a two-mass structure's two modes, no single mass or stiffness)."""
    from scipy.linalg import eigh

    if rig == "1dof-damper":
        return {"parameters": {"damping_heave_Ns_per_m": r["damping_Ns_per_m"], "friction_coulomb_N": r["yield_N"]},
                "modes": {"mechanical": {}, "integrated": {}}, "mode_names": {}, "n_modes": 0}
    Mm, Km, _ = _two_mass_matrices(r)
    f = np.sqrt(np.clip(eigh(Km, Mm, eigvals_only=True), 0, None)) / (2 * math.pi)
    names = {f"mechanical_{i}_hz": float(x) for i, x in enumerate(sorted(f), start=1)}
    return {"parameters": {}, "modes": {"mechanical": {}, "integrated": {}}, "mode_names": names, "n_modes": 2}


def _check_overrides(base: dict[str, float], overrides: dict[str, Any]) -> dict[str, float]:
    bad = sorted(set(overrides) - set(base))
    if bad:
        raise ValueError(f"unknown rig parameter(s) {bad}; known: {sorted(base)}")
    return {**base, **{k: float(v) for k, v in overrides.items()}}


# --------------------------------------------------------------------------------------------
# truth
# --------------------------------------------------------------------------------------------
def _mk(r: dict[str, float]) -> tuple[np.ndarray, np.ndarray]:
    """Mass and spring stiffness matrices in (heave z, pitch theta)."""
    k1, k2 = r["spring_left_N_per_m"], r["spring_right_N_per_m"]
    s1, s2 = r["spring_arm_left_m"], r["spring_arm_right_m"]
    Mm = np.diag([r["mass_kg"], r["inertia_kgm2"]])
    Km = np.array([[k1 + k2, -s1 * k1 + s2 * k2], [-s1 * k1 + s2 * k2, k1 * s1**2 + k2 * s2**2]])
    return Mm, Km


def static_state(r: dict[str, float]) -> dict[str, float]:
    """Cylinder forces that hold the rig at z = theta = 0 (lever rule) and the equilibrium."""
    l1, l2 = r["arm_left_m"], r["arm_right_m"]
    s1, s2 = r["spring_arm_left_m"], r["spring_arm_right_m"]
    f1, f2 = r["preload_left_N"], r["preload_right_N"]
    w = r["mass_kg"] * r["gravity_m_s2"]
    # F_L + F_R = W - f1 - f2 ;  -l1 F_L + l2 F_R = s1 f1 - s2 f2
    A = np.array([[1.0, 1.0], [-l1, l2]])
    fl, fr = np.linalg.solve(A, [w - f1 - f2, s1 * f1 - s2 * f2])
    return {"force_left_N": float(fl), "force_right_N": float(fr)}


def _hydraulic_k(r: dict[str, float], side: str, z_side: float = 0.0) -> float:
    aa, ab, va, vb = chambers(r, side)
    if aa == ab and va == vb:
        return r["bulk_modulus_Pa"] * aa**2 * (1.0 / (va - aa * z_side) + 1.0 / (va + aa * z_side))
    return r["bulk_modulus_Pa"] * (aa**2 / (va - aa * z_side) + ab**2 / (vb + ab * z_side))


def _classify(Mm: np.ndarray, Km: np.ndarray) -> dict[str, float]:
    from scipy.linalg import eigh

    w2, vec = eigh(Km, Mm)
    out: dict[str, float] = {}
    for i in range(w2.size):
        e = Mm.diagonal() * vec[:, i] ** 2
        dof = "heave" if e[0] >= e[1] else "pitch"
        if dof in out:  # both alike: name by order
            dof = "pitch" if dof == "heave" else "heave"
        out[dof] = float(math.sqrt(max(w2[i], 0.0)) / (2 * math.pi))
    return out


def plant_truth(r: dict[str, float]) -> dict[str, Any]:
    """True parameters (rigid's report names) and modes of the 2-DoF plant ``r``."""
    Mm, Km = _mk(r)
    l1, l2 = r["arm_left_m"], r["arm_right_m"]
    s1, s2 = r["spring_arm_left_m"], r["spring_arm_right_m"]
    khl, khr = _hydraulic_k(r, "left"), _hydraulic_k(r, "right")
    B = np.array([[1.0, 1.0], [-l1, l2]])
    Kh = B @ np.diag([khl, khr]) @ B.T
    cvl, cvr = r["viscous_left_Ns_per_m"], r["viscous_right_Ns_per_m"]
    c1, c2 = r["spring_damping_left_Ns_per_m"], r["spring_damping_right_Ns_per_m"]
    p = {
        "mass_kg": r["mass_kg"], "inertia_kgm2": r["inertia_kgm2"],
        "stiffness_heave_N_per_m": Km[0, 0], "stiffness_pitch_Nm_per_rad": Km[1, 1],
        "stiffness_coupling_N_per_rad": Km[0, 1],
        "damping_heave_Ns_per_m": c1 + c2 + cvl + cvr,
        "damping_pitch_Nms_per_rad": c1 * s1**2 + c2 * s2**2 + cvl * l1**2 + cvr * l2**2,
        "friction_coulomb_left_N": r["coulomb_left_N"], "friction_coulomb_right_N": r["coulomb_right_N"],
        "friction_viscous_left_Ns_per_m": cvl, "friction_viscous_right_Ns_per_m": cvr,
        "bulk_modulus_Pa": r["bulk_modulus_Pa"],
        "hydraulic_stiffness_left_N_per_m": khl, "hydraulic_stiffness_right_N_per_m": khr,
    }
    for side in ("left", "right"):
        for kind in ("internal", "external"):
            p[f"leakage_{kind}_{side}_m5_per_Ns"] = r[f"leakage_{kind}_{side}_m5_per_Ns"]
    modes = {"mechanical": _classify(Mm, Km), "integrated": _classify(Mm, Km + Kh)}
    return {"parameters": {k: float(v) for k, v in p.items()}, "modes": modes, "mode_names": _mode_names(modes),
            "static": static_state(r)}


def _mode_names(modes: dict[str, dict[str, float]]) -> dict[str, float]:
    out: dict[str, float] = {}
    for kind, by in modes.items():
        for i, f in enumerate(sorted(by.values()), start=1):
            out[f"{kind}_{i}_hz"] = f
    return out


def one_dof_truth(r: dict[str, float]) -> dict[str, Any]:
    """True parameters and mode of the 1-DoF force drive ``r`` (no oil: no hydraulic values)."""
    p = {"mass_kg": r["mass_kg"], "stiffness_heave_N_per_m": r["stiffness_N_per_m"],
         "damping_heave_Ns_per_m": r["spring_damping_Ns_per_m"] + r["viscous_Ns_per_m"],
         "friction_coulomb_N": r["coulomb_N"]}
    f = math.sqrt(r["stiffness_N_per_m"] / r["mass_kg"]) / (2 * math.pi)
    modes: dict[str, dict[str, float]] = {"mechanical": {"heave": f} if r["stiffness_N_per_m"] > 0 else {},
                                          "integrated": {}}
    return {"parameters": p, "modes": modes, "mode_names": _mode_names(modes)}


# --------------------------------------------------------------------------------------------
# simulation
# --------------------------------------------------------------------------------------------
def _plant_vector(r: dict[str, float]) -> np.ndarray:
    p = np.zeros(K.NP2)
    p[K.M], p[K.J], p[K.L1], p[K.L2] = r["mass_kg"], r["inertia_kgm2"], r["arm_left_m"], r["arm_right_m"]
    p[K.LS1], p[K.LS2] = r["spring_arm_left_m"], r["spring_arm_right_m"]
    p[K.K1], p[K.K2] = r["spring_left_N_per_m"], r["spring_right_N_per_m"]
    p[K.C1], p[K.C2] = r["spring_damping_left_Ns_per_m"], r["spring_damping_right_Ns_per_m"]
    p[K.FS1], p[K.FS2], p[K.G] = r["preload_left_N"], r["preload_right_N"], r["gravity_m_s2"]
    for i, s in enumerate(("left", "right")):
        p[K.A_L + i], p[K.AB_L + i], p[K.V0_L + i], p[K.V0B_L + i] = chambers(r, s)
        p[K.BETA_L + i] = r["bulk_modulus_Pa"]
        p[K.CI_L + i] = r[f"leakage_internal_{s}_m5_per_Ns"]
        p[K.CE_L + i] = r[f"leakage_external_{s}_m5_per_Ns"]
        p[K.FC_L + i], p[K.FST_L + i] = r[f"coulomb_{s}_N"], r[f"stribeck_{s}_N"]
        p[K.CV_L + i], p[K.KV_L + i] = r[f"viscous_{s}_Ns_per_m"], r[f"valve_flow_{s}"]
        p[K.ZOFF_L + i], p[K.ZGAIN_L + i] = r[f"z_offset_{s}_m"], r[f"z_gain_{s}"]
    p[K.VST], p[K.VEPS] = r["stribeck_velocity_m_s"], r["friction_smoothing_m_s"]
    p[K.U0], p[K.PS], p[K.PT], p[K.DP0] = r["valve_underlap"], r["supply_Pa"], r["tank_Pa"], r["orifice_smoothing_Pa"]
    p[K.TAU_V], p[K.UMAX], p[K.KFF] = r["spool_time_s"], r["spool_max"], r["feedforward"]
    kq0 = r["valve_flow_right"] * math.sqrt(0.5 * (r["supply_Pa"] - r["tank_Pa"]))
    p[K.KP] = 2 * math.pi * r["loop_crossover_hz"] * r["piston_area_right_m2"] / kq0
    p[K.KI] = p[K.KP] * 2 * math.pi * r["loop_integral_hz"]
    return p


def _command(excitation: str | Sequence[tuple[str, float, dict]], t: np.ndarray, params: dict[str, Any]
             ) -> tuple[np.ndarray, np.ndarray]:
    if isinstance(excitation, str):
        return signal(excitation, t, **params)
    return composite([(k, d, {**params, **pp}) for k, d, pp in excitation], t)


def _duration(excitation: str | Sequence[tuple[str, float, dict]], duration_s: float) -> float:
    return duration_s if isinstance(excitation, str) else float(sum(d for _, d, _ in excitation))


def _run_plant(r: dict[str, float], refL: np.ndarray, drefL: np.ndarray, refR: np.ndarray, drefR: np.ndarray,
               dt_ctrl: float, nsub: int, preroll: int, beta: np.ndarray | None = None) -> np.ndarray:
    p = _plant_vector(r)
    if beta is not None:
        p[K.BETA_L] = p[K.BETA_R] = beta[0]
    st = static_state(r)
    pm = 0.5 * (r["supply_Pa"] + r["tank_Pa"])
    x = np.zeros(10)
    for i, s in enumerate(("left", "right")):
        aa, ab, _, _ = chambers(r, s)
        if aa == ab:
            dp = st[f"force_{s}_N"] / r[f"piston_area_{s}_m2"]
            x[4 + 2 * i], x[5 + 2 * i] = pm - 0.5 * dp, pm + 0.5 * dp
        else:  # single-rod: p_b A_b - p_a A_a carries the static force, about the mean pressure
            d = (st[f"force_{s}_N"] - (ab - aa) * pm) / (aa + ab)
            x[4 + 2 * i], x[5 + 2 * i] = pm - d, pm + d
    kq0L = r["valve_flow_left"] * math.sqrt(0.5 * (r["supply_Pa"] - r["tank_Pa"]))
    kq0R = r["valve_flow_right"] * math.sqrt(0.5 * (r["supply_Pa"] - r["tank_Pa"]))
    integ = np.zeros(2)
    zpad = np.zeros(preroll)
    rl, dl = np.concatenate((zpad, refL)), np.concatenate((zpad, drefL))
    rr, dr = np.concatenate((zpad, refR)), np.concatenate((zpad, drefR))
    out = np.empty((rl.size, K.NREC2))
    if beta is None:
        done = K.run2(x, p, rl, dl, rr, dr, kq0L, kq0R, dt_ctrl, nsub, integ, out)
    else:
        done = _run_drifting(x, p, (rl, dl, rr, dr), (kq0L, kq0R), dt_ctrl, nsub, integ, out,
                             np.concatenate((np.full(preroll, beta[0]), beta)))
    if done < rl.size:
        raise ArithmeticError(f"independent simulation diverged at tick {done - preroll}")
    return out[preroll:]


# ---- drifting bulk modulus (oil warming over a log; option ``bulk_modulus_drift``) -----------
#: the bulk modulus is held over chunks of this length and stepped between them [s]
DRIFT_CHUNK_S = 0.05


def bulk_modulus_at(knots: Sequence[tuple[float, float]], t: np.ndarray) -> np.ndarray:
    """The bulk modulus of the drift ``knots`` ((time s, Pa), linear between, held beyond) at ``t``."""
    kt, kb = np.asarray([k[0] for k in knots], float), np.asarray([k[1] for k in knots], float)
    return np.interp(t, kt, kb)


def bulk_modulus_mean(knots: Sequence[tuple[float, float]], t0: float, t1: float) -> float:
    """The time mean of the drifting bulk modulus over [t0, t1] [Pa]."""
    t = np.linspace(t0, t1, 2001)
    return float(np.mean(bulk_modulus_at(knots, t)))


def _run_drifting(x: np.ndarray, p: np.ndarray, refs: tuple[np.ndarray, ...], kq0: tuple[float, float],
                  dt_ctrl: float, nsub: int, integ: np.ndarray, out: np.ndarray, beta: np.ndarray) -> int:
    """:func:`K.run2` in chunks of :data:`DRIFT_CHUNK_S`, each with the bulk modulus at its middle
    (the states and the loop's integrators carry over from chunk to chunk)."""
    n = refs[0].size
    step = max(1, int(round(DRIFT_CHUNK_S / dt_ctrl)))
    for j0 in range(0, n, step):
        j1 = min(n, j0 + step)
        p[K.BETA_L] = p[K.BETA_R] = beta[(j0 + j1 - 1) // 2]
        done = K.run2(x, p, *(a[j0:j1] for a in refs), kq0[0], kq0[1], dt_ctrl, nsub, integ, out[j0:j1])
        if done < j1 - j0:
            return j0 + done
    return n
# ---- end of the drifting bulk modulus --------------------------------------------------------


def _decimate(x: np.ndarray, q: int) -> np.ndarray:
    return resample_poly(x, 1, q, padtype="line")


def _sensor(x: np.ndarray, gain: float, offset: float, std: float, quantum: float, rng: np.random.Generator,
            errors: bool, noise: bool) -> np.ndarray:
    y = gain * x + offset if errors else x.copy()
    if noise:
        y = y + std * rng.standard_normal(y.size)
        if quantum > 0:
            y = np.round(y / quantum) * quantum
    return y


# --------------------------------------------------------------------------------------------
# acquisition: per-group channel delays, first-order transducers, ADC resolution (all off by
# default: the logs are then today's, bit for bit)
# --------------------------------------------------------------------------------------------
#: channel groups of the acquisition options (``delays_s``, ``transducer_hz``, ``adc_bits``)
ACQ_GROUPS = ("displacement", "pressure", "flow", "force", "command")
#: full-scale span of each group's converter [SI] for ``adc_bits`` (quantum = span / 2**bits)
FULL_SCALE: dict[str, float] = {"displacement": 0.1, "pressure": 40e6, "flow": 2e-2, "force": 2e4, "command": 0.1}


def _check_acquisition(**opts: dict[str, float] | None) -> dict[str, dict[str, float]]:
    out: dict[str, dict[str, float]] = {}
    for key, d in opts.items():
        bad = sorted(set(d or {}) - set(ACQ_GROUPS))
        if bad:
            raise ValueError(f"{key}: unknown channel group(s) {bad}; known: {list(ACQ_GROUPS)}")
        out[key] = {g: float(v) for g, v in (d or {}).items()}
    return out


def _acquire(x: np.ndarray, group: str, fs_hz: float, acq: dict[str, dict[str, float]]) -> np.ndarray:
    """The channel as the acquisition sees it: through its transducer's first-order response
    (corner ``transducer_hz``; steady at the first sample), sampled ``delays_s`` late (a cubic
    spline of the band-limited clean channel; the rig is at rest before the log starts).
    Unchanged (the same array) when neither applies to ``group``."""
    from scipy.interpolate import CubicSpline
    from scipy.signal import cont2discrete, lfilter, lfilter_zi

    f_c = acq["transducer_hz"].get(group)
    if f_c is not None:
        b, a, _ = cont2discrete(([1.0], [1.0 / (2 * math.pi * f_c), 1.0]), 1.0 / fs_hz, method="foh")
        b = np.ravel(b)
        x = lfilter(b, a, x, zi=lfilter_zi(b, a) * x[0])[0]
    d = acq["delays_s"].get(group, 0.0)
    if d != 0.0:
        t = np.arange(x.size) / fs_hz
        x = CubicSpline(t, x)(np.clip(t - d, t[0], t[-1]))
    return x


def _quantum(group: str, quantum: float, acq: dict[str, dict[str, float]]) -> float:
    bits = acq["adc_bits"].get(group)
    return quantum if bits is None else FULL_SCALE[group] / 2.0**bits


# ---------------------------------------------------------------------- end of the acquisition block


def _rates(fs_hz: float) -> tuple[int, float, int]:
    q = 4
    dt_ctrl = 1.0 / (q * fs_hz)
    nsub = max(1, int(math.ceil(dt_ctrl / 5e-5 - 1e-9)))
    return q, dt_ctrl, nsub


def _plant_log(r: dict[str, float], excitation: Any, params: dict[str, Any], fs_hz: float, duration_s: float,
               flows: bool, mode: str, rng: np.random.Generator, noise: bool, errors: bool,
               acq: dict[str, dict[str, float]], drift: Sequence[tuple[float, float]] | None = None
               ) -> tuple[pd.DataFrame, pd.DataFrame]:
    q, dt_ctrl, nsub = _rates(fs_hz)
    if not errors:  # the loop sees the same exact sensors as the log
        r = {**r, "z_offset_left_m": 0.0, "z_offset_right_m": 0.0, "z_gain_left": 1.0, "z_gain_right": 1.0}
    n_out = int(round(duration_s * fs_hz)) + 1
    tc = np.arange(n_out * q) * dt_ctrl
    ref, dref = _command(excitation, tc, params)
    sgn = -1.0 if mode == "pitch" else 1.0
    beta = None if drift is None else bulk_modulus_at(drift, tc)
    out = _run_plant(r, sgn * ref, sgn * dref, ref, dref, dt_ctrl, nsub, preroll=int(round(2.0 / dt_ctrl)), beta=beta)
    dec = {i: _decimate(out[:, i], q)[:n_out] for i in range(K.NREC2)}
    t = np.arange(n_out) / fs_hz
    names = ["z_left", "z_right", "p_left_a", "p_left_b", "p_right_a", "p_right_b",
             "q_left_a", "q_left_b", "q_right_a", "q_right_b"]
    clean = pd.DataFrame({"t": t, **{n: dec[i] for i, n in enumerate(names)},
                          "z_heave": dec[10], "theta": dec[11], "v_heave": dec[12], "omega_pitch": dec[13],
                          "spool_left": dec[14], "spool_right": dec[15], "v_left": dec[16], "v_right": dec[17]})
    cols: dict[str, np.ndarray] = {"t": t}
    cmd = _acquire(ref[::q][:n_out], "command", fs_hz, acq)
    if mode == "pitch":
        cols["z_ref_left"], cols["z_ref_right"] = -cmd, cmd
    else:
        cols["z_ref"] = cmd
    for s in ("left", "right"):
        cols[f"z_{s}"] = _sensor(_acquire(clean[f"z_{s}"].to_numpy(), "displacement", fs_hz, acq), r[f"z_gain_{s}"],
                                 r[f"z_offset_{s}_m"], r["z_noise_m"], _quantum("displacement", r["z_quantum_m"], acq),
                                 rng, errors, noise)
    for s in ("left", "right"):
        for c in ("a", "b"):
            cols[f"p_{s}_{c}"] = _sensor(_acquire(clean[f"p_{s}_{c}"].to_numpy(), "pressure", fs_hz, acq), r["p_gain"],
                                         r[f"p_offset_{s}_{c}_Pa"], r["p_noise_Pa"],
                                         _quantum("pressure", r["p_quantum_Pa"], acq), rng, errors, noise)
    if flows:
        for s in ("left", "right"):
            for c in ("a", "b"):
                cols[f"q_{s}_{c}"] = _sensor(_acquire(clean[f"q_{s}_{c}"].to_numpy(), "flow", fs_hz, acq), r["q_gain"],
                                             r["q_offset_m3_s"], r["q_noise_m3_s"],
                                             _quantum("flow", r["q_quantum_m3_s"], acq), rng, errors, noise)
    return pd.DataFrame(cols), clean


def _one_dof_log(r: dict[str, float], excitation: Any, params: dict[str, Any], fs_hz: float, duration_s: float,
                 rng: np.random.Generator, noise: bool, errors: bool, acq: dict[str, dict[str, float]]
                 ) -> tuple[pd.DataFrame, pd.DataFrame, dict]:
    q, dt_ctrl, nsub = _rates(fs_hz)
    if not errors:  # the loop sees the same exact sensor as the log
        r = {**r, "z_offset_m": 0.0, "z_gain": 1.0}
    n_out = int(round(duration_s * fs_hz)) + 1
    tc = np.arange(n_out * q) * dt_ctrl
    closed = r["closed_loop"] > 0
    p = np.zeros(K.NP1)
    m = r["mass_kg"]
    p[K.M1], p[K.K1_1], p[K.K3_1], p[K.C_1] = m, r["stiffness_N_per_m"], r["stiffness_cubic_N_per_m3"], \
        r["spring_damping_Ns_per_m"]
    p[K.FC_1], p[K.FST_1], p[K.VST_1] = r["coulomb_N"], r["stribeck_N"], r["stribeck_velocity_m_s"]
    p[K.VEPS_1], p[K.CV_1], p[K.F0_1] = r["friction_smoothing_m_s"], r["viscous_Ns_per_m"], r["static_force_N"]
    p[K.TAU_F], p[K.FMAX_1], p[K.XGAIN_1], p[K.XOFF_1] = r["actuator_time_s"], r["force_max_N"], r["z_gain"], \
        r["z_offset_m"]
    preroll = int(round(1.0 / dt_ctrl))
    if closed:
        ref, dref = _command(excitation, tc, params)
        ddref = np.gradient(dref, dt_ctrl)
        wc = 2 * math.pi * r["loop_crossover_hz"]
        p[K.KP_1] = m * wc**2
        p[K.KD_1] = 2 * r["loop_damping"] * m * wc
        p[K.KI_1] = p[K.KP_1] * 2 * math.pi * r["loop_integral_hz"]
        p[K.MFF_1] = r["mass_feedforward"] * m
        fff = np.zeros_like(ref)
    else:
        fcmd, _ = _command(excitation, tc, {**params, "stroke_m": r["force_amplitude_N"]})
        ref = dref = ddref = np.zeros_like(fcmd)
        fff = fcmd
    pad = np.zeros(preroll)
    arrs = [np.concatenate((pad, a)) for a in (ref, dref, ddref, fff)]
    out = np.empty((arrs[0].size, K.NREC1))
    x = np.array([r["static_force_N"] / max(r["stiffness_N_per_m"], 1e-300) if r["stiffness_N_per_m"] > 0 else 0.0,
                  0.0, 0.0])
    done = K.run1(x, p, *arrs, dt_ctrl, nsub, np.zeros(1), out)
    if done < arrs[0].size:
        raise ArithmeticError(f"independent 1-DoF simulation diverged at tick {done - preroll}")
    out = out[preroll:]
    dec = [_decimate(out[:, i], q)[:n_out] for i in range(K.NREC1)]
    t = np.arange(n_out) / fs_hz
    clean = pd.DataFrame({"t": t, "z": dec[0], "v": dec[1], "force": dec[2], "a": dec[3]})
    cols: dict[str, np.ndarray] = {"t": t}
    if closed:
        cols["z_ref"] = _acquire(ref[::q][:n_out], "command", fs_hz, acq)
    cols["z"] = _sensor(_acquire(dec[0], "displacement", fs_hz, acq), r["z_gain"], r["z_offset_m"], r["z_noise_m"],
                        _quantum("displacement", r["z_quantum_m"], acq), rng, errors, noise)
    cols["force"] = _sensor(_acquire(dec[2], "force", fs_hz, acq), r["force_gain"], r["force_offset_N"],
                            r["force_noise_N"], _quantum("force", r["force_quantum_N"], acq), rng, errors, noise)
    extra: dict[str, Any] = {}
    if r["stiffness_cubic_N_per_m3"] != 0:
        # best linear approximation (Gaussian equivalent linearisation): k + 3 k3 E[x^2]
        x0 = dec[0] - np.mean(dec[0])
        k_bla = r["stiffness_N_per_m"] + 3 * r["stiffness_cubic_N_per_m3"] * float(np.mean(x0**2))
        extra["bla"] = {"stiffness_N_per_m": k_bla, "mode_hz": math.sqrt(k_bla / m) / (2 * math.pi)}
    return pd.DataFrame(cols), clean, extra


def plant_rig_dict(r: dict[str, float]) -> dict[str, Any]:
    """The rig file of the plant: areas, chamber volumes, arms (what a user knows); per chamber
    where a cylinder's chambers differ (single-rod)."""
    def cylinder(s: str) -> dict[str, float]:
        aa, ab, va, vb = chambers(r, s)
        area = {"piston_area_m2": aa} if aa == ab else {"piston_area_a_m2": aa, "piston_area_b_m2": ab}
        vol = {"chamber_volume_m3": va} if va == vb else {"chamber_volume_a_m3": va, "chamber_volume_b_m3": vb}
        return {**area, **vol}
    return {"rig": {"name": "independent-plant", "dof": 2},
            "cylinder": {s: cylinder(s) for s in ("left", "right")},
            "geometry": {"l_h_left_m": r["arm_left_m"], "l_h_right_m": r["arm_right_m"],
                         "l_s_left_m": r["spring_arm_left_m"], "l_s_right_m": r["spring_arm_right_m"]}}


def simulate_log(rig: str = "plant", excitation: str | Sequence[tuple[str, float, dict]] = "linear_chirp", *,
                 fs_hz: float = 1000.0, duration_s: float = 30.0, flows: bool = True, seed: int = 0,
                 mode: str = "heave", noise: bool = True, sensor_errors: bool = True,
                 excitation_params: dict[str, Any] | None = None, name: str | None = None,
                 delays_s: dict[str, float] | None = None, transducer_hz: dict[str, float] | None = None,
                 adc_bits: dict[str, float] | None = None, bulk_modulus_drift: Sequence[tuple[float, float]] | None = None,
                 **overrides: float) -> tuple[Any, dict[str, Any]]:
    """Simulate one log of ``rig``; see the module docstring.  Returns ``(SweepLog, truth)``."""
    from rigid.io import Source, SweepLog, rig_from_dict

    if rig not in ("plant", "1dof", "1dof-damper", "1dof-2mass"):
        raise ValueError(f"rig must be 'plant', '1dof', '1dof-damper' or '1dof-2mass', not {rig!r}")
    if mode not in ("heave", "pitch"):
        raise ValueError(f"mode must be 'heave' or 'pitch', not {mode!r}")
    if bulk_modulus_drift is not None and rig != "plant":
        raise ValueError("bulk_modulus_drift is an option of the plant rig")
    params = {"seed": seed, **(excitation_params or {})}
    dur = _duration(excitation, duration_s)
    rng = np.random.default_rng(10_000 + seed)
    acq = _check_acquisition(delays_s=delays_s, transducer_hz=transducer_hz, adc_bits=adc_bits)
    if rig == "plant":
        r = _check_overrides(PLANT, overrides)
        table, clean = _plant_log(r, excitation, params, fs_hz, dur, flows, mode, rng, noise, sensor_errors, acq,
                                  drift=bulk_modulus_drift)
        if bulk_modulus_drift is None:
            truth = plant_truth(r)
        else:  # the truth of the whole log at its mean bulk modulus; each span's by bulk_modulus_mean
            truth = plant_truth({**r, "bulk_modulus_Pa": bulk_modulus_mean(bulk_modulus_drift, 0.0, dur)})
            truth["bulk_modulus_drift"] = [tuple(map(float, k)) for k in bulk_modulus_drift]
        rig_d = plant_rig_dict(r)
    elif rig in ("1dof-damper", "1dof-2mass"):
        r = _check_overrides(DAMPER if rig == "1dof-damper" else TWO_MASS, overrides)
        make = _damper_log if rig == "1dof-damper" else _two_mass_log
        table, clean = make(r, excitation, params, fs_hz, dur, rng, noise, sensor_errors)
        truth = _variant_truth(rig, r)
        rig_d = {"rig": {"name": f"independent-{rig}", "dof": 1}}
    else:
        r = _check_overrides(ONE_DOF, overrides)
        table, clean, extra = _one_dof_log(r, excitation, params, fs_hz, dur, rng, noise, sensor_errors, acq)
        truth = {**one_dof_truth(r), **extra}
        rig_d = {"rig": {"name": "independent-1dof", "dof": 1}}
    truth.update(rig=rig_d, clean=clean, values=r,
                 settings={"rig": rig, "excitation": excitation, "fs_hz": fs_hz, "duration_s": dur, "flows": flows,
                           "seed": seed, "mode": mode, "noise": noise, "sensor_errors": sensor_errors, **params,
                           **{k: v for k, v in acq.items() if v}})
    src = name or f"independent-{rig}-{mode}-{excitation if isinstance(excitation, str) else 'multi'}-{seed}.csv"
    log = SweepLog(data=table, rig=rig_from_dict(rig_d), source=Source(path=src))
    return log, truth


def write_log(path: str | os.PathLike, rig: str = "plant", excitation: Any = "linear_chirp",
              **kw: Any) -> dict[str, Any]:
    """Simulate and write the log to ``path`` (format by suffix) with its rig file; returns the truth."""
    from rigid.io import save_sweep

    log, truth = simulate_log(rig, excitation, name=os.fspath(path), **kw)
    save_sweep(log, path)
    return truth
