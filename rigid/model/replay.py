"""Replay: the plant driven by logged inputs on short segments (docs/design.md section 3, step 4).

:func:`rigid.model.simulate` runs the plant under its own predictor; an output-error fit
needs the plant driven by what was *measured*: the logged entrance flows (``drive="flows"``,
the full hydraulic plant) or the logged hydraulic forces ``A (P_B - P_A)``
(``drive="forces"``, the mechanics only).  Each segment starts from a given state (in
practice the smoothed states of :func:`rigid.estimate.estimate_states`) and runs open loop
for a second or so, short enough that the unmodelled drift stays small.

The equations are those of the simulator's plant (:mod:`rigid.model._kernels`):

    Q_A = -A z' + (V0 - A z)/beta dP_A/dt + C_int (P_A - P_B) + C_ext P_A   (paper eq. 1)
    Q_B = +A z' + (V0 + A z)/beta dP_B/dt + C_int (P_B - P_A) + C_ext P_B
    M q'' + C q' + K q = B [F_L, F_R] + [F_0, M_0],  F_side = A (P_B - P_A) - F_c tanh(v / v_s)

with ``q = (z, theta)``, ``B = [[1, 1], [-l_h1, l_h2]]`` and piston displacements
``z_L = z - l_h1 theta``, ``z_R = z + l_h2 theta`` (1-DoF: ``m z'' + c z' + k z = F + F_0``).
``C`` is the *total* damping (spring packs and viscous friction ``B diag(c_v) B^T``: they
are not separable in the equation of motion), ``F_0, M_0`` the static offsets (spring
preloads minus weight).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields, replace
from typing import Literal

import numpy as np
import numpy.typing as npt

from rigid.exceptions import MissingChannelError, ParameterError
from rigid.model import _replay_kernels as RK
from rigid.model.params import Oscillator1DoF, Oscillator2DoF, _older_keywords
from rigid.parameters import PARAMETERS, current_name, report_name, spec_of

__all__ = ["ReplayParams", "replay_segments", "replay_outputs", "replay_inputs", "replay_states",
           "MAX_STEP_S"]

FloatArray = npt.NDArray[np.float64]

#: largest RK4 step [s]; each sample interval is split into ceil(dt / MAX_STEP_S) steps
MAX_STEP_S = 2e-4

#: vector names of the matrix entries -> (field, index)
_MATRIX_NAMES = {"k_zz": ("K", 0), "k_zt": ("K", 1), "k_tt": ("K", 2),
                 "c_zz": ("C", 0), "c_zt": ("C", 1), "c_tt": ("C", 2)}
#: 1-DoF aliases: the single cylinder lives in the left-side fields
_ALIASES_1DOF = {"k": "k_zz", "c": "c_zz", "coulomb_N": "coulomb_left_N", "arm_m": "arm_left_m",
                 "piston_area_m2": "piston_area_left_m2", "chamber_volume_m3": "chamber_volume_left_m3",
                 "leakage_internal_m5_per_Ns": "leakage_internal_left_m5_per_Ns",
                 "leakage_external_m5_per_Ns": "leakage_external_left_m5_per_Ns"}
_POSITIVE = ("mass_kg", "inertia_kgm2", "smoothing_m_s", "arm_left_m", "arm_right_m", "piston_area_left_m2",
             "piston_area_right_m2", "chamber_volume_left_m3", "chamber_volume_right_m3", "bulk_modulus_Pa")
#: chamber B's area and volume (single-rod cylinders): None = as chamber A's
_CHAMBER_B = ("piston_area_left_b_m2", "piston_area_right_b_m2", "chamber_volume_left_b_m3", "chamber_volume_right_b_m3")
_NONNEG = ("coulomb_left_N", "coulomb_right_N", "leakage_internal_left_m5_per_Ns",
           "leakage_internal_right_m5_per_Ns", "leakage_external_left_m5_per_Ns",
           "leakage_external_right_m5_per_Ns")

Drive = Literal["flows", "forces"]


@_older_keywords
@dataclass(frozen=True, slots=True, kw_only=True)
class ReplayParams:
    """Plant parameters of a replay, SI, in the form the equation of motion sees them.

    Attributes
    ----------
    dof : int
        1 or 2.  A 1-DoF model keeps its single cylinder in the ``*_left*`` fields (names
        such as ``coulomb_N``, ``piston_area_m2``, ``k``, ``c`` are accepted as aliases by
        :meth:`to_vector` / :meth:`with_vector`).  An older name of a field (:data:`rigid.parameters.OLDER_NAMES`:
        ``area_left_m2`` is the older name of ``piston_area_left_m2``) is accepted by :meth:`to_vector` /
        :meth:`with_vector`, and as a keyword and an attribute with a DeprecationWarning.
    mass_kg : float
        m [kg].
    inertia_kgm2 : float
        J [kg m^2] about the transverse axis (2-DoF; ignored for 1-DoF).
    K : tuple of float
        Stiffness: ``(k_zz, k_zt, k_tt)`` [N/m, N/rad, N m/rad] (2-DoF), ``(k,)`` (1-DoF).
    C : tuple of float
        Total damping, same layout [N s/m, N s/rad, N m s/rad]: spring packs plus viscous
        friction ``B diag(c_v) B^T``.
    coulomb_left_N, coulomb_right_N : float
        Coulomb friction F_c of each cylinder [N].
    smoothing_m_s : float
        v_s of the ``tanh(v / v_s)`` regularisation [m/s].
    offset_force_N : float
        Constant heave force F_0 [N]: spring preloads minus weight.
    offset_moment_Nm : float
        Constant pitch moment M_0 [N m] (2-DoF).
    arm_left_m, arm_right_m : float
        Cylinder arms l_h1, l_h2 [m] (2-DoF).
    piston_area_left_m2, piston_area_right_m2 : float
        Piston areas A [m^2] (of chamber A where the chambers differ).
    chamber_volume_left_m3, chamber_volume_right_m3 : float
        Chamber volume V0 at mid-stroke [m^3], lines included (chamber A's where they differ).
    piston_area_left_b_m2, piston_area_right_b_m2, chamber_volume_left_b_m3, chamber_volume_right_b_m3 : float or None
        Chamber B's area and volume of a single-rod cylinder (None: as chamber A's).
    bulk_modulus_Pa : float
        Effective bulk modulus beta [Pa], shared by both cylinders.
    leakage_internal_left_m5_per_Ns, leakage_internal_right_m5_per_Ns : float
        C_int [m^5/(N s)].
    leakage_external_left_m5_per_Ns, leakage_external_right_m5_per_Ns : float
        C_ext [m^5/(N s)].
    """

    dof: int = 2
    mass_kg: float
    inertia_kgm2: float = 1.0
    K: tuple[float, ...]
    C: tuple[float, ...]
    coulomb_left_N: float = 0.0
    coulomb_right_N: float = 0.0
    smoothing_m_s: float = 1e-3
    offset_force_N: float = 0.0
    offset_moment_Nm: float = 0.0
    arm_left_m: float = 1.0
    arm_right_m: float = 1.0
    piston_area_left_m2: float
    piston_area_right_m2: float = 1.0
    chamber_volume_left_m3: float
    chamber_volume_right_m3: float = 1.0
    bulk_modulus_Pa: float
    leakage_internal_left_m5_per_Ns: float = 0.0
    leakage_internal_right_m5_per_Ns: float = 0.0
    leakage_external_left_m5_per_Ns: float = 0.0
    leakage_external_right_m5_per_Ns: float = 0.0
    piston_area_left_b_m2: float | None = None
    piston_area_right_b_m2: float | None = None
    chamber_volume_left_b_m3: float | None = None
    chamber_volume_right_b_m3: float | None = None

    def __post_init__(self) -> None:
        where = "ReplayParams"
        if self.dof not in (1, 2):
            raise ParameterError("dof", self.dof, "1 or 2", where)
        n = 3 if self.dof == 2 else 1
        for name in ("K", "C"):
            v = getattr(self, name)
            if not (isinstance(v, tuple) and len(v) == n and all(math.isfinite(float(x)) for x in v)):
                raise ParameterError(name, v, f"a tuple of {n} finite numbers", where)
        for f in fields(self):
            if f.name in ("dof", "K", "C"):
                continue
            v = getattr(self, f.name)
            if v is None and f.name in _CHAMBER_B:
                continue
            if not (isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)):
                raise ParameterError(f.name, v, "a finite number", where)
            if (f.name in _POSITIVE or f.name in _CHAMBER_B) and v <= 0:
                raise ParameterError(f.name, v, "a positive number", where)
            if f.name in _NONNEG and v < 0:
                raise ParameterError(f.name, v, "zero or a positive number", where)

    # -- construction ----------------------------------------------------------------------
    @classmethod
    def from_oscillator(cls, osc: Oscillator1DoF | Oscillator2DoF) -> "ReplayParams":
        """The replay form of a simulator model (its truth, for tests and what-if studies).

        ``K = osc.K``, ``C = osc.C + B diag(c_v) B^T``, ``F_0 = F_s1 + F_s2 - m g``,
        ``M_0 = -l_s1 F_s1 + l_s2 F_s2``.  Stribeck friction and valve gain have no place
        here (the valve gain acts before the logged flow).
        """
        if isinstance(osc, Oscillator1DoF):
            cyl, fr, sp = osc.cylinder, osc.friction, osc.spring
            return cls(dof=1, mass_kg=osc.mass_kg, K=(sp.stiffness_N_per_m,),
                       C=(sp.damping_Ns_per_m + fr.viscous_Ns_per_m,), coulomb_left_N=fr.coulomb_N,
                       smoothing_m_s=fr.smoothing_m_s, offset_force_N=-osc.static_load_N,
                       piston_area_left_m2=cyl.piston_area_m2, chamber_volume_left_m3=cyl.chamber_volume_m3,
                       piston_area_left_b_m2=cyl.piston_area_b_m2, chamber_volume_left_b_m3=cyl.chamber_volume_b_m3,
                       bulk_modulus_Pa=cyl.bulk_modulus_Pa,
                       leakage_internal_left_m5_per_Ns=cyl.leakage_internal_m5_per_Ns,
                       leakage_external_left_m5_per_Ns=cyl.leakage_external_m5_per_Ns)
        if not isinstance(osc, Oscillator2DoF):
            raise ParameterError("osc", type(osc).__name__, "an Oscillator1DoF or Oscillator2DoF",
                                 "ReplayParams.from_oscillator")
        B = osc.B
        Cm = osc.C + B @ np.diag([osc.friction_left.viscous_Ns_per_m, osc.friction_right.viscous_Ns_per_m]) @ B.T
        Km = osc.K
        cl, cr = osc.cylinder_left, osc.cylinder_right
        if cl.bulk_modulus_Pa != cr.bulk_modulus_Pa:
            raise ParameterError("bulk_modulus_Pa", (cl.bulk_modulus_Pa, cr.bulk_modulus_Pa),
                                 "the same bulk modulus on both sides (a replay shares one)",
                                 "ReplayParams.from_oscillator")
        fs1, fs2 = osc.spring_left.preload_N, osc.spring_right.preload_N
        return cls(
            dof=2, mass_kg=osc.mass_kg, inertia_kgm2=osc.inertia_kgm2,
            K=(float(Km[0, 0]), float(Km[0, 1]), float(Km[1, 1])),
            C=(float(Cm[0, 0]), float(Cm[0, 1]), float(Cm[1, 1])),
            coulomb_left_N=osc.friction_left.coulomb_N, coulomb_right_N=osc.friction_right.coulomb_N,
            smoothing_m_s=osc.friction_left.smoothing_m_s,
            offset_force_N=fs1 + fs2 - osc.mass_kg * osc.gravity_m_s2,
            offset_moment_Nm=-osc.spring_left.arm_m * fs1 + osc.spring_right.arm_m * fs2,
            arm_left_m=osc.arm_left_m, arm_right_m=osc.arm_right_m,
            piston_area_left_m2=cl.piston_area_m2, piston_area_right_m2=cr.piston_area_m2,
            chamber_volume_left_m3=cl.chamber_volume_m3, chamber_volume_right_m3=cr.chamber_volume_m3,
            piston_area_left_b_m2=cl.piston_area_b_m2, piston_area_right_b_m2=cr.piston_area_b_m2,
            chamber_volume_left_b_m3=cl.chamber_volume_b_m3, chamber_volume_right_b_m3=cr.chamber_volume_b_m3,
            bulk_modulus_Pa=cl.bulk_modulus_Pa,
            leakage_internal_left_m5_per_Ns=cl.leakage_internal_m5_per_Ns,
            leakage_internal_right_m5_per_Ns=cr.leakage_internal_m5_per_Ns,
            leakage_external_left_m5_per_Ns=cl.leakage_external_m5_per_Ns,
            leakage_external_right_m5_per_Ns=cr.leakage_external_m5_per_Ns,
        )

    # -- vector form -----------------------------------------------------------------------
    @property
    def coulomb_N(self) -> float:
        """1-DoF Coulomb friction [N] (the left-side field)."""
        return self.coulomb_left_N

    def _resolve(self, name: str) -> str:
        name = current_name(name)  # an older name (rigid.parameters.OLDER_NAMES) -> the field's
        spec = spec_of(name)  # a report name (rigid.parameters) -> its replay slot
        if spec is not None and spec.replay_slot is not None and self.dof in spec.dof:
            name = spec.replay_slot
        if self.dof == 1:
            name = _ALIASES_1DOF.get(name, name)
        if name in _MATRIX_NAMES:
            if self.dof == 1 and name not in ("k_zz", "c_zz"):
                raise ParameterError("names", name, "k or c for a 1-DoF model", "ReplayParams")
            return name
        scalar = [f.name for f in fields(self) if f.name not in ("dof", "K", "C")]
        if name not in scalar:
            raise ParameterError("names", name, "a parameter name among "
                                 + ", ".join(sorted([*_MATRIX_NAMES, *scalar])), "ReplayParams")
        return name

    def report_values(self) -> dict[str, float]:
        """The values under their report names (every registry parameter with a replay slot)."""
        return {report_name(s, self.dof): float(self.to_vector([s.replay_slot])[0])
                for s in PARAMETERS.values() if s.replay_slot is not None and self.dof in s.dof}

    def to_vector(self, names: Sequence[str]) -> FloatArray:
        """Values of the parameters ``names`` (fields, ``k_zz``..``c_tt``, 1-DoF aliases, and the
        report names of :data:`rigid.parameters.PARAMETERS`, e.g. ``stiffness_heave_N_per_m``)."""
        out = np.empty(len(names))
        for i, n in enumerate(names):
            r = self._resolve(n)
            if r in _MATRIX_NAMES:
                f, j = _MATRIX_NAMES[r]
                out[i] = getattr(self, f)[j]
            else:
                out[i] = getattr(self, r)
        return out

    def with_vector(self, names: Sequence[str], values: npt.ArrayLike) -> "ReplayParams":
        """A copy with the parameters ``names`` set to ``values`` (checked again)."""
        vals = np.asarray(values, dtype=float).ravel()
        if vals.size != len(names):
            raise ParameterError("values", vals.size, f"{len(names)} values, one per name", "ReplayParams")
        changes: dict[str, object] = {}
        mats = {"K": list(self.K), "C": list(self.C)}
        for n, v in zip(names, vals):
            r = self._resolve(n)
            if r in _MATRIX_NAMES:
                f, j = _MATRIX_NAMES[r]
                mats[f][j] = float(v)
            else:
                changes[r] = float(v)
        return replace(self, K=tuple(mats["K"]), C=tuple(mats["C"]), **changes)  # type: ignore[arg-type]

    def chamber_b(self) -> tuple[float, float, float, float]:
        """Chamber B's areas (left, right) and volumes (left, right); chamber A's where not given."""
        def b(v: float | None, a: float) -> float:
            return a if v is None else v
        return (b(self.piston_area_left_b_m2, self.piston_area_left_m2),
                b(self.piston_area_right_b_m2, self.piston_area_right_m2),
                b(self.chamber_volume_left_b_m3, self.chamber_volume_left_m3),
                b(self.chamber_volume_right_b_m3, self.chamber_volume_right_m3))

    def kernel_vector(self) -> FloatArray:
        """The compiled kernel's parameter vector (layout ``RP_*`` in ``_replay_kernels``)."""
        rp = np.zeros(RK.NRP)
        rp[RK.RP_M], rp[RK.RP_J] = self.mass_kg, self.inertia_kgm2
        rp[RK.RP_L1], rp[RK.RP_L2] = self.arm_left_m, self.arm_right_m
        if self.dof == 2:
            rp[RK.RP_K00], rp[RK.RP_K01], rp[RK.RP_K11] = self.K
            rp[RK.RP_C00], rp[RK.RP_C01], rp[RK.RP_C11] = self.C
        else:
            rp[RK.RP_K00], rp[RK.RP_C00] = self.K[0], self.C[0]
        rp[RK.RP_F0], rp[RK.RP_M0] = self.offset_force_N, self.offset_moment_Nm
        rp[RK.RP_FCL], rp[RK.RP_FCR], rp[RK.RP_VS] = self.coulomb_left_N, self.coulomb_right_N, self.smoothing_m_s
        rp[RK.RP_AL], rp[RK.RP_AR] = self.piston_area_left_m2, self.piston_area_right_m2
        rp[RK.RP_V0L], rp[RK.RP_V0R] = self.chamber_volume_left_m3, self.chamber_volume_right_m3
        rp[RK.RP_ABL], rp[RK.RP_ABR], rp[RK.RP_V0BL], rp[RK.RP_V0BR] = self.chamber_b()
        rp[RK.RP_BETA] = self.bulk_modulus_Pa
        rp[RK.RP_CIL], rp[RK.RP_CIR] = self.leakage_internal_left_m5_per_Ns, self.leakage_internal_right_m5_per_Ns
        rp[RK.RP_CEL], rp[RK.RP_CER] = self.leakage_external_left_m5_per_Ns, self.leakage_external_right_m5_per_Ns
        return rp


