"""Identified modes: eigen-solutions of the identified M, K (and K + K_h), with standard errors
by the delta method (numerical gradients of each frequency against the parameters).

:func:`mech_vector` turns the equation-of-motion fit into the parameter vector of the modes
(:class:`MechVector`, with the :class:`ModalModel` that builds M, K from it);
:func:`mechanical_modes` and :func:`integrated_modes` (given a bulk modulus per side) solve them.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt
import scipy.linalg

from rigid.exceptions import IdentificationError, ModalInputError, check_pencil

if TYPE_CHECKING:  # pragma: no cover
    from rigid.identify._prep import Geometry
    from rigid.identify.hydraulics import SideHydraulics
    from rigid.identify.mechanics import MechanicsFit

__all__ = ["IdentifiedMode", "solve_modes", "hydraulic_matrix", "ModalModel", "MechVector", "mech_vector",
           "mechanical_modes", "integrated_modes", "null_mode", "missing_directions", "sorted_modes", "sides_of"]

FloatArray = npt.NDArray[np.float64]
TWO_PI = 2 * math.pi


@dataclass(frozen=True, slots=True, kw_only=True)
class IdentifiedMode:
    """One identified mode (docs/contract.md section 4 ``modes`` entry).

    ``freq_hz`` is None when the logs cannot determine it; ``reason`` then says why and what
    to do.
    """

    kind: str
    dof: str
    freq_hz: float | None
    freq_std_hz: float | None
    damping_ratio: float | None
    shape: dict[str, float] = field(default_factory=dict)
    excited_by: tuple[str, ...] = ()
    reason: str | None = None
    method: str = ""

    def to_json(self) -> dict[str, Any]:
        d: dict[str, Any] = {"freq_hz": self.freq_hz, "freq_std_hz": self.freq_std_hz, "damping_ratio": self.damping_ratio,
                             "dof": self.dof, "shape": dict(self.shape), "excited_by": list(self.excited_by)}
        if self.reason:
            d["reason"] = self.reason
        if self.method:
            d["method"] = self.method
        return d


def hydraulic_matrix(kh_left: float, kh_right: float, l1: float, l2: float) -> FloatArray:
    B = np.array([[1.0, 1.0], [-l1, l2]])
    out: FloatArray = B @ np.diag([kh_left, kh_right]) @ B.T
    return out


def _eig(M: FloatArray, K: FloatArray) -> tuple[FloatArray, FloatArray]:
    w2, V = scipy.linalg.eigh(K, M)
    return w2, V


def _not_solvable(M: FloatArray, K: FloatArray) -> str:
    """Why the eigenproblem of ``(M, K)`` has no meaningful solution ("" when it has one)."""
    if not (np.all(np.isfinite(M)) and np.all(np.isfinite(K))):
        return "a mass or stiffness it needs was not determined"
    if np.any(np.linalg.eigvalsh(0.5 * (M + M.T)) <= 0):
        return "the identified mass matrix is not positive definite (mass or inertia <= 0)"
    return ""


def _freqs_or_nan(M: FloatArray, K: FloatArray) -> FloatArray:
    """Frequencies of a perturbed pencil (NaN where it has none: no usable standard error)."""
    try:
        check_pencil(M, K, "modes")
    except ModalInputError:
        return np.full(M.shape[0], np.nan)
    return np.sqrt(np.clip(_eig(M, K)[0], 0, None)) / TWO_PI


def _damping(M: FloatArray, C: FloatArray, K: FloatArray, freqs: FloatArray) -> list[float | None]:
    n = M.shape[0]
    if not np.all(np.isfinite(C)):
        return [None] * len(freqs)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-np.linalg.solve(M, K), -np.linalg.solve(M, C)]])
    lam = np.linalg.eigvals(A)
    lam = lam[lam.imag > 1e-9]
    out: list[float | None] = []
    for f in freqs:
        if lam.size == 0:
            out.append(None)
            continue
        j = int(np.argmin(np.abs(np.abs(lam) - TWO_PI * f)))
        out.append(float(-lam[j].real / abs(lam[j])))
    return out


def solve_modes(p: FloatArray, cov: FloatArray, build: Callable[[FloatArray], tuple[FloatArray, FloatArray]], *,
                kind: str, l_ref: float, single: str = "heave", excited_by: Mapping[str, tuple[str, ...]],
                C: FloatArray | None = None) -> list[IdentifiedMode]:
    """Modes of M(p), K(p) = build(p) with frequency stds from the parameter covariance.

    ``build(p) -> (M, K)``; ``cov`` is the covariance of ``p``.

    A pencil without a meaningful solution (a mass or stiffness not determined, a mass matrix
    that is not positive definite) gives modes with ``freq_hz=None`` and the reason, never an
    exception: such data are reported, not crashed on.
    """
    M, K = build(p)
    n = M.shape[0]
    why = _not_solvable(M, K)
    if why:
        names = [single] if n == 1 else ["heave", "pitch"]
        return [IdentifiedMode(kind=kind, dof=d, freq_hz=None, freq_std_hz=None, damping_ratio=None,
                               excited_by=excited_by.get(d, ()), reason=why) for d in names]
    w2, V = _eig(M, K)
    freqs = np.sqrt(np.clip(w2, 0, None)) / TWO_PI
    # delta method: df_i/dp_j by central differences
    G = np.zeros((n, p.size))
    for j in range(p.size):
        h = 1e-6 * max(abs(p[j]), 1e-12)
        pp, pm = p.copy(), p.copy()
        pp[j] += h
        pm[j] -= h
        fp = _freqs_or_nan(*build(pp))
        fm = _freqs_or_nan(*build(pm))
        G[:, j] = (fp - fm) / (2 * h)
    fstd = np.sqrt(np.clip(np.einsum("ij,jk,ik->i", G, cov, G), 0, None))
    zetas = _damping(M, C, K, freqs) if C is not None else [None] * n
    modes = []
    for i in range(n):
        v = V[:, i]
        if n == 1:  # one coordinate only: a 1-DoF rig, or one direction of a 2-DoF rig
            dof, shape = single, ({"z": 1.0} if single == "heave" else {"theta": 1.0})
        elif abs(v[0]) >= abs(v[1]) * l_ref:
            dof, shape = "heave", {"z": 1.0, "theta": float(v[1] / v[0])}
        else:
            dof, shape = "pitch", {"z": float(v[0] / v[1]), "theta": 1.0}
        modes.append(IdentifiedMode(kind=kind, dof=dof, freq_hz=float(freqs[i]), freq_std_hz=float(fstd[i]),
                                    damping_ratio=zetas[i], shape=shape, excited_by=excited_by.get(dof, ())))
    return modes


def sides_of(dof: int) -> tuple[str, ...]:
    """The cylinders of a ``dof`` rig."""
    return ("left", "right") if dof == 2 else ("left",)


def _given(x: float | None, what: str) -> float:
    if x is None:
        raise IdentificationError(f"the rig file gives no {what}: the oil columns' stiffness needs it")
    return float(x)


def _kh(beta: float, geo: Geometry, side: str) -> float:
    """The oil columns' stiffness of ``side`` at mid-stroke (per chamber: single-rod cylinders)."""
    ch = geo.chambers(side)
    _given(None if ch.areas is None else 1.0, "piston area (piston_area_m2)")
    _given(None if ch.volumes is None else 1.0, "chamber volume (chamber_volume_m3)")
    return float(ch.hydraulic_stiffness(beta))  # type: ignore[arg-type] # both known (checked above)


