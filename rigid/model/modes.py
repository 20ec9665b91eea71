"""Natural frequencies, damping ratios and mode shapes; the linearised model as a state space.

1-DoF (paper eqs. 6-7): omega_mech = sqrt(k/m), omega_hyd = sqrt(k_h/m),
omega_int = sqrt((k_h + k)/m), k_h = 2 beta A^2 / V0.

2-DoF (docs/design.md section 2.3): mechanical modes from eig(M^-1 K); integrated modes from
eig(M^-1 (K + K_h)), K_h = B diag(k_hL, k_hR) B^T, B = [[1, 1], [-l_h1, l_h2]].  Mode shapes
say whether a mode is heave (z) or pitch (theta) dominated: theta is compared after scaling by
the mean cylinder arm, so both are piston displacements in metres.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from types import MappingProxyType
from typing import Literal, Mapping, Sequence

import numpy as np
import numpy.typing as npt
import scipy.linalg

from rigid.exceptions import check_pencil
from rigid.model.params import Oscillator1DoF, Oscillator2DoF

__all__ = [
    "Mode",
    "ModeSet",
    "modes",
    "mechanical_modes",
    "integrated_modes",
    "hydraulic_stiffness_matrix",
    "natural_frequencies_1dof",
    "linearize",
    "frequency_response",
    "swept_flow_response",
    "hydraulic_state_matrices",
]

Oscillator = Oscillator1DoF | Oscillator2DoF
TWO_PI = 2.0 * math.pi


@dataclass(frozen=True, slots=True, kw_only=True)
class Mode:
    """One natural mode.

    Attributes
    ----------
    kind : {"mechanical", "integrated"}
    freq_hz : float
        Undamped natural frequency [Hz].
    damping_ratio : float
        From the damped (linearised) eigenvalue nearest this mode; viscous friction, spring
        damping and leakage included, Coulomb friction not (it has no linear equivalent).
    dof : {"heave", "pitch"}
        The dominant coordinate.
    shape : Mapping[str, float]
        Eigenvector, normalised so the dominant coordinate is 1 (``z`` in m, ``theta`` in rad).
    """

    kind: str
    freq_hz: float
    damping_ratio: float
    dof: str
    shape: Mapping[str, float]

    def to_json(self) -> dict:
        return {"freq_hz": float(self.freq_hz), "damping_ratio": float(self.damping_ratio),
                "dof": self.dof, "shape": {k: float(v) for k, v in self.shape.items()}}


@dataclass(frozen=True, slots=True, kw_only=True)
class ModeSet:
    """Mechanical and integrated modes, each ascending in frequency."""

    mechanical: tuple[Mode, ...]
    integrated: tuple[Mode, ...]

    def to_json(self) -> dict:
        return {"modes": {"mechanical": [m.to_json() for m in self.mechanical],
                          "integrated": [m.to_json() for m in self.integrated]}}

    def summary(self) -> str:
        lines = []
        for kind, ms in (("mechanical", self.mechanical), ("integrated", self.integrated)):
            if not ms:
                lines.append(f"{kind:>10}: none (no spring stiffness)" if kind == "mechanical" else f"{kind:>10}: none")
            for i, m in enumerate(ms, 1):
                lines.append(f"{kind:>10} {i}: {m.freq_hz:9.4f} Hz  zeta = {m.damping_ratio:.4f}  ({m.dof})")
        return "\n".join(lines)


def _coupling(osc: Oscillator) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """M, K (springs), C (spring packs + viscous friction), B for either model."""
    if isinstance(osc, Oscillator1DoF):
        M = np.array([[osc.mass_kg]])
        K = np.array([[osc.spring.stiffness_N_per_m]])
        C = np.array([[osc.spring.damping_Ns_per_m + osc.friction.viscous_Ns_per_m]])
        B = np.array([[1.0]])
        return M, K, C, B
    B = osc.B
    cv = np.diag([osc.friction_left.viscous_Ns_per_m, osc.friction_right.viscous_Ns_per_m])
    return osc.M, osc.K, osc.C + B @ cv @ B.T, B


def hydraulic_stiffness_matrix(osc: Oscillator) -> npt.NDArray[np.float64]:
    """K_h = B diag(k_h per cylinder) B^T [N/m, N, N m/rad] at mid-stroke."""
    _, _, _, B = _coupling(osc)
    kh = np.diag([c.hydraulic_stiffness_N_per_m for c in osc.cylinders])
    return B @ kh @ B.T


def natural_frequencies_1dof(osc: Oscillator1DoF) -> dict[str, float]:
    """Paper eq. 7: ``mechanical_hz``, ``hydraulic_hz``, ``integrated_hz`` (NaN if no spring)."""
    m = osc.mass_kg
    k = osc.spring.stiffness_N_per_m
    kh = osc.cylinder.hydraulic_stiffness_N_per_m
    return {
        "mechanical_hz": math.sqrt(k / m) / TWO_PI if k > 0 else float("nan"),
        "hydraulic_hz": math.sqrt(kh / m) / TWO_PI,
        "integrated_hz": math.sqrt((kh + k) / m) / TWO_PI,
    }


def _shape(vec: np.ndarray, osc: Oscillator) -> tuple[str, dict[str, float]]:
    if vec.size == 1:
        return "heave", {"z": 1.0}
    l_ref = 0.5 * (osc.arm_left_m + osc.arm_right_m)  # type: ignore[union-attr]
    z, th = float(vec[0]), float(vec[1])
    if abs(z) >= abs(th) * l_ref:
        return "heave", {"z": 1.0, "theta": th / z}
    return "pitch", {"z": z / th, "theta": 1.0}


def _damped_ratios(A: np.ndarray, freqs_hz: np.ndarray) -> np.ndarray:
    """Damping ratio of the eigenvalue of A nearest each undamped frequency."""
    lam = np.linalg.eigvals(A)
    lam = lam[lam.imag > 1e-9]
    out = np.full(freqs_hz.size, float("nan"))
    for i, f in enumerate(freqs_hz):
        if lam.size == 0:
            break
        j = int(np.argmin(np.abs(np.abs(lam) - TWO_PI * f)))
        out[i] = float(-lam[j].real / abs(lam[j]))
    return out


def _modes(osc: Oscillator, Ktot: np.ndarray, kind: str, A_damped: np.ndarray) -> tuple[Mode, ...]:
    M = _coupling(osc)[0]
    check_pencil(M, Ktot, f"{kind} modes of {osc.name}")  # a clear error, never a NaN from eigh
    w2, vecs = scipy.linalg.eigh(Ktot, M)
    scale = max(float(np.max(np.abs(np.diag(Ktot)) / np.diag(M))), 1e-300)
    keep = w2 > 1e-10 * scale
    w2, vecs = w2[keep], vecs[:, keep]
    freqs = np.sqrt(w2) / TWO_PI
    zetas = _damped_ratios(A_damped, freqs)
    out = []
    for f, zeta, v in zip(freqs, zetas, vecs.T):
        dof, shape = _shape(v, osc)
        out.append(Mode(kind=kind, freq_hz=float(f), damping_ratio=float(zeta), dof=dof,
                        shape=MappingProxyType(shape)))
    return tuple(out)


def mechanical_modes(osc: Oscillator) -> tuple[Mode, ...]:
    """Modes of mass and springs alone (oil column removed); empty without springs."""
    M, K, C, _ = _coupling(osc)
    n = M.shape[0]
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-np.linalg.solve(M, K), -np.linalg.solve(M, C)]])
    return _modes(osc, K, "mechanical", A)


def integrated_modes(osc: Oscillator) -> tuple[Mode, ...]:
    """Modes of mass, springs and oil columns together (the cylinders' chambers closed)."""
    _, K, _, _ = _coupling(osc)
    A = linearize(osc, kind="integrated", as_arrays=True)[0]
    return _modes(osc, K + hydraulic_stiffness_matrix(osc), "integrated", A)


def modes(osc: Oscillator) -> ModeSet:
    """All modes of a model."""
    return ModeSet(mechanical=mechanical_modes(osc), integrated=integrated_modes(osc))


def hydraulic_state_matrices(M: np.ndarray, K: np.ndarray, C: np.ndarray, Bq: np.ndarray,
                             cylinders: Sequence[tuple[float, ...]]
                             ) -> tuple[np.ndarray, np.ndarray]:
    """State matrices (A, B) of mechanics + oil columns linearised at mid-stroke.

    States (q, q', P_A1, P_B1, P_A2, P_B2, ...), inputs (Q_A1, Q_B1, ...).  ``cylinders`` holds
    (A, V0, beta, C_int, C_ext) per cylinder, in the columns' order of ``Bq``, or per chamber
    (A_a, A_b, V_a, V_b, beta, C_int, C_ext) (a single-rod cylinder).
    """
    n = M.shape[0]
    nc = Bq.shape[1]
    Minv = np.linalg.inv(M)
    ns = 2 * n + 2 * nc
    A = np.zeros((ns, ns))
    B = np.zeros((ns, 2 * nc))
    A[:n, n:2 * n] = np.eye(n)
    A[n:2 * n, :n] = -Minv @ K
    A[n:2 * n, n:2 * n] = -Minv @ C
    for j, cyl in enumerate(cylinders):
        if len(cyl) == 5:
            a, v0, beta, ci, ce = cyl
            a_b, v_b = a, v0
        else:
            a, a_b, v0, v_b, beta, ci, ce = cyl
        ia, ib = 2 * n + 2 * j, 2 * n + 2 * j + 1
        # force of cylinder j: A_b P_B - A_a P_A, mapped by column j of Bq
        A[n:2 * n, ia] = -Minv @ Bq[:, j] * a
        A[n:2 * n, ib] = Minv @ Bq[:, j] * a_b
        g, g_b = beta / v0, beta / v_b
        # piston velocity of cylinder j = Bq[:, j] . q'
        A[ia, n:2 * n] = g * a * Bq[:, j]
        A[ib, n:2 * n] = -g_b * a_b * Bq[:, j]
        A[ia, ia] = -g * (ci + ce)
        A[ia, ib] = g * ci
        A[ib, ib] = -g_b * (ci + ce)
        A[ib, ia] = g_b * ci
        B[ia, 2 * j] = g
        B[ib, 2 * j + 1] = g_b
    return A, B


def linearize(osc: Oscillator, *, kind: Literal["integrated", "mechanical"] = "integrated",  # noqa: ANN201 - control.StateSpace or a tuple of arrays; control is imported inside
              as_arrays: bool = False):  # control.StateSpace, or a tuple of arrays
    """The model linearised about mid-stroke, as a :class:`control.StateSpace`.

    ``kind="integrated"``: states (q, q', chamber pressures), inputs the entrance flows
    (Q_A, Q_B per cylinder) [m^3/s], outputs piston displacements [m] and chamber pressures
    [Pa].  ``kind="mechanical"``: states (q, q'), inputs the cylinder forces [N], outputs the
    piston displacements.  Coulomb friction is left out (not linearisable); viscous friction,
    spring damping and leakage are in.  Its oscillatory poles are the damped modes.

    With ``as_arrays=True`` returns (A, B, C, D) instead (no python-control needed).
    """
    if kind not in ("integrated", "mechanical"):
        from rigid.exceptions import ParameterError

        raise ParameterError("kind", kind, "'integrated' or 'mechanical'", "linearize")
    M, K, C, Bq = _coupling(osc)
    n = M.shape[0]
    nc = Bq.shape[1]
    Minv = np.linalg.inv(M)
    if kind == "mechanical":
        A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ K, -Minv @ C]])
        B = np.vstack([np.zeros((n, nc)), Minv @ Bq])
        Cm = np.hstack([Bq.T, np.zeros((nc, n))])
        D = np.zeros((nc, nc))
    else:
        cyl = [(c.piston_area_m2, c.chamber_b[0], c.chamber_volume_m3, c.chamber_b[1], c.bulk_modulus_Pa,
                c.leakage_internal_m5_per_Ns, c.leakage_external_m5_per_Ns) if c.single_rod
               else (c.piston_area_m2, c.chamber_volume_m3, c.bulk_modulus_Pa, c.leakage_internal_m5_per_Ns,
                     c.leakage_external_m5_per_Ns) for c in osc.cylinders]
        A, B = hydraulic_state_matrices(M, K, C, Bq, cyl)
        ns = A.shape[0]
        Cm = np.zeros((nc + 2 * nc, ns))
        Cm[:nc, :n] = Bq.T
        Cm[nc:, 2 * n:] = np.eye(2 * nc)
        D = np.zeros((3 * nc, 2 * nc))
    if as_arrays:
        return A, B, Cm, D
    import control

    return control.ss(A, B, Cm, D)


