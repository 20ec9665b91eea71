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
from typing import TYPE_CHECKING, Any

import numpy as np

from rigid.exceptions import DataQualityError, IdentificationError, ParameterError, RigFileError
from rigid.parameters import current_name

if TYPE_CHECKING:  # pragma: no cover
    from rigid.diagnose.window import ModeWindow, WindowMode

__all__ = ["Calibration", "calibrate", "model_from_identification", "identified_values", "WhatIf", "whatif", "window_from_modes", "window_of_modes",
           "set_parameter", "mode_provenance", "IDENTIFIED", "KNOWN", "STAND_IN"]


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
    warnings : tuple of str
        The analysis's report warnings (e.g. logs that disagree), for the caller to show.
    """

    model: Any
    stderr: dict
    provenance: dict
    identification: Any = field(repr=False)
    warnings: tuple = ()

    def write(self, path: str | Path) -> None:
        """Write the parameter file (TOML) with ``[stderr]`` and ``[provenance]`` tables
        (``[provenance.source]``: identified / known / stand-in per value, ``[provenance.reason]``)."""
        from rigid.model.paramfile import write_params

        write_params(self.model, path, extra={"stderr": dict(self.stderr), "provenance": dict(self.provenance)},
                     header="calibrated by rigid calibrate: values SI; [stderr] standard errors; [provenance]")


#: provenance of a parameter-file value
IDENTIFIED, KNOWN, STAND_IN = "identified", "known", "stand-in"


def _rows(a1: float, a2: float) -> np.ndarray:
    """(z z, z theta, theta theta) entries of a pair of elements at -a1 and +a2 (per unit value)."""
    return np.array([[1.0, 1.0], [-a1, a2], [a1**2, a2**2]])


def _nnls_rows(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Non-negative least squares with each equation scaled by its own size."""
    from scipy.optimize import nnls

    w = 1.0 / np.maximum(np.abs(b), 1e-12 * max(float(np.abs(b).max()), 1.0))
    return nnls(A * w[:, None], b * w)[0]


def _split_springs(K3: np.ndarray, ok: tuple[bool, bool, bool], arms: tuple[float | None, float | None]
                   ) -> tuple[float, float, float, float, list[str]]:
    """Spring packs (k1 at -a1, k2 at +a2) reproducing the identified stiffness entries.

    ``K3`` = (k_zz, k_zt, k_tt), ``ok`` which of them the logs determine (the others are
    stand-ins).  With the rig's arms, k1 and k2 follow from k_zz and k_zt exactly; when k_tt is
    identified too, both arms are scaled by one factor so that it is reproduced as well (a
    model that reproduces the identified modes).  Without arms, symmetric packs at
    a = sqrt(k_tt / k_zz) reproduce all three.
    """
    from scipy.optimize import brentq

    kzz, kzt, ktt = (float(x) for x in K3)
    notes: list[str] = []
    l1, l2 = arms
    if l1 is None or l2 is None:
        if kzz <= 0 or ktt <= 0:
            return max(kzz, 0.0) / 2, max(kzz, 0.0) / 2, 1.0, 1.0, ["no positive stiffness: packs at 1 m"]
        a = math.sqrt(ktt / kzz)            # symmetric arms: k1 + k2 = kzz, a (k2 - k1) = kzt
        d = kzt / a
        notes.append(f"spring arms not in the rig file: symmetric packs at {a:.4g} m reproduce the stiffness matrix"
                     + ("" if ok[2] else " (its pitch entry is a stand-in)"))
        return float(max((kzz - d) / 2, 0.0)), float(max((kzz + d) / 2, 0.0)), a, a, notes
    used = [i for i in range(3) if ok[i]]

    def two(s: float, rows: list[int]) -> np.ndarray:
        return np.linalg.solve(_rows(s * l1, s * l2)[rows], K3[rows])

    if len(used) == 3:
        try:
            s = brentq(lambda s: float(_rows(s * l1, s * l2)[2] @ two(s, [0, 1])) - ktt, 0.5, 2.0, xtol=1e-14)
            k = two(s, [0, 1])
            if k.min() >= 0:
                if abs(s - 1) > 1e-9:
                    notes.append(f"spring arms {l1:g} / {l2:g} m from the rig file scaled by {s:.6f} to "
                                 f"{s * l1:.6g} / {s * l2:.6g} m so that the model reproduces the identified pitch "
                                 "stiffness (and so the pitch mode)")
                return float(k[0]), float(k[1]), s * l1, s * l2, notes
        except (ValueError, np.linalg.LinAlgError):
            pass
        used = [0, 1]
    if len(used) == 2:
        k = two(1.0, used)
        if k.min() >= 0:
            return float(k[0]), float(k[1]), l1, l2, notes
    if used == [0]:
        return kzz * l2 / (l1 + l2), kzz * l1 / (l1 + l2), l1, l2, notes  # no coupling (stand-in)
    k = _nnls_rows(_rows(l1, l2)[used or [0, 1, 2]], K3[used or [0, 1, 2]])
    notes.append("the identified stiffness matrix cannot be reproduced by two packs of non-negative stiffness at "
                 "the rig's spring arms: closest fit used; check l_s_left_m / l_s_right_m")
    return float(k[0]), float(k[1]), l1, l2, notes