@dataclass(frozen=True, slots=True, kw_only=True)
class ModalModel:
    """How the identified parameter vector becomes (M, K) on the coordinates the logs excite.

    ``p`` is ``(m, J, k_zz, k_zt, k_tt)`` (2-DoF) or ``(m, k)`` (1-DoF), optionally followed by
    one bulk modulus per side (integrated modes); ``sel`` lists the coordinates kept (0 heave,
    1 pitch).
    """

    geo: Geometry
    sel: tuple[int, ...]
    n_mech: int

    def reduce(self, A: FloatArray) -> FloatArray:
        return A[np.ix_(self.sel, self.sel)]

    def mechanical(self, pv: FloatArray) -> tuple[FloatArray, FloatArray]:
        if self.geo.dof == 1:
            return np.array([[pv[0]]]), np.array([[pv[1]]])
        M = np.diag([pv[0], pv[1] if pv[1] > 0 else 1.0])
        K = np.array([[pv[2], pv[3]], [pv[3], pv[4]]])
        return self.reduce(M), self.reduce(K)

    def hydraulic(self, beta_left: float, beta_right: float) -> FloatArray:
        """The oil columns' stiffness on the full coordinates (1x1 or 2x2)."""
        g = self.geo
        kl = _kh(beta_left, g, "left")
        if g.dof == 1:
            return np.array([[kl]])
        return hydraulic_matrix(kl, _kh(beta_right, g, "right"),
                                g.arm_left_m, g.arm_right_m)

    def integrated(self, pv: FloatArray) -> tuple[FloatArray, FloatArray]:
        M, K = self.mechanical(pv[: self.n_mech])
        bl = float(pv[self.n_mech])
        if self.geo.dof == 1:
            return M, K + _kh(bl, self.geo, "left")
        return M, K + self.reduce(self.hydraulic(bl, float(pv[self.n_mech + 1])))

    def first_integrated_hz(self, p: FloatArray, beta: float) -> float:
        """The lowest integrated frequency with one bulk modulus on every side [Hz]."""
        M, K = self.integrated(np.concatenate([p, [beta] * len(sides_of(self.geo.dof))]))
        w2 = scipy.linalg.eigh(K, M, eigvals_only=True)
        return float(np.sqrt(max(float(np.min(w2)), 0.0)) / TWO_PI)


