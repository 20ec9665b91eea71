"""Time simulation of the 1-DoF and 2-DoF oscillators (paper section 2, docs/design.md section 2).

The predictor computes the entrance flows from the pre-defined displacement and pressure;
the plant integrates the chamber pressures with the paper's Taylor series of order n and
the equation of motion with those pressures as the force (one coupled Taylor step, see
:mod:`rigid.model._kernels`).  ``method="rk4"`` and :func:`simulate_reference`
(``scipy.integrate.solve_ivp`` on the same right-hand side) cross-check it.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import partial
from typing import Any, Literal

import numpy as np
import numpy.typing as npt
import pandas as pd

from rigid.exceptions import ParameterError, RigidError
from rigid.model import _kernels as K
from rigid.model.excitation import Excitation
from rigid.model.params import Cylinder, Friction, Oscillator1DoF, Oscillator2DoF

__all__ = ["SensorNoise", "LeakageStep", "SimResult", "SimulationDiverged", "simulate", "simulate_reference"]

Oscillator = Oscillator1DoF | Oscillator2DoF

#: measured channel kinds by name prefix (z_left -> length, p_right_a -> pressure, ...)
_QUANTITY_BY_PREFIX = {"z": "length", "p": "pressure", "q": "flow", "force": "force"}


class SimulationDiverged(RigidError, ArithmeticError):
    """The time integration blew up (order too low or step too large for the model)."""


@dataclass(frozen=True, slots=True, kw_only=True)
class SensorNoise:
    """White Gaussian sensor noise and quantisation per channel kind (SI units).

    Defaults are those of the bundled samples: an LVDT with 2 um noise and 0.5 um
    resolution, pressure transducers with 20 kPa noise (0.08 % of 25 MPa) and 1 kPa steps,
    flow meters with 2e-6 m^3/s (0.12 l/min) noise and 1e-7 m^3/s steps.  Commands are
    digital and stay exact.
    """

    displacement_std_m: float = 2e-6
    displacement_quantum_m: float = 0.5e-6
    pressure_std_Pa: float = 2e4
    pressure_quantum_Pa: float = 1e3
    flow_std_m3_s: float = 2e-6
    flow_quantum_m3_s: float = 1e-7
    force_std_N: float = 50.0
    force_quantum_N: float = 1.0

    def __post_init__(self) -> None:
        for name in self.__dataclass_fields__:
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise ParameterError(name, v, "a finite number >= 0", "SensorNoise")

    def for_quantity(self, quantity: str) -> tuple[float, float]:
        """(std, quantum) for ``"length"``, ``"pressure"``, ``"flow"`` or ``"force"``."""
        return {
            "length": (self.displacement_std_m, self.displacement_quantum_m),
            "pressure": (self.pressure_std_Pa, self.pressure_quantum_Pa),
            "flow": (self.flow_std_m3_s, self.flow_quantum_m3_s),
            "force": (self.force_std_N, self.force_quantum_N),
        }[quantity]


@dataclass(frozen=True, slots=True, kw_only=True)
class LeakageStep:
    """Internal leakage of one cylinder jumps to a new value at ``t_s`` (a seal failing)."""

    t_s: float
    side: Literal["left", "right"] = "left"
    internal_m5_per_Ns: float

    def __post_init__(self) -> None:
        if self.side not in ("left", "right"):
            raise ParameterError("side", self.side, "'left' or 'right'", "LeakageStep")
        if not (math.isfinite(self.t_s) and self.t_s >= 0):
            raise ParameterError("t_s", self.t_s, "a time >= 0", "LeakageStep")
        if not (math.isfinite(self.internal_m5_per_Ns) and self.internal_m5_per_Ns >= 0):
            raise ParameterError("internal_m5_per_Ns", self.internal_m5_per_Ns, "a number >= 0", "LeakageStep")


@dataclass(frozen=True, slots=True, kw_only=True)
class SimResult:
    """A simulated sweep.

    Attributes
    ----------
    table : pandas.DataFrame
        Canonical channels (docs/contract.md section 1), SI, with sensor noise if it was asked for.
    truth_table : pandas.DataFrame
        The same channels without noise, plus true derivatives: ``v_*`` [m/s], ``a_*``
        [m/s^2], ``dp_*`` [Pa/s], and for 2-DoF heave ``z_heave``, pitch ``theta`` [rad].
        Built on first access from the simulation's recording (then kept): a simulation
        whose truth is never read costs about half the memory.
    oscillator, excitation : the model and the command used.
    settings : dict
        order, method, dt_s, rate_hz, excitation mode, seed, wall time.
    """

    table: pd.DataFrame
    oscillator: Oscillator
    excitation: Excitation | tuple[Excitation, Excitation]
    settings: dict = field(default_factory=dict)
    _truth: _Truth | pd.DataFrame | None = field(default=None, repr=False, compare=False)
    _cache: dict = field(default_factory=dict, repr=False, compare=False)

    @property
    def truth_table(self) -> pd.DataFrame:
        """The noise-free channels and true derivatives (see the class notes)."""
        tab = self._cache.get("truth")
        if tab is None:
            tab = self._truth.build() if isinstance(self._truth, _Truth) else self._truth
            if tab is None:
                raise AttributeError("this SimResult was made without a truth table")
            self._cache["truth"] = tab
        return tab


def _side_vector(cyl: Cylinder, fric: Friction, *, osc: Oscillator, pm: float, pc: float, pk: float,
                 pf0: float, stroke: float, leak: LeakageStep | None, side: str) -> npt.NDArray[np.float64]:
    sv = osc.servo
    sp = np.zeros(K.NSP)
    sp[K.S_A] = cyl.piston_area_m2
    sp[K.S_V0] = cyl.chamber_volume_m3
    sp[K.S_AB], sp[K.S_V0B] = cyl.chamber_b
    sp[K.S_BETA] = cyl.bulk_modulus_Pa
    sp[K.S_CI] = cyl.leakage_internal_m5_per_Ns
    sp[K.S_CE] = cyl.leakage_external_m5_per_Ns
    sp[K.S_GAIN] = cyl.valve_gain
    sp[K.S_FC], sp[K.S_FS] = fric.coulomb_N, fric.stribeck_N
    sp[K.S_VST], sp[K.S_VS], sp[K.S_CV] = fric.stribeck_velocity_m_s, fric.smoothing_m_s, fric.viscous_Ns_per_m
    sp[K.P_M], sp[K.P_C], sp[K.P_K], sp[K.P_F0] = pm, pc, pk, pf0
    if sv.knows_friction:
        sp[K.P_FC], sp[K.P_FS] = fric.coulomb_N, fric.stribeck_N
        sp[K.P_CV] = fric.viscous_Ns_per_m
    sp[K.P_VST], sp[K.P_VS] = fric.stribeck_velocity_m_s, fric.smoothing_m_s
    if sv.knows_leakage:
        sp[K.P_CI] = cyl.leakage_internal_m5_per_Ns
        sp[K.P_CE] = cyl.leakage_external_m5_per_Ns
    sp[K.P_PAFIX], sp[K.P_PAST], sp[K.P_SPLIT] = sv.p_a_fix_Pa, sv.p_a_stroke_Pa, sv.pressure_split
    sp[K.P_KQ] = sv.feedback_gain_m2_s
    if sv.mean_pressure_time_s > 0:
        sp[K.P_KP] = cyl.chamber_volume_m3 / (cyl.bulk_modulus_Pa * sv.mean_pressure_time_s)
    sp[K.P_S] = stroke
    sp[K.S_CI_AFTER] = cyl.leakage_internal_m5_per_Ns
    sp[K.S_T_STEP] = np.inf
    if leak is not None and leak.side == side:
        sp[K.S_CI_AFTER] = leak.internal_m5_per_Ns
        sp[K.S_T_STEP] = leak.t_s
    return sp


def _check_stroke(cyl: Cylinder, stroke: float, side: str) -> None:
    for chamber, (area, volume) in (("", (cyl.piston_area_m2, cyl.chamber_volume_m3)), (" B", cyl.chamber_b)):
        if area * abs(stroke) >= 0.9 * volume:
            what = f"{side} chamber{chamber if cyl.single_rod else ''}".strip()
            raise ParameterError("stroke_m", stroke, f"a stroke whose swept volume stays below 90 % of the {what} "
                                 f"volume V0 = {volume:.6g} m^3", "simulate")
    if cyl.max_stroke_m is not None and abs(stroke) > cyl.max_stroke_m:
        raise ParameterError("stroke_m", stroke, f"at most the {side} cylinder's max_stroke_m = {cyl.max_stroke_m}",
                             "simulate")


@dataclass(frozen=True, slots=True)
class _Packed:
    dof: int
    spL: np.ndarray
    spR: np.ndarray
    gp: np.ndarray
    kindL: int
    epL: np.ndarray
    kindR: int
    epR: np.ndarray
    x0: np.ndarray
    duration_s: float
    command_channels: tuple[str, ...]


def _excitations(exc: Excitation | tuple[Excitation, Excitation], mode: str, dof: int
                 ) -> tuple[Excitation, Excitation, float, float, tuple[str, ...]]:
    if isinstance(exc, tuple):
        if dof != 2 or len(exc) != 2:
            raise ParameterError("excitation", exc, "a single Excitation (a pair only for a 2-DoF model)", "simulate")
        return exc[0], exc[1], exc[0].stroke_m, exc[1].stroke_m, ("z_ref_left", "z_ref_right")
    if mode not in ("heave", "pitch"):
        raise ParameterError("mode", mode, "'heave' or 'pitch'", "simulate")
    if dof == 1:
        return exc, exc, exc.stroke_m, exc.stroke_m, ("z_ref",)
    if mode == "heave":
        return exc, exc, exc.stroke_m, exc.stroke_m, ("z_ref",)
    return exc, exc, -exc.stroke_m, exc.stroke_m, ("z_ref_left", "z_ref_right")


def pack(osc: Oscillator, exc: Excitation | tuple[Excitation, Excitation], *, mode: str = "heave",
         leakage_step: LeakageStep | None = None) -> _Packed:
    """Parameter vectors and initial state for the kernels (internal, but stable)."""
    eL, eR, sL, sR, cmd = _excitations(exc, mode, osc.dof)
    sv = osc.servo
    W = K.workspace()
    if isinstance(osc, Oscillator1DoF):
        _check_stroke(osc.cylinder, sL, "")
        spg = osc.spring
        sp = _side_vector(osc.cylinder, osc.friction, osc=osc, pm=osc.mass_kg,
                          pc=spg.damping_Ns_per_m if sv.knows_spring else 0.0,
                          pk=spg.stiffness_N_per_m if sv.knows_spring else 0.0,
                          pf0=osc.static_load_N if sv.knows_spring else osc.mass_kg * osc.gravity_m_s2,
                          stroke=sL, leak=leakage_step, side="left")
        gp = np.zeros(K.NGP1)
        gp[K.G1_M], gp[K.G1_K], gp[K.G1_C] = osc.mass_kg, spg.stiffness_N_per_m, spg.damping_Ns_per_m
        gp[K.G1_F0] = -osc.static_load_N
        x0 = K.predictor_state(eL.kind, eL.params(), 0.0, sp, W)
        return _Packed(1, sp, sp.copy(), gp, eL.kind, eL.params(), eL.kind, eL.params(), x0,
                       eL.duration_s, cmd)
    l1, l2 = osc.arm_left_m, osc.arm_right_m
    L = l1 + l2
    _check_stroke(osc.cylinder_left, sL, "left")
    _check_stroke(osc.cylinder_right, sR, "right")
    # lever-rule shares of mass and spring packs carried by each side's 1-DoF predictor
    if sv.knows_geometry:
        mL, mR = osc.mass_kg * l2 / L, osc.mass_kg * l1 / L
        a1 = (l2 + osc.spring_left.arm_m) / L      # left pack (at -l_s1): share to the left cylinder
        a2 = (l2 - osc.spring_right.arm_m) / L     # right pack (at +l_s2): share to the left cylinder
    else:
        mL = mR = 0.5 * osc.mass_kg
        a1 = a2 = 0.5
    k1, k2 = osc.spring_left.stiffness_N_per_m, osc.spring_right.stiffness_N_per_m
    c1, c2 = osc.spring_left.damping_Ns_per_m, osc.spring_right.damping_Ns_per_m
    if sv.knows_spring:
        kL, kR = a1 * k1 + a2 * k2, (1 - a1) * k1 + (1 - a2) * k2
        cL, cR = a1 * c1 + a2 * c2, (1 - a1) * c1 + (1 - a2) * c2
        fL0, fR0 = osc.static_forces_N if sv.knows_geometry else (0.5 * (sum(osc.static_forces_N)),) * 2
    else:
        kL = kR = cL = cR = 0.0
        fL0, fR0 = mL * osc.gravity_m_s2, mR * osc.gravity_m_s2
    spL = _side_vector(osc.cylinder_left, osc.friction_left, osc=osc, pm=mL, pc=cL, pk=kL, pf0=fL0,
                       stroke=sL, leak=leakage_step, side="left")
    spR = _side_vector(osc.cylinder_right, osc.friction_right, osc=osc, pm=mR, pc=cR, pk=kR, pf0=fR0,
                       stroke=sR, leak=leakage_step, side="right")
    Km, Cm = osc.K, osc.C
    gp = np.zeros(K.NGP)
    gp[K.G_M], gp[K.G_J], gp[K.G_L1], gp[K.G_L2] = osc.mass_kg, osc.inertia_kgm2, l1, l2
    gp[K.G_K00], gp[K.G_K01], gp[K.G_K11] = Km[0, 0], Km[0, 1], Km[1, 1]
    gp[K.G_C00], gp[K.G_C01], gp[K.G_C11] = Cm[0, 0], Cm[0, 1], Cm[1, 1]
    Fs1, Fs2 = osc.spring_left.preload_N, osc.spring_right.preload_N
    gp[K.G_F0Z] = Fs1 + Fs2 - osc.mass_kg * osc.gravity_m_s2
    gp[K.G_M0] = -osc.spring_left.arm_m * Fs1 + osc.spring_right.arm_m * Fs2
    xl = K.predictor_state(eL.kind, eL.params(), 0.0, spL, W)
    xr = K.predictor_state(eR.kind, eR.params(), 0.0, spR, W)
    x0 = np.array([(l2 * xl[0] + l1 * xr[0]) / L, (xr[0] - xl[0]) / L,
                   (l2 * xl[1] + l1 * xr[1]) / L, (xr[1] - xl[1]) / L, xl[2], xl[3], xr[2], xr[3]])
    return _Packed(2, spL, spR, gp, eL.kind, eL.params(), eR.kind, eR.params(), x0,
                   max(eL.duration_s, eR.duration_s), cmd)


def _recording_frame(p: _Packed, out: np.ndarray, t: np.ndarray) -> pd.DataFrame:
    """The recorded quantities as named columns: views of the recording buffer ``out`` (Fortran
    order, so every column is contiguous), not copies.  Tables made from this frame share its
    columns under pandas' copy-on-write: a change to a table copies the column first, so the
    recording (and the truth table built from it later) never sees it."""
    ns = p.x0.size
    c = 2 * ns
    cols: dict[str, np.ndarray] = {"t": t}
    if p.command_channels == ("z_ref",) or p.dof == 1:
        cols["z_ref"] = out[:, c]
    else:
        cols["z_ref_left"], cols["z_ref_right"] = out[:, c], out[:, c + 3]
    if p.dof == 1:
        cols.update(z=out[:, 0], v=out[:, 1], p_a=out[:, 2], p_b=out[:, 3], a=out[:, ns + 1],
                    dp_a=out[:, ns + 2], dp_b=out[:, ns + 3], q_a=out[:, c + 1], q_b=out[:, c + 2])
    else:
        cols.update(z_heave=out[:, 0], theta=out[:, 1], v_heave=out[:, 2], omega_pitch=out[:, 3])
        for i, name in enumerate(("p_left_a", "p_left_b", "p_right_a", "p_right_b")):
            cols[name] = out[:, 4 + i]
            cols["d" + name] = out[:, ns + 4 + i]
        cols.update(_a_heave=out[:, ns + 2], _a_pitch=out[:, ns + 3],
                    q_left_a=out[:, c + 1], q_left_b=out[:, c + 2], q_right_a=out[:, c + 4], q_right_b=out[:, c + 5])
    return pd.DataFrame(cols, copy=False)


class _Truth:
    """Builds a simulation's truth table on first use, from its recording (private).

    The truth table holds about twice as many columns as the log; building it only when it is
    asked for keeps :func:`simulate`'s peak memory near the log and its recording."""

    __slots__ = ("rec", "clean", "dof", "arms", "piston_area_m2", "flows", "force")

    def __init__(self, rec: pd.DataFrame, clean: pd.DataFrame | None, dof: int, arms: tuple[float, float],
                 piston_area_m2: tuple[float, float] | None, flows: bool, force: bool) -> None:
        self.rec, self.clean, self.dof, self.arms = rec, clean, dof, arms
        self.piston_area_m2, self.flows, self.force = piston_area_m2, flows, force

    def build(self) -> pd.DataFrame:
        """The truth table: the noise-free log's channels, then the true derivatives."""
        clean = self.clean
        if clean is None:  # a noisy log: its noise-free channels from the recording (the same numbers)
            clean = _log_frame(self.rec, self.dof, self.arms, self.piston_area_m2, self.flows, self.force)
        extras = _truth_extras(self.rec, self.dof, self.arms)
        extra = {k: v for k, v in extras.items() if k not in clean.columns}
        return pd.concat([clean, pd.DataFrame(extra, copy=False)], axis=1)  # copy-on-write views of clean