def _split_damping(C3: np.ndarray, ok: tuple[bool, bool, bool], arms: tuple[float, float],
                   cyl_arms: tuple[float, float], k: tuple[float, float]
                   ) -> tuple[tuple[float, float], tuple[float, float], list[str]]:
    """Spring-pack damping (c1, c2) and viscous friction (v1, v2) reproducing the identified
    damping entries (c_zz, c_zt, c_tt) that the logs determine.

    Both are velocity-proportional and act at different arms (packs at the spring arms,
    friction at the cylinders); only their sum is identified, so the split is a choice: packs
    first, a common viscous friction where the three entries need it.  Entries that are
    stand-ins are not imposed (a heave sweep alone fixes c_zz: the packs share it in
    proportion to their stiffness).
    """
    S, V = _rows(*arms), _rows(*cyl_arms)
    used = [i for i in range(3) if ok[i]]
    zero = (0.0, 0.0)
    if len(used) == 3:
        x = np.linalg.solve(np.column_stack([S, V.sum(axis=1)]), C3)
        if x.min() >= 0:
            return (float(x[0]), float(x[1])), (float(x[2]), float(x[2])), []
    elif len(used) == 2:
        x = np.linalg.solve(S[used], C3[used])
        if x.min() >= 0:
            return (float(x[0]), float(x[1])), zero, []
    elif used == [0] and C3[0] >= 0:
        ks = k[0] + k[1]
        w = (k[0] / ks, k[1] / ks) if ks > 0 else (0.5, 0.5)
        return (float(C3[0] * w[0]), float(C3[0] * w[1])), zero, []
    if not used:
        return zero, zero, ["no damping determined: packs without damping"]
    x = _nnls_rows(np.column_stack([S, V])[used], C3[used])
    return (float(x[0]), float(x[1])), (float(x[2]), float(x[3])), [
        "the identified damping matrix cannot be reproduced with non-negative spring and viscous damping: closest fit"]


def _value_sources(idn: Any, stand_ins: dict[str, tuple[str, str]]) -> dict[str, tuple[str, str]]:
    """Parameter-file path -> (identified | known | stand-in, how)."""
    mech, P = idn.mechanics, idn.parameters
    out: dict[str, tuple[str, str]] = {}

    def col(path: str, c: str, what: str) -> None:
        if c in mech.known:
            out[path] = (KNOWN, "given in the rig file [known]")
        elif c in mech.undetermined:
            out[path] = (STAND_IN, f"{what}: {mech.undetermined[c]}")
        else:
            out[path] = (IDENTIFIED, f"{what}: equation-of-motion least squares")

    sides = ("left", "right") if idn.dof == 2 else ("",)
    col("model.mass_kg", "m", "mass")
    if idn.dof == 2:
        col("model.inertia_kgm2", "J", "pitch inertia")
        for s in sides:
            out[f"model.arm_{s}_m"] = (KNOWN, "rig file [geometry]")
    for s in sides:
        cyl = f"cylinder.{s}" if s else "cylinder"
        out[f"{cyl}.piston_area_m2"] = (KNOWN, "rig file [cylinder]")
        out[f"{cyl}.chamber_volume_m3"] = (KNOWN, "rig file [cylinder]")
        if not idn.geometry.chambers(s or "left").symmetric:
            out[f"{cyl}.piston_area_b_m2"] = (KNOWN, "rig file [cylinder], chamber B of a single-rod cylinder")
            out[f"{cyl}.chamber_volume_b_m3"] = (KNOWN, "rig file [cylinder], chamber B of a single-rod cylinder")
        b = P["bulk_modulus_Pa"]
        out[f"{cyl}.bulk_modulus_Pa"] = (IDENTIFIED, b.method or "identified")
        for kind in ("internal", "external"):
            p = P[f"leakage_{kind}{'_' + s if s else ''}_m5_per_Ns"]
            out[f"{cyl}.leakage_{kind}_m5_per_Ns"] = ((IDENTIFIED, p.method) if p.value is not None
                                                      else (STAND_IN, f"0 assumed: {p.reason}"))
        out[f"{cyl}.valve_gain"] = (STAND_IN, "1 assumed: the logged flow is what the valve delivered")
        fr = f"friction.{s}" if s else "friction"
        col(f"{fr}.coulomb_N", {"left": "FcL", "right": "FcR", "": "Fc"}[s], "Coulomb friction")
        out[f"{fr}.viscous_Ns_per_m"] = (STAND_IN, "viscous friction and spring damping are identified as one sum: "
                                         "the split between them is a choice")
    out.update(stand_ins)
    out["servo"] = (STAND_IN, "the servo (predictor knowledge, position and mean-pressure trims) is assumed, "
                    "not identified; it does not enter the modes")
    return out