def frequency_response(osc: Oscillator, freq_hz: npt.ArrayLike, *,
                       kind: Literal["integrated", "mechanical"] = "integrated") -> npt.NDArray[np.complex128]:
    """``H(f) = C (j 2 pi f I - A)^-1 B + D`` of :func:`linearize` (the same states, inputs and
    outputs), shape ``(n_freq, n_outputs, n_inputs)``: what MATLAB's ``freqresp`` gives."""
    A, B, C, D = linearize(osc, kind=kind, as_arrays=True)
    f = np.atleast_1d(np.asarray(freq_hz, dtype=float))
    eye = np.eye(A.shape[0])
    X = np.linalg.solve((1j * TWO_PI * f)[:, None, None] * eye[None] - A[None], np.broadcast_to(B, (f.size, *B.shape)))
    out: npt.NDArray[np.complex128] = (C[None] @ X + D[None]).astype(np.complex128)
    return out


def swept_flow_response(osc: Oscillator, freq_hz: npt.ArrayLike, coordinate: Literal["heave", "pitch"] = "heave"
                        ) -> npt.NDArray[np.complex128]:
    """The swept coordinate per net entrance flow of the linearised model [m per m^3/s], shape
    ``(n_freq,)``: heave (the mean piston displacement) when each cylinder takes the net flow
    ``u`` (``Q_B = u``, ``Q_A = -u``), pitch (half the right-minus-left piston displacement)
    when the left takes ``-u`` and the right ``+u``.  The measured counterpart is
    :func:`rigid.identify.response.flow_frf`."""
    H = frequency_response(osc, freq_hz, kind="integrated")
    nc = H.shape[2] // 2
    side = np.array([1.0] if nc == 1 else ([1.0, 1.0] if coordinate == "heave" else [-1.0, 1.0]))
    u = np.ravel(np.column_stack([-side, side]))          # (Q_A1, Q_B1, Q_A2, Q_B2)
    y = (side / (nc if coordinate == "heave" or nc == 1 else 2.0))  # heave: the mean; pitch: (z_R - z_L) / 2
    out: npt.NDArray[np.complex128] = np.einsum("o,foi,i->f", y, H[:, :nc, :], u)
    return out