def _arms(osc: Oscillator) -> tuple[float, float]:
    """The 2-DoF sensor arms (l_h1, l_h2) [m]; (0, 0) for a 1-DoF model."""
    return (osc.arm_left_m, osc.arm_right_m) if isinstance(osc, Oscillator2DoF) else (0.0, 0.0)


def _log_columns(rec: pd.DataFrame, dof: int, arms: tuple[float, float], piston_area_m2: tuple[float, float] | None, flows: bool,
                 force: bool) -> dict[str, Callable[[], Any]]:
    """The log's channels, in their order: each a recorded column (a shared view) or how to
    derive it (a new array).  ``piston_area_m2``: the 1-DoF cylinder's (A_A, A_B), for the force
    channel A_B P_B - A_A P_A."""
    def col(k: str) -> Callable[[], Any]:
        return partial(rec.__getitem__, k)

    def arr(k: str) -> np.ndarray:
        return rec[k].to_numpy()

    r: dict[str, Callable[[], Any]] = {k: col(k) for k in rec.columns if k == "t" or k.startswith("z_ref")}
    if dof == 1:
        names = ["z", "p_a", "p_b"] + (["q_a", "q_b"] if flows else [])
        r.update({k: col(k) for k in names})
        if force and piston_area_m2 is not None:
            aa, ab = piston_area_m2
            if aa == ab:
                r["force"] = lambda: aa * (arr("p_b") - arr("p_a"))
            else:
                r["force"] = lambda: ab * arr("p_b") - aa * arr("p_a")
        return r
    l1, l2 = arms
    r["z_left"] = lambda: arr("z_heave") - l1 * arr("theta")
    r["z_right"] = lambda: arr("z_heave") + l2 * arr("theta")
    names = ["p_left_a", "p_left_b", "p_right_a", "p_right_b"]
    names += ["q_left_a", "q_left_b", "q_right_a", "q_right_b"] if flows else []
    r.update({k: col(k) for k in names})
    return r