def _spring_sources(idn, ok_k: tuple[bool, bool, bool], ok_c: tuple[bool, bool, bool],
                    arm_note: str | None) -> dict[str, tuple[str, str]]:
    mech = idn.mechanics
    why = next((mech.undetermined[c] for c in ("kzz", "kzt", "ktt") if c in mech.undetermined), "")
    why_c = next((mech.undetermined[c] for c in ("czz", "czt", "ctt") if c in mech.undetermined), "")
    out: dict[str, tuple[str, str]] = {}
    for s in ("left", "right"):
        out[f"spring.{s}.stiffness_N_per_m"] = ((IDENTIFIED, "from k_zz, k_zt (and k_tt) of the equation of motion")
                                                if all(ok_k[:2]) else (STAND_IN, f"split rests on a stand-in: {why}"))
        out[f"spring.{s}.damping_Ns_per_m"] = ((IDENTIFIED, "from the identified damping matrix")
                                               if all(ok_c) else (STAND_IN, "only the heave damping is identified "
                                                                  f"({why_c}); the split between packs is a choice"))
        out[f"spring.{s}.arm_m"] = ((KNOWN, "rig file [geometry]") if arm_note is None
                                    else (STAND_IN if "not in the rig file" in arm_note else KNOWN, arm_note))
        out[f"spring.{s}.preload_N"] = (IDENTIFIED, "from the static offsets of the equation of motion")
    return out


def identified_values(idn: Any) -> dict[str, tuple[float, float | None]]:
    """Parameter-file path -> (value, std) of the identified parameters the model has exactly.

    Read through the parameter registry (:data:`rigid.parameters.PARAMETERS`,
    ``ParameterSpec.paramfile_key``): a parameter without a key for the rig's degrees of freedom
    (the 2-DoF heave stiffness, a matrix entry the spring packs share) or without a value is left
    out.  The 2-DoF key ``cylinder.bulk_modulus_Pa`` (both sides) is kept: the sides fall back on it.
    """
    from rigid.parameters import PARAMETERS, report_name

    out: dict[str, tuple[float, float | None]] = {}
    for spec in PARAMETERS.values():
        key = spec.paramfile_key.get(idn.dof)
        p = idn.parameters.get(report_name(spec, idn.dof)) if key is not None else None
        if key is None or p is None or p.value is None or not math.isfinite(float(p.value)):
            continue
        out[key] = (float(p.value), None if p.std is None else float(p.std))
    return out


def _stand_in_notes(idn: Any) -> list[str]:
    mech = idn.mechanics
    notes = ["viscous friction is folded into the spring-pack damping (not separable)",
             "servo (predictor knowledge, position trim, mean-pressure trim) assumed, not identified",
             "valve gain 1 (the logged flow is what the valve delivered)"]
    for c, what in (("m", "mass"), ("J", "pitch inertia"), ("ktt", "pitch stiffness"), ("kzz", "heave stiffness")):
        if c in mech.undetermined and (idn.dof == 2 or c in ("m", "kzz")):
            notes.append(f"{what} not determined by the logs: a stand-in value is used "
                         "(modes that rest on it are marked by rigid whatif)")
    return notes


def equivalent_cylinder(ch: Any) -> tuple[float | None, float | None]:
    """The symmetric cylinder (A, V0) of a single-rod one (:class:`rigid.identify._prep.Chambers`)
    with the same mean piston area and the same oil-column stiffness at mid-stroke:
    ``A = (A_a + A_b) / 2``, ``V0 = 2 A^2 / (A_a^2 / V_a + A_b^2 / V_b)``; a symmetric cylinder's own
    (A, V0).  rigid's model holds single-rod cylinders as they are (:class:`rigid.model.Cylinder`
    ``piston_area_b_m2``, ``chamber_volume_b_m3``); this symmetric equivalent (the same modes, not
    the single chamber pressures) is what a study without chamber B's values can compare with."""
    if ch.symmetric or ch.areas is None:
        return ch.area_a_m2, ch.volume_a_m3
    (aa, ab), vols = ch.areas, ch.volumes
    area = 0.5 * (aa + ab)
    if vols is None:
        return area, None
    return area, 2.0 * area**2 / (aa**2 / vols[0] + ab**2 / vols[1])


