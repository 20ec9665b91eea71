"""Physical parameter objects: cylinder, friction, spring pack, servo predictor, oscillators.

All values SI.  Objects are frozen and checked on construction; make variants with
:func:`dataclasses.replace`.  See docs/design.md section 2 and Park, Lee & Kim (2019)
eqs. (1)-(2) and the 2-DoF equation of section 2.3.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import warnings
from dataclasses import dataclass, field
from typing import Any, Callable, TypeVar

from rigid.exceptions import ParameterError
from rigid.parameters import OLDER_NAMES

__all__ = [
    "Cylinder",
    "Friction",
    "SpringPack",
    "Servo",
    "Oscillator1DoF",
    "Oscillator2DoF",
    "GRAVITY_M_S2",
    "hydraulic_stiffness",
]

GRAVITY_M_S2 = 9.81

_Cls = TypeVar("_Cls", bound=type)


def _older_keywords(cls: _Cls) -> _Cls:
    """Let ``cls(...)`` take the older names of its fields (:data:`rigid.parameters.OLDER_NAMES`) as
    keywords and attributes, both with a DeprecationWarning (``Cylinder(area_m2=...)``: older name)."""
    names = {f.name for f in dataclasses.fields(cls)}
    older = {old: new for old, new in OLDER_NAMES.items() if new in names}
    init: Callable[..., None] = cls.__dict__["__init__"]  # the dataclass-made __init__

    def _warn(old: str, new: str) -> None:
        warnings.warn(f"{cls.__name__}.{old} is the older name of {new}: use {new}", DeprecationWarning,
                      stacklevel=3)

    @functools.wraps(init)
    def __init__(self: object, *args: Any, **kw: Any) -> None:
        for old in sorted(older.keys() & kw.keys()):
            new = older[old]
            if new in kw:
                raise TypeError(f"{cls.__name__}() got {new} and its older name {old}: give {new} only")
            _warn(old, new)
            kw[new] = kw.pop(old)
        init(self, *args, **kw)

    def _older(old: str, new: str) -> property:
        def get(self: object) -> Any:
            _warn(old, new)
            return getattr(self, new)
        return property(get, doc=f"Older name of :attr:`{new}` (deprecated).")

    setattr(cls, "__init__", __init__)
    for old, new in older.items():
        setattr(cls, old, _older(old, new))
    return cls


def hydraulic_stiffness(bulk_modulus_Pa: float, piston_area_m2: float, chamber_volume_m3: float, *,
                        piston_area_b_m2: float | None = None, chamber_volume_b_m3: float | None = None) -> float:
    """Hydraulic stiffness of one cylinder at mid-stroke, k_h = 2 beta A^2 / V0 [N/m].

    The two oil columns (each V0 at mid-stroke) act as springs in parallel:
    beta A^2 (1/V_A + 1/V_B) at V_A = V_B = V0 (paper eq. 6; docs/design.md section 2.1).  The one
    place this formula is written: the model, the identified parameters and the bulk modulus
    found from an integrated-mode peak all call it.  Linear in beta, so it also maps a standard
    error of beta to one of k_h.

    A single-rod cylinder: ``piston_area_m2`` and ``chamber_volume_m3`` are chamber A's,
    ``piston_area_b_m2`` / ``chamber_volume_b_m3`` chamber B's (None: as chamber A's), and
    k_h = beta (A_a^2 / V_a + A_b^2 / V_b).
    """
    ab = piston_area_m2 if piston_area_b_m2 is None else piston_area_b_m2
    vb = chamber_volume_m3 if chamber_volume_b_m3 is None else chamber_volume_b_m3
    if ab != piston_area_m2 or vb != chamber_volume_m3:
        return bulk_modulus_Pa * (piston_area_m2**2 / chamber_volume_m3 + ab**2 / vb)
    return 2.0 * bulk_modulus_Pa * piston_area_m2**2 / chamber_volume_m3


def _finite(obj: object, name: str, value: float) -> None:
    if not isinstance(value, (int, float)) or isinstance(value, bool) or not math.isfinite(value):
        raise ParameterError(name, value, "a finite number", type(obj).__name__)


def _positive(obj: object, name: str, value: float) -> None:
    _finite(obj, name, value)
    if value <= 0:
        raise ParameterError(name, value, "a positive number", type(obj).__name__)


def _nonneg(obj: object, name: str, value: float) -> None:
    _finite(obj, name, value)
    if value < 0:
        raise ParameterError(name, value, "zero or a positive number", type(obj).__name__)


@_older_keywords
@dataclass(frozen=True, slots=True, kw_only=True)
class Cylinder:
    """A double-acting hydraulic cylinder and its oil column (symmetric or single-rod).

    Attributes
    ----------
    piston_area_m2 : float
        Piston area A [m^2]: chamber A's (the area of both chambers of a double-rod cylinder).
    chamber_volume_m3 : float
        V0 [m^3]: chamber A's oil volume at mid-stroke, lines included (both chambers' of a
        symmetric cylinder).
    bulk_modulus_Pa : float
        Effective bulk modulus beta [Pa] (oil, hoses, entrained air).
    leakage_internal_m5_per_Ns : float
        C_int [m^5/(N s)]: leakage across the piston, flow = C_int (P_A - P_B).
    leakage_external_m5_per_Ns : float
        C_ext [m^5/(N s)]: leakage from each chamber to tank, flow = C_ext P.
    valve_gain : float
        Delivered / commanded flow (1 = healthy valve; 0.97 = a valve delivering 3 % short).
    max_stroke_m : float or None
        Largest piston displacement from mid-stroke the cylinder allows; each chamber's V0 must
        exceed its swept volume A * max_stroke_m.
    piston_area_b_m2, chamber_volume_b_m3 : float or None
        Chamber B's piston area and mid-stroke volume of a single-rod (differential) cylinder;
        None (default): as chamber A's (a symmetric, double-rod cylinder).

    Notes
    -----
    Chamber B pushes the mold up: the cylinder force is P_B A_B - P_A A_A, the chamber volumes
    V_A = V0_A - A_A z, V_B = V0_B + A_B z (paper eq. 1 with per-chamber values).  Hydraulic
    stiffness at mid-stroke k_h = beta (A_A^2 / V0_A + A_B^2 / V0_B), = 2 beta A^2 / V0 for a
    symmetric cylinder (= 4 beta A^2 / V_t, eq. 6).  The older field names of
    :data:`rigid.parameters.OLDER_NAMES` still work, with a DeprecationWarning.
    """

    piston_area_m2: float
    chamber_volume_m3: float
    bulk_modulus_Pa: float
    leakage_internal_m5_per_Ns: float = 0.0
    leakage_external_m5_per_Ns: float = 0.0
    valve_gain: float = 1.0
    max_stroke_m: float | None = None
    piston_area_b_m2: float | None = None
    chamber_volume_b_m3: float | None = None

    def __post_init__(self) -> None:
        _positive(self, "piston_area_m2", self.piston_area_m2)
        _positive(self, "chamber_volume_m3", self.chamber_volume_m3)
        _positive(self, "bulk_modulus_Pa", self.bulk_modulus_Pa)
        _nonneg(self, "leakage_internal_m5_per_Ns", self.leakage_internal_m5_per_Ns)
        _nonneg(self, "leakage_external_m5_per_Ns", self.leakage_external_m5_per_Ns)
        _positive(self, "valve_gain", self.valve_gain)
        if self.piston_area_b_m2 is not None:
            _positive(self, "piston_area_b_m2", self.piston_area_b_m2)
        if self.chamber_volume_b_m3 is not None:
            _positive(self, "chamber_volume_b_m3", self.chamber_volume_b_m3)
        if self.max_stroke_m is not None:
            _positive(self, "max_stroke_m", self.max_stroke_m)
            for name, area, volume in (("chamber_volume_m3", self.piston_area_m2, self.chamber_volume_m3),
                                       ("chamber_volume_b_m3", *self.chamber_b)):
                swept = area * self.max_stroke_m
                if volume <= swept:
                    raise ParameterError(
                        name, volume, f"more than the swept volume A*max_stroke = {swept:.6g} m^3", "Cylinder")

    @property
    def chamber_b(self) -> tuple[float, float]:
        """Chamber B's (piston area [m^2], mid-stroke volume [m^3]): chamber A's unless given."""
        a = self.piston_area_m2 if self.piston_area_b_m2 is None else self.piston_area_b_m2
        v = self.chamber_volume_m3 if self.chamber_volume_b_m3 is None else self.chamber_volume_b_m3
        return a, v

    @property
    def single_rod(self) -> bool:
        """Whether the chambers differ (a single-rod, differential cylinder)."""
        return self.chamber_b != (self.piston_area_m2, self.chamber_volume_m3)

    @classmethod
    def from_bore_rod(cls, *, bore_m: float, rod_m: float, rod_b_m: float | None = None, **kw: float) -> "Cylinder":
        """Cylinder from bore and rod diameters [m]: A = pi/4 (bore^2 - rod^2).

        ``rod_b_m``: chamber B's rod of a single-rod cylinder (0: no rod, the full bore; None:
        ``rod_m`` through both chambers); ``rod_m`` is then chamber A's.  A single-rod cylinder
        needs ``chamber_volume_b_m3`` only when its chamber volumes differ."""
        _positive(cls, "bore_m", bore_m)
        for name, rod in (("rod_m", rod_m), ("rod_b_m", rod_b_m)):
            if rod is None:
                continue
            _nonneg(cls, name, rod)
            if rod >= bore_m:
                raise ParameterError(name, rod, f"smaller than bore_m = {bore_m}", "Cylinder")
        area = math.pi / 4.0 * (bore_m**2 - rod_m**2)
        if rod_b_m is not None and rod_b_m != rod_m:
            kw = {**kw, "piston_area_b_m2": math.pi / 4.0 * (bore_m**2 - rod_b_m**2)}
        return cls(piston_area_m2=area, **kw)  # type: ignore[arg-type]

    @classmethod
    def from_radii(cls, *, r_outer_m: float, r_inner_m: float, **kw: float) -> "Cylinder":
        """Cylinder from piston and rod radii [m] (the paper's r_o, r_i): A = pi (r_o^2 - r_i^2)."""
        if not 0 <= r_inner_m < r_outer_m:
            raise ParameterError("r_inner_m", r_inner_m, f"in [0, r_outer_m = {r_outer_m})", "Cylinder")
        return cls(piston_area_m2=math.pi * (r_outer_m**2 - r_inner_m**2), **kw)  # type: ignore[arg-type]

    @property
    def hydraulic_stiffness_N_per_m(self) -> float:
        """k_h = beta (A_A^2 / V0_A + A_B^2 / V0_B) [N/m] at mid-stroke (2 beta A^2 / V0, paper eq. 6)."""
        ab, vb = self.chamber_b
        return hydraulic_stiffness(self.bulk_modulus_Pa, self.piston_area_m2, self.chamber_volume_m3,
                                   piston_area_b_m2=ab, chamber_volume_b_m3=vb)


@dataclass(frozen=True, slots=True, kw_only=True)
class Friction:
    """Cylinder friction: regularised Coulomb + viscous, optional Stribeck.

    F(v) = (F_c + F_s exp(-(v/v_st)^2)) tanh(v / v_s) + c_v v   [N]

    Attributes
    ----------
    coulomb_N : float
        F_c [N].
    viscous_Ns_per_m : float
        c_v [N s/m].
    smoothing_m_s : float
        v_s [m/s], the tanh regularisation velocity (small against the sweep's velocities).
    stribeck_N : float
        F_s [N], extra breakaway friction at low speed (0 = no Stribeck effect).
    stribeck_velocity_m_s : float
        v_st [m/s].
    """

    coulomb_N: float = 0.0
    viscous_Ns_per_m: float = 0.0
    smoothing_m_s: float = 1e-3
    stribeck_N: float = 0.0
    stribeck_velocity_m_s: float = 5e-3

    def __post_init__(self) -> None:
        _nonneg(self, "coulomb_N", self.coulomb_N)
        _nonneg(self, "viscous_Ns_per_m", self.viscous_Ns_per_m)
        _positive(self, "smoothing_m_s", self.smoothing_m_s)
        _nonneg(self, "stribeck_N", self.stribeck_N)
        _positive(self, "stribeck_velocity_m_s", self.stribeck_velocity_m_s)

    def force(self, v):  # noqa: ANN001, ANN201 - numpy in, numpy out
        """Friction force [N] at piston velocity ``v`` [m/s] (array or scalar)."""
        import numpy as np

        v = np.asarray(v, dtype=float)
        amp = self.coulomb_N + self.stribeck_N * np.exp(-((v / self.stribeck_velocity_m_s) ** 2))
        return amp * np.tanh(v / self.smoothing_m_s) + self.viscous_Ns_per_m * v


NO_FRICTION = Friction()


@dataclass(frozen=True, slots=True, kw_only=True)
class SpringPack:
    """A spring/damper pack between the mold table and the frame.

    Attributes
    ----------
    stiffness_N_per_m : float
        k_s [N/m].
    damping_Ns_per_m : float
        c_s [N s/m].
    arm_m : float
        Distance from the centre of gravity [m] (2-DoF: left pack at -arm, right at +arm).
    preload_N : float
        Upward spring force at the mid position [N]: the springs carry this part of the
        weight, the cylinders the rest.
    """

    stiffness_N_per_m: float = 0.0
    damping_Ns_per_m: float = 0.0
    arm_m: float = 0.0
    preload_N: float = 0.0

    def __post_init__(self) -> None:
        _nonneg(self, "stiffness_N_per_m", self.stiffness_N_per_m)
        _nonneg(self, "damping_Ns_per_m", self.damping_Ns_per_m)
        _nonneg(self, "arm_m", self.arm_m)
        _finite(self, "preload_N", self.preload_N)


NO_SPRING = SpringPack()


@dataclass(frozen=True, slots=True, kw_only=True)
class Servo:
    """What the flow predictor (the servo's feed-forward) knows, and its position trim.

    The predictor computes the entrance flows Q_A, Q_B from a pre-defined displacement and
    pressure (docs/design.md section 2.2, paper Table 2).  It may know less than the plant: that
    mismatch is what the paper's case studies vary.

    Attributes
    ----------
    knows_spring, knows_friction, knows_leakage : bool
        Whether the predictor includes the spring/damper packs, the friction and the leakage.
    knows_geometry : bool
        2-DoF: each side's 1-DoF predictor carries its lever-rule share of mass, springs and
        static load (True, the choice of docs/design.md section 2.3) or an equal half of each (False: a servo
        "designed for one-directional motion" that cannot see the arms, paper section 2.3).
    p_a_fix_Pa : float
        P_A,fix [Pa], the pre-defined mean pressure of chamber A.
    p_a_stroke_Pa : float
        P_A,stroke [Pa], amplitude of the pre-defined sinusoidal part of P_A (paper Table 2).
    pressure_split : float
        Share of the dynamic pressure difference taken by chamber A, in [0, 1]: 0 is the
        paper's scheme (P_B carries all of it); 0.5 is a symmetric valve
        (P_A = P_mid - dP/2, P_B = P_mid + dP/2).
    feedback_gain_m2_s : float
        K_q [m^3/s per m of position error]: a proportional position trim added to the
        predicted flow, Q_B += K_q e, Q_A -= K_q e, e = z_ref - z (0 = open loop, as in the
        paper).  Its crossover is K_q / A [rad/s].
    mean_pressure_time_s : float
        Time constant [s] of a mean-pressure trim: equal flows into both chambers that pull
        P_A + P_B back to the pre-defined sum (a real 4-way valve between supply and tank
        holds the mean pressure; a pure flow source would let external leakage drain it).
        It moves no piston.  0 = off (the paper's scheme).
    """

    knows_spring: bool = True
    knows_friction: bool = False
    knows_leakage: bool = False
    knows_geometry: bool = True
    p_a_fix_Pa: float = 1.0e6
    p_a_stroke_Pa: float = 0.0
    pressure_split: float = 0.0
    feedback_gain_m2_s: float = 0.0
    mean_pressure_time_s: float = 0.0

    def __post_init__(self) -> None:
        _finite(self, "p_a_fix_Pa", self.p_a_fix_Pa)
        _finite(self, "p_a_stroke_Pa", self.p_a_stroke_Pa)
        _finite(self, "pressure_split", self.pressure_split)
        if not 0.0 <= self.pressure_split <= 1.0:
            raise ParameterError("pressure_split", self.pressure_split, "a number in [0, 1]", "Servo")
        _nonneg(self, "feedback_gain_m2_s", self.feedback_gain_m2_s)
        _nonneg(self, "mean_pressure_time_s", self.mean_pressure_time_s)


@dataclass(frozen=True, slots=True, kw_only=True)
class Oscillator1DoF:
    """One cylinder driving a mass on a spring/damper (paper section 2.2, eqs. 1-2, 6-7).

    m z'' + c z' + k z = P_B A_B - P_A A_A - (m g - F_preload) - F_fric(z')
    """

    name: str = "1dof"
    mass_kg: float
    cylinder: Cylinder
    friction: Friction = NO_FRICTION
    spring: SpringPack = NO_SPRING
    servo: Servo = field(default_factory=Servo)
    gravity_m_s2: float = GRAVITY_M_S2

    dof: int = field(default=1, init=False)

    def __post_init__(self) -> None:
        _positive(self, "mass_kg", self.mass_kg)
        _nonneg(self, "gravity_m_s2", self.gravity_m_s2)

    @property
    def static_load_N(self) -> float:
        """Force the cylinder must hold at mid position: m g - spring preload [N]."""
        return self.mass_kg * self.gravity_m_s2 - self.spring.preload_N

    @property
    def cylinders(self) -> tuple[Cylinder]:
        return (self.cylinder,)


@dataclass(frozen=True, slots=True, kw_only=True)
class Oscillator2DoF:
    """Two cylinders (left at x = -l_h1, right at x = +l_h2) on a mold with heave z and pitch theta.

    M q'' + C q' + K q = B [F_L, F_R]^T + static terms, q = (z, theta), B = [[1, 1], [-l_h1, l_h2]],
    F_side = A_B P_B - A_A P_A - F_fric(piston velocity); piston displacements
    z_L = z - l_h1 theta, z_R = z + l_h2 theta (docs/design.md section 2.3).
    Spring packs at -l_s1 (left) and +l_s2 (right).
    """

    name: str = "2dof"
    mass_kg: float
    inertia_kgm2: float
    cylinder_left: Cylinder
    cylinder_right: Cylinder
    arm_left_m: float
    arm_right_m: float
    friction_left: Friction = NO_FRICTION
    friction_right: Friction = NO_FRICTION
    spring_left: SpringPack = NO_SPRING
    spring_right: SpringPack = NO_SPRING
    servo: Servo = field(default_factory=Servo)
    gravity_m_s2: float = GRAVITY_M_S2

    dof: int = field(default=2, init=False)

    def __post_init__(self) -> None:
        _positive(self, "mass_kg", self.mass_kg)
        _positive(self, "inertia_kgm2", self.inertia_kgm2)
        _positive(self, "arm_left_m", self.arm_left_m)
        _positive(self, "arm_right_m", self.arm_right_m)
        _nonneg(self, "gravity_m_s2", self.gravity_m_s2)

    @property
    def cylinders(self) -> tuple[Cylinder, Cylinder]:
        return (self.cylinder_left, self.cylinder_right)

    @property
    def B(self):  # noqa: N802, ANN201 - the matrices' names in the equations of motion; numpy arrays
        """Input matrix mapping cylinder forces (left, right) to (heave force, pitch moment)."""
        import numpy as np

        return np.array([[1.0, 1.0], [-self.arm_left_m, self.arm_right_m]])

    @property
    def M(self):  # noqa: N802, ANN201 - the matrices' names in the equations of motion; numpy arrays
        import numpy as np

        return np.diag([self.mass_kg, self.inertia_kgm2])

    def _spring_matrix(self, kl: float, kr: float):  # noqa: ANN202 - a numpy array; numpy is imported inside
        import numpy as np

        l1, l2 = self.spring_left.arm_m, self.spring_right.arm_m
        return np.array([[kl + kr, -kl * l1 + kr * l2], [-kl * l1 + kr * l2, kl * l1**2 + kr * l2**2]])

    @property
    def K(self):  # noqa: N802, ANN201 - the matrices' names in the equations of motion; numpy arrays
        """Spring stiffness matrix in (z, theta) [N/m, N, N m/rad]."""
        return self._spring_matrix(self.spring_left.stiffness_N_per_m, self.spring_right.stiffness_N_per_m)

    @property
    def C(self):  # noqa: N802, ANN201 - the matrices' names in the equations of motion; numpy arrays
        """Spring-pack damping matrix in (z, theta)."""
        return self._spring_matrix(self.spring_left.damping_Ns_per_m, self.spring_right.damping_Ns_per_m)

    @property
    def static_forces_N(self) -> tuple[float, float]:
        """Cylinder forces (left, right) [N] that hold the mold at rest in mid position.

        Solves heave and moment balance: F_L + F_R = m g - F_s1 - F_s2 and
        -l_h1 F_L + l_h2 F_R = l_s1 F_s1 - l_s2 F_s2.
        """
        import numpy as np

        w = self.mass_kg * self.gravity_m_s2 - self.spring_left.preload_N - self.spring_right.preload_N
        m0 = self.spring_left.arm_m * self.spring_left.preload_N - self.spring_right.arm_m * self.spring_right.preload_N
        fl, fr = np.linalg.solve(self.B, np.array([w, m0]))
        return float(fl), float(fr)
