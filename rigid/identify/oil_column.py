"""The oil columns: their bulk modulus and the integrated modes it implies (:func:`oil_column`),
and the cross-check of the continuity fit against the pressure peak (:func:`cross_check`).

The bulk modulus comes from the continuity least squares where the entrance flows are logged;
without flows, from the pressure peak of the 1st integrated (heave) mode (a spectral peak, or
the free ringing after the friction reversals of a stepped sine): the beta whose integrated
frequency, with the identified mechanics, is the peak's once the valve's leak is taken out
(:func:`undamped_column_hz`).  A peak that would need a bulk modulus outside the registry's
plausible range (:data:`rigid.parameters.BULK_MODULUS_PLAUSIBLE_PA`) is not taken for the
integrated mode.  What is not determined carries the reason.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from rigid.identify.containers import CrossCheck, ReadOnlyMap
from rigid.identify.modal import (IdentifiedMode, MechVector, integrated_modes, missing_directions, null_mode,
                                  sides_of, sorted_modes)
from rigid.identify.pressure_peak import IntegratedPeak, PeakSearch, pooled_sets
from rigid.parameters import BULK_MODULUS_PLAUSIBLE_PA

if TYPE_CHECKING:  # pragma: no cover
    from rigid.identify._prep import Geometry
    from rigid.identify.hydraulics import SideHydraulics
    from rigid.identify.mechanics import MechanicsFit

__all__ = ["OilColumn", "oil_column", "cross_check", "peak_beta", "PeakBeta", "undamped_column_hz",
           "column_of_pole", "ringing_column_hz", "stroke_factor", "BETA_PLAUSIBLE_PA"]

#: a bulk modulus from a pressure peak outside this range [Pa] is not an oil column's (the registry's)
BETA_PLAUSIBLE_PA = BULK_MODULUS_PLAUSIBLE_PA

Source = Literal["continuity", "spectral peak", "ringing", ""]


@dataclass(frozen=True, slots=True, kw_only=True)
class OilColumn:
    """The oil columns as identified.

    Attributes
    ----------
    source : str
        ``"continuity"`` (logged flows), ``"spectral peak"``, ``"ringing"`` (a stepped sine's
        free ringing), ``""`` when the bulk modulus is not determined.
    betas : Mapping[str, (float, float)]
        Bulk modulus and its standard error per side [Pa] (one value for both sides from a peak);
        empty when not determined.
    bulk_modulus_Pa, bulk_modulus_std_Pa : float or None
        The rig's bulk modulus: the inverse-variance mean of the sides' continuity fits (widened
        by their spread), or the peak's.
    method : str
        How the integrated modes were computed (their ``method``).
    integrated : tuple of IdentifiedMode
        The integrated modes the bulk modulus implies, ascending (null ones with the reason).
    peak : IntegratedPeak or None
        The pressure peak of the 1st integrated (heave) mode, where a log that excites heave has one.
    reason : str or None
        Why the bulk modulus is not determined (None when it is, or when the continuity fit had
        no weight).
    notes : tuple of str
        Diagnostics for the identification's notes.
    """

    source: Source = ""
    betas: Mapping[str, tuple[float, float]] = field(default_factory=ReadOnlyMap)
    bulk_modulus_Pa: float | None = None
    bulk_modulus_std_Pa: float | None = None
    method: str = ""
    integrated: tuple[IdentifiedMode, ...] = ()
    peak: IntegratedPeak | None = None
    reason: str | None = None
    notes: tuple[str, ...] = ()

    @property
    def parameter_method(self) -> str:
        """The bulk modulus parameter's ``method``."""
        if self.source == "continuity":
            return "continuity least squares"
        return self.method + " (one beta for both sides)"


@dataclass(frozen=True, slots=True, kw_only=True)
class PeakBeta:
    """The bulk modulus a pressure peak implies (``beta``: value, std [Pa]; ``method``), or the
    reason it implies none."""

    beta: tuple[float, float] | None = None
    method: str = ""
    reason: str | None = None


