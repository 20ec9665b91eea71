"""Identified modes: eigen-solutions of the identified M, K (and K + K_h), with standard errors
by the delta method (numerical gradients of each frequency against the parameters)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt
import scipy.linalg

from rigid.exceptions import ModalInputError, check_pencil

__all__ = ["IdentifiedMode", "solve_modes", "hydraulic_matrix"]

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
    shape: dict = field(default_factory=dict)
    excited_by: tuple[str, ...] = ()
    reason: str | None = None
    method: str = ""

    def to_json(self) -> dict:
        d = {"freq_hz": self.freq_hz, "freq_std_hz": self.freq_std_hz, "damping_ratio": self.damping_ratio,
             "dof": self.dof, "shape": dict(self.shape), "excited_by": list(self.excited_by)}
        if self.reason:
            d["reason"] = self.reason
        if self.method:
            d["method"] = self.method
        return d


def hydraulic_matrix(kh_left: float, kh_right: float, l1: float, l2: float) -> FloatArray:
    B = np.array([[1.0, 1.0], [-l1, l2]])
    return B @ np.diag([kh_left, kh_right]) @ B.T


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


def solve_modes(p: FloatArray, cov: FloatArray, build, *, kind: str, l_ref: float, single: str = "heave",  # noqa: ANN001 - ``build``: a callable p -> (M, K)
                excited_by: dict[str, tuple[str, ...]], C: FloatArray | None = None) -> list[IdentifiedMode]:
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