@dataclass(frozen=True, slots=True, kw_only=True)
class MechVector:
    """The mechanics' parameter vector for the modes, its covariance and what is excited."""

    p: FloatArray
    cov: FloatArray
    heave_ok: bool
    pitch_ok: bool
    model: ModalModel
    C: FloatArray
    K_full: FloatArray
    excited: Mapping[str, tuple[str, ...]]

    @property
    def single(self) -> str:
        """The direction of a mode computed with one coordinate alone."""
        return "pitch" if self.model.sel == (1,) else "heave"


def mech_vector(mech: MechanicsFit, geo: Geometry) -> MechVector:
    """Values (known or fitted) and covariance of the mass and stiffness columns."""
    dof = geo.dof
    fit = mech.fit
    names = ["m", "J", "kzz", "kzt", "ktt"] if dof == 2 else ["m", "k"]
    p = np.zeros(len(names))
    cov = np.zeros((len(names), len(names)))
    for i, n in enumerate(names):
        if n in mech.known:
            p[i] = mech.known[n]
        elif n in fit.names:
            p[i] = fit.get(n)[0]
    free = [i for i, n in enumerate(names) if n in fit.names and n not in mech.known]
    idx = [fit.names.index(names[i]) for i in free]
    cov[np.ix_(free, free)] = fit.cov[np.ix_(idx, idx)]
    heave_ok = "m" not in mech.undetermined
    pitch_ok = dof == 2 and "J" not in mech.undetermined
    sel = ((0,) if heave_ok else ()) if dof == 1 else tuple(c for c, ok in ((0, heave_ok), (1, pitch_ok)) if ok)
    model = ModalModel(geo=geo, sel=sel, n_mech=len(names))
    _, K_, C_ = mech.matrices()
    return MechVector(p=p, cov=cov, heave_ok=heave_ok, pitch_ok=pitch_ok, model=model,
                      C=model.reduce(C_) if dof == 2 else C_, K_full=K_,
                      excited={k: tuple(v) for k, v in mech.excited_by.items()})


def null_mode(kind: str, dof: str, reason: str, excited: Mapping[str, tuple[str, ...]]) -> IdentifiedMode:
    return IdentifiedMode(kind=kind, dof=dof, freq_hz=None, freq_std_hz=None, damping_ratio=None,
                          shape={}, excited_by=excited.get(dof, ()), reason=reason)