def _cylinder(reg: dict[str, tuple[float, float | None]], side: str, ch: Any) -> Any:
    """The cylinder of one side (``side`` "" for a 1-DoF rig) from the registry's values and the
    rig file's chambers (a single-rod cylinder keeps its chambers: chamber B's area and volume)."""
    from rigid.model.params import Cylinder

    area, volume = ch.area_a_m2, ch.volume_a_m3
    chamber_b: dict[str, float] = {}
    if not ch.symmetric:
        if ch.areas is None or ch.volumes is None:  # a chamber unknown: the symmetric stand-in is no better
            area, volume = equivalent_cylinder(ch)
        else:
            chamber_b = {"piston_area_b_m2": ch.areas[1], "chamber_volume_b_m3": ch.volumes[1]}
    pre = f"cylinder.{side}." if side else "cylinder."
    if area is None:
        raise IdentificationError(f"the rig file gives no piston area{' ' + side if side else ''}: a model "
                                  "cannot be calibrated; add piston_area_m2 under [cylinder]")
    if volume is None:
        raise IdentificationError(f"the rig file gives no chamber volume{' ' + side if side else ''}: a model "
                                  "cannot be calibrated; add chamber_volume_m3 under [cylinder]")
    beta = reg.get(pre + "bulk_modulus_Pa") or reg["cylinder.bulk_modulus_Pa"]
    leak = {k: max(reg.get(pre + k, (0.0, None))[0], 0.0)
            for k in ("leakage_internal_m5_per_Ns", "leakage_external_m5_per_Ns")}
    return Cylinder(piston_area_m2=area, chamber_volume_m3=volume, bulk_modulus_Pa=beta[0], **leak, **chamber_b)


def _stderr(reg: dict[str, tuple[float, float | None]], dof: int) -> dict[str, float]:
    """``[stderr]`` of the parameter file: the registry's stds under paths the model has."""
    out = {k: s for k, (_, s) in reg.items() if s is not None}
    if dof == 2 and "cylinder.bulk_modulus_Pa" in out:
        common = out.pop("cylinder.bulk_modulus_Pa")
        for side in ("left", "right"):
            if f"cylinder.{side}.bulk_modulus_Pa" not in reg:
                out[f"cylinder.{side}.bulk_modulus_Pa"] = common
    return out


def model_from_identification(idn: Any, *, servo: Any = None,
                              spring_arms: tuple[float | None, float | None] = (None, None)
                              ) -> tuple[Any, dict[str, float], list[str], dict[str, tuple[str, str]]]:
    """A simulator model from an identification; returns (model, stderr, assumptions, sources).

    The identified values come through the parameter registry (:func:`identified_values`); the
    replay model of the identification (:func:`rigid.identify.refine.replay_params_from_identification`)
    supplies the stiffness and damping matrices with their stand-ins and the offsets.
    ``spring_arms`` (l_s1, l_s2) from the rig file place the spring packs; without them
    symmetric packs reproduce the identified stiffness matrix.  ``sources`` maps each
    parameter-file path to (``identified`` | ``known`` | ``stand-in``, how).
    """
    from rigid.identify.refine import replay_params_from_identification
    from rigid.model.params import Friction, Oscillator1DoF, Servo, SpringPack

    reg = identified_values(idn)
    if "cylinder.bulk_modulus_Pa" not in reg:
        raise IdentificationError("the logs do not determine the bulk modulus (no flows and no integrated-mode "
                                  "peak): a model cannot be calibrated; log the entrance flows")
    geo, mech = idn.geometry, idn.mechanics
    rp = replay_params_from_identification(idn)  # physical stand-ins where a direction is not excited
    assumptions = _stand_in_notes(idn)
    stderr = _stderr(reg, idn.dof)
    if servo is None:
        servo = Servo(knows_spring=True, knows_friction=False, knows_leakage=False, p_a_fix_Pa=7e6,
                      pressure_split=0.5,
                      feedback_gain_m2_s=2 * math.pi * 0.5 * float(equivalent_cylinder(geo.chambers("left"))[0] or 1.0),
                      mean_pressure_time_s=1.0)
    m = reg.get("model.mass_kg", (rp.mass_kg, None))[0]
    if idn.dof == 2:
        return _model_2dof(idn, rp, reg, m, servo, spring_arms, stderr, assumptions)
    k = max(reg.get("spring.stiffness_N_per_m", (rp.K[0], None))[0], 0.0)
    c = max(reg.get("spring.damping_Ns_per_m", (rp.C[0], None))[0], 0.0)
    fc = max(reg.get("friction.coulomb_N", (rp.coulomb_left_N, None))[0], 0.0)
    osc = Oscillator1DoF(name="calibrated", mass_kg=m,
                         cylinder=_cylinder(reg, "", geo.chambers("left")),
                         friction=Friction(coulomb_N=fc),
                         spring=SpringPack(stiffness_N_per_m=k, damping_Ns_per_m=c,
                                           preload_N=m * _G + rp.offset_force_N),
                         servo=servo, gravity_m_s2=_G)
    src = _value_sources(idn, {})
    for key, col in (("stiffness_N_per_m", "k"), ("damping_Ns_per_m", "c")):
        src[f"spring.{key}"] = ((KNOWN, "rig file [known]") if col in mech.known else
                                (IDENTIFIED, "equation-of-motion least squares") if col not in mech.undetermined
                                else (STAND_IN, mech.undetermined[col]))
    src["spring.preload_N"] = (IDENTIFIED, "from the static offset of the equation of motion")
    return osc, stderr, assumptions, src