def oil_column(mech: MechanicsFit, mv: MechVector, hyd: Mapping[str, SideHydraulics],
               peaks: Sequence[IntegratedPeak], miss: PeakSearch | None) -> OilColumn:
    """The bulk modulus (continuity fit, else the pressure peak) and the integrated modes.

    ``miss``: why no log gave a pressure peak (the first log's that did not; None when some did).
    """
    geo = mv.model.geo
    dof = geo.dof
    sides = sides_of(dof)
    have_v = geo.volumes_known
    # the peak stands for the 1st integrated (heave) mode: only logs that excite heave count (a
    # pitch sweep's summed pressure differences cancel the heave column and show other lines)
    heave_logs = set(mech.excited_by.get("heave", ())) if dof == 2 else {pk.log for pk in peaks}
    usable = [pk for pk in peaks if pk.log in heave_logs]
    peak = min(usable, key=lambda pk: pk.freq_std_hz) if usable else None
    betas: dict[str, tuple[float, float]] = {}
    bulk: tuple[float, float] | None = None
    method, reason = "", None
    source: Source = ""
    notes: list[str] = []
    if hyd:
        betas = {s: (hyd[s].bulk_modulus_Pa, hyd[s].bulk_modulus_std_Pa) for s in sides}
        method, source = "continuity least squares (logged flows)", "continuity"
        bulk = _continuity_mean(hyd)
    if not betas and peak is not None and have_v and mv.model.sel and (dof == 1 or mv.heave_ok):
        pb = peak_beta(mv, peak)
        if pb.beta is None:
            reason = pb.reason
            notes.append(str(reason))
        else:
            betas, bulk, method = {s: pb.beta for s in sides}, pb.beta, pb.method
            source = "ringing" if peak.ringings else "spectral peak"
    if betas and have_v and mv.model.sel:
        modes = integrated_modes(mv, hyd, betas, method)
        modes += [null_mode("integrated", d, r, mv.excited) for d, r in missing_directions(mech, mv)]
    else:
        no_pressures = miss is not None and miss.no_pressures
        why = _integrated_why(have_v, miss, reason, bool(mv.model.sel))
        reason = why if not betas else reason
        unexcited = {} if no_pressures else dict(missing_directions(mech, mv))
        modes = [null_mode("integrated", d, unexcited.get(d, why), mv.excited)
                 for d in (("heave", "pitch") if dof == 2 else ("heave",))]
    return OilColumn(source=source if betas else "", betas=ReadOnlyMap(betas), method=method,
                     bulk_modulus_Pa=None if bulk is None else bulk[0],
                     bulk_modulus_std_Pa=None if bulk is None else bulk[1],
                     integrated=sorted_modes(modes), peak=peak, reason=reason, notes=tuple(notes))


def _continuity_mean(hyd: Mapping[str, SideHydraulics]) -> tuple[float, float] | None:
    """Inverse-variance mean of the sides' bulk moduli; sides that differ widen the error."""
    vals = [(h.bulk_modulus_Pa, h.bulk_modulus_std_Pa) for h in hyd.values()]
    w = np.array([1 / s**2 if s and s > 0 else 0.0 for _, s in vals])
    if not w.sum() > 0:
        return None
    b = float(np.sum(w * np.array([v for v, _ in vals])) / w.sum())
    bs = float(1 / np.sqrt(w.sum()))
    spread = np.std([v for v, _ in vals]) if len(vals) > 1 else 0.0
    return b, float(np.hypot(bs, spread / np.sqrt(len(vals))))