def missing_directions(mech: MechanicsFit, mv: MechVector) -> list[tuple[str, str]]:
    """(direction, reason) for the directions the logs do not excite."""
    missing = []
    if not mv.heave_ok:
        missing.append(("heave", str(mech.undetermined["m"])))
    if mv.model.geo.dof == 2 and not mv.pitch_ok:
        missing.append(("pitch", str(mech.undetermined["J"])))
    return missing


def mechanical_modes(mech: MechanicsFit, mv: MechVector) -> list[IdentifiedMode]:
    """Eigen-solutions of the identified M, K; null where there is no spring (or no excitation)."""
    out: list[IdentifiedMode] = []
    geo = mv.model.geo
    dof = geo.dof
    if mv.model.sel:
        for m in solve_modes(mv.p, mv.cov, mv.model.mechanical, kind="mechanical", l_ref=geo.l_ref_m,
                             excited_by=mv.excited, C=mv.C, single=mv.single):
            kcol = "k" if dof == 1 else ("kzz" if m.dof == "heave" else "ktt")
            kv, ks = mech.value(kcol)
            if kv is None or kv <= 3.0 * (ks or 0.0) or m.freq_hz is None or m.freq_hz < 0.05:
                out.append(null_mode("mechanical", m.dof, (
                    f"no spring stiffness detected ({kcol} = {kv:.4g} +- {ks or 0.0:.2g}): a rig without springs has "
                    "no mechanical mode" if kv is not None else "stiffness not determined"), mv.excited))
            else:
                if len(mv.model.sel) == 1 and dof == 2:
                    m = reduced(m, mv.K_full, geo.l_ref_m)
                out.append(m)
    out += [null_mode("mechanical", d, r, mv.excited) for d, r in missing_directions(mech, mv)]
    return out


def integrated_modes(mv: MechVector, hyd: Mapping[str, SideHydraulics], betas: Mapping[str, tuple[float, float]],
                     method: str) -> list[IdentifiedMode]:
    """Eigen-solutions of M, K + K_h with the bulk modulus of each side and its error."""
    geo = mv.model.geo
    sides = sides_of(geo.dof)
    p, model = mv.p, mv.model
    pb = np.concatenate([p, [betas[s][0] for s in sides]])
    cb = np.zeros((pb.size, pb.size))
    cb[: p.size, : p.size] = mv.cov
    for j, s in enumerate(sides):
        cb[p.size + j, p.size + j] = betas[s][1] ** 2
    Mi, _ = model.integrated(pb)
    modes = solve_modes(pb, cb, model.integrated, kind="integrated", l_ref=geo.l_ref_m, excited_by=mv.excited,
                        C=mv.C, single=mv.single)
    zetas = _integrated_damping(Mi, mv.C, geo, list(model.sel), hyd, betas, [m.freq_hz for m in modes],
                                model.mechanical(p)[1])
    modes = [replace(m, method=method, damping_ratio=z) for m, z in zip(modes, zetas)]
    if len(model.sel) == 1 and geo.dof == 2:
        Kh_full = model.hydraulic(betas["left"][0], betas["right"][0])
        modes = [reduced(m, mv.K_full + Kh_full, geo.l_ref_m) for m in modes]
    return modes


def sorted_modes(modes: list[IdentifiedMode]) -> tuple[IdentifiedMode, ...]:
    """Ascending in frequency, the undetermined ones last."""
    key = {"heave": 0, "pitch": 1}
    return tuple(sorted(modes, key=lambda m: (m.freq_hz is None, m.freq_hz or 0.0, key[m.dof])))