# -- channel layouts ----------------------------------------------------------------------
def _check_drive(drive: str) -> int:
    if drive not in ("flows", "forces"):
        raise ParameterError("drive", drive, "'flows' or 'forces'", "replay")
    return RK.DRIVE_FLOWS if drive == "flows" else RK.DRIVE_FORCES


def replay_outputs(dof: int, drive: Drive) -> tuple[str, ...]:
    """Output channels of a replay, in the order of the last axis of :func:`replay_segments`."""
    _check_drive(drive)
    if dof == 2:
        return ("z_left", "z_right") + (("p_left_a", "p_left_b", "p_right_a", "p_right_b")
                                        if drive == "flows" else ())
    return ("z",) + (("p_a", "p_b") if drive == "flows" else ())


def replay_inputs(dof: int, drive: Drive) -> tuple[str, ...]:
    """Input channels a replay needs (forces may also be given as the chamber pressures)."""
    _check_drive(drive)
    if drive == "flows":
        return ("q_left_a", "q_left_b", "q_right_a", "q_right_b") if dof == 2 else ("q_a", "q_b")
    return ("force_left", "force_right") if dof == 2 else ("force",)


def replay_states(dof: int, drive: Drive) -> tuple[str, ...]:
    """State layout of ``x0s``: heave/pitch and their rates (2-DoF), then the pressures."""
    _check_drive(drive)
    if dof == 2:
        return ("z_heave", "theta", "v_heave", "omega_pitch") + (
            ("p_left_a", "p_left_b", "p_right_a", "p_right_b") if drive == "flows" else ())
    return ("z", "v") + (("p_a", "p_b") if drive == "flows" else ())


