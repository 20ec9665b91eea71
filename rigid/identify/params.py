"""Identified parameters in the report's names and units (docs/contract.md section 4)."""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from rigid.identify._prep import Geometry
from rigid.identify.mechanics import MechanicsFit
from rigid.parameters import PARAMETERS, ParameterSpec, report_name, spec_of

if TYPE_CHECKING:  # pragma: no cover
    from rigid.identify.hydraulics import SideHydraulics
    from rigid.identify.identify import Identification
    from rigid.identify.oil_column import OilColumn
    from rigid.io.rig import RigDescription

__all__ = ["ParameterEstimate", "parameter_table", "physical_friction", "CheckedTable", "spring_side_table", "with_spring_sides",
           "SPRING_SIDE_NAMES"]

VISCOUS_REASON = ("not separable from the spring-pack damping: both are forces proportional to velocity, so the "
                  "equation of motion sees only their sum, reported as damping_heave_Ns_per_m; no log and no "
                  "[known] value splits them (giving damping_heave_Ns_per_m under [known] fixes the sum, not "
                  "the split)")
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

    def to_json(self) -> dict[str, Any]:
        def clean(x: float | None) -> float | None:
            return None if x is None or not math.isfinite(x) else float(x)

        d: dict[str, Any] = {"value": clean(self.value), "std": clean(self.std), "unit": self.unit}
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


#: regression columns of the inertias: positive by physics
_INERTIA_COLUMNS = ("m", "J")
#: an inertia whose estimate is not above zero by this many standard errors is not determined
INERTIA_Z_MIN = 3.0
INERTIA_NOT_RESOLVED = ("not determined by this log: {v:.3g} +- {s:.2g} {unit} cannot be told from zero (the "
                        "inertial force is below what the logged forces resolve; a larger stroke, higher "
                        "frequencies or a longer log help)")


def _mech(mech: MechanicsFit, name: str, col: str, unit: str) -> ParameterEstimate:
    v, s = mech.value(col)
    if v is None:
        return ParameterEstimate(name=name, value=None, std=None, unit=unit, reason=mech.undetermined.get(col))
    if col in _INERTIA_COLUMNS and col not in mech.known and s and v < INERTIA_Z_MIN * s and v + INERTIA_Z_MIN * s > 0:
        # within 3 std of zero: no evidence for an inertia (a damper between load cell and rod has no
        # mass on its side), not a sign error either (a sign error, e.g. chambers A and B swapped, lies
        # beyond its error and is judged a data problem by the report)
        return ParameterEstimate(name=name, value=None, std=None, unit=unit,
                                 reason=INERTIA_NOT_RESOLVED.format(v=v, s=s, unit=unit))
    method = "given in the rig file [known]" if col in mech.known else "equation-of-motion least squares"
    return ParameterEstimate(name=name, value=v, std=s, unit=unit, method=method)


@dataclass(frozen=True, slots=True)
class _Inputs:
    """What the parameters are computed from (one identification)."""

    mech: MechanicsFit
    hyd: Mapping[str, SideHydraulics]
    geo: Geometry
    column: OilColumn
    has_flows: bool
    volumes: bool


def _null(spec: ParameterSpec, name: str, reason: str) -> ParameterEstimate:
    return ParameterEstimate(name=name, value=None, std=None, unit=spec.unit, reason=reason)


def _viscous(spec: ParameterSpec, name: str, side: str, x: _Inputs, P: dict[str, ParameterEstimate]
             ) -> ParameterEstimate:
    return _null(spec, name, VISCOUS_REASON)


def _bulk_modulus(spec: ParameterSpec, name: str, side: str, x: _Inputs, P: dict[str, ParameterEstimate]
                  ) -> ParameterEstimate:
    """The oil column's (:class:`~rigid.identify.oil_column.OilColumn`): the continuity fit's
    inverse-variance mean over the sides, else the pressure peak's (one beta for both sides)."""
    c = x.column
    if c.reason is not None:
        return _null(spec, name, c.reason)
    if c.bulk_modulus_Pa is not None and c.bulk_modulus_std_Pa is not None:
        return ParameterEstimate(name=name, value=c.bulk_modulus_Pa, std=c.bulk_modulus_std_Pa, unit=spec.unit,
                                 method=c.parameter_method)
    return _null(spec, name, "no flow channels and no integrated-mode peak in the pressure spectra" if x.volumes
                 else "the rig file gives no chamber volume (chamber_volume_m3)")