def reduced(m: IdentifiedMode, K: FloatArray, l_ref: float) -> IdentifiedMode:
    """A mode computed with one direction alone: corrected for the coupling it ignores, and its
    error widened by the size of that correction.

    The neglected heave-pitch coupling pushes the two frequencies apart by a relative amount of
    about (e / r)^2 / 2, with e = k_zt / k_zz the offset of the elastic centre and r ~ l_ref (a
    proxy for the radius of gyration).  On a mold oscillator the pitch modes lie above the heave
    ones: the heave mode found alone is lowered by that amount, the pitch mode raised, and the
    same amount is added to the standard error (the estimate of the shift is uncertain by its own
    size).  Checked on the plant preset's heave log: the heave-alone mechanical mode is 0.27 %
    above the coupled one (estimate 0.30 %), the integrated 0.029 % (estimate 0.021 %); the
    calibrated model, which couples, then agrees with the analysis within its error.  When the
    heave stiffness is not determined at all (a pitch sweep alone), the coupling is barely
    determined either: the pitch mode's shift is then only added to the error, not applied.
    """
    # each direction's shift needs the coupling and its own stiffness only (a pitch sweep leaves
    # k_zz undetermined, NaN: the pitch mode was reported uncorrected, its error 13x too small)
    own = K[0, 0] if m.dof == "heave" else K[1, 1]
    if not np.all(np.isfinite([own, K[0, 1]])) or own == 0 or m.freq_hz is None:
        return m
    rel = (K[0, 1] / own / l_ref) ** 2 if m.dof == "heave" else (K[0, 1] * l_ref / own) ** 2
    shift = 0.5 * rel * m.freq_hz
    std = float(np.hypot(m.freq_std_hz or 0.0, shift))
    other = "pitch" if m.dof == "heave" else "heave"
    if m.dof == "pitch" and not np.isfinite(K[0, 0]):
        # a pitch sweep alone (heave not determined at all): its coupling is barely determined
        # either, so the shift is not applied, only added to the error (applied, it moved a
        # rigid-simulator pitch sweep's mode +0.5-1 % off the joint analysis' value; on a heave
        # sweep alone the applied shift matches the coupled model, see above)
        return replace(m, freq_std_hz=std, method=(m.method + "; " if m.method else "")
                       + f"{m.dof} alone ({other} not determined; the coupling's possible shift is in the error)")
    freq = m.freq_hz - shift if m.dof == "heave" else m.freq_hz + shift
    return replace(m, freq_hz=float(freq), freq_std_hz=std, method=(m.method + "; " if m.method else "")
                   + f"{m.dof} alone ({other} not determined; corrected for the coupling, which widens the error)")


def _integrated_damping(M: FloatArray, C: FloatArray, geo: Geometry, sel: list[int],
                        hyd: Mapping[str, SideHydraulics], betas: Mapping[str, tuple[float, float]],
                        freqs: list[float | None], K_red: FloatArray) -> list[float | None]:
    """Damping ratios of the integrated modes from the linearised mechanics + oil columns
    (leakage included where it was identified)."""
    from rigid.model.modes import hydraulic_state_matrices

    if not (np.all(np.isfinite(C)) and np.all(np.isfinite(M)) and np.all(np.isfinite(K_red))) or None in freqs:
        return [None] * len(freqs)
    Bq = np.array([[1.0, 1.0], [-geo.arm_left_m, geo.arm_right_m]])[sel, :] if geo.dof == 2 else np.array([[1.0]])
    cyl = []
    for s in sides_of(geo.dof):
        ch = geo.chambers(s)
        ci = ce = 0.0
        if s in hyd:
            ci = max(hyd[s].fit.get("c_int")[0], 0.0)
            ce = max(hyd[s].fit.get("c_ext")[0], 0.0)
        cyl.append((_given(ch.area_a_m2, "piston area"), _given(ch.area_b_m2, "piston area"),
                    _given(ch.volume_a_m3, "chamber volume"), _given(ch.volume_b_m3, "chamber volume"),
                    betas[s][0], ci, ce))
    A, _ = hydraulic_state_matrices(M, K_red, C, Bq, cyl)
    lam = np.linalg.eigvals(A)
    lam = lam[lam.imag > 1e-6]
    out: list[float | None] = []
    for f in freqs:
        if lam.size == 0 or f is None:
            out.append(None)
            continue
        j = int(np.argmin(np.abs(np.abs(lam) - TWO_PI * f)))
        out.append(float(-lam[j].real / abs(lam[j])))
    return out
