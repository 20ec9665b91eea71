"""Sensor faults seen against the physics: :func:`find_consistency_faults`.

The signal-only checks (stuck, outliers, steps, a displacement against its command) are in
:mod:`rigid.io.faults`; these need the piston areas and the continuity of the oil columns, on
a log with entrance flows.  All signals are low-passed (zero phase) to the excitation band
first; every test is a correlation, so it does not depend on the noise level.  Each case (see
``docs/formats.md``, "Sensor faults"):

=====================================  =================================================  ==========================
kind                                   found when                                         what the analysis does
=====================================  =================================================  ==========================
``sign_flip`` (flows of a side)        the side's flows run against its piston velocity:  both negated back
                                       corr(q_a, -A z') and corr(q_b, A z') both <
                                       -:data:`CORR_MIN` while the position agrees with
                                       its command (or there is none to ask)
``sign_flip`` (one flow channel)       one of the two below -:data:`CORR_MIN`             that channel negated back
``swapped`` (``z_left``/``z_right``)   the left/right difference of the velocities from   swapped back
                                       the flows runs against that of the displacements
                                       (corr < -:data:`CORR_MIN`)
``swapped`` (``p_<side>_a``/``_b``)    the chamber pressures' rates run against the       swapped back
                                       compressibility flows (q_a + A z', q_b - A z') of
                                       their chambers, below -:data:`COMP_MIN` on both
                                       chambers of one side while the other side is
                                       above +:data:`COMP_MIN`, and the two cylinder
                                       forces disagree with the motions (below)
``gain`` (``z_left`` or ``z_right``)   the displacement's piston velocity against the     reported, left in the
                                       flows' (leakage flows the chamber pressures        data; a data problem (no
                                       explain fitted out) differs left from right by     result is computed)
                                       more than :data:`FLOW_GAIN_TOL`, and the           
                                       displacements against their commands disagree the  
                                       same way (named on the side the command tracking   
                                       puts farther off)                                  
=====================================  =================================================  ==========================

The gain test tells a displacement sensor's gain error of a few per cent (below the command
test's :data:`~rigid.io.faults.GAIN_TOL`) from a real stroke gap: a valve that delivers less
makes its piston move less and its flows follow (rigid's ``plant`` preset strokes 2 % short on
the left: the flows' ratio 1.000, the command's 0.981), while a sensor that reads 5 % short
leaves the flows as they were (ratio 0.95).  Without flows the two cannot be told apart.

The swap tests read the displacements' amplitudes and rates: after a ``gain``, ``drift`` or
``dead`` finding of :mod:`rigid.io.faults` (left in the data) they are not made.  Without flows
none of these can be told from the data.  On every 2-DoF log (after the tests
above) :func:`check_force_balance` compares the two cylinder forces with the two motions: forces
anti-correlated while the motions agree (or the reverse) mean one cylinder's chamber pressures
are swapped; without flows the side cannot be told, so the log is refused
(:class:`~rigid.exceptions.DataQualityError`, exit status 1) rather than analysed into wrong
numbers.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
import numpy.typing as npt

from rigid.io.faults import CORR_MIN, LEFT_IN_DATA, DataFault
from rigid.io.sweeplog import SweepLog

__all__ = ["find_consistency_faults", "check_force_balance", "COMP_MIN", "FLOW_GAIN_TOL"]

FloatArray = npt.NDArray[np.float64]

COMP_MIN = 0.25  #: |correlation| of a pressure rate with its compressibility flow that decides a swap
#: relative left/right disagreement of the displacements' piston velocities against those of the
#: flows that is a displacement gain error: at most 0.0024 on the 28 clean 2-DoF logs with flows
#: of both simulators, 0.049 to 0.052 with one displacement read 5 % short
FLOW_GAIN_TOL = 0.02
_BALANCE = ("z_left", "z_right", "p_left_a", "p_left_b", "p_right_a", "p_right_b")  #: the force-balance channels


def _lowpass(x: FloatArray, rate: float, fc: float) -> FloatArray:
    from scipy.signal import butter, sosfiltfilt

    return sosfiltfilt(butter(4, min(fc / (0.5 * rate), 0.95), output="sos"), x)


def _corr(a: FloatArray, b: FloatArray) -> float:
    a = a - a.mean()
    b = b - b.mean()
    den = float(np.sqrt((a @ a) * (b @ b)))
    return float(a @ b) / den if den > 0 else 0.0


def _band_hz(log: SweepLog, z: FloatArray) -> float:
    """The low-pass: 3x the top of the excitation band (PSD within 20 dB of its peak), 5-25 Hz."""
    from scipy.signal import welch

    rate = log.rate_hz
    f, p = welch(z - z.mean(), fs=rate, nperseg=int(min(z.size, max(256, 8 * rate))))
    top = float(f[1:][p[1:] >= p[1:].max() * 0.01].max()) if np.any(p[1:] > 0) else 5.0
    return min(max(3.0 * top, 5.0), 25.0, 0.4 * rate)


def _sides(log: SweepLog) -> list[tuple[str, str, str, str, str, str, str]]:
    """(side, z, p_a, p_b, q_a, q_b, command side) of each cylinder."""
    if log.dof == 2:
        return [(s, f"z_{s}", f"p_{s}_a", f"p_{s}_b", f"q_{s}_a", f"q_{s}_b", s) for s in ("left", "right")]
    return [("left", "z", "p_a", "p_b", "q_a", "q_b", "")]


def _fault(log: SweepLog, kind: str, channels: tuple[str, ...], detail: str, action: str, fix: str) -> DataFault:
    t = log.t
    return DataFault(kind=kind, channel=channels[0], channels=channels, t_start_s=float(t[0]),
                     t_end_s=float(t[-1]), detail=detail, action=action, log=log.name, fix=fix)


def _flow_signs(log: SweepLog, side: str, z: str, qa: str, qb: str, sig: dict, vel: FloatArray
                ) -> list[DataFault]:
    out = []
    ca, cb = _corr(sig[qa], -vel), _corr(sig[qb], vel)
    if ca < -CORR_MIN and cb < -CORR_MIN:
        out.append(_fault(log, "sign_flip", (qa, qb),
                          f"both flows of the {side} cylinder run against its piston velocity (correlation of "
                          f"{qa} with -A {z}' {ca:+.2f}, of {qb} with +A {z}' {cb:+.2f})",
                          f"{qa} and {qb} were negated back for the analysis (a swap of the two looks alike); "
                          "fix the flow meters' sign or wiring", "negate"))
    else:
        for q, c, want in ((qa, ca, f"-A {z}'"), (qb, cb, f"+A {z}'")):
            if c < -CORR_MIN:
                out.append(_fault(log, "sign_flip", (q,), f"{q} runs against {want} (correlation {c:+.2f})",
                                  f"{q} was negated back for the analysis; fix the flow meter's sign", "negate"))
    return out


def _z_swap(vq: dict, vel: dict, leak: dict | None = None, step: int = 1) -> tuple[float, float]:
    """The correlations of the left-right velocity differences (flows against displacements):
    as they are, and with the leakage flows taken out (``leak``: per side the low-passed
    chamber pressures, every ``step``-th sample).

    A chamber's flow is its piston's displacement flow plus leakage flows proportional to the
    chamber pressures (internal to ``p_a - p_b``, external to each): in a heave sweep the two
    pistons move almost alike, and the small left-right difference of the velocities from the
    flows can be mostly the leakage of a worn cylinder (5x leakage: correlation 0.45).  The
    part of both differences that the four chamber pressures do not explain (a least-squares
    fit on the log) is the motion alone (correlation 0.90 or more on the clean corpus)."""
    dq = vq["left"] - vq["right"]
    dz = vel["left"] - vel["right"]
    plain = _corr(dq, dz)
    if not leak:
        return plain, plain
    a, b = dq[::step], dz[::step]
    basis = np.column_stack([np.ones(a.size), *leak["left"], *leak["right"]])
    fit = np.linalg.lstsq(basis, np.column_stack([a, b]), rcond=None)[0]
    res = np.column_stack([a, b]) - basis @ fit
    return plain, _corr(res[:, 0], res[:, 1])


def _z_swap_fault(log: SweepLog, c: tuple[float, float]) -> list[DataFault]:
    """A swap of ``z_left`` and ``z_right`` when the velocity differences, the leakage flows
    taken out, run against each other (below -:data:`~rigid.io.faults.CORR_MIN`) and the plain
    ones do not agree (``c``: :func:`_z_swap`)."""
    plain, part = c
    if part >= -CORR_MIN or plain >= 0.0:
        return []
    return [_fault(log, "swapped", ("z_left", "z_right"),
                   f"the left-right difference of the piston velocities from the flows runs against that of z_left "
                   f"and z_right (correlation {part:+.2f} once the leakage flows the chamber pressures explain are "
                   f"taken out, {plain:+.2f} as they are): the displacement channels are swapped",
                   "z_left and z_right were swapped back for the analysis; fix the channel map ([channels] in the "
                   "rig file) or the wiring", "swap")]


def _compressibility(log: SweepLog, sig: dict, vel: FloatArray, area: tuple[float, float], pa: str, pb: str, qa: str,
                     qb: str, lowpass: Callable[[str], FloatArray], keep_force: dict | None = None
                     ) -> tuple[float, float]:
    """Correlations of the chamber pressures' rates with their chambers' compressibility flows
    (``area``: chamber A's and B's piston areas).

    ``keep_force``: a dict that receives the low-passed cylinder force ``p_b - p_a`` (SI, per
    unit area; a single-rod cylinder's ``p_b A_b / A_a - p_a``) under ``"force_<side>"`` (the
    force-balance check uses it)."""
    rate = log.rate_hz
    aa, ab = area
    lpa = lowpass(pa)
    ca = _corr(np.gradient(lpa, 1.0 / rate), sig[qa] + aa * vel)
    if keep_force is None:
        del lpa
    lpb = lowpass(pb)
    cb = _corr(np.gradient(lpb, 1.0 / rate), sig[qb] - ab * vel)
    if keep_force is not None:
        if ab != aa:
            lpb *= ab / aa
        lpb -= lpa  # lp(p_b) - lp(p_a), in place: the same numbers
        keep_force["force_" + pa.split("_")[1]] = lpb
    return ca, cb


def _p_swap(log: SweepLog, comp: dict[str, tuple[float, float]]) -> list[DataFault]:
    out = []
    for side, _z, pa, pb, _qa, _qb, _c in _sides(log):
        others = [v for s, v in comp.items() if s != side]
        if not others:
            continue  # one cylinder: nothing to compare with
        ca, cb = comp[side]
        if ca < -COMP_MIN and cb < -COMP_MIN and all(min(o) > COMP_MIN for o in others):
            out.append(_fault(log, "swapped", (pa, pb),
                              f"the rates of {pa} and {pb} run against the compressibility flows of their chambers "
                              f"(correlations {ca:+.2f}, {cb:+.2f}; the other cylinder's are positive): the chamber "
                              "pressures are swapped",
                              f"{pa} and {pb} were swapped back for the analysis; fix the channel map or the wiring",
                              "swap"))
    return out


def check_force_balance(log: SweepLog) -> None:
    """Refuse a 2-DoF log whose cylinder forces run against each other while the motions agree
    (or the other way round): one cylinder's chamber pressures are swapped, or its force has the
    wrong sign, and without flows the data cannot tell which (:class:`DataQualityError`)."""
    if log.dof != 2 or not all(log.has(n) for n in _BALANCE):
        return
    rate = log.rate_hz
    fc = _band_hz(log, log.channel("z_left"))

    def lp(n: str) -> FloatArray:
        return _lowpass(log.channel(n), rate, fc)

    # one low-passed channel at a time where possible (a long log: a few full-rate columns)
    cz = _corr(lp("z_left"), lp("z_right"))
    ratio = {s: _area_ratio(log, s) for s in ("left", "right")}
    force = {s: ratio[s] * lp(f"p_{s}_b") - lp(f"p_{s}_a") for s in ("left", "right")}
    cf = _corr(force["left"], force["right"])
    del force
    _refuse_imbalance(log, cz, cf)


def _area_ratio(log: SweepLog, side: str) -> float:
    """A_b / A_a of ``side``'s cylinder (1 for a symmetric one or without the areas)."""
    cyl = getattr(log.rig, f"cylinder_{side}", None) if log.rig is not None else None
    if cyl is None or not cyl.areas_known or not cyl.single_rod:
        return 1.0
    return float(cyl.piston_area_b_m2 / cyl.piston_area_a_m2)