def _log_frame(rec: pd.DataFrame, dof: int, arms: tuple[float, float], piston_area_m2: tuple[float, float] | None, flows: bool,
               force: bool) -> pd.DataFrame:
    """The noise-free log table: recorded columns shared, derived ones computed."""
    cols = _log_columns(rec, dof, arms, piston_area_m2, flows, force)
    return pd.DataFrame({k: f() for k, f in cols.items()}, copy=False)


def _truth_extras(rec: pd.DataFrame, dof: int, arms: tuple[float, float]) -> dict[str, Any]:
    """The truth table's columns beyond the log's (true derivatives, heave and pitch, flows)."""
    if dof == 1:
        return {k: rec[k] for k in ("v", "a", "dp_a", "dp_b", "q_a", "q_b")}
    l1, l2 = arms
    a_h, a_p = rec["_a_heave"].to_numpy(), rec["_a_pitch"].to_numpy()
    v_h, om = rec["v_heave"].to_numpy(), rec["omega_pitch"].to_numpy()
    out: dict[str, Any] = {k: rec[k] for k in ("z_heave", "theta", "v_heave", "omega_pitch")}
    out.update(v_left=v_h - l1 * om, v_right=v_h + l2 * om, a_left=a_h - l1 * a_p, a_right=a_h + l2 * a_p)
    out.update({k: rec[k] for k in ("dp_left_a", "dp_left_b", "dp_right_a", "dp_right_b")})
    out.update({k: rec[k] for k in ("q_left_a", "q_left_b", "q_right_a", "q_right_b")})
    return out


