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
                                       above +:data:`COMP_MIN`
=====================================  =================================================  ==========================

Without flows none of these can be told from the data.  On every 2-DoF log (after the tests
above) :func:`check_force_balance` compares the two cylinder forces with the two motions: forces
anti-correlated while the motions agree (or the reverse) mean one cylinder's chamber pressures
are swapped; without flows the side cannot be told, so the log is refused
(:class:`~rigid.exceptions.DataQualityError`, exit status 1) rather than analysed into wrong
numbers.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from rigid.io.faults import CORR_MIN, DataFault
from rigid.io.sweeplog import SweepLog

__all__ = ["find_consistency_faults", "check_force_balance", "COMP_MIN"]

FloatArray = npt.NDArray[np.float64]

COMP_MIN = 0.25  #: |correlation| of a pressure rate with its compressibility flow that decides a swap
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


def _flow_signs(log: SweepLog, sig: dict, vel: dict) -> list[DataFault]:
    out = []
    for side, z, _pa, _pb, qa, qb, _c in _sides(log):
        ca, cb = _corr(sig[qa], -vel[side]), _corr(sig[qb], vel[side])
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


def _z_swap(log: SweepLog, sig: dict, vel: dict, area: dict) -> list[DataFault]:
    if log.dof != 2:
        return []
    vq = {s: (sig[f"q_{s}_b"] - sig[f"q_{s}_a"]) / (2.0 * area[s]) for s in ("left", "right")}
    c = _corr(vq["left"] - vq["right"], vel["left"] - vel["right"])
    if c >= -CORR_MIN:
        return []
    return [_fault(log, "swapped", ("z_left", "z_right"),
                   f"the left-right difference of the piston velocities from the flows runs against that of z_left "
                   f"and z_right (correlation {c:+.2f}): the displacement channels are swapped",
                   "z_left and z_right were swapped back for the analysis; fix the channel map ([channels] in the "
                   "rig file) or the wiring", "swap")]


def _p_swap(log: SweepLog, sig: dict, vel: dict, area: dict) -> list[DataFault]:
    comp: dict[str, tuple[float, float]] = {}
    for side, _z, pa, pb, qa, qb, _c in _sides(log):
        rate = log.rate_hz
        ca = _corr(np.gradient(sig[pa], 1.0 / rate), sig[qa] + area[side] * vel[side])
        cb = _corr(np.gradient(sig[pb], 1.0 / rate), sig[qb] - area[side] * vel[side])
        comp[side] = (ca, cb)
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
    _force_balance(log, {n: _lowpass(log.channel(n), rate, fc) for n in _BALANCE})


def _force_balance(log: SweepLog, sig: dict) -> None:
    """:func:`check_force_balance` on the signals already low-passed (``sig`` holds :data:`_BALANCE`)."""
    from rigid.exceptions import DataQualityError

    cz = _corr(sig["z_left"], sig["z_right"])
    cf = _corr(sig["p_left_b"] - sig["p_left_a"], sig["p_right_b"] - sig["p_right_a"])
    if abs(cz) > CORR_MIN and abs(cf) > CORR_MIN and np.sign(cz) != np.sign(cf):
        raise DataQualityError(
            log.source.path, f"the cylinder forces A (p_b - p_a) of the two sides are {'anti-' if cf < 0 else ''}"
            f"correlated ({cf:+.2f}) while the displacements are {'anti-' if cz < 0 else ''}correlated ({cz:+.2f}): "
            "the chamber pressures of one cylinder are swapped (p_<side>_a / p_<side>_b)",
            "fix the channel map ([channels] in the rig file) or the wiring; with flow channels logged rigid can "
            "tell which side", channel="p_left_a, p_left_b, p_right_a, p_right_b")


def find_consistency_faults(log: SweepLog) -> list[DataFault]:
    """Sign flips and swaps of flows, displacements and chamber pressures (needs the flows).

    Parameters
    ----------
    log : SweepLog
        A validated log, after :func:`rigid.io.faults.repair` of the signal faults (a
        displacement against its command is already negated back).

    Returns
    -------
    list of DataFault
        Empty without flow channels or piston areas.
    """
    rig = log.rig
    if not log.has_flows or rig is None:
        check_force_balance(log)
        return []
    area = {"left": rig.cylinder_left.piston_area_m2,
            "right": rig.cylinder_right.piston_area_m2 if log.dof == 2 else None}
    if area["left"] is None or (log.dof == 2 and area["right"] is None):
        return []
    rate = log.rate_hz
    zname = "z_left" if log.dof == 2 else "z"
    fc = _band_hz(log, log.channel(zname))
    names = [n for s in _sides(log) for n in s[1:6]]
    sig = {n: _lowpass(log.channel(n), rate, fc) for n in names}
    vel = {s[0]: np.gradient(sig[s[1]], 1.0 / rate) for s in _sides(log)}
    found = _flow_signs(log, sig, vel)
    for f in found:  # test the rest on the flows as corrected
        for c in f.channels:
            sig[c] = -sig[c]
    found += _z_swap(log, sig, vel, area)
    if found:
        return found  # a pressure test on a log with another fault is not trusted
    found = _p_swap(log, sig, vel, area)
    if not found and log.dof == 2:
        _force_balance(log, sig)  # the same low-pass of the same channels (none of them changed)
    return found