def _imbalanced(cz: float, cf: float) -> bool:
    """Whether the two sides' forces (``cf``) and motions (``cz``) disagree: one anti-correlated,
    the other correlated, both beyond :data:`~rigid.io.faults.CORR_MIN`."""
    return bool(abs(cz) > CORR_MIN and abs(cf) > CORR_MIN and np.sign(cz) != np.sign(cf))


def _refuse_imbalance(log: SweepLog, cz: float, cf: float) -> None:
    """The verdict of :func:`check_force_balance` from the correlations of the two sides'
    low-passed displacements (``cz``) and cylinder forces (``cf``)."""
    from rigid.exceptions import DataQualityError

    if _imbalanced(cz, cf):
        raise DataQualityError(
            log.source.path, f"the cylinder forces A (p_b - p_a) of the two sides are {'anti-' if cf < 0 else ''}"
            f"correlated ({cf:+.2f}) while the displacements are {'anti-' if cz < 0 else ''}correlated ({cz:+.2f}): "
            "the chamber pressures of one cylinder are swapped (p_<side>_a / p_<side>_b)",
            "fix the channel map ([channels] in the rig file) or the wiring; with flow channels logged rigid can "
            "tell which side", channel="p_left_a, p_left_b, p_right_a, p_right_b")


def _flow_gain(vq: FloatArray, vel: FloatArray, leak: Sequence[FloatArray], step: int,
               compressibility: bool = False) -> float:
    """How many times the piston velocity the flows give (``vq``; the leakage flows that the
    chamber pressures ``leak`` explain, with a constant, fitted out on the log) the displacement's
    velocity ``vel`` is: a least-squares slope on every ``step``-th sample.  ``compressibility``:
    the pressures' rates are fitted out too (the oil's compression flows), which puts the slope
    at 1 within 0.5 % on the clean logs of a sweep (about 1.01 without them, up to 1.06 on a soft
    oil column, alike on both sides); on a fixed sine the rates and the pressures span every
    sinusoid of its frequency, and the slope is not told."""
    rates = [np.gradient(p) for p in leak] if compressibility else []
    basis = np.column_stack([vq[::step], np.ones(leak[0].size), *leak, *rates])
    return float(np.linalg.lstsq(basis, vel[::step], rcond=None)[0][0])