def _noisy_frame(cols: dict[str, Callable[[], Any]], noise: SensorNoise, rng: np.random.Generator, n: int
                 ) -> pd.DataFrame:
    """The log with seeded noise and quantisation on the measured channels (commands and time
    exact, shared with the recording).  One channel at a time, in place: a channel's noisy
    column is the only new array (the same operations, in the same order, as
    ``round((x + std * w) / quantum) * quantum``)."""
    out: dict[str, Any] = {}
    for name, make in cols.items():
        q = _QUANTITY_BY_PREFIX.get(name.split("_")[0])
        if q is None or name.startswith("z_ref"):
            out[name] = make()
            continue
        std, quantum = noise.for_quantity(q)
        x = make()
        w = rng.standard_normal(n)
        w *= std
        np.add(np.asarray(x), w, out=w)
        del x
        if quantum > 0:
            w /= quantum
            np.round(w, out=w)
            w *= quantum
        out[name] = w
    return pd.DataFrame(out, copy=False)


def simulate(
    osc: Oscillator,
    excitation: Excitation | tuple[Excitation, Excitation],
    *,
    mode: Literal["heave", "pitch"] = "heave",
    rate_hz: float = 1000.0,
    dt_s: float = 1e-4,
    order: int = 3,
    method: Literal["taylor", "rk4"] = "taylor",
    noise: SensorNoise | None = None,
    seed: int | None = 0,
    flows: bool = True,
    force: bool = False,
    leakage_step: LeakageStep | None = None,
    start: Literal["predicted", "rest"] = "predicted",
    kernel: Literal["fast", "generic"] = "fast",
) -> SimResult:
    """Simulate a sweep and return the canonical channel table.

    Parameters
    ----------
    osc : Oscillator1DoF or Oscillator2DoF
        The model.
    excitation : Excitation or (Excitation, Excitation)
        The pre-defined displacement; a pair gives each cylinder its own command
        (``z_ref_left``, ``z_ref_right``; 2-DoF only).
    mode : {"heave", "pitch"}
        2-DoF: both cylinders commanded alike (heave sweep) or in anti-phase (pitch sweep,
        left = -S sin, right = +S sin, logged as ``z_ref_left``/``z_ref_right``).
    rate_hz : float
        Output sample rate [Hz].
    dt_s : float
        Largest integration step [s]; the step used divides the output interval.
    order : int
        Taylor order n (1-4) of the pressure/motion update (paper eq. 3; the paper uses 3).
    method : {"taylor", "rk4"}
        "taylor" is the paper's scheme; "rk4" the classical Runge-Kutta on the same ODE.
    noise : SensorNoise, optional
        Adds seeded white noise and quantisation to measured channels.
    seed : int, optional
        Seed of the noise generator.
    flows : bool
        Include the entrance-flow channels ``q_*``.
    force : bool
        1-DoF: include the cylinder force channel ``force`` [N] = A_B P_B - A_A P_A.
    leakage_step : LeakageStep, optional
        Internal leakage of one side jumps at a given time.
    start : {"predicted", "rest"}
        Initial state: on the predictor's trajectory (no start-up transient when the
        predictor knows the plant), or at rest (velocities zero: the sudden start rings the
        integrated modes, which is how the paper's FFTs show them).
    kernel : {"fast", "generic"}
        The specialised compiled loop of the model structure and order (default; both
        methods) or the generic jet code of any order it is tested against (the same scheme
        and numbers to rounding level, about 1e-12 of each channel's range; about ten times
        slower per step).  Each loop compiles on first use, then loads from numba's cache.

    Returns
    -------
    SimResult

    Examples
    --------
    >>> from rigid.model import get_preset, simulate, FixedSine
    >>> res = simulate(get_preset("paper-1dof"), FixedSine(freq_hz=5.0, stroke_m=0.1, duration_s=0.2))
    >>> round(float(res.table["z"].abs().max()), 3)
    0.1
    """
    if method not in ("taylor", "rk4"):
        raise ParameterError("method", method, "'taylor' or 'rk4'", "simulate")
    if not (isinstance(order, (int, np.integer)) and 1 <= order <= 4):
        raise ParameterError("order", order, "an integer 1, 2, 3 or 4", "simulate")
    if not (math.isfinite(rate_hz) and rate_hz > 0):
        raise ParameterError("rate_hz", rate_hz, "a positive sample rate", "simulate")
    if not (math.isfinite(dt_s) and dt_s > 0):
        raise ParameterError("dt_s", dt_s, "a positive step", "simulate")
    if start not in ("predicted", "rest"):
        raise ParameterError("start", start, "'predicted' or 'rest'", "simulate")
    if kernel not in ("fast", "generic"):
        raise ParameterError("kernel", kernel, "'fast' or 'generic'", "simulate")
    p = pack(osc, excitation, mode=mode, leakage_step=leakage_step)
    if start == "rest":
        n = p.dof
        p.x0[n:2 * n] = 0.0
    t_out = 1.0 / rate_hz
    sub = max(1, int(math.ceil(t_out / dt_s - 1e-9)))
    dt = t_out / sub
    n_out = int(math.floor(p.duration_s * rate_hz + 1e-9)) + 1
    n_steps = (n_out - 1) * sub
    ns = p.x0.size
    out = np.full((n_out, 2 * ns + 6), np.nan, order="F")  # a contiguous column per quantity
    t0 = time.perf_counter()
    if kernel == "fast" and K.single_rod(p.dof, p.spL, p.spR):
        kernel = "generic"  # the generated loops hold symmetric cylinders (rigid.model._kernels.single_rod)
    if method == "taylor" and kernel == "fast":
        rows = K.run_fast(p.dof, p.x0, 0.0, dt, n_steps, sub, int(order),
                          p.spL, p.spR, p.gp, p.kindL, p.epL, p.kindR, p.epR, out)
    elif kernel == "fast":
        rows = K.run_fast_rk4(p.dof, p.x0, 0.0, dt, n_steps, sub,
                              p.spL, p.spR, p.gp, p.kindL, p.epL, p.kindR, p.epR, out)
    else:
        rows = K.run(p.dof, p.x0, 0.0, dt, n_steps, sub, int(order), 0 if method == "taylor" else 1,
                     p.spL, p.spR, p.gp, p.kindL, p.epL, p.kindR, p.epR, out)
    wall = time.perf_counter() - t0
    if rows < n_out:
        raise SimulationDiverged(
            f"simulation of {osc.name} diverged at t = {rows / rate_hz:.4g} s (order {order}, dt = {dt:.3g} s): "
            "the state became non-finite or a piston left its chamber; use a higher order or a smaller dt_s, "
            "or the model is unstable (e.g. the servo's position trim without leakage or damping to "
            "damp the oil-column mode)")
    t = np.arange(n_out) / rate_hz
    rec = _recording_frame(p, out, t)
    del out  # the recording frame holds its columns
    area = (osc.cylinder.piston_area_m2, osc.cylinder.chamber_b[0]) if isinstance(osc, Oscillator1DoF) else None
    dof, arms = p.dof, _arms(osc)
    if noise is None:
        clean = _log_frame(rec, dof, arms, area, flows, force)
        table = clean.copy(deep=False)  # a change to the table leaves the truth as it was
    else:
        clean = None
        table = _noisy_frame(_log_columns(rec, dof, arms, area, flows, force), noise,
                             np.random.default_rng(seed), n_out)
    truth = _Truth(rec, clean, dof, arms, area, flows, force)
    settings = dict(order=int(order), method=method, kernel=kernel,
                    dt_s=dt, rate_hz=float(rate_hz), mode=mode,
                    seed=seed, noise=noise is not None, wall_s=wall)
    return SimResult(table=table, oscillator=osc, excitation=excitation, settings=settings, _truth=truth)