def _integrated_why(have_v: bool, miss: PeakSearch | None, beta_why: str | None, mechanics_ok: bool) -> str:
    """Why the integrated modes are not determined."""
    peak_why = miss.why if miss is not None else None
    if miss is not None and miss.no_pressures and peak_why is not None:
        return peak_why
    if not have_v:
        return "the rig file gives no chamber volume (chamber_volume_m3)"
    if not mechanics_ok:
        return ("mass and stiffness are not determined, so neither a pressure peak nor the continuity fit can be "
                "turned into an integrated mode")
    return "no flow channels and " + (beta_why or peak_why or "no clear integrated-mode peak in the pressure spectra")


def peak_beta(mv: MechVector, peak: IntegratedPeak) -> PeakBeta:
    """The bulk modulus from the pressure peak, if the plausible range accepts it."""
    bp = beta_from_peak(mv, peak)
    lo, hi = BETA_PLAUSIBLE_PA
    what = "free ringing of the pressures" if peak.ringings else "pressure peak"
    if bp is None:
        return PeakBeta(reason=(f"the {what} at {peak.freq_hz:.2f} Hz cannot be an integrated mode of the "
                                "identified mechanics; bulk modulus not determined"))
    if not bp[0] > 3.0 * bp[1]:
        return PeakBeta(reason=(
            f"the {what} at {peak.freq_hz:.2f} Hz gives a bulk modulus of {bp[0]:.3g} +- {bp[1]:.2g} Pa with the "
            "identified mechanics, which cannot be told from zero: the mass and stiffness it rests on are too "
            "uncertain (a larger stroke, higher frequencies or a longer log help), or log the entrance flows"))
    if not lo <= bp[0] <= hi:
        return PeakBeta(reason=(
            f"the {what} at {peak.freq_hz:.2f} Hz would need a bulk modulus of {bp[0]:.3g} Pa, outside the "
            f"range of hydraulic oil columns ({lo:.0e}-{hi:.0e} Pa): it is not taken for the integrated mode; "
            "check chamber_volume_m3 and piston_area_m2, or log the flows"))
    method = (f"free ringing at {peak.freq_hz:.2f} Hz after the friction reversals in the pressures of {peak.log}"
              if peak.ringings else f"spectral peak at {peak.freq_hz:.2f} Hz in the pressures of {peak.log}")
    return PeakBeta(beta=bp, method=method)


def beta_from_peak(mv: MechVector, peak: IntegratedPeak) -> tuple[float, float] | None:
    """The bulk modulus whose 1st integrated (heave) frequency, with the identified mechanics,
    is the peak's (corrected for the valve's leak, :func:`undamped_column_hz`); its error from
    the frequency's by the slope df/dbeta.  None if there is none."""
    from scipy.optimize import brentq

    column = undamped_column_hz(mv, peak)
    if column is None:
        return None
    f_t, f_std = column

    def gap(beta: float) -> float:
        return mv.model.first_integrated_hz(mv.p, beta) - f_t

    try:
        b0 = float(brentq(gap, 1e6, 1e12, xtol=1.0, rtol=1e-10))
    except ValueError:
        return None
    h = 1e-4 * b0
    dfdb = (mv.model.first_integrated_hz(mv.p, b0 + h) - mv.model.first_integrated_hz(mv.p, b0 - h)) / (2 * h)
    if dfdb == 0:
        return b0, float("inf")
    # the mechanics' own errors: beta is the column stiffness m w^2 - k over the geometry, so the
    # mass's relative error enters it whole (a 0.5-mm random log: mass 1.04e4 +- 2.1e4 kg, the
    # peak's beta had been given +-3.4 %, 10 % low at z = -3.1)
    grad = np.zeros(mv.p.size)
    for i in range(mv.p.size):
        if not mv.cov[i, i] > 0:
            continue
        dp = np.zeros(mv.p.size)
        dp[i] = 1e-4 * max(abs(float(mv.p[i])), math.sqrt(float(mv.cov[i, i])))
        dfdp = (mv.model.first_integrated_hz(mv.p + dp, b0) - mv.model.first_integrated_hz(mv.p - dp, b0)) / (2 * dp[i])
        grad[i] = -dfdp / dfdb
    var_mech = float(grad @ mv.cov @ grad) if np.all(np.isfinite(mv.cov)) else float("inf")
    return b0, float(math.sqrt((f_std / dfdb) ** 2 + max(var_mech, 0.0)))