def _command_gain(log: SweepLog, side: str) -> float | None:
    """The slope of ``z_<side>`` on its command (``z_ref_<side>`` or ``z_ref``); None without a
    moving command."""
    cmd = f"z_ref_{side}" if log.has(f"z_ref_{side}") else "z_ref"
    if not log.has(cmd) or not np.ptp(log.channel(cmd)) > 0:
        return None
    c = log.channel(cmd) - float(np.mean(log.channel(cmd)))
    z = log.channel(f"z_{side}")
    return float((z - z.mean()) @ c / (c @ c))


def _gain_fault(log: SweepLog, vq: dict, vel: dict, leak: dict, step: int) -> list[DataFault]:
    """A displacement gain error that the flows show (see the module's table): the left/right
    ratio of the displacements' velocities over the flows' beyond :data:`FLOW_GAIN_TOL`, and the
    command tracking's ratio off the same way by at least half as much.  A ratio does not say
    which side is off: named on the side whose slope with the compression flows fitted out
    (1 within 0.5 % on a clean log) is farther from 1, when that side carries at least half of
    the ratio and the other side at most a quarter of it (else nothing is reported)."""
    g = {s: _flow_gain(vq[s], vel[s], leak[s], step) for s in ("left", "right")}
    c = {s: _command_gain(log, s) for s in ("left", "right")}
    cl, cr = c["left"], c["right"]
    if not all(v > 0 for v in g.values()) or cl is None or cr is None or not (cl > 0 and cr > 0):
        return []
    r = float(np.log(g["left"] / g["right"]))
    rc = float(np.log(cl / cr))
    if abs(r) <= np.log1p(FLOW_GAIN_TOL) or np.sign(rc) != np.sign(r) or abs(rc) < 0.5 * abs(r):
        return []
    g1 = {s: _flow_gain(vq[s], vel[s], leak[s], step, compressibility=True) for s in ("left", "right")}
    if not all(v > 0 for v in g1.values()):
        return []
    bad = max(g1, key=lambda s: abs(np.log(g1[s])))
    good = "right" if bad == "left" else "left"
    if abs(np.log(g1[bad])) < 0.5 * abs(r) or abs(np.log(g1[good])) > 0.25 * abs(r):
        return []  # both sides off (a swap of a plant whose sides stroke apart: 1.02 and 0.98)
    name = f"z_{bad}"
    return [_fault(log, "gain", (name,),
                   f"{name} moves {g1[bad]:.3g} times as fast as the flows of its cylinder say (z_{good}: "
                   f"{g1[good]:.3g}; the velocities from the flows, the leakage and compression flows the chamber "
                   f"pressures explain taken out), {g[bad] / g[good]:.3g} times z_{good}'s ratio, and "
                   f"{c[bad]:.3g} times its command against {c[good]:.3g}: a real stroke gap moves the flows too, "
                   f"so the gain of {name}'s sensor is wrong",
                   f"no result is computed from a displacement with the wrong gain; calibrate {name} (its gain in "
                   "the logger or [units] of the rig file) and re-record", "")]