def _input_matrix(params: ReplayParams, inputs: Mapping[str, npt.ArrayLike], drive: Drive, n: int) -> FloatArray:
    names = replay_inputs(params.dof, drive)
    cols = []
    sides = ("left", "right") if params.dof == 2 else ("",)
    areas = (params.piston_area_left_m2, params.piston_area_right_m2)
    areas_b = params.chamber_b()[:2]
    for i, name in enumerate(names):
        if name in inputs:
            cols.append(np.asarray(inputs[name], dtype=float))
            continue
        if drive == "forces":
            s = f"_{sides[i]}" if sides[i] else ""
            pa, pb = f"p{s}_a", f"p{s}_b"
            if pa in inputs and pb in inputs:
                p_a, p_b = np.asarray(inputs[pa], dtype=float), np.asarray(inputs[pb], dtype=float)
                cols.append(areas[i] * (p_b - p_a) if areas_b[i] == areas[i] else areas_b[i] * p_b - areas[i] * p_a)
                continue
            raise MissingChannelError("replay inputs", [f"{name} (or {pa} and {pb})"], list(inputs))
        raise MissingChannelError("replay inputs", [name], list(inputs))
    for name, c in zip(names, cols):
        if c.shape != (n,):
            raise ParameterError(f"inputs[{name!r}]", c.shape, f"shape ({n},) like t", "replay_segments")
        if not np.all(np.isfinite(c)):
            raise ParameterError(f"inputs[{name!r}]", "non-finite values", "finite samples", "replay_segments")
    return np.ascontiguousarray(np.column_stack(cols))