def _heave_mck(mv: MechVector) -> tuple[float, float, float]:
    M, K = mv.model.mechanical(mv.p)
    c = float(mv.C[0, 0]) if np.all(np.isfinite(mv.C)) else 0.0
    return float(M[0, 0]), float(K[0, 0]), c


def _leak_and_column(m: float, c: float, k: float, sp: complex) -> tuple[float, float] | None:
    """(leak rate a, column stiffness K_h) of the heave equation ``(m s^2 + c s + k)(s + a) + K_h s = 0``
    at the pole ``sp`` (linear in a, K_h), None when singular."""
    P = m * sp * sp + c * sp + k
    try:
        a, kh = np.linalg.solve(np.array([[P.real, sp.real], [P.imag, sp.imag]]),
                                -np.array([(P * sp).real, (P * sp).imag]))
    except np.linalg.LinAlgError:
        return None
    return float(a), float(kh)


def undamped_column_hz(mv: MechVector, peak: IntegratedPeak) -> tuple[float, float] | None:
    """The frequency the peak's oil columns would give without the valve's leak, and its std.

    A real valve's pressure-flow coefficient is a leak in series with the oil spring (a
    Maxwell element: stiffness K_h, relaxation rate a = beta K_c / V): it damps the integrated
    mode and softens it, and the pressure spectrum peaks below the damped mode's natural
    frequency.  From the peak's frequency and its width (damping ratio zeta) the pole is
    ``s = w_n (-zeta + i sqrt(1 - zeta^2))`` with ``w_n = w_peak / sqrt(1 - 2 zeta^2)``; the heave
    characteristic equation ``(m s^2 + c s + k)(s + a) + K_h s = 0`` is linear in (a, K_h) and
    gives the column's own stiffness K_h; the frequency returned is ``sqrt((k + K_h) / m)``
    scaled onto the peak (so the full model's brentq sees it).  Half the correction is added to
    the std (the one-element leak model is a simplification).  Without a resolved width, or
    when the inversion is not physical, the peak frequency is returned as it is.  A free ringing
    (``peak.ringings``) goes to :func:`ringing_column_hz` (None when its poles are not a leaky
    column's).
    """
    if peak.ringings:
        return ringing_column_hz(mv, peak)
    f_p, s_p = peak.freq_hz, peak.freq_std_hz
    zeta = peak.damping_ratio
    m, k, c = _heave_mck(mv)
    if zeta is None or not 0.0 < zeta < 0.5 or not m > 0:
        return f_p, s_p
    wp = 2 * math.pi * f_p
    wn = wp / math.sqrt(1 - 2 * zeta**2)
    sp = complex(-zeta * wn, wn * math.sqrt(1 - zeta**2))
    solved = _leak_and_column(m, c, k, sp)
    if solved is None:
        return f_p, s_p
    a, kh = solved
    kh0 = m * wp**2 - k
    if not (a >= 0 and kh > 0 and kh0 > 0):
        return f_p, s_p
    f_t = f_p * math.sqrt((k + kh) / (k + kh0))
    return f_t, math.hypot(s_p * f_t / f_p, 0.5 * (f_t - f_p))


