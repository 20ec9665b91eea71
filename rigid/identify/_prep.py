"""Per-log preparation for the regressions: kinematics, forces, excitation range, filtering."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from rigid.exceptions import IdentificationError

if TYPE_CHECKING:  # pragma: no cover
    from rigid.estimate.result import StateEstimate
    from rigid.identify.spectra import InstantaneousFrequency
    from rigid.io import CylinderSpec, SweepLog

__all__ = ["Chambers", "Geometry", "geometry_of", "excitation_range_hz", "LogData", "prepare", "V_S_GRID_M_S"]

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True, slots=True, kw_only=True)
class Chambers:
    """One cylinder's piston area and mid-stroke volume per chamber (None where unknown); chamber
    B pushes the mass up: force ``p_b A_b - p_a A_a``, volumes ``V_a - A_a z``, ``V_b + A_b z``."""

    area_a_m2: float | None
    area_b_m2: float | None
    volume_a_m3: float | None
    volume_b_m3: float | None

    @property
    def areas(self) -> tuple[float, float] | None:
        """``(A_a, A_b)`` when both are known."""
        a, b = self.area_a_m2, self.area_b_m2
        return (float(a), float(b)) if a is not None and b is not None else None

    @property
    def volumes(self) -> tuple[float, float] | None:
        """``(V_a, V_b)`` when both are known."""
        a, b = self.volume_a_m3, self.volume_b_m3
        return (float(a), float(b)) if a is not None and b is not None else None

    @property
    def symmetric(self) -> bool:
        """Both chambers alike (a double-rod cylinder, or no per-chamber values)."""
        return self.area_a_m2 == self.area_b_m2 and self.volume_a_m3 == self.volume_b_m3

    def hydraulic_stiffness(self, beta: float) -> float | None:
        """beta (A_a^2 / V_a + A_b^2 / V_b) at mid-stroke [N/m] (None without areas and volumes)."""
        from rigid.model import hydraulic_stiffness

        if self.areas is None or self.volumes is None:
            return None
        (aa, ab), (va, vb) = self.areas, self.volumes
        return hydraulic_stiffness(beta, aa, va, piston_area_b_m2=ab, chamber_volume_b_m3=vb)


@dataclass(frozen=True, slots=True, kw_only=True)
class Geometry:
    """What the rig file tells: arms, piston areas, chamber volumes (None where unknown).

    ``piston_area_<side>_m2`` / ``chamber_volume_<side>_m3``: the value both chambers share (None
    for a single-rod cylinder whose chambers differ); ``chambers_<side>``: per chamber (None: both
    as the shared value), see :meth:`chambers`.
    """

    dof: int
    arm_left_m: float
    arm_right_m: float
    piston_area_left_m2: float | None
    piston_area_right_m2: float | None
    chamber_volume_left_m3: float | None
    chamber_volume_right_m3: float | None
    arms_given: bool
    chambers_left: Chambers | None = None
    chambers_right: Chambers | None = None

    @property
    def l_ref_m(self) -> float:
        return 0.5 * (self.arm_left_m + self.arm_right_m)

    def chambers(self, side: str) -> Chambers:
        """The per-chamber areas and volumes of ``side`` ("left" is a 1-DoF rig's cylinder)."""
        given = self.chambers_left if side == "left" else self.chambers_right
        if given is not None:
            return given
        a = self.piston_area_left_m2 if side == "left" else self.piston_area_right_m2
        v = self.chamber_volume_left_m3 if side == "left" else self.chamber_volume_right_m3
        return Chambers(area_a_m2=a, area_b_m2=a, volume_a_m3=v, volume_b_m3=v)

    @property
    def volumes_known(self) -> bool:
        """Whether every cylinder's chamber volumes are given."""
        return all(self.chambers(s).volumes is not None for s in (("left", "right") if self.dof == 2 else ("left",)))


def geometry_of(log: SweepLog) -> Geometry:
    rig = log.rig
    dof = log.dof
    if rig is None:
        raise IdentificationError(
            f"{log.source.path}: no rig description; the piston areas (and for 2-DoF the cylinder arms) are needed "
            "to turn pressures into forces: pass --rig FILE or put <log stem>.rig.toml beside the log")
    cl, cr = rig.cylinder_left, rig.cylinder_right
    # a 1-DoF log with a load cell (``force``) needs no piston area for the equation of motion
    force_logged = dof == 1 and log.has("force")
    if (not cl.areas_known and not force_logged) or (dof == 2 and not cr.areas_known):
        raise IdentificationError(f"{log.source.path}: the rig file gives no piston area; add piston_area_m2 "
                                  "(or bore_m and rod_m; per chamber piston_area_a_m2 and piston_area_b_m2) "
                                  "under [cylinder]")
    arms = rig.l_h_left_m is not None and rig.l_h_right_m is not None
    if dof == 2 and not arms:
        raise IdentificationError(f"{log.source.path}: the rig file gives no cylinder arms; add l_h_left_m and "
                                  "l_h_right_m under [geometry]")
    return Geometry(dof=dof, arm_left_m=float(rig.l_h_left_m or 1.0), arm_right_m=float(rig.l_h_right_m or 1.0),
                    piston_area_left_m2=cl.piston_area_m2, piston_area_right_m2=cr.piston_area_m2 if dof == 2 else None,
                    chamber_volume_left_m3=cl.chamber_volume_m3, chamber_volume_right_m3=cr.chamber_volume_m3 if dof == 2 else None,
                    arms_given=arms, chambers_left=_chambers_of(cl),
                    chambers_right=_chambers_of(cr) if dof == 2 else None)


def _chambers_of(cyl: CylinderSpec) -> Chambers:
    return Chambers(area_a_m2=cyl.piston_area_a_m2, area_b_m2=cyl.piston_area_b_m2,
                    volume_a_m3=cyl.chamber_volume_a_m3, volume_b_m3=cyl.chamber_volume_b_m3)


def excitation_range_hz(x: FloatArray, rate_hz: float, *, level_db: float = -20.0) -> tuple[float, float]:
    """Band where the PSD of ``x`` is within ``level_db`` of its peak (the swept range)."""
    from rigid.identify._spectra_peaks import welch_rows

    nper = int(min(x.size, max(256, 8 * rate_hz)))
    f, p = welch_rows(x, rate_hz, nper)  # scipy.signal.welch (each segment's mean removed)
    f, p = f[1:], p[1:]
    if not np.any(p > 0):
        raise IdentificationError("the log shows no motion (flat command and displacement)")
    keep = p >= p.max() * 10 ** (level_db / 10)
    return float(f[keep].min()), float(f[keep].max())


#: grid of Coulomb-regressor velocity scales v_s [m/s] profiled when none is given: the
#: tanh(v / v_s) shape of a real seal is unknown, and sensor noise on the smoothed velocity
#: widens the apparent v_s near reversals; steps of a factor 2 (see fit_mechanics)
V_S_GRID_M_S = (0.5e-3, 1e-3, 2e-3, 4e-3, 8e-3)


@dataclass(frozen=True, slots=True, kw_only=True)
class LogData:
    """Filtered, decimated signals of one log (SI).

    ``v_grid`` lists the Coulomb velocity scales whose regressors are in ``cols`` as
    ``sL0, sR0, sL1, ...`` (2-DoF) or ``s0, s1, ...`` (1-DoF).
    """

    name: str
    rate_hz: float
    cutoff_hz: float
    f_exc_hz: tuple[float, float]
    cols: dict
    dof: int
    v_grid: tuple[float, ...] = ()
    #: variance of the regressor noise of columns that carry differentiated sensor noise
    noise_var: dict = field(default_factory=dict)
    #: the held excitation frequencies of a stepped-sine or fixed-frequency log [Hz] (empty for
    #: chirps, multisines, noise, pulses: any excitation that is not held at discrete frequencies)
    steps_hz: tuple[float, ...] = ()
    #: the steps (:class:`rigid.identify._forced.Step`) of the log's command, as
    #: :func:`rigid.identify._forced.excitation_steps` finds them, or None when the excitation was
    #: read from the displacement (no command that moves): the pressure-peak search reuses them
    command_steps: tuple | None = None


#: the kinematic columns that are the Coulomb regressors' velocities (one per cylinder), kept at the
#: full rate: the velocity fed to tanh(v / v_s) is the smoothed velocity through the common
#: (zero-phase) low-pass first.  Near a reversal the smoothed velocity's noise (~1 mm/s for
#: 2 um LVDT noise) is as large as v_s, so tanh of it is a noisy regressor with a large
#: coefficient; its errors are correlated with the displacement (reversals happen at the stroke
#: ends) and biased the stiffnesses and mechanical frequencies by 0.03-0.1 %.  The low-pass
#: removes the noise above the excitation band and does not move the reversals (zero phase).
_SIGN_VELOCITIES = ("v_sign_left", "v_sign_right")


def _white_floor_vars(xs: list[FloatArray], rate_hz: float) -> list[float]:
    """Variance of the white sensor noise in each of ``xs`` from the floor of its spectrum.

    The median PSD over the top 40 % of the band (above any excitation and, usually, the
    integrated modes' strongest lines) times the bandwidth; one Welch call for all the channels.
    The Kalman smoother's own noise estimate is not used here: at low sample rates it absorbs
    the oil column's ringing.  Floored at the channel's quantisation variance ``q^2 / 12``
    (:func:`rigid.estimate.noise.quantisation_variance`): a coarse converter's rounding is
    white noise the spectrum's floor may not show where the signal is slow.
    """
    from rigid.identify._spectra_peaks import welch_rows

    from rigid.estimate.noise import quantisation_variance

    nper = int(min(xs[0].size, 1024))
    f, p = welch_rows(xs, rate_hz, nper)
    band = f > 0.6 * 0.5 * rate_hz
    floors = [quantisation_variance(x) for x in xs]  # a converter's rounding: q^2 / 12 at least
    if not np.any(band):
        return floors
    return [max(float(v) * 0.5 * rate_hz, q) for v, q in zip(np.median(p[:, band], axis=1), floors)]


def _required(log: SweepLog, value: float | None, side: str, what: str, key: str) -> float:
    """``value`` (a rig-file quantity of ``side``); refuses a rig file without it."""
    if value is None:
        raise IdentificationError(f"{log.source.path}: the rig file gives no {what} ({side} cylinder); add "
                                  f"{key} under [cylinder]")
    return value


def _piston_areas(log: SweepLog, geo: Geometry, side: str) -> tuple[float, float]:
    """The piston areas ``(A_a, A_b)`` of ``side`` [m^2]."""
    ch = geo.chambers(side)
    a = _required(log, ch.area_a_m2, side, "piston area", "piston_area_m2 (or bore_m and rod_m)")
    b = _required(log, ch.area_b_m2, side, "piston area", "piston_area_m2 (or bore_m and rod_m)")
    return a, b


def _chamber_volumes(log: SweepLog, geo: Geometry, side: str) -> tuple[float, float]:
    """The mid-stroke chamber volumes ``(V_a, V_b)`` of ``side`` [m^3]."""
    ch = geo.chambers(side)
    return (_required(log, ch.volume_a_m3, side, "chamber volume", "chamber_volume_m3"),
            _required(log, ch.volume_b_m3, side, "chamber volume", "chamber_volume_m3"))


def _cylinder_force(log: SweepLog, geo: Geometry, side: str, pa: str, pb: str) -> Callable[[], FloatArray]:
    """The cylinder's force ``p_b A_b - p_a A_a`` at full rate, as a lazy column."""
    aa, ab = _piston_areas(log, geo, side)
    if aa == ab:
        return lambda: aa * (log.channel(pb) - log.channel(pa))
    return lambda: ab * log.channel(pb) - aa * log.channel(pa)


def _sum_force(log: SweepLog, geo: Geometry, side: str, pa: str, pb: str) -> Callable[[], FloatArray]:
    """The chambers' sum force ``(p_b A_b + p_a A_a) / 2`` (the area check's regressor,
    :mod:`rigid.identify.areas`), as a lazy column."""
    aa, ab = _piston_areas(log, geo, side)
    return lambda: 0.5 * (ab * log.channel(pb) + aa * log.channel(pa))


def _volume_rate(log: SweepLog, geo: Geometry, side: str, chamber: str, zname: str, pname: str
                 ) -> Callable[[], FloatArray]:
    """(V_a - A_a z) dP_a/dt or (V_b + A_b z) dP_b/dt at full rate, as a lazy column."""
    from rigid.identify._regress import _derivative

    i = 0 if chamber == "a" else 1
    area = _piston_areas(log, geo, side)[i]
    v0 = _chamber_volumes(log, geo, side)[i]
    sign = -1.0 if chamber == "a" else 1.0

    def col() -> FloatArray:
        return (v0 + sign * area * log.channel(zname)) * _derivative(log.channel(pname), log.rate_hz)
    return col


def prepare(log: SweepLog, states: StateEstimate, geo: Geometry, *, cutoff_hz: float | None, v_s: float | None,
            include_flows: bool, like: LogData | None = None,
            command_frequency: InstantaneousFrequency | None = None) -> LogData:
    """Smoothed kinematics + raw forces (and flows), one common low-pass, decimated.

    ``v_s`` None: Coulomb regressors for every value of :data:`V_S_GRID_M_S`.  ``like``: an
    earlier preparation of the same log whose excitation range and held frequencies are taken
    (they do not depend on the cutoff or v_s) instead of analysing the command again.
    ``command_frequency``: the command's instantaneous frequency when the caller has it
    (:func:`rigid.identify.response.command_frequency`).
    """
    from rigid.identify._regress import lowpass_decimate

    rate = log.rate_hz
    if like is not None:
        (f_lo, f_hi), steps_hz, command_steps = like.f_exc_hz, like.steps_hz, like.command_steps
    else:
        from rigid.identify._forced import excitation_steps

        cmd = log.command("left") if log.dof == 2 else log.command()
        zname = "z_left" if log.dof == 2 else "z"
        moves = cmd is not None and bool(np.ptp(cmd) > 0)
        ref = cmd if cmd is not None and moves else states[zname].value
        f_lo, f_hi = excitation_range_hz(ref, rate)
        steps = tuple(excitation_steps(np.asarray(ref, dtype=np.float64), rate,
                                       inst=command_frequency if moves else None)[0])
        steps_hz = _held_frequencies(steps)
        command_steps = steps if moves else None
        del ref
    fc = cutoff_hz or min(max(3.0 * f_hi, 5.0), 0.4 * rate)
    # columns are built lazily (one zero-argument function each) and filtered one at a time, so
    # a long log never holds more than a couple of full-rate temporaries (1 h at 2 kHz: 7.2 M rows);
    # the kinematic columns first, while the smoothed states are held (a long log's states are
    # rebuilt on demand, rigid.estimate), then the rest without them
    grid = V_S_GRID_M_S if v_s is None else (float(v_s),)
    filt, vel, rate_d = _kinematics(log, states, geo, rate, fc)  # the states are let go here
    filt.update(lowpass_decimate(_other_columns(log, geo, grid, vel, include_flows), rate, fc)[0])
    del vel
    noise_var: dict[str, float] = {}
    if include_flows:
        from rigid.identify._regress import derivative_noise_gain

        gain = derivative_noise_gain(rate, fc)
        chambers = [(side, ch) for side in (("left", "right") if log.dof == 2 else ("left",)) for ch in ("a", "b")]
        floors = _white_floor_vars([log.channel(f"p_{side}_{ch}" if log.dof == 2 else f"p_{ch}")
                                    for side, ch in chambers], rate)
        for (side, ch), r in zip(chambers, floors):
            noise_var[f"vdp_{side}_{ch}"] = _chamber_volumes(log, geo, side)[0 if ch == "a" else 1]**2 * r * gain
    return LogData(name=log.name, rate_hz=rate_d, cutoff_hz=fc, f_exc_hz=(f_lo, f_hi), cols=filt, dof=log.dof,
                   v_grid=tuple(grid), noise_var=noise_var, steps_hz=steps_hz, command_steps=command_steps)


def _kinematics(log: SweepLog, states: StateEstimate, geo: Geometry, rate: float, fc: float
                ) -> tuple[dict[str, FloatArray], list[FloatArray], float]:
    """The kinematic columns from the smoothed states, low-passed and decimated (heave/pitch or
    z: value ``z``/``th``, velocity ``v``/``om``, acceleration ``a``/``al``), the Coulomb
    regressors' velocities (one per cylinder, low-passed at the full rate) and the decimated rate.

    A two-cylinder rig's columns are filtered one cylinder at a time and combined afterwards
    (heave = (l2 z_l + l1 z_r) / L, pitch = (z_r - z_l) / L): the filter is linear, so this is
    the same low-pass of the same combination, and a long log, whose states are rebuilt on
    demand (:mod:`rigid.estimate`), holds one cylinder's states at a time, not both.
    """
    from rigid.identify._regress import lowpass_decimate

    def side(name: str, sign_name: str) -> tuple[dict[str, FloatArray], FloatArray, float]:
        x = states[name].states
        cols: dict[str, Callable[[], FloatArray]] = {"z": lambda: x[:, 0], "v": lambda: x[:, 1],
                                                     "a": lambda: x[:, 2], sign_name: lambda: x[:, 1]}
        filt, rate_d, _ = lowpass_decimate(cols, rate, fc, full=(sign_name,))
        return filt, filt.pop(sign_name), rate_d

    if log.dof == 1:
        filt, vel, rate_d = side("z", _SIGN_VELOCITIES[0])
        return filt, [vel], rate_d
    l1, l2 = geo.arm_left_m, geo.arm_right_m
    L = l1 + l2
    fl, vl, rate_d = side("z_left", _SIGN_VELOCITIES[0])
    fr, vr, _ = side("z_right", _SIGN_VELOCITIES[1])
    out: dict[str, FloatArray] = {}
    for k, kp in (("z", "th"), ("v", "om"), ("a", "al")):
        out[k] = (l2 * fl[k] + l1 * fr[k]) / L
        out[kp] = (fr[k] - fl[k]) / L
    return out, [vl, vr], rate_d


def _other_columns(log: SweepLog, geo: Geometry, grid: tuple[float, ...], vel: list[FloatArray],
                   include_flows: bool) -> dict:
    """Coulomb regressors, forces and (with ``include_flows``) the continuity fit's columns."""
    from rigid.identify._regress import Derivative

    cols: dict = {}
    if log.dof == 2:
        vl, vr = vel
        for i, vs in enumerate(grid):
            cols[f"sL{i}"] = (lambda vs=vs: np.tanh(vl / vs))
            cols[f"sR{i}"] = (lambda vs=vs: np.tanh(vr / vs))
        cols["FL"] = _cylinder_force(log, geo, "left", "p_left_a", "p_left_b")
        cols["FR"] = _cylinder_force(log, geo, "right", "p_right_a", "p_right_b")
        cols["GL"] = _sum_force(log, geo, "left", "p_left_a", "p_left_b")
        cols["GR"] = _sum_force(log, geo, "right", "p_right_a", "p_right_b")
        if include_flows:
            for side in ("left", "right"):
                cols[f"vp_{side}"] = Derivative(lambda n=f"z_{side}": log.channel(n))
                for ch in ("a", "b"):
                    cols[f"p_{side}_{ch}"] = (lambda n=f"p_{side}_{ch}": log.channel(n))
                    cols[f"vdp_{side}_{ch}"] = _volume_rate(log, geo, side, ch, f"z_{side}", f"p_{side}_{ch}")
                    cols[f"q_{side}_{ch}"] = (lambda n=f"q_{side}_{ch}": log.channel(n))
        return cols
    (v1,) = vel
    for i, vs in enumerate(grid):
        cols[f"s{i}"] = (lambda vs=vs: np.tanh(v1 / vs))
    if log.has("force"):
        cols["F"] = lambda: log.channel("force")
    else:
        cols["F"] = _cylinder_force(log, geo, "left", "p_a", "p_b")
        cols["GL"] = _sum_force(log, geo, "left", "p_a", "p_b")
    if include_flows:
        cols["vp_left"] = Derivative(lambda: log.channel("z"))
        for ch in ("a", "b"):
            cols[f"p_left_{ch}"] = (lambda n=f"p_{ch}": log.channel(n))
            cols[f"vdp_left_{ch}"] = _volume_rate(log, geo, "left", ch, "z", f"p_{ch}")
            cols[f"q_left_{ch}"] = (lambda n=f"q_{ch}": log.channel(n))
    return cols


def _held_frequencies(steps: tuple) -> tuple[float, ...]:
    """The distinct held frequencies of a stepped-sine or fixed-frequency signal's ``steps``
    (:func:`rigid.identify._forced.excitation_steps`), else ()."""
    from rigid.identify._forced import STEP_RTOL

    out: list[float] = []
    for f in sorted(s.freq_hz for s in steps):
        if not out or f > out[-1] * (1 + 2 * STEP_RTOL):
            out.append(f)
    return tuple(out)