def simulate_reference(
    osc: Oscillator,
    excitation: Excitation | tuple[Excitation, Excitation],
    *,
    mode: Literal["heave", "pitch"] = "heave",
    rate_hz: float = 1000.0,
    rtol: float = 1e-6,
    atol: float | None = None,
    ivp_method: str = "RK45",
    leakage_step: LeakageStep | None = None,
) -> SimResult:
    """The same ODE integrated by :func:`scipy.integrate.solve_ivp` (a reference, slower).

    ``atol`` defaults to ``rtol`` times the state's scale (1 mm, 1 mrad, 1 m/s, 1 MPa).
    """
    from scipy.integrate import solve_ivp

    p = pack(osc, excitation, mode=mode, leakage_step=leakage_step)
    ns = p.x0.size
    W = K.workspace()
    X = np.zeros((ns, K.NJ))
    buf = np.empty(ns)

    def f(t: float, x: np.ndarray) -> np.ndarray:
        K.rhs(p.dof, t, x, p.spL, p.spR, p.gp, p.kindL, p.epL, p.kindR, p.epR, W, X, buf)
        return buf.copy()

    n_out = int(math.floor(p.duration_s * rate_hz + 1e-9)) + 1
    t = np.arange(n_out) / rate_hz
    if atol is None:
        scale = np.array([1e-3, 1e-3, 1.0, 1.0, 1e6, 1e6, 1e6, 1e6]) if ns == 8 else np.array([1e-3, 1.0, 1e6, 1e6])
        atol_v: float | np.ndarray = rtol * scale
    else:
        atol_v = atol
    t0 = time.perf_counter()
    sol = solve_ivp(f, (0.0, t[-1]), p.x0, method=ivp_method, t_eval=t, rtol=rtol, atol=atol_v)
    wall = time.perf_counter() - t0
    out = np.empty((n_out, 2 * ns + 6), order="F")
    for i in range(n_out):
        K._record(p.dof, t[i], np.ascontiguousarray(sol.y[:, i]), p.spL, p.spR, p.gp, p.kindL, p.epL,
                  p.kindR, p.epR, W, X, i, out)
    rec = _recording_frame(p, out, t)
    del out
    arms = _arms(osc)
    clean = _log_frame(rec, p.dof, arms, None, True, False)
    settings = dict(method=f"solve_ivp:{ivp_method}", rtol=rtol, rate_hz=float(rate_hz), mode=mode,
                    wall_s=wall, nfev=int(sol.nfev))
    return SimResult(table=clean.copy(deep=False), oscillator=osc, excitation=excitation, settings=settings,
                     _truth=_Truth(rec, clean, p.dof, arms, None, True, False))