def stroke_factor(geo: Geometry | None, z_m: float) -> float:
    """K_h(0) / K_h(z): the heave columns' stiffness at mid-stroke over the one at displacement
    ``z_m``, each side ``beta A^2 (1 / (V0 - A z) + 1 / (V0 + A z))`` (a single-rod cylinder:
    ``beta (A_a^2 / (V_a - A_a z) + A_b^2 / (V_b + A_b z))``; 1 without the geometry)."""
    if geo is None or z_m == 0.0:
        return 1.0
    chs = [geo.chambers(s) for s in (("left", "right") if geo.dof == 2 else ("left",))]
    if not all(c.areas is not None and c.volumes is not None and min(c.volumes) > 0 for c in chs):
        return 1.0
    at0 = atz = 0.0
    for c in chs:
        (aa, ab), (va, vb) = c.areas or (0.0, 0.0), c.volumes or (1.0, 1.0)
        if c.symmetric:
            at0 += aa * aa / va
            atz += aa * aa / va / max(1.0 - (aa * z_m / va) ** 2, 1e-3)
        else:
            at0 += 0.5 * (aa * aa / va + ab * ab / vb)
            atz += 0.5 * (aa * aa / max(va - aa * z_m, 1e-3 * va) + ab * ab / max(vb + ab * z_m, 1e-3 * vb))
    return float(at0 / atz)


def column_of_pole(mv: MechVector, sp: complex, position_m: float = 0.0) -> float | None:
    """The undamped column frequency [Hz] ``sqrt((k + K_h) / m) / 2 pi`` of a damped integrated
    pole ``sp`` [1/s]: the heave equation ``(m s^2 + c s + k)(s + a) + K_h s = 0`` solved for the
    leak rate a and the column's stiffness K_h (see :func:`undamped_column_hz`), K_h taken back
    to mid-stroke from the (rms) displacement ``position_m`` it rang at (:func:`stroke_factor`).
    A pole less damped than the mechanics' own damping allows (a < 0: a tight valve, the damping
    within its error) is taken without a leak, ``K_h = m |sp|^2 - k``; None when no column fits
    (K_h <= 0)."""
    m, k, c = _heave_mck(mv)
    if not m > 0:
        return None
    solved = _leak_and_column(m, c, k, sp)
    if solved is None:
        return None
    a, kh = solved
    if a < 0:
        kh = m * abs(sp) ** 2 - k
    geo: Any = getattr(mv.model, "geo", None)
    kh *= stroke_factor(geo, position_m)
    if not (kh > 0 and k + kh > 0):
        return None
    return math.sqrt((k + kh) / m) / (2 * math.pi)