#: gravity of the calibrated models [m/s^2]
_G = 9.81


def _model_2dof(idn: Any, rp: Any, reg: dict[str, tuple[float, float | None]], m: float,
                servo: Any, spring_arms: tuple[float | None, float | None], stderr: dict[str, float],
                assumptions: list[str]) -> tuple[Any, dict[str, float], list[str], dict[str, tuple[str, str]]]:
    from rigid.model.params import Friction, Oscillator2DoF, SpringPack

    geo, mech = idn.geometry, idn.mechanics
    J = reg.get("model.inertia_kgm2", (rp.inertia_kgm2, None))[0]
    ok_k = (bool("kzz" not in mech.undetermined), bool("kzt" not in mech.undetermined),
            bool("ktt" not in mech.undetermined))
    ok_c = (bool("czz" not in mech.undetermined), bool("czt" not in mech.undetermined),
            bool("ctt" not in mech.undetermined))
    k1, k2, a1, a2, notes = _split_springs(np.array(rp.K, dtype=float), ok_k, spring_arms)
    (c1, c2), (v1, v2), cnotes = _split_damping(np.array(rp.C, dtype=float), ok_c, (a1, a2),
                                                (geo.arm_left_m, geo.arm_right_m), (k1, k2))
    assumptions += notes + cnotes
    if v1 or v2:
        at = next(i for i, a in enumerate(assumptions) if a.startswith("viscous friction is folded"))
        assumptions[at] = ("viscous friction and spring damping are one identified sum: a common viscous friction "
                           f"of {v1:.4g} N s/m per cylinder completes the spring damping so that the damping matrix "
                           "is reproduced")
    # preloads from the offsets: F_s1 + F_s2 = m g + offset_force; -a1 F_s1 + a2 F_s2 = offset_moment
    Fs = np.linalg.solve(np.array([[1.0, 1.0], [-a1, a2]]),
                         np.array([m * _G + rp.offset_force_N, rp.offset_moment_Nm]))
    fc = {s: max(reg.get(f"friction.{s}.coulomb_N", (getattr(rp, f"coulomb_{s}_N"), None))[0], 0.0)
          for s in ("left", "right")}
    osc = Oscillator2DoF(
        name="calibrated", mass_kg=m, inertia_kgm2=J,
        cylinder_left=_cylinder(reg, "left", geo.chambers("left")),
        cylinder_right=_cylinder(reg, "right", geo.chambers("right")),
        arm_left_m=geo.arm_left_m, arm_right_m=geo.arm_right_m,
        friction_left=Friction(coulomb_N=fc["left"], viscous_Ns_per_m=v1),
        friction_right=Friction(coulomb_N=fc["right"], viscous_Ns_per_m=v2),
        spring_left=SpringPack(stiffness_N_per_m=k1, damping_Ns_per_m=c1, arm_m=a1, preload_N=float(Fs[0])),
        spring_right=SpringPack(stiffness_N_per_m=k2, damping_Ns_per_m=c2, arm_m=a2, preload_N=float(Fs[1])),
        servo=servo, gravity_m_s2=_G)
    arm_note = next((n for n in notes if "arms" in n), None)
    src = _value_sources(idn, _spring_sources(idn, ok_k, ok_c, arm_note))
    return osc, stderr, assumptions, src


