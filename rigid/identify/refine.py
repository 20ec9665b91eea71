"""From the linear least squares to the output-error refinement (docs/design.md section 3, step 4).

:func:`refine_from_identification` turns an :class:`~rigid.identify.Identification` into a
:class:`~rigid.model.replay.ReplayParams`, replays short segments of the log with it and
refines the well-excited parameters by output error.  The report keeps the least-squares
values as its parameters (they use every sample) and takes its ``fit`` (NRMSE per channel)
from the refined model; the refined values go into ``output_error`` for comparison.
"""

from __future__ import annotations

import warnings
from typing import TYPE_CHECKING, Any

import numpy as np

from rigid.exceptions import ConvergenceWarning, ParameterError, RigidError

if TYPE_CHECKING:  # pragma: no cover
    from rigid.estimate.result import StateEstimate
    from rigid.identify._prep import Geometry
    from rigid.identify.identify import Identification
    from rigid.identify.output_error import OutputErrorResult
    from rigid.io.sweeplog import SweepLog

__all__ = ["replay_params_from_identification", "refine_from_identification"]


def replay_params_from_identification(idn):  # noqa: ANN001, ANN201 - an Identification in, ReplayParams out; imported inside
    """The replay model of an identification (nuisance estimates where a value is not determined)."""
    from rigid.model.replay import ReplayParams

    mech, geo = idn.mechanics, idn.geometry
    fit = mech.fit
    # the regression's offsets F0, M0 stand on the left of the equation of motion (weight minus
    # preload); the replay's offsets are forces on the mold: the opposite sign

    def col(c: str, default: float) -> float:
        if c in mech.known:
            return float(mech.known[c])
        if c in fit.names:
            return float(fit.get(c)[0])
        return default

    hyd = idn.hydraulics
    beta = idn.parameters["bulk_modulus_Pa"].value
    if beta is None or not np.isfinite(beta) or beta <= 0:
        beta = 1.0e9  # not used by the forces drive
    leak = {}
    for kind, c in (("internal", "c_int"), ("external", "c_ext")):
        for side in ("left", "right"):
            leak[f"leakage_{kind}_{side}_m5_per_Ns"] = max(hyd[side].fit.get(c)[0], 0.0) if side in hyd else 0.0
    if geo.dof == 1:
        return ReplayParams(dof=1, mass_kg=col("m", 1.0), K=(col("k", 0.0),), C=(col("c", 0.0),),
                            coulomb_left_N=max(col("Fc", 0.0), 0.0), smoothing_m_s=mech.smoothing_m_s,
                            offset_force_N=-col("F0_0", 0.0), bulk_modulus_Pa=beta, **_chambers(geo, ("left",)),
                            leakage_internal_left_m5_per_Ns=leak["leakage_internal_left_m5_per_Ns"],
                            leakage_external_left_m5_per_Ns=leak["leakage_external_left_m5_per_Ns"])
    m, kzz, czz = col("m", 1.0), col("kzz", 0.0), col("czz", 0.0)
    J, ktt, ctt = col("J", 0.0), col("ktt", 0.0), col("ctt", 0.0)
    l2 = geo.l_ref_m**2
    if "J" in mech.undetermined:
        # an unexcited pitch direction: the regression's nuisance values can be unphysical
        # (negative damping makes the replayed pitch mode grow); use the heave terms scaled
        # by the arms instead - it barely moves, but it must not ring
        J = J if 0 < J < 10 * m * l2 else m * l2 / 3.0
        ktt = ktt if ktt > 0 else kzz * l2
        ctt = ctt if ctt > 0 else czz * l2
    if "m" in mech.undetermined:
        m = m if m > 0 else 3.0 * J / l2
        kzz = kzz if kzz > 0 else ktt / l2
        czz = czz if czz > 0 else ctt / l2
    return ReplayParams(
        dof=2, mass_kg=m, inertia_kgm2=J, K=(kzz, col("kzt", 0.0), ktt),
        C=(czz, col("czt", 0.0), ctt), coulomb_left_N=max(col("FcL", 0.0), 0.0),
        coulomb_right_N=max(col("FcR", 0.0), 0.0), smoothing_m_s=mech.smoothing_m_s,
        offset_force_N=-col("F0_0", 0.0), offset_moment_Nm=-col("M0_0", 0.0), arm_left_m=geo.arm_left_m,
        arm_right_m=geo.arm_right_m, **_chambers(geo, ("left", "right")),
        bulk_modulus_Pa=beta, **leak)


def _chambers(geo: Geometry, sides: tuple[str, ...]) -> dict[str, Any]:
    """The replay's piston areas and chamber volumes (chamber B's apart where they differ)."""
    out: dict[str, Any] = {}
    for s in sides:
        ch = geo.chambers(s)
        out[f"piston_area_{s}_m2"] = ch.area_a_m2
        out[f"chamber_volume_{s}_m3"] = ch.volume_a_m3 or 1.0
        if not ch.symmetric:
            out[f"piston_area_{s}_b_m2"] = ch.area_b_m2
            out[f"chamber_volume_{s}_b_m3"] = ch.volume_b_m3 or 1.0
    return out


def refine_from_identification(log: SweepLog, states: StateEstimate, idn: Identification
                                ) -> OutputErrorResult | None:
    """Output-error refinement of the well-excited parameters of ``idn`` on ``log``.

    Returns the :class:`~rigid.identify.output_error.OutputErrorResult`, or None when the log
    is too short for it (a warning says why).
    """
    from rigid.identify.output_error import refine_output_error

    mech = idn.mechanics
    flows = bool(idn.hydraulics) and log.has_flows and idn.geometry.volumes_known
    heave = "m" not in mech.undetermined
    pitch = idn.dof == 2 and "J" not in mech.undetermined
    # the parameters the replay sees best; friction, damping and stiffness stay at their
    # least-squares values (they use every sample; on short open-loop segments the friction
    # and damping trade off against the integrated flow noise)
    free: list[str] = []
    if heave:
        free += ["mass_kg", "offset_force_N"]
    if pitch:
        free += ["inertia_kgm2", "offset_moment_Nm"]
    if flows:
        free += ["bulk_modulus_Pa", "leakage_internal_left_m5_per_Ns"]
        if idn.dof == 2:
            free += ["leakage_internal_right_m5_per_Ns"]
    known = set(mech.known)
    free = [f for f in free if not ((f == "mass_kg" and "m" in known) or (f == "inertia_kgm2" and "J" in known))]
    try:
        init = replay_params_from_identification(idn)
        if log.duration_s < 4.0:
            warnings.warn(f"{log.name}: too short for the output-error refinement (< 4 s); no fit quality",
                          ConvergenceWarning, stacklevel=2)
            return None
        return refine_output_error(log, states, init, free=free, drive="flows" if flows else "forces")
    except (ParameterError, RigidError, ValueError, np.linalg.LinAlgError) as e:
        warnings.warn(f"output-error refinement skipped: {e}", ConvergenceWarning, stacklevel=2)
        return None
