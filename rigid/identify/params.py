"""Identified parameters in the report's names and units (CONTRACT.md section 4)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rigid.identify._prep import Geometry
from rigid.identify.mechanics import MechanicsFit

__all__ = ["ParameterEstimate", "parameter_table", "spring_side_table", "with_spring_sides", "SPRING_SIDE_NAMES"]

VISCOUS_REASON = ("not separable from the spring-pack damping: both are forces proportional to velocity, so the "
                  "equation of motion sees only their sum (damping_heave_Ns_per_m); give the spring damping "
                  "under [known] to split them")
NO_FLOWS = ("no flow channels (q_*) in the log: leakage needs the entrance flows; log them, or use the "
            "leakage tracking of rigid.estimate on a log that has them")


@dataclass(frozen=True, slots=True, kw_only=True)
class ParameterEstimate:
    """One identified parameter: value and standard error in SI, or None with the reason."""

    name: str
    value: float | None
    std: float | None
    unit: str
    reason: str | None = None
    method: str = ""

    def to_json(self) -> dict:
        def clean(x: float | None) -> float | None:
            return None if x is None or not math.isfinite(x) else float(x)

        d: dict = {"value": clean(self.value), "std": clean(self.std), "unit": self.unit}
        if d["value"] is None:
            d["std"] = None
            d["reason"] = self.reason or "not determined"
        elif self.reason:
            d["note"] = self.reason
        return d

    def line(self) -> str:
        if self.value is None:
            return f"{self.name}: not determined ({self.reason})"
        return f"{self.name}: {self.value:.6g} +- {self.std:.2g} {self.unit}"


def _mech(mech: MechanicsFit, name: str, col: str, unit: str) -> ParameterEstimate:
    v, s = mech.value(col)
    if v is None:
        return ParameterEstimate(name=name, value=None, std=None, unit=unit, reason=mech.undetermined.get(col))
    method = "given in the rig file [known]" if col in mech.known else "equation-of-motion least squares"
    return ParameterEstimate(name=name, value=v, std=s, unit=unit, method=method)


def parameter_table(mech: MechanicsFit, hyd: dict, geo: Geometry, modes: dict, cross: dict, *,
                    has_flows: bool, volumes: bool) -> dict[str, ParameterEstimate]:
    """All parameters of the report, in contract order, extensions after."""
    P: dict[str, ParameterEstimate] = {}
    unit = {"kg": "kg", "kgm2": "kg m^2", "N_per_m": "N/m", "Nm_per_rad": "N m/rad", "Ns_per_m": "N s/m",
            "N": "N", "Pa": "Pa", "m5": "m^5/(N s)"}
    sides = ("left", "right") if geo.dof == 2 else ("",)

    def sfx(side: str) -> str:
        return f"_{side}" if side else ""

    P["mass_kg"] = _mech(mech, "mass_kg", "m", unit["kg"])
    if geo.dof == 2:
        P["inertia_kgm2"] = _mech(mech, "inertia_kgm2", "J", unit["kgm2"])
        P["stiffness_heave_N_per_m"] = _mech(mech, "stiffness_heave_N_per_m", "kzz", unit["N_per_m"])
        P["stiffness_pitch_Nm_per_rad"] = _mech(mech, "stiffness_pitch_Nm_per_rad", "ktt", unit["Nm_per_rad"])
        P["damping_heave_Ns_per_m"] = _mech(mech, "damping_heave_Ns_per_m", "czz", unit["Ns_per_m"])
    else:
        # CONTRACT.md section 4: a 1-DoF report drops only the side suffix
        P["stiffness_heave_N_per_m"] = _mech(mech, "stiffness_heave_N_per_m", "k", unit["N_per_m"])
        P["damping_heave_Ns_per_m"] = _mech(mech, "damping_heave_Ns_per_m", "c", unit["Ns_per_m"])
    for s in sides:
        col = {"left": "FcL", "right": "FcR", "": "Fc"}[s]
        P[f"friction_coulomb{sfx(s)}_N"] = _mech(mech, f"friction_coulomb{sfx(s)}_N", col, unit["N"])
    for s in sides:
        n = f"friction_viscous{sfx(s)}_Ns_per_m"
        P[n] = ParameterEstimate(name=n, value=None, std=None, unit=unit["Ns_per_m"], reason=VISCOUS_REASON)
    # bulk modulus: continuity fit per side (inverse-variance mean), else from the spectral peak
    beta_method = next((m.method for m in modes["integrated"] if m.freq_hz is not None), "")
    if hyd:
        vals = [(h.bulk_modulus_Pa, h.bulk_modulus_std_Pa) for h in hyd.values()]
        w = np.array([1 / s**2 if s and s > 0 else 0.0 for _, s in vals])
        if w.sum() > 0:
            b = float(np.sum(w * np.array([v for v, _ in vals])) / w.sum())
            bs = float(1 / np.sqrt(w.sum()))
            spread = np.std([v for v, _ in vals]) if len(vals) > 1 else 0.0
            bs = float(np.hypot(bs, spread / np.sqrt(len(vals))))  # sides that differ widen the error
            P["bulk_modulus_Pa"] = ParameterEstimate(name="bulk_modulus_Pa", value=b, std=bs, unit=unit["Pa"],
                                                     method="continuity least squares")
    elif "bulk_modulus_from_peak_Pa" in cross:
        # the beta whose 1st integrated (heave) frequency, with the identified mechanics, is the
        # pressure-spectrum peak (identify._modes); one beta for both sides
        P["bulk_modulus_Pa"] = ParameterEstimate(
            name="bulk_modulus_Pa", value=float(cross["bulk_modulus_from_peak_Pa"]),
            std=float(cross["bulk_modulus_from_peak_std_Pa"]), unit=unit["Pa"],
            method=str(cross.get("bulk_modulus_from_peak_method", beta_method)))
    if "bulk_modulus_Pa" not in P:
        P["bulk_modulus_Pa"] = ParameterEstimate(
            name="bulk_modulus_Pa", value=None, std=None, unit=unit["Pa"],
            reason=("no flow channels and no integrated-mode peak in the pressure spectra" if volumes
                    else "the rig file gives no chamber volume (chamber_volume_m3)"))
    for s in sides:
        side = s or "left"
        n = f"hydraulic_stiffness{sfx(s)}_N_per_m"
        area = geo.area_left_m2 if side == "left" else geo.area_right_m2
        v0 = geo.volume_left_m3 if side == "left" else geo.volume_right_m3
        if side in hyd and v0:
            h = hyd[side]
            k = 2 * h.bulk_modulus_Pa * area**2 / v0
            ks = 2 * h.bulk_modulus_std_Pa * area**2 / v0
            P[n] = ParameterEstimate(name=n, value=k, std=ks, unit=unit["N_per_m"], method="2 beta A^2 / V0")
        elif v0 and area and P["bulk_modulus_Pa"].value is not None:
            b, bs = P["bulk_modulus_Pa"].value, P["bulk_modulus_Pa"].std or 0.0
            P[n] = ParameterEstimate(name=n, value=2 * b * area**2 / v0, std=2 * bs * area**2 / v0,
                                     unit=unit["N_per_m"],
                                     method="2 beta A^2 / V0, beta from the integrated-mode peak")
        else:
            P[n] = ParameterEstimate(name=n, value=None, std=None, unit=unit["N_per_m"],
                                     reason=P["bulk_modulus_Pa"].reason or "bulk modulus from the spectral peak only")
    for kind, col in (("internal", "c_int"), ("external", "c_ext")):
        for s in sides:
            side = s or "left"
            n = f"leakage_{kind}{sfx(s)}_m5_per_Ns"
            if side in hyd:
                v, sd = hyd[side].fit.get(col)
                note = None
                if kind == "internal" and hyd[side].leak_fraction < 0.02:
                    note = (f"leakage flow is only {100 * hyd[side].leak_fraction:.2g} % of the piston flow; "
                            "the estimate rests on small flows")
                P[n] = ParameterEstimate(name=n, value=v, std=sd, unit=unit["m5"], reason=note,
                                         method="continuity least squares")
            else:
                P[n] = ParameterEstimate(name=n, value=None, std=None, unit=unit["m5"],
                                         reason=NO_FLOWS if not has_flows else "the rig file gives no chamber volume")
    # extensions
    if geo.dof == 2:
        P["stiffness_coupling_N_per_rad"] = _mech(mech, "stiffness_coupling_N_per_rad", "kzt", "N/rad")
        P["damping_pitch_Nms_per_rad"] = _mech(mech, "damping_pitch_Nms_per_rad", "ctt", "N m s/rad")
        for s in sides:
            if s in hyd:
                h = hyd[s]
                P[f"bulk_modulus_{s}_Pa"] = ParameterEstimate(name=f"bulk_modulus_{s}_Pa", value=h.bulk_modulus_Pa,
                                                              std=h.bulk_modulus_std_Pa, unit="Pa",
                                                              method="continuity least squares")
    return P


#: per-side spring-pack stiffness (2-DoF rigs whose rig file gives the spring arms)
SPRING_SIDE_NAMES = ("stiffness_spring_left_N_per_m", "stiffness_spring_right_N_per_m")


def spring_side_table(mech: MechanicsFit, arms: tuple[float | None, float | None]
                      ) -> dict[str, ParameterEstimate]:
    """Per-side spring-pack stiffness from the heave and coupling stiffness and the spring arms.

    With packs k_s1 at -l_s1 and k_s2 at +l_s2: ``k_s1 + k_s2 = k_zz`` and
    ``-k_s1 l_s1 + k_s2 l_s2 = k_zt``, so ``k_s1 = (l_s2 k_zz - k_zt) / (l_s1 + l_s2)`` and
    ``k_s2 = (l_s1 k_zz + k_zt) / (l_s1 + l_s2)``; the covariance of (k_zz, k_zt) is propagated.
    A pack that lost 8 % of its stiffness shows as an 8 % lower value on its side.

    Parameters
    ----------
    mech : MechanicsFit
        A 2-DoF equation-of-motion fit.
    arms : (l_s1, l_s2)
        Spring arms from the rig file [m] (None where not given).

    Returns
    -------
    dict
        ``stiffness_spring_left_N_per_m`` and ``..._right_...`` (None with the reason where the
        logs or the rig file do not determine them); empty for a 1-DoF fit.
    """
    if mech.dof != 2:
        return {}
    unit = "N/m"
    l1, l2 = arms

    def null(reason: str) -> dict[str, ParameterEstimate]:
        return {n: ParameterEstimate(name=n, value=None, std=None, unit=unit, reason=reason) for n in SPRING_SIDE_NAMES}

    if l1 is None or l2 is None or not l1 > 0 or not l2 > 0:
        return null("the rig file gives no spring arms: add l_s_left_m and l_s_right_m under [geometry]")
    (kzz, _), (kzt, _) = mech.value("kzz"), mech.value("kzt")
    if kzz is None or kzt is None:
        return null(mech.undetermined.get("kzz") or mech.undetermined.get("kzt") or "stiffness not determined")
    free = [c for c in ("kzz", "kzt") if c not in mech.known and c in mech.fit.names]
    cov = np.zeros((2, 2))
    pos = {"kzz": 0, "kzt": 1}
    idx = [mech.fit.names.index(c) for c in free]
    cov[np.ix_([pos[c] for c in free], [pos[c] for c in free])] = mech.fit.cov[np.ix_(idx, idx)]
    jac = np.array([[l2, -1.0], [l1, 1.0]]) / (l1 + l2)
    k = jac @ np.array([kzz, kzt])
    std = np.sqrt(np.maximum(np.diag(jac @ cov @ jac.T), 0.0))
    method = "k_zz and k_zt with the rig's spring arms l_s_left_m, l_s_right_m"
    return {n: ParameterEstimate(name=n, value=float(v), std=float(s), unit=unit, method=method)
            for n, v, s in zip(SPRING_SIDE_NAMES, k, std)}


def with_spring_sides(idn, rig):  # noqa: ANN001, ANN201 - Identification, RigDescription
    """``idn`` with :func:`spring_side_table` added to its parameters (2-DoF only)."""
    from dataclasses import replace

    if idn.dof != 2:
        return idn
    arms = (getattr(rig, "l_s_left_m", None), getattr(rig, "l_s_right_m", None)) if rig is not None else (None, None)
    return replace(idn, parameters={**idn.parameters, **spring_side_table(idn.mechanics, arms)})