def _hydraulic_stiffness(spec: ParameterSpec, name: str, side: str, x: _Inputs, P: dict[str, ParameterEstimate]
                         ) -> ParameterEstimate:
    """k_h = 2 beta A^2 / V0 of one side (a single-rod cylinder: beta (A_a^2 / V_a + A_b^2 / V_b)),
    beta from that side's continuity fit or the common one."""
    if x.column.reason is not None:
        return _null(spec, name, x.column.reason)
    ch = x.geo.chambers(side)
    formula = "2 beta A^2 / V0" if ch.symmetric else "beta (A_a^2 / V_a + A_b^2 / V_b)"
    beta = P["bulk_modulus_Pa"]
    known = ch.areas is not None and ch.volumes is not None
    if side in x.hyd and known:
        h = x.hyd[side]
        k, ks = ch.hydraulic_stiffness(h.bulk_modulus_Pa), ch.hydraulic_stiffness(h.bulk_modulus_std_Pa)
        return ParameterEstimate(name=name, value=k, std=ks, unit=spec.unit, method=formula)
    if known and beta.value is not None:
        return ParameterEstimate(name=name, value=ch.hydraulic_stiffness(beta.value),
                                 std=ch.hydraulic_stiffness(beta.std or 0.0), unit=spec.unit,
                                 method=f"{formula}, beta from the integrated-mode peak")
    return ParameterEstimate(name=name, value=None, std=None, unit=spec.unit,
                             reason=beta.reason or "bulk modulus from the spectral peak only")


def _leakage(spec: ParameterSpec, name: str, side: str, x: _Inputs, P: dict[str, ParameterEstimate]
             ) -> ParameterEstimate:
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


def _bulk_modulus_side(spec: ParameterSpec, name: str, side: str, x: _Inputs, P: dict[str, ParameterEstimate]
                       ) -> ParameterEstimate | None:
    if side not in x.hyd:
        return None  # an extension: absent rather than null
    if x.column.reason is not None:
        return _null(spec, name, x.column.reason)
    h = x.hyd[side]
    return ParameterEstimate(name=name, value=h.bulk_modulus_Pa, std=h.bulk_modulus_std_Pa, unit=spec.unit,
                             method="continuity least squares")


#: quantity -> how a parameter without a regression column is computed
_COMPUTED: dict[str, Callable[[ParameterSpec, str, str, _Inputs, dict[str, ParameterEstimate]],
                               ParameterEstimate | None]] = {
    "friction_viscous": _viscous, "bulk_modulus": _bulk_modulus, "hydraulic_stiffness": _hydraulic_stiffness,
    "leakage_internal": _leakage, "leakage_external": _leakage, "bulk_modulus_side": _bulk_modulus_side,
}


def parameter_table(mech: MechanicsFit, hyd: Mapping[str, SideHydraulics], geo: Geometry, column: OilColumn, *,
                    has_flows: bool, volumes: bool) -> dict[str, ParameterEstimate]:
    """All parameters of the report, in the registry's order (:data:`rigid.parameters.PARAMETERS`:
    the contract's first, extensions after).  A parameter with a regression column is read from
    the equation-of-motion fit; the others are computed by the function of their quantity (the
    bulk modulus and the hydraulic stiffnesses from ``column``, null with its reason where it is
    not determined)."""
    x = _Inputs(mech, hyd, geo, column, has_flows, volumes)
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


@dataclass(frozen=True, slots=True)
class CheckedTable:
    """The parameter table after a physical check, and the notes of what it nulled."""

    parameters: dict[str, ParameterEstimate]
    notes: tuple[str, ...]


def physical_friction(params: Mapping[str, ParameterEstimate]) -> CheckedTable:
    """A Coulomb friction below zero by more than 3 standard errors is not a friction: null
    with the reason (and a note), never a number."""
    out, notes = dict(params), []
    for name, p in params.items():
        spec = spec_of(name)
        if spec is None or spec.quantity != "friction_coulomb" or p.value is None or p.std is None:
            continue
        if p.value + 3.0 * p.std < 0.0:
            why = (f"the fit gives a negative Coulomb friction ({p.value:.3g} +- {p.std:.2g} N): the log shows no "
                   "friction of the tanh(v / v_s) kind (none at all, or force errors such as a nonlinear spring "
                   "or a load-cell offset that moves with the stroke); not reported")
            out[name] = replace(p, value=None, std=None, reason=why, method="")
            notes.append(f"{name}: {why}")
    return CheckedTable(out, tuple(notes))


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


def with_spring_sides(idn: Identification, rig: RigDescription | None) -> Identification:
    """``idn`` with :func:`spring_side_table` added to its parameters (2-DoF only)."""
    if idn.dof != 2:
        return idn
    arms = (getattr(rig, "l_s_left_m", None), getattr(rig, "l_s_right_m", None)) if rig is not None else (None, None)
    return replace(idn, parameters={**idn.parameters, **spring_side_table(idn.mechanics, arms)})