def calibrate(logs, *, rig=None, identification=None, analysis=None) -> Calibration:
    """Analyse ``logs`` (paths or SweepLogs of one rig) as ``rigid analyze`` does and build the
    calibrated model.

    The identification is :func:`rigid.pipeline.analyze`'s (same stages, same checks of a joint
    run), so the calibrated model reproduces the analysis's modes; logs with a data problem (the
    analysis withholds its values: implausible units or physics, or the logs of a joint run
    disagree beyond their errors) raise :class:`~rigid.exceptions.DataQualityError` and give no
    model.  ``analysis`` (a
    :class:`~rigid.pipeline.Analysis`) or ``identification`` skips the analysis of logs that
    were analysed already.  The parameter file's ``[stderr]`` table holds the standard errors of
    the values the logs determine directly, by parameter-file path; ``[provenance.source]``
    says of every value whether it is identified, known (rig file) or a stand-in, and
    ``[provenance.reason]`` why.
    """
    import rigid
    from rigid.io import SweepLog, load_sweep

    items = list(logs) if isinstance(logs, (list, tuple)) else [logs]
    if analysis is None and identification is None:
        from rigid.pipeline import analyze

        analysis = analyze(items, rig=rig, output_error=False)
    if analysis is not None and (analysis.identification is None or analysis.report.get("status") == "data_problem"):
        # nothing identified, or values withheld (implausible physics; logs of a joint run that
        # disagree beyond their errors, whose blended values would describe neither rig state)
        dps = analysis.report.get("data_problems") or [{}]
        dp = dps[0]
        raise DataQualityError(str(dp.get("log", "the logs")), "data problem: " + "; ".join(
                               dict.fromkeys(str(p.get("message", "see the report")) for p in dps)),
                               str(dp.get("fix", "")) + "; a model is calibrated only from logs rigid analyze accepts",
                               channel=dp.get("channel"))
    if analysis is not None:
        loaded, idn = list(analysis.logs), analysis.identification
    else:
        loaded = [x if isinstance(x, SweepLog) else load_sweep(x, rig=rig) for x in items]
        idn = identification
    rig0 = loaded[0].rig
    arms = ((float(rig0.l_s_left_m), float(rig0.l_s_right_m))
            if rig0 is not None and rig0.l_s_left_m is not None and rig0.l_s_right_m is not None else (None, None))
    osc, stderr, assumptions, sources = model_from_identification(idn, spring_arms=arms)
    prov = {"logs": [lg.source.path for lg in loaded], "sha256": [lg.source.sha256 for lg in loaded],
            "date": datetime.now(timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"),
            "rigid_version": rigid.__version__, "assumptions": assumptions,
            "modes_identified_hz": [m.freq_hz for k in ("mechanical", "integrated") for m in idn.modes[k]
                                    if m.freq_hz is not None],
            "modes_identified": _identified_modes(idn),
            "source": {k: s for k, (s, _) in sources.items()},
            "reason": {k: r for k, (_, r) in sources.items() if r},
            "identified": {k: {"value": p.value, "std": p.std, "unit": p.unit}
                           for k, p in idn.parameters.items() if p.value is not None and p.std is not None}}
    warns = tuple(analysis.report.get("warnings") or ()) if analysis is not None else ()
    return Calibration(model=osc, stderr=stderr, provenance=prov, identification=idn, warnings=warns)


def _identified_modes(idn) -> dict:
    """The analysis's modes as ``{"mechanical_1": {freq_hz, std_hz, damping_ratio, dof}, ...}``."""
    out = {}
    for kind in ("mechanical", "integrated"):
        for i, m in enumerate(idn.modes[kind], 1):
            if m.freq_hz is None:
                continue
            d = {"freq_hz": float(m.freq_hz), "std_hz": float(m.freq_std_hz or 0.0), "dof": m.dof}
            if m.damping_ratio is not None:
                d["damping_ratio"] = float(m.damping_ratio)
            out[f"{kind}_{i}"] = d
    return out


# ------------------------------------------------------------------------------ what-if
def window_modes(ms: Any, stand_in: dict[str, str] | None = None, *, measured_only: bool = False
                 ) -> list[WindowMode]:
    """A model's modes for the operating-window rule (:class:`rigid.diagnose.window.WindowMode`),
    named as ``rigid analyze`` names them (``"2nd mechanical"``); ``stand_in``: what each mode
    rests on (``{"mechanical_2": "model.inertia_kgm2 (...)"}``, :func:`mode_provenance`);
    ``measured_only``: a mode resting on a stand-in is taken as not determined, as the analysis
    of the logs that calibrated the model saw it."""
    from rigid.diagnose.diagnosis import ordinal
    from rigid.diagnose.window import WindowMode

    marks = stand_in or {}
    out = []
    for kind in ("mechanical", "integrated"):
        for i, m in enumerate(getattr(ms, kind), 1):  # the order mode_provenance marks
            mark = marks.get(f"{kind}_{i}", "")
            out.append(WindowMode(name=f"{ordinal(i)} {kind}", dof=str(m.dof or ""),
                                  freq_hz=None if (mark and measured_only) else float(m.freq_hz), stand_in=mark))
    return out


def window_of_modes(ms: Any, sweep_hz: tuple[float, float] = (1.0, 7.0), *, margin: float = 0.10,
                    stand_in: dict[str, str] | None = None, measured_only: bool = False) -> ModeWindow:
    """The operating window of a model's modes over ``sweep_hz`` by the rule ``rigid analyze``
    applies to its bands (:func:`rigid.diagnose.window.mode_window`): the edges resting on
    stand-in modes known (``stand_in``, see :func:`window_modes`)."""
    from rigid.diagnose.window import mode_window

    return mode_window(window_modes(ms, stand_in, measured_only=measured_only), sweep_hz, margin=margin)


def window_from_modes(ms: Any, sweep_hz: tuple[float, float] = (1.0, 7.0), *, margin: float = 0.10
                      ) -> tuple[list[float] | None, str]:
    """Recommended operating window ``[lo, hi]`` [Hz] (3 decimals) from a model's modes (no log
    needed) and the reason: :func:`window_of_modes`.

    Rule (paper section 5, :mod:`rigid.diagnose.window`, the one ``rigid analyze`` applies): the
    1st mechanical mode is the safe region (lowest pressure for a given stroke); every other mode
    (2nd mechanical, integrated) is a hazard with a +-10 % keep-out band.  The window is the part
    of the swept range free of keep-out bands that contains the 1st mechanical mode, else the
    widest such part.
    """
    w = window_of_modes(ms, sweep_hz, margin=margin)
    return _rounded(w.window), w.reason


def set_parameter(osc, name: str, value: float):  # noqa: ANN201 - returns a copy of ``osc``, whose type calibrate leaves open
    """A copy of ``osc`` with one parameter-file value changed.

    ``name`` is a dotted path of the parameter file: ``model.arm_left_m``,
    ``spring.left.stiffness_N_per_m``, ``cylinder.right.chamber_volume_m3``; for a 2-DoF
    model ``cylinder.bulk_modulus_Pa`` (no side) changes both sides, likewise for springs.
    An older name (``cylinder.area_m2``, :data:`rigid.parameters.OLDER_NAMES`) is read as the current one.
    """
    from rigid.model.paramfile import params_from_dict, params_to_dict

    name = current_name(name)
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


def _numeric_paths(d: dict, prefix: str = "") -> dict[str, float]:
    out: dict[str, float] = {}
    for k, v in d.items():
        path = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(_numeric_paths(v, path + "."))
        elif isinstance(v, float) or (isinstance(v, int) and not isinstance(v, bool)):
            out[path] = float(v)
    return out


def mode_provenance(osc, source: dict, reason: dict | None = None, *, threshold: float = 0.02
                    ) -> dict[str, str]:
    """The modes of ``osc`` that rest on stand-in values: ``{"mechanical_2": "model.inertia_kgm2 (why)"}``.

    A mode rests on a value when a 1 % change of the value moves its frequency by more than
    ``threshold`` % (a relative sensitivity above 0.02: the pitch mode on the pitch inertia,
    not the heave mode on it).  ``source`` maps parameter-file paths to ``identified`` /
    ``known`` / ``stand-in`` (``[provenance.source]`` of a calibrated model).
    """
    from rigid.model import modes
    from rigid.model.paramfile import params_to_dict

    reason = reason or {}
    values = _numeric_paths(params_to_dict(osc))
    stand = [p for p, v in values.items() if source.get(p) == STAND_IN and v != 0.0]
    if not stand:
        return {}
    base = modes(osc)
    out: dict[str, list[str]] = {}
    for path in stand:
        try:
            ms = modes(set_parameter(osc, path, values[path] * 1.01))
        except (ParameterError, RigFileError, ValueError):
            continue
        for kind in ("mechanical", "integrated"):
            for i, (b, a) in enumerate(zip(getattr(base, kind), getattr(ms, kind)), 1):
                if abs(math.log(a.freq_hz / b.freq_hz)) / math.log(1.01) > threshold:
                    why = reason.get(path, "")
                    out.setdefault(f"{kind}_{i}", []).append(path + (f" ({why})" if why else ""))
    return {k: "; ".join(v) for k, v in out.items()}


@dataclass(frozen=True, slots=True, kw_only=True)
class WhatIf:
    """Modes and operating window before and after a change.

    ``stand_in_before`` / ``stand_in_after`` name, per mode (``"mechanical_2"``), the stand-in
    values it rests on (empty for a model without provenance, e.g. a preset or a truth file).
    """

    changes: dict
    before: Any
    after: Any
    window_before: list | None
    window_after: list | None
    reason_after: str
    model_after: Any = field(repr=False)
    stand_in_before: dict = field(default_factory=dict)
    stand_in_after: dict = field(default_factory=dict)
    source: dict = field(default_factory=dict)
    #: the windows as :class:`rigid.diagnose.window.ModeWindow` (the modes their edges rest on);
    #: ``measured_*``: with the modes resting on stand-ins taken as not determined (what
    #: ``rigid analyze`` of the calibrating logs gives); None where no mode rests on a stand-in
    detail_before: Any = field(default=None, repr=False)
    detail_after: Any = field(default=None, repr=False)
    measured_before: Any = field(default=None, repr=False)
    measured_after: Any = field(default=None, repr=False)

    def to_json(self) -> dict:
        def modes_json(ms: Any, marks: dict) -> dict:
            d = ms.to_json()["modes"]
            for kind in ("mechanical", "integrated"):
                for i, m in enumerate(d[kind], 1):
                    m["provenance"] = STAND_IN if marks.get(f"{kind}_{i}") else "from the model's values"
                    if marks.get(f"{kind}_{i}"):
                        m["rests_on"] = marks[f"{kind}_{i}"]
            return d

        return {"changes": self.changes, "before": modes_json(self.before, self.stand_in_before),
                "after": modes_json(self.after, self.stand_in_after), "operating_window_before_hz": self.window_before,
                "operating_window_after_hz": self.window_after, "operating_window_reason": self.reason_after,
                "operating_window_edges_on_stand_ins": sorted({m.words for d in (self.detail_before, self.detail_after)
                                                              if d is not None for m in d.stand_in_edges}),
                "changed_values_provenance": {k: self.source.get(k, "") for k in self.changes}}

    def summary(self) -> str:
        lines = ["what if " + (", ".join(f"{k} = {v:g}" for k, v in self.changes.items()) or "nothing changes")]
        for k in self.changes:
            if self.source.get(k) == STAND_IN:
                lines.append(f"  note: {k} was a stand-in in the model; now set to the given value")
        for kind in ("mechanical", "integrated"):
            b, a = getattr(self.before, kind), getattr(self.after, kind)
            for i in range(max(len(a), len(b))):
                fb = f"{b[i].freq_hz:8.3f}" if i < len(b) else "     -  "
                fa = f"{a[i].freq_hz:8.3f}" if i < len(a) else "     -  "
                dof = (a[i] if i < len(a) else b[i]).dof
                mark = self.stand_in_after.get(f"{kind}_{i + 1}")
                lines.append(f"  {kind:>10} {i + 1} ({dof}): {fb} -> {fa} Hz"
                             + (f"  [STAND-IN: rests on {mark}; not a measured number]" if mark else ""))
        lines += self.window_lines()
        return "\n".join(lines)

    def window_lines(self) -> list[str]:
        """The operating window before and after, as ``rigid analyze`` prints one (``1.0–5.0 Hz``),
        an edge resting on a stand-in mode marked ``*`` with a footnote naming the mode and what
        it rests on, and the window without the stand-in modes."""
        from rigid.diagnose.window import window_text

        def text(detail: Any, window: list | None) -> str:
            return detail.text() if detail is not None else window_text(window)

        lines = [f"  operating window: {text(self.detail_before, self.window_before)} -> "
                 f"{text(self.detail_after, self.window_after)} ({self.reason_after})"]
        marked = {m.words: m.stand_in for d in (self.detail_before, self.detail_after) if d is not None
                  for m in d.stand_in_edges}
        for words, rests in marked.items():
            lines.append(f"  * STAND-IN edge: it rests on the {words}, which rests on {rests}; not a measured number")
        if marked and self.measured_after is not None:
            mb, ma = self.measured_before, self.measured_after
            lines.append(f"  without the STAND-IN modes (the window stops at the region of the measured modes, as "
                         f"rigid analyze of the calibrating logs gives it): {mb.text() if mb is not None else '?'} -> "
                         f"{ma.text()}")
        return lines


def whatif(osc, changes: dict[str, float], *, sweep_hz: tuple[float, float] = (1.0, 7.0),
           source: dict | None = None, reason: dict | None = None) -> WhatIf:
    """Modes and operating window of ``osc`` before and after ``changes`` (see :func:`set_parameter`).

    ``source`` / ``reason`` (the ``[provenance]`` tables of a calibrated parameter file, see
    :func:`rigid.model.paramfile.read_provenance`) mark the modes that rest on stand-in
    values; a value given in ``changes`` is the user's and no longer a stand-in.
    """
    from rigid.model import modes

    changes = {current_name(k): v for k, v in changes.items()}  # an older name: rigid.parameters.OLDER_NAMES
    after = osc
    for k, v in changes.items():
        after = set_parameter(after, k, v)
    src = {current_name(k): v for k, v in (source or {}).items()}
    reason = {current_name(k): v for k, v in (reason or {}).items()}
    src_after = dict(src)
    for k in changes:
        for key in list(src_after):
            if key == k or (key.startswith(k.split(".")[0] + ".") and key.endswith("." + k.split(".")[-1])
                            and len(k.split(".")) == 2):
                src_after[key] = "set"
    mb, ma = modes(osc), modes(after)
    sb = mode_provenance(osc, src, reason) if src else {}
    sa = mode_provenance(after, src_after, reason) if src else {}
    db, da = window_of_modes(mb, sweep_hz, stand_in=sb), window_of_modes(ma, sweep_hz, stand_in=sa)
    rests = bool(db.stand_in_edges or da.stand_in_edges)
    return WhatIf(changes=dict(changes), before=mb, after=ma, window_before=_rounded(db.window),
                  window_after=_rounded(da.window), reason_after=da.reason, model_after=after, stand_in_before=sb,
                  stand_in_after=sa, source=src, detail_before=db, detail_after=da,
                  measured_before=window_of_modes(mb, sweep_hz, stand_in=sb, measured_only=True) if rests else None,
                  measured_after=window_of_modes(ma, sweep_hz, stand_in=sa, measured_only=True) if rests else None)


def _rounded(w: tuple[float, float] | None) -> list[float] | None:
    """A window as the JSON and the callers take it: ``[lo, hi]`` [Hz], 3 decimals."""
    return None if w is None else [round(w[0], 3), round(w[1], 3)]