def ringing_column_hz(mv: MechVector, peak: IntegratedPeak) -> tuple[float, float] | None:
    """The undamped column frequency and its std from free ringings: each ringing's pole turned
    into a column frequency (:func:`column_of_pole`; the leak differs from step to step, the
    column does not), the median per way of fitting them (background model, window start), the
    mean of those.  The std holds the robust spread over the ringings (over the square root of
    the number of steps), half the spread of the ways and the whole leak correction (the
    one-element leak model is a simplification, and more so here than for a spectral peak: the
    leak grows while the column rings, as the spool opens after the reversal; the mid-stroke
    correction is geometry and adds nothing).  None when most poles are not those of a leaky
    column on the identified mechanics (:func:`column_of_pole`)."""
    from rigid.identify.ringing import robust_std

    meds, spreads, corrs = [], [], []
    for rings in peak.ringings:
        ft = [(column_of_pole(mv, r.pole, r.position_rms_m), r) for r in rings]
        ok = [(f, r) for f, r in ft if f is not None]
        if len(ok) < max(len(rings) // 2, 2):
            return None
        f = np.array([f for f, _ in ok])
        n_steps = len({round(r.step_hz, 6) for _, r in ok})
        meds.append(float(np.median(f)))
        spreads.append(robust_std(f) / math.sqrt(n_steps))
        leak = [(column_of_pole(mv, r.pole) or r.fit.freq_hz) - r.fit.freq_hz for _, r in ok]  # at the pole's place
        corrs.append(float(np.median(leak)))
    f_t = float(np.mean(meds))
    std = math.sqrt(max(spreads) ** 2 + (0.5 * (max(meds) - min(meds))) ** 2 + float(np.mean(corrs)) ** 2)
    own = pooled_sets(peak.ringings)[1]
    widened = math.sqrt(max(peak.freq_std_hz**2 - own**2, 0.0))  # a disagreement with the spectral route
    return f_t, math.hypot(std, widened * f_t / peak.freq_hz)


#: a pressure peak fewer dB above its surroundings is weak: it may be a noise or forced line, not
#: the oil column (the column's own peak stands 30-37 dB out on simulated 10-60 s plant sweeps)
PEAK_WEAK_DB = 15.0
#: the shortest log whose pressure peak is read as the oil column's when it disagrees with the
#: continuity fit [s] (simulated 1-7 Hz plant sweeps: every 30-s and 60-s log agreed, a 10-s one
#: did not)
PEAK_LOG_MIN_S = 30.0


def cross_check(column: OilColumn, hyd: Mapping[str, SideHydraulics], mv: MechVector,
                durations_s: Mapping[str, float] | None = None) -> CrossCheck:
    """The 1st integrated (heave) mode from the continuity fit against the pressure peak (a
    free ringing as its undamped column frequency: its damped frequency is lowered by the
    valve's leak by more than its small error).

    ``durations_s``: each log's length [s] by name.  A disagreement on a log shorter than
    :data:`PEAK_LOG_MIN_S`, or with a peak weaker than :data:`PEAK_WEAK_DB`, says the log cannot
    support the peak (and the length that would do); only a clear peak on a long log points at
    the rig file's chamber volume.
    """
    peak = column.peak
    if peak is None:
        return CrossCheck()
    heave_int = [(m.freq_hz, m.freq_std_hz or 0.0) for m in column.integrated
                 if m.dof == "heave" and m.freq_hz is not None]
    if peak.ringings and mv.model.sel:
        col = ringing_column_hz(mv, peak)
        if col is not None:
            peak = replace(peak, freq_hz=col[0], freq_std_hz=col[1])
    base = CrossCheck(peak_hz=peak.freq_hz, peak_std_hz=peak.freq_std_hz, peak_log=peak.log)
    if not (heave_int and hyd):  # the peak is the 1st integrated (heave) mode
        return base
    f_c, s_c = heave_int[0]
    z = (peak.freq_hz - f_c) / math.hypot(peak.freq_std_hz, s_c) if (peak.freq_std_hz or s_c) else 0.0
    note = None
    if abs(z) >= 3:
        note = _disagreement(f_c, peak, z, (durations_s or {}).get(peak.log))
    return replace(base, continuity_hz=f_c, continuity_std_hz=s_c, z=z, note=note)


def _disagreement(f_c: float, peak: IntegratedPeak, z: float, duration_s: float | None) -> str:
    """The note when the continuity fit and the pressure peak disagree: what the log cannot
    support (too short, a weak peak), else the rig file's chamber volume."""
    head = (f"the 1st integrated mode from the continuity fit ({f_c:.2f} Hz) and the pressure peak "
            f"({peak.freq_hz:.2f} Hz in {peak.log}) disagree (z = {z:.1f})")
    short = duration_s is not None and duration_s < PEAK_LOG_MIN_S
    weak = math.isfinite(peak.prominence_db) and peak.prominence_db < PEAK_WEAK_DB
    if short or weak:
        why = []
        if short:
            why.append(f"the log is {duration_s:.0f} s long, too short for a pressure peak")
        if weak:
            why.append(f"the peak stands only {peak.prominence_db:.0f} dB above its surroundings "
                       f"(the oil column's stands {PEAK_WEAK_DB:.0f} dB or more)")
        return (head + ": " + ", and ".join(why) + "; the continuity fit (logged flows) stands, the rig file is "
                f"not in question; a sweep of {PEAK_LOG_MIN_S:.0f} s or longer gives a peak that can confirm it")
    return head + "; check chamber_volume_m3 in the rig file ([cylinder] or [cylinder.left] / [cylinder.right])"
