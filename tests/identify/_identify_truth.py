"""Truth of a simulated oscillator in the report's parameter names, and a comparison helper.

Shared by tests/identify/test_identify_*.py and benchmarks/validate_identify.py.
"""

from __future__ import annotations

import numpy as np

from rigid.model import modes as model_modes

__all__ = ["truth_parameters", "truth_modes", "compare", "make_log", "rig_dict", "plant_1dof"]


def truth_parameters(osc) -> dict[str, float]:
    """Contract name -> true value (SI)."""
    if osc.dof == 1:
        c, f, s = osc.cylinder, osc.friction, osc.spring
        return {"mass_kg": osc.mass_kg, "stiffness_heave_N_per_m": s.stiffness_N_per_m,
                "damping_heave_Ns_per_m": s.damping_Ns_per_m + f.viscous_Ns_per_m, "friction_coulomb_N": f.coulomb_N,
                "bulk_modulus_Pa": c.bulk_modulus_Pa, "hydraulic_stiffness_N_per_m": c.hydraulic_stiffness_N_per_m,
                "leakage_internal_m5_per_Ns": c.leakage_internal_m5_per_Ns,
                "leakage_external_m5_per_Ns": c.leakage_external_m5_per_Ns}
    B = osc.B
    C = osc.C + B @ np.diag([osc.friction_left.viscous_Ns_per_m, osc.friction_right.viscous_Ns_per_m]) @ B.T
    K = osc.K
    cl, cr = osc.cylinder_left, osc.cylinder_right
    t = {"mass_kg": osc.mass_kg, "inertia_kgm2": osc.inertia_kgm2,
         "stiffness_heave_N_per_m": K[0, 0], "stiffness_pitch_Nm_per_rad": K[1, 1],
         "stiffness_coupling_N_per_rad": K[0, 1],
         "damping_heave_Ns_per_m": C[0, 0], "damping_pitch_Nms_per_rad": C[1, 1],
         "friction_coulomb_left_N": osc.friction_left.coulomb_N,
         "friction_coulomb_right_N": osc.friction_right.coulomb_N,
         "bulk_modulus_Pa": 0.5 * (cl.bulk_modulus_Pa + cr.bulk_modulus_Pa),
         "bulk_modulus_left_Pa": cl.bulk_modulus_Pa, "bulk_modulus_right_Pa": cr.bulk_modulus_Pa,
         "hydraulic_stiffness_left_N_per_m": cl.hydraulic_stiffness_N_per_m,
         "hydraulic_stiffness_right_N_per_m": cr.hydraulic_stiffness_N_per_m}
    for side, c in (("left", cl), ("right", cr)):
        t[f"leakage_internal_{side}_m5_per_Ns"] = c.leakage_internal_m5_per_Ns
        t[f"leakage_external_{side}_m5_per_Ns"] = c.leakage_external_m5_per_Ns
    return t


def truth_modes(osc) -> dict[str, dict[str, float]]:
    """{"mechanical": {"heave": f, "pitch": f}, "integrated": {...}} [Hz] (mechanical only with a spring)."""
    ms = model_modes(osc)
    out: dict[str, dict[str, float]] = {"mechanical": {}, "integrated": {}}
    for kind in ("mechanical", "integrated"):
        for m in getattr(ms, kind):
            if m.freq_hz > 1e-3:
                out[kind].setdefault(m.dof, float(m.freq_hz))
    return out


def rig_dict(osc, known: dict | None = None) -> dict:
    from rigid.cli import rig_for

    d = rig_for(osc)
    if known:
        d = {**d, "known": dict(known)}
    return d


def make_log(osc, exc, *, mode: str = "heave", rate_hz: float = 1000.0, noise=None, seed: int = 0,
             flows: bool = True, force: bool = False, name: str | None = None, known: dict | None = None,
             drop: tuple[str, ...] = ()):
    from rigid.io import Source, SweepLog, rig_from_dict
    from rigid.model import simulate

    res = simulate(osc, exc, mode=mode, rate_hz=rate_hz, noise=noise, seed=seed, flows=flows, force=force)
    data = res.table.drop(columns=list(drop)) if drop else res.table
    return SweepLog(data=data, rig=rig_from_dict(rig_dict(osc, known)),
                    source=Source(path=name or f"{osc.name}-{mode}-{seed}.csv"))


def compare(idn, osc, *, kinds=("mechanical", "integrated")) -> list[dict]:
    """One row per reported value (parameters and modes): truth, value, std, rel error, z."""
    rows = []
    tp = truth_parameters(osc)
    for name, p in idn.parameters.items():
        if p.value is None or name not in tp:
            continue
        if p.method.startswith("given"):
            continue
        t = tp[name]
        rows.append(dict(name=name, truth=t, value=p.value, std=p.std,
                         rel=(p.value - t) / t if t != 0 else float("nan"),
                         z=(p.value - t) / p.std if p.std else float("inf")))
    tm = truth_modes(osc)
    for kind in kinds:
        for m in idn.modes[kind]:
            if m.freq_hz is None or m.dof not in tm[kind]:
                continue
            t = tm[kind][m.dof]
            rows.append(dict(name=f"{kind}_{m.dof}_hz", truth=t, value=m.freq_hz, std=m.freq_std_hz,
                             rel=(m.freq_hz - t) / t,
                             z=(m.freq_hz - t) / m.freq_std_hz if m.freq_std_hz else float("inf")))
    return rows


def plant_1dof(*, spring: bool = True):
    """A single plant cylinder carrying half the mold (6 t) on leaf springs (2.5 Hz), or without springs."""
    import math
    from dataclasses import replace

    from rigid.model import Friction, Oscillator1DoF, SpringPack, get_preset

    p = get_preset("plant")
    m = 6000.0
    sp = (SpringPack(stiffness_N_per_m=m * (2 * math.pi * 2.5) ** 2, damping_Ns_per_m=2000.0, preload_N=0.8 * m * 9.81)
          if spring else SpringPack())
    return Oscillator1DoF(name="plant-1dof" if spring else "plant-1dof-nospring", mass_kg=m,
                          cylinder=replace(p.cylinder_left, valve_gain=1.0, leakage_internal_m5_per_Ns=3e-11),
                          friction=Friction(coulomb_N=1600.0, viscous_Ns_per_m=3000.0), spring=sp, servo=p.servo)
