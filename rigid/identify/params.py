"""Identified parameters in the report's names and units (docs/contract.md section 4)."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from rigid.identify._prep import Geometry
from rigid.identify.mechanics import MechanicsFit
from rigid.model import hydraulic_stiffness
from rigid.parameters import PARAMETERS, ParameterSpec, report_name

__all__ = ["ParameterEstimate", "parameter_table"]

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


@dataclass(frozen=True, slots=True)
class _Inputs:
    """What the parameters are computed from (one identification)."""

    mech: MechanicsFit
    hyd: dict
    geo: Geometry
    modes: dict
    cross: dict
    has_flows: bool
    volumes: bool


def _viscous(spec: ParameterSpec, name: str, side: str, x: _Inputs, P: dict) -> ParameterEstimate:
    return ParameterEstimate(name=name, value=None, std=None, unit=spec.unit, reason=VISCOUS_REASON)


def _bulk_modulus(spec: ParameterSpec, name: str, side: str, x: _Inputs, P: dict) -> ParameterEstimate:
    """Continuity fit per side (inverse-variance mean), else from the spectral peak."""
    beta_method = next((m.method for m in x.modes["integrated"] if m.freq_hz is not None), "")
    if x.hyd:
        vals = [(h.bulk_modulus_Pa, h.bulk_modulus_std_Pa) for h in x.hyd.values()]
        w = np.array([1 / s**2 if s and s > 0 else 0.0 for _, s in vals])
        if w.sum() > 0:
            b = float(np.sum(w * np.array([v for v, _ in vals])) / w.sum())
            bs = float(1 / np.sqrt(w.sum()))
            spread = np.std([v for v, _ in vals]) if len(vals) > 1 else 0.0
            bs = float(np.hypot(bs, spread / np.sqrt(len(vals))))  # sides that differ widen the error
            return ParameterEstimate(name=name, value=b, std=bs, unit=spec.unit, method="continuity least squares")
    elif "bulk_modulus_from_peak_Pa" in x.cross:
        # the beta whose 1st integrated (heave) frequency, with the identified mechanics, is the
        # pressure-spectrum peak (identify._modes); one beta for both sides
        return ParameterEstimate(
            name=name, value=float(x.cross["bulk_modulus_from_peak_Pa"]),
            std=float(x.cross["bulk_modulus_from_peak_std_Pa"]), unit=spec.unit,
            method=str(x.cross.get("bulk_modulus_from_peak_method", beta_method)))
    return ParameterEstimate(
        name=name, value=None, std=None, unit=spec.unit,
        reason=("no flow channels and no integrated-mode peak in the pressure spectra" if x.volumes
                else "the rig file gives no chamber volume (chamber_volume_m3)"))


def _hydraulic_stiffness(spec: ParameterSpec, name: str, side: str, x: _Inputs, P: dict) -> ParameterEstimate:
    """k_h = 2 beta A^2 / V0 of one side, beta from that side's continuity fit or the common one."""
    geo = x.geo
    area = geo.area_left_m2 if side == "left" else geo.area_right_m2
    v0 = geo.volume_left_m3 if side == "left" else geo.volume_right_m3
    beta = P["bulk_modulus_Pa"]
    if side in x.hyd and v0:
        h = x.hyd[side]
        k, ks = hydraulic_stiffness(h.bulk_modulus_Pa, area, v0), hydraulic_stiffness(h.bulk_modulus_std_Pa, area, v0)
        return ParameterEstimate(name=name, value=k, std=ks, unit=spec.unit, method="2 beta A^2 / V0")
    if v0 and area and beta.value is not None:
        return ParameterEstimate(name=name, value=hydraulic_stiffness(beta.value, area, v0),
                                 std=hydraulic_stiffness(beta.std or 0.0, area, v0), unit=spec.unit,
                                 method="2 beta A^2 / V0, beta from the integrated-mode peak")
    return ParameterEstimate(name=name, value=None, std=None, unit=spec.unit,
                             reason=beta.reason or "bulk modulus from the spectral peak only")


def _leakage(spec: ParameterSpec, name: str, side: str, x: _Inputs, P: dict) -> ParameterEstimate:
    col = {"leakage_internal": "c_int", "leakage_external": "c_ext"}[spec.quantity]
    if side not in x.hyd:
        return ParameterEstimate(name=name, value=None, std=None, unit=spec.unit,
                                 reason=NO_FLOWS if not x.has_flows else "the rig file gives no chamber volume")
    h = x.hyd[side]
    v, sd = h.fit.get(col)
    note = None
    if spec.quantity == "leakage_internal" and h.leak_fraction < 0.02:
        note = (f"leakage flow is only {100 * h.leak_fraction:.2g} % of the piston flow; "
                "the estimate rests on small flows")
    return ParameterEstimate(name=name, value=v, std=sd, unit=spec.unit, reason=note, method="continuity least squares")


def _bulk_modulus_side(spec: ParameterSpec, name: str, side: str, x: _Inputs, P: dict) -> ParameterEstimate | None:
    if side not in x.hyd:
        return None  # an extension: absent rather than null
    h = x.hyd[side]
    return ParameterEstimate(name=name, value=h.bulk_modulus_Pa, std=h.bulk_modulus_std_Pa, unit=spec.unit,
                             method="continuity least squares")


#: quantity -> how a parameter without a regression column is computed
_COMPUTED: dict[str, Callable[[ParameterSpec, str, str, _Inputs, dict], ParameterEstimate | None]] = {
    "friction_viscous": _viscous, "bulk_modulus": _bulk_modulus, "hydraulic_stiffness": _hydraulic_stiffness,
    "leakage_internal": _leakage, "leakage_external": _leakage, "bulk_modulus_side": _bulk_modulus_side,
}


def parameter_table(mech: MechanicsFit, hyd: dict, geo: Geometry, modes: dict, cross: dict, *,
                    has_flows: bool, volumes: bool) -> dict[str, ParameterEstimate]:
    """All parameters of the report, in the registry's order (:data:`rigid.parameters.PARAMETERS`:
    the contract's first, extensions after).  A parameter with a regression column is read from
    the equation-of-motion fit; the others are computed by the function of their quantity."""
    x = _Inputs(mech, hyd, geo, modes, cross, has_flows, volumes)
    P: dict[str, ParameterEstimate] = {}
    for spec in PARAMETERS.values():
        if geo.dof not in spec.dof or not spec.reported:
            continue
        name = report_name(spec, geo.dof)  # a 1-DoF report drops only the side suffix
        side = spec.side or "left"
        if geo.dof in spec.regression_column:
            P[name] = _mech(mech, name, spec.regression_column[geo.dof], spec.unit)
            continue
        est = _COMPUTED[spec.quantity](spec, name, side, x, P)
        if est is not None:
            P[name] = est
    return P
