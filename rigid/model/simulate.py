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
from dataclasses import dataclass, field
from typing import Literal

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
    oscillator, excitation : the model and the command used.
    settings : dict
        order, method, dt_s, rate_hz, excitation mode, seed, wall time.
    """

    table: pd.DataFrame
    truth_table: pd.DataFrame
    oscillator: Oscillator
    excitation: Excitation | tuple[Excitation, Excitation]
    settings: dict = field(default_factory=dict)


def _side_vector(cyl: Cylinder, fric: Friction, *, osc: Oscillator, pm: float, pc: float, pk: float,
                 pf0: float, stroke: float, leak: LeakageStep | None, side: str) -> npt.NDArray[np.float64]:
    sv = osc.servo
    sp = np.zeros(K.NSP)
    sp[K.S_A] = cyl.area_m2
    sp[K.S_V0] = cyl.chamber_volume_m3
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
    if cyl.area_m2 * abs(stroke) >= 0.9 * cyl.chamber_volume_m3:
        raise ParameterError("stroke_m", stroke, f"a stroke whose swept volume stays below 90 % of the {side} "
                             f"chamber volume V0 = {cyl.chamber_volume_m3:.6g} m^3", "simulate")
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


def _tables(p: _Packed, out: np.ndarray, t: np.ndarray, osc: Oscillator, flows: bool, force: bool
            ) -> tuple[pd.DataFrame, pd.DataFrame]:
    ns = p.x0.size
    c = 2 * ns
    cols: dict[str, np.ndarray] = {"t": t}
    truth: dict[str, np.ndarray] = {}
    if p.dof == 1:
        cols["z_ref"] = out[:, c]
        cols["z"] = out[:, 0]
        cols["p_a"], cols["p_b"] = out[:, 2], out[:, 3]
        if flows:
            cols["q_a"], cols["q_b"] = out[:, c + 1], out[:, c + 2]
        if force and isinstance(osc, Oscillator1DoF):
            cols["force"] = osc.cylinder.area_m2 * (out[:, 3] - out[:, 2])
        truth.update(v=out[:, 1], a=out[:, ns + 1], dp_a=out[:, ns + 2], dp_b=out[:, ns + 3],
                     q_a=out[:, c + 1], q_b=out[:, c + 2])
    elif isinstance(osc, Oscillator2DoF):
        l1, l2 = osc.arm_left_m, osc.arm_right_m
        if p.command_channels == ("z_ref",):
            cols["z_ref"] = out[:, c]
        else:
            cols["z_ref_left"], cols["z_ref_right"] = out[:, c], out[:, c + 3]
        cols["z_left"] = out[:, 0] - l1 * out[:, 1]
        cols["z_right"] = out[:, 0] + l2 * out[:, 1]
        for i, name in enumerate(("p_left_a", "p_left_b", "p_right_a", "p_right_b")):
            cols[name] = out[:, 4 + i]
        if flows:
            cols["q_left_a"], cols["q_left_b"] = out[:, c + 1], out[:, c + 2]
            cols["q_right_a"], cols["q_right_b"] = out[:, c + 4], out[:, c + 5]
        truth.update(
            z_heave=out[:, 0], theta=out[:, 1], v_heave=out[:, 2], omega_pitch=out[:, 3],
            v_left=out[:, 2] - l1 * out[:, 3], v_right=out[:, 2] + l2 * out[:, 3],
            a_left=out[:, ns + 2] - l1 * out[:, ns + 3], a_right=out[:, ns + 2] + l2 * out[:, ns + 3],
            dp_left_a=out[:, ns + 4], dp_left_b=out[:, ns + 5], dp_right_a=out[:, ns + 6], dp_right_b=out[:, ns + 7],
            q_left_a=out[:, c + 1], q_left_b=out[:, c + 2], q_right_a=out[:, c + 4], q_right_b=out[:, c + 5],
        )
    # one contiguous array per column, shared by both tables (no consolidation copy, and the
    # recording buffer ``out`` can be let go once the tables exist)
    cols = {k: np.ascontiguousarray(v) for k, v in cols.items()}
    extra = {k: np.ascontiguousarray(v) for k, v in truth.items() if k not in cols}
    clean = pd.DataFrame(cols, copy=False)
    truth_df = pd.concat([clean, pd.DataFrame(extra, copy=False)], axis=1)  # copy-on-write views of clean
    return clean, truth_df


def _add_noise(df: pd.DataFrame, noise: SensorNoise, rng: np.random.Generator) -> pd.DataFrame:
    out = df.copy(deep=False)  # copy-on-write: the columns left noise-free are shared, not copied
    for name in df.columns:
        q = _QUANTITY_BY_PREFIX.get(name.split("_")[0])
        if q is None or name.startswith("z_ref"):
            continue
        std, quantum = noise.for_quantity(q)
        x = df[name].to_numpy() + std * rng.standard_normal(len(df))
        if quantum > 0:
            x = np.round(x / quantum) * quantum
        out[name] = x
    return out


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
        1-DoF: include the cylinder force channel ``force`` [N] = A (P_B - P_A).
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
    out = np.full((n_out, 2 * ns + 6), np.nan)
    t0 = time.perf_counter()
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
    clean, truth = _tables(p, out, t, osc, flows, force)
    del out  # the tables hold their own columns
    table = _add_noise(clean, noise, np.random.default_rng(seed)) if noise is not None else clean
    settings = dict(order=int(order), method=method, kernel=kernel,
                    dt_s=dt, rate_hz=float(rate_hz), mode=mode,
                    seed=seed, noise=noise is not None, wall_s=wall)
    return SimResult(table=table, truth_table=truth, oscillator=osc, excitation=excitation, settings=settings)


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
    out = np.empty((n_out, 2 * ns + 6))
    for i in range(n_out):
        K._record(p.dof, t[i], np.ascontiguousarray(sol.y[:, i]), p.spL, p.spR, p.gp, p.kindL, p.epL,
                  p.kindR, p.epR, W, X, i, out)
    clean, truth = _tables(p, out, t, osc, True, False)
    settings = dict(method=f"solve_ivp:{ivp_method}", rtol=rtol, rate_hz=float(rate_hz), mode=mode,
                    wall_s=wall, nfev=int(sol.nfev))
    return SimResult(table=clean, truth_table=truth, oscillator=osc, excitation=excitation, settings=settings)