def replay_segments(
    params: ReplayParams,
    t: npt.ArrayLike,
    inputs: Mapping[str, npt.ArrayLike],
    x0s: npt.ArrayLike,
    starts: npt.ArrayLike,
    length: int,
    *,
    drive: Drive,
    dt_s: float | None = None,
) -> FloatArray:
    """Integrate the plant on segments of a log, driven by the logged inputs.

    Parameters
    ----------
    params : ReplayParams
        The plant.
    t : (n,) array
        Uniform time base of the log [s].
    inputs : mapping of str to (n,) array
        Logged inputs, see :func:`replay_inputs`: ``drive="flows"`` the entrance flows
        [m^3/s]; ``drive="forces"`` the hydraulic forces ``force_left``, ``force_right``
        (1-DoF ``force``) [N] or the chamber pressures [Pa] from which ``A (P_B - P_A)`` is
        formed.  Linear between samples.
    x0s : (n_seg, n_state) array
        Initial state of each segment, layout :func:`replay_states` (SI).
    starts : (n_seg,) int array
        Sample index at which each segment starts.
    length : int
        Samples per segment (the first is the initial state's output).
    drive : {"flows", "forces"}
        Full hydraulic plant driven by flows, or mechanics driven by forces.
    dt_s : float, optional
        Largest integration step [s]; default :data:`MAX_STEP_S`.  The step used divides
        the sample interval.

    Returns
    -------
    (n_seg, length, n_out) array
        Outputs :func:`replay_outputs` at the samples ``starts[k] .. starts[k] + length - 1``
        (NaN after a segment blew up).

    Notes
    -----
    Classical RK4 with a fixed step.  Replaying the ``plant`` preset's 1-6 Hz chirp from
    its true states and flows (1 kHz) reproduces :func:`simulate` (Taylor order 3,
    ``dt = 1e-4 s``) to 1e-4 of the displacement's RMS and 4.5e-4 of the pressure
    variation's RMS over 1 s segments; the difference is the linear interpolation of the
    1 kHz inputs (a smaller step changes nothing).
    """
    kdrive = _check_drive(drive)
    t = np.asarray(t, dtype=float)
    n = t.size
    if n < 2:
        raise ParameterError("t", n, "at least 2 samples", "replay_segments")
    dt_log = float((t[-1] - t[0]) / (n - 1))
    step = MAX_STEP_S if dt_s is None else float(dt_s)
    if not (math.isfinite(step) and step > 0):
        raise ParameterError("dt_s", dt_s, "a positive step [s]", "replay_segments")
    sub = max(1, int(math.ceil(dt_log / step - 1e-9)))
    u = _input_matrix(params, inputs, drive, n)
    x0s = np.ascontiguousarray(np.atleast_2d(np.asarray(x0s, dtype=float)))
    ns = len(replay_states(params.dof, drive))
    if x0s.shape[1] != ns:
        raise ParameterError("x0s", x0s.shape, f"(n_seg, {ns}) with states {replay_states(params.dof, drive)}",
                             "replay_segments")
    starts = np.ascontiguousarray(np.asarray(starts, dtype=np.int64).ravel())
    if starts.size != x0s.shape[0]:
        raise ParameterError("starts", starts.size, f"{x0s.shape[0]} starts, one per row of x0s", "replay_segments")
    length = int(length)
    if length < 1 or (starts.size and (starts.min() < 0 or starts.max() + length > n)):
        raise ParameterError("starts/length", (int(starts.min()), int(starts.max()), length),
                             f"segments inside the log's {n} samples", "replay_segments")
    n_out = len(replay_outputs(params.dof, drive))
    out = np.empty((starts.size, length, n_out))
    RK.replay(params.dof, kdrive, params.kernel_vector(), u, dt_log, sub, x0s, starts, length, out)
    return out
