"""Calibrate a model on sweep logs, then ask what-if questions before a redesign.

:func:`calibrate` turns an identification into a simulator model (:mod:`rigid.model` parameter
objects) with standard errors and provenance; :func:`whatif` changes parameters of a model and
reports how the natural frequencies and the recommended operating window move (the paper's
redesign guidance, section 5).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import numpy as np

from rigid.exceptions import IdentificationError, ParameterError, RigFileError

__all__ = ["Calibration", "calibrate", "model_from_identification", "WhatIf", "whatif", "window_from_modes",
           "set_parameter"]


@dataclass(frozen=True, slots=True, kw_only=True)
class Calibration:
    """A calibrated model.

    Attributes
    ----------
    model : Oscillator1DoF or Oscillator2DoF
    stderr : dict
        Parameter-file path (``"model.mass_kg"``, ``"spring.left.stiffness_N_per_m"``) -> std.
    provenance : dict
        Logs (path, sha256), date, rigid version, assumptions.
    identification : Identification
    """

    model: Any
    stderr: dict
    provenance: dict
    identification: Any = field(repr=False)

    def write(self, path: str | Path) -> None:
        """Write the parameter file (TOML) with ``[stderr]`` and ``[provenance]`` tables."""
        from rigid.model.paramfile import write_params

        write_params(self.model, path, extra={"stderr": dict(self.stderr), "provenance": dict(self.provenance)},
                     header="calibrated by rigid calibrate: values SI; [stderr] standard errors; [provenance]")


def _split_springs(K: np.ndarray, arms: tuple[float | None, float | None], l_ref: float
                   ) -> tuple[float, float, float, float]:
    """Spring packs (k1 at -a1, k2 at +a2) reproducing a 2x2 stiffness matrix.

    With the rig's arms, k1 + k2 = k_zz holds exactly (the heave mode depends on it most) and
    the coupling and pitch terms are matched in least squares (3 equations, 2 unknowns).
    Without arms, symmetric packs at a = sqrt(k_tt / k_zz) reproduce all three exactly.
    """
    kzz, kzt, ktt = K[0, 0], K[0, 1], K[1, 1]
    a1, a2 = arms
    if a1 is not None and a2 is not None:
        # k2 = kzz - k1; residuals of the coupling (scaled by l_ref) and pitch (by l_ref^2) terms
        A = np.array([(-a1 - a2) / l_ref, (a1**2 - a2**2) / l_ref**2])
        b = np.array([(kzt - a2 * kzz) / l_ref, (ktt - a2**2 * kzz) / l_ref**2])
        k1 = float(np.clip(A @ b / (A @ A), 0.0, kzz))
        return k1, float(kzz - k1), a1, a2
    if kzz <= 0 or ktt <= 0:
        return max(kzz, 0.0) / 2, max(kzz, 0.0) / 2, 1.0, 1.0
    a = math.sqrt(ktt / kzz)           # symmetric arms: k1 + k2 = kzz, a (k2 - k1) = kzt
    d = kzt / a
    return float(max((kzz - d) / 2, 0.0)), float(max((kzz + d) / 2, 0.0)), a, a


def model_from_identification(idn, *, servo=None,  # noqa: ANN001, ANN201
                              spring_arms: tuple[float | None, float | None] = (None, None)):
    """A simulator model from an identification; returns (model, stderr, assumptions).

    ``spring_arms`` (l_s1, l_s2) from the rig file place the spring packs; without them
    symmetric packs reproduce the identified stiffness matrix.
    """
    from rigid.identify.refine import replay_params_from_identification
    from rigid.model.params import Cylinder, Friction, Oscillator1DoF, Oscillator2DoF, Servo, SpringPack

    P = idn.parameters
    geo = idn.geometry
    rp = replay_params_from_identification(idn)  # physical stand-ins where a direction is not excited
    assumptions = ["viscous friction is folded into the spring-pack damping (not separable)",
                   "servo (predictor knowledge, position trim, mean-pressure trim) assumed, not identified",
                   "valve gain 1 (the logged flow is what the valve delivered)"]
    stderr: dict[str, float] = {}

    def v(name: str, fallback: float, path: str) -> float:
        p = P.get(name)
        if p is None or p.value is None:
            assumptions.append(f"{name} not determined by the logs: stand-in value {fallback:.6g}")
            return float(fallback)
        if p.std is not None and path:
            stderr[path] = float(p.std)
        return float(p.value)

    beta = P["bulk_modulus_Pa"].value
    if beta is None:
        raise IdentificationError("the logs do not determine the bulk modulus (no flows and no integrated-mode "
                                  "peak): a model cannot be calibrated; log the entrance flows")
    if idn.dof == 1:
        stderr["cylinder.bulk_modulus_Pa"] = float(P["bulk_modulus_Pa"].std or 0.0)
    g = 9.81
    if servo is None:
        servo = Servo(knows_spring=True, knows_friction=False, knows_leakage=False, p_a_fix_Pa=7e6,
                      pressure_split=0.5, feedback_gain_m2_s=2 * math.pi * 0.5 * geo.area_left_m2,
                      mean_pressure_time_s=1.0)
    if idn.dof == 1:
        m = v("mass_kg", rp.mass_kg, "model.mass_kg")
        cyl = Cylinder(area_m2=geo.area_left_m2, chamber_volume_m3=geo.volume_left_m3, bulk_modulus_Pa=beta,
                       leakage_internal_m5_per_Ns=max(P["leakage_internal_m5_per_Ns"].value or 0.0, 0.0),
                       leakage_external_m5_per_Ns=max(P["leakage_external_m5_per_Ns"].value or 0.0, 0.0))
        k = max(v("stiffness_heave_N_per_m", rp.K[0], "spring.stiffness_N_per_m"), 0.0)
        c = max(v("damping_heave_Ns_per_m", rp.C[0], "spring.damping_Ns_per_m"), 0.0)
        preload = m * g + rp.offset_force_N
        osc = Oscillator1DoF(name="calibrated", mass_kg=m, cylinder=cyl,
                             friction=Friction(coulomb_N=max(rp.coulomb_left_N, 0.0)),
                             spring=SpringPack(stiffness_N_per_m=k, damping_Ns_per_m=c, preload_N=preload),
                             servo=servo, gravity_m_s2=g)
        return osc, stderr, assumptions
    m = v("mass_kg", rp.mass_kg, "model.mass_kg")
    J = v("inertia_kgm2", rp.inertia_kgm2, "model.inertia_kgm2")
    K = np.array([[rp.K[0], rp.K[1]], [rp.K[1], rp.K[2]]])
    C = np.array([[rp.C[0], rp.C[1]], [rp.C[1], rp.C[2]]])
    rig = idn.geometry
    arms = spring_arms
    k1, k2, a1, a2 = _split_springs(K, arms, geo.l_ref_m)
    if arms == (None, None):
        assumptions.append(f"spring arms not in the rig file: symmetric packs at {a1:.3f} m reproduce the "
                           "identified stiffness matrix")
    A = np.array([[1.0, 1.0], [-a1, a2], [a1**2, a2**2]])
    cs, *_ = np.linalg.lstsq(A, np.array([C[0, 0], C[0, 1], C[1, 1]]), rcond=None)
    # preloads from the offsets: F_s1 + F_s2 = m g + offset_force; -a1 F_s1 + a2 F_s2 = offset_moment
    Fs = np.linalg.solve(np.array([[1.0, 1.0], [-a1, a2]]), np.array([m * g + rp.offset_force_N, rp.offset_moment_Nm]))
    betas = {s: (P.get(f"bulk_modulus_{s}_Pa").value if P.get(f"bulk_modulus_{s}_Pa") is not None else beta)
             for s in ("left", "right")}
    cyls = {}
    for s in ("left", "right"):
        cyls[s] = Cylinder(area_m2=rig.area_left_m2 if s == "left" else rig.area_right_m2,
                           chamber_volume_m3=rig.volume_left_m3 if s == "left" else rig.volume_right_m3,
                           bulk_modulus_Pa=float(betas[s]),
                           leakage_internal_m5_per_Ns=max(P[f"leakage_internal_{s}_m5_per_Ns"].value or 0.0, 0.0),
                           leakage_external_m5_per_Ns=max(P[f"leakage_external_{s}_m5_per_Ns"].value or 0.0, 0.0))
        for kind in ("internal", "external"):
            p = P[f"leakage_{kind}_{s}_m5_per_Ns"]
            if p.std is not None:
                stderr[f"cylinder.{s}.leakage_{kind}_m5_per_Ns"] = float(p.std)
        fc = P[f"friction_coulomb_{s}_N"]
        if fc.std is not None:
            stderr[f"friction.{s}.coulomb_N"] = float(fc.std)
        pb = P.get(f"bulk_modulus_{s}_Pa") or P["bulk_modulus_Pa"]
        if pb.std is not None:
            stderr[f"cylinder.{s}.bulk_modulus_Pa"] = float(pb.std)
    osc = Oscillator2DoF(
        name="calibrated", mass_kg=m, inertia_kgm2=J, cylinder_left=cyls["left"], cylinder_right=cyls["right"],
        arm_left_m=geo.arm_left_m, arm_right_m=geo.arm_right_m,
        friction_left=Friction(coulomb_N=max(rp.coulomb_left_N, 0.0)),
        friction_right=Friction(coulomb_N=max(rp.coulomb_right_N, 0.0)),
        spring_left=SpringPack(stiffness_N_per_m=k1, damping_Ns_per_m=max(float(cs[0]), 0.0), arm_m=a1,
                               preload_N=float(Fs[0])),
        spring_right=SpringPack(stiffness_N_per_m=k2, damping_Ns_per_m=max(float(cs[1]), 0.0), arm_m=a2,
                                preload_N=float(Fs[1])),
        servo=servo, gravity_m_s2=g)
    return osc, stderr, assumptions


def calibrate(logs, *, rig=None, identification=None) -> Calibration:  # noqa: ANN001
    """Identify ``logs`` (paths or SweepLogs of one rig) and build the calibrated model.

    ``identification`` (e.g. ``rigid.analyze(...).identification``) skips the identification
    of logs that were analysed already.  The parameter file's ``[stderr]`` table holds the
    standard errors of the values the logs determine directly, by parameter-file path; the
    identified quantities themselves (stiffness matrix terms, modes) are listed with their
    standard errors under ``[provenance.identified]``.
    """
    import rigid
    from rigid.estimate import estimate_states
    from rigid.identify import identify
    from rigid.io import SweepLog, load_sweep
    from rigid.pipeline import ESTIMATE_CHANNELS

    items = list(logs) if isinstance(logs, (list, tuple)) else [logs]
    loaded = [x if isinstance(x, SweepLog) else load_sweep(x, rig=rig) for x in items]
    if identification is None:
        from rigid.pipeline import WHITENESS_TOL

        states = [estimate_states(lg, channels=ESTIMATE_CHANNELS(lg), whiteness_tol=WHITENESS_TOL) for lg in loaded]
        idn = identify(loaded, states=states)
    else:
        idn = identification
    rig0 = loaded[0].rig
    arms = ((float(rig0.l_s_left_m), float(rig0.l_s_right_m))
            if rig0 is not None and rig0.l_s_left_m is not None and rig0.l_s_right_m is not None else (None, None))
    osc, stderr, assumptions = model_from_identification(idn, spring_arms=arms)
    prov = {"logs": [lg.source.path for lg in loaded], "sha256": [lg.source.sha256 for lg in loaded],
            "date": datetime.now(timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"),
            "rigid_version": rigid.__version__, "assumptions": assumptions,
            "modes_identified_hz": [m.freq_hz for k in ("mechanical", "integrated") for m in idn.modes[k]
                                    if m.freq_hz is not None],
            "identified": {k: {"value": p.value, "std": p.std, "unit": p.unit}
                           for k, p in idn.parameters.items() if p.value is not None and p.std is not None}}
    return Calibration(model=osc, stderr=stderr, provenance=prov, identification=idn)


# ------------------------------------------------------------------------------ what-if
def window_from_modes(ms, sweep_hz: tuple[float, float] = (1.0, 7.0), *, margin: float = 0.10
                      ) -> tuple[list[float] | None, str]:
    """Recommended operating window from a model's modes (no log needed).

    Rule (paper section 5): the 1st mechanical mode is the safe region (lowest pressure for a
    given stroke); every other mode (2nd mechanical, integrated) is a hazard with a +-10 %
    keep-out band.  The window is the widest part of the swept range free of keep-out bands,
    preferring the one that contains the 1st mechanical mode.
    """
    lo, hi = sweep_hz
    mech = [m.freq_hz for m in ms.mechanical]
    hazards = sorted(mech[1:] + [m.freq_hz for m in ms.integrated])
    cuts = [(f * (1 - margin), f * (1 + margin)) for f in hazards if f * (1 - margin) < hi and f * (1 + margin) > lo]
    free = []
    start = lo
    for a, b in cuts:
        if a > start:
            free.append((start, min(a, hi)))
        start = max(start, b)
    if start < hi:
        free.append((start, hi))
    if not free:
        return None, "every part of the swept range is within 10 % of a mode"
    if mech:
        f1 = mech[0]
        inside = [w for w in free if w[0] <= f1 <= w[1]]
        if inside:
            w = inside[0]
            return [round(w[0], 3), round(w[1], 3)], (f"contains the 1st mechanical mode {f1:.3f} Hz (the safe "
                                                        "region) and keeps 10 % away from the other modes")
    w = max(free, key=lambda x: x[1] - x[0])
    return [round(w[0], 3), round(w[1], 3)], "the widest part of the sweep 10 % away from every mode"


def set_parameter(osc, name: str, value: float):  # noqa: ANN001, ANN201
    """A copy of ``osc`` with one parameter-file value changed.

    ``name`` is a dotted path of the parameter file: ``model.arm_left_m``,
    ``spring.left.stiffness_N_per_m``, ``cylinder.right.chamber_volume_m3``; for a 2-DoF
    model ``cylinder.bulk_modulus_Pa`` (no side) changes both sides, likewise for springs.
    """
    from rigid.model.paramfile import params_from_dict, params_to_dict

    d = params_to_dict(osc)
    parts = name.split(".")
    targets = [parts]
    if osc.dof == 2 and parts[0] in ("cylinder", "spring", "friction") and len(parts) == 2:
        targets = [[parts[0], "left", parts[1]], [parts[0], "right", parts[1]]]
    for path in targets:
        node = d
        for p in path[:-1]:
            if not isinstance(node, dict) or p not in node:
                raise ParameterError(name, value, "a parameter-file path such as spring.left.stiffness_N_per_m",
                                     "whatif")
            node = node[p]
        if path[-1] not in node:
            raise ParameterError(name, value, f"one of {', '.join(sorted(node))} under {'.'.join(path[:-1])}",
                                 "whatif")
        node[path[-1]] = value
    try:
        return params_from_dict(d, path=f"--set {name}")
    except RigFileError as e:
        raise ParameterError(name, value, str(e.problem), "whatif") from None


@dataclass(frozen=True, slots=True, kw_only=True)
class WhatIf:
    """Modes and operating window before and after a change."""

    changes: dict
    before: Any
    after: Any
    window_before: list | None
    window_after: list | None
    reason_after: str
    model_after: Any = field(repr=False)

    def to_json(self) -> dict:
        return {"changes": self.changes, "before": self.before.to_json()["modes"],
                "after": self.after.to_json()["modes"], "operating_window_before_hz": self.window_before,
                "operating_window_after_hz": self.window_after, "operating_window_reason": self.reason_after}

    def summary(self) -> str:
        lines = ["what if " + ", ".join(f"{k} = {v:g}" for k, v in self.changes.items())]
        for kind in ("mechanical", "integrated"):
            b, a = getattr(self.before, kind), getattr(self.after, kind)
            for i in range(max(len(a), len(b))):
                fb = f"{b[i].freq_hz:8.3f}" if i < len(b) else "     -  "
                fa = f"{a[i].freq_hz:8.3f}" if i < len(a) else "     -  "
                dof = (a[i] if i < len(a) else b[i]).dof
                lines.append(f"  {kind:>10} {i + 1} ({dof}): {fb} -> {fa} Hz")
        lines.append(f"  operating window: {self.window_before} -> {self.window_after} Hz ({self.reason_after})")
        return "\n".join(lines)


def whatif(osc, changes: dict[str, float], *, sweep_hz: tuple[float, float] = (1.0, 7.0)) -> WhatIf:  # noqa: ANN001
    """Modes and operating window of ``osc`` before and after ``changes`` (see :func:`set_parameter`)."""
    from rigid.model import modes

    after = osc
    for k, v in changes.items():
        after = set_parameter(after, k, v)
    mb, ma = modes(osc), modes(after)
    wb, _ = window_from_modes(mb, sweep_hz)
    wa, why = window_from_modes(ma, sweep_hz)
    return WhatIf(changes=dict(changes), before=mb, after=ma, window_before=wb, window_after=wa, reason_after=why,
                  model_after=after)