def find_consistency_faults(log: SweepLog, prior: Sequence[DataFault] = ()) -> list[DataFault]:
    """Sign flips and swaps of flows, displacements and chamber pressures, and a displacement
    gain error the flows show (needs the flows).

    Parameters
    ----------
    log : SweepLog
        A validated log, after :func:`rigid.io.faults.repair` of the signal faults (a
        displacement against its command is already negated back).
    prior : sequence of DataFault
        The signal faults found already.  A displacement whose gain or drift is wrong, or whose
        command is dead, is left in the data: the swap tests read the displacements' amplitudes
        and rates, so they are not made on such a log (a 0.5x gain on ``z_left`` would otherwise
        look like swapped chamber pressures).

    Returns
    -------
    list of DataFault
        Empty without flow channels or piston areas.
    """
    trusted = not any(f.kind in LEFT_IN_DATA for f in prior)
    rig = log.rig
    if not log.has_flows or rig is None:
        check_force_balance(log)
        return []
    cyls = {"left": rig.cylinder_left, "right": rig.cylinder_right if log.dof == 2 else None}
    if not rig.cylinder_left.areas_known or (log.dof == 2 and not rig.cylinder_right.areas_known):
        return []
    area = {side: (c.piston_area_a_m2 or 0.0, c.piston_area_b_m2 or 0.0)  # those of _sides(log)
            for side, c in cyls.items() if c is not None and c.areas_known}
    rate = log.rate_hz
    zname = "z_left" if log.dof == 2 else "z"
    fc = _band_hz(log, log.channel(zname))

    def lowpass(n: str) -> FloatArray:
        return _lowpass(log.channel(n), rate, fc)

    # side by side, so that a long log holds a few full-rate columns, not all ten low-passed
    # signals at once; every statistic is the same expression on the same arrays as when they
    # were all held
    found: list[DataFault] = []
    vq: dict[str, FloatArray] = {}
    vel: dict[str, FloatArray] = {}
    comp: dict[str, tuple[float, float]] = {}
    # the force-balance check's statistics (the same low-passed arrays, fc from z_left too)
    # are taken on the way instead of filtering six channels again at the end
    balance = log.dof == 2 and all(log.has(n) for n in _BALANCE)
    held: dict[str, FloatArray] = {}
    corrs: dict[str, float] = {}
    leak: dict[str, list[FloatArray]] = {}  # per side, the chamber pressures (the leakage flows' regressors)
    step = max(1, int(rate // (10.0 * fc)))  # every step-th sample of signals low-passed at fc
    for side, z, pa, pb, qa, qb, _c in _sides(log):
        lz = lowpass(z)
        v = np.gradient(lz, 1.0 / rate)
        if balance and side == "left":
            held["z"] = lz
        elif balance:
            corrs["z"] = _corr(held.pop("z"), lz)
        del lz
        sig = {qa: lowpass(qa), qb: lowpass(qb)}
        flips = _flow_signs(log, side, z, qa, qb, sig, v)
        found += flips
        # the chamber pressures, low-passed once: the leakage flows' regressors of the
        # displacement-swap test, then the compressibility test's own
        lp_p: dict[str, FloatArray] = {}
        if log.dof == 2 and log.has(pa) and log.has(pb):
            lp_p = {pa: lowpass(pa), pb: lowpass(pb)}
            leak[side] = [lp_p[pa][::step].copy(), lp_p[pb][::step].copy()]

        def lowpass_p(n: str, _held: dict[str, FloatArray] = lp_p) -> FloatArray:
            return _held.pop(n) if n in _held else lowpass(n)
        # the pressure test is decided only on a log without any other fault (below), whose
        # flows are then as measured
        if not found:
            comp[side] = _compressibility(log, sig, v, area[side], pa, pb, qa, qb, lowpass_p,
                                          keep_force=held if balance else None)
            if balance and side == "right":
                corrs["force"] = _corr(held.pop("force_left"), held.pop("force_right"))
        del lp_p
        for f in flips:  # test the rest on the flows as corrected
            for c in f.channels:
                sig[c] = -sig[c]
        if log.dof == 2:
            aa, ab = area[side]
            vq[side] = (sig[qb] - sig[qa]) / (2.0 * aa if aa == ab else aa + ab)
            vel[side] = v
        del sig, v
    if log.dof == 2 and trusted:
        # a gain error first: one side's displacement off its flows while the other's agrees
        # (a swap puts both off, in opposite directions); z_left read 5 % long on rigid's plant,
        # whose left strokes 2 % short, turns the sign of the left-right difference as a swap
        # does.  After a gain the other tests, which read the displacements' amplitudes, are
        # not made (as after io's gain)
        gain = _gain_fault(log, vq, vel, leak, step) if len(leak) == 2 else []
        if gain:
            return found + gain
        found += _z_swap_fault(log, _z_swap(vq, vel, leak if len(leak) == 2 else None, step))
    del vq, vel
    if found or not trusted:
        return found  # a pressure test on a log with another fault is not trusted
    # a pressure swap is decided only when the force balance shows it too: the compressibility
    # flows are the small difference of two large flows, and a displacement gain error of a few
    # percent (below the gain test's tolerance) turns their sign while the forces still agree
    found = _p_swap(log, comp) if "force" in corrs and _imbalanced(corrs["z"], corrs["force"]) else []
    if not found:
        if "force" in corrs:
            _refuse_imbalance(log, corrs["z"], corrs["force"])
        else:
            check_force_balance(log)
    return found
