"""Checks of the identified numbers against the data that made them: :func:`check_results`.

Each case (see ``docs/report.md``, ``data_faults``):

==========================================  ==================================================
case                                        what the report does
==========================================  ==================================================
an identified integrated mode above         ``low_rate`` finding on ``t``; the integrated
rate / :data:`SAMPLES_PER_PERIOD`           modes, bulk modulus, hydraulic stiffness and
                                            leakage are ``null`` with the reason
no integrated mode identified, and the      the same (the oil columns' stiffness of the rig
rig's oil columns at the softest plausible  file's piston areas and chamber volumes at
bulk modulus on the identified mass above   ``BULK_MODULUS_PLAUSIBLE_PA[0]`` puts the heave
rate / :data:`SAMPLES_PER_PERIOD`           mode no lower than that)
a parameter that is physically >= 0         ``implausible_value`` finding; the value is
(mass, inertia, heave/pitch stiffness,      ``null`` with the reason (a sensor fault, a sign
leakage, bulk modulus, hydraulic            or a channel map is the likely cause)
stiffness, Coulomb friction)
negative by more than :data:`NEG_STD` std
==========================================  ==================================================
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import copy
import dataclasses
from collections.abc import Sequence

import numpy as np

from rigid.io.faults import DataFault
from rigid.parameters import BULK_MODULUS_PLAUSIBLE_PA, PARAMETERS, spec_of


if TYPE_CHECKING:  # pragma: no cover
    from rigid.diagnose.segment import Segmentation
    from rigid.io.rig import RigDescription

__all__ = ["check_results", "column_floor_hz", "exclude_spans", "SAMPLES_PER_PERIOD", "NEG_STD", "HYDRAULIC", "NON_NEGATIVE"]

SAMPLES_PER_PERIOD = 5.0  #: fewest samples per period of an integrated mode for hydraulic numbers
NEG_STD = 2.0  #: a non-negative parameter below -NEG_STD std is a finding, not a value
#: parameters that come from the oil columns (widened to null at a too low sample rate): the
#: registry's ``hydraulic`` ones (report names, 2-DoF form)
HYDRAULIC = tuple(n for n, s in PARAMETERS.items() if s.hydraulic)
#: parameters that cannot be negative (the registry's ``non_negative``), with the channels they are computed from
NON_NEGATIVE = {n: s.channel for n, s in PARAMETERS.items() if s.non_negative}


def _channel_for(name: str, dof: int) -> str:
    spec = spec_of(name)
    if spec is None or not spec.non_negative:
        return ""
    ch = spec.channel.replace("left", "right") if spec.side == "right" else spec.channel
    return {"z_left": "z", "p_left_a": "p_a", "q_left_a": "q_a"}.get(ch, ch) if dof == 1 else ch


def column_floor_hz(rig: "RigDescription | None", params: dict, dof: int) -> float | None:
    """The lowest frequency [Hz] the integrated heave mode can have: the oil columns' stiffness
    ``beta (A_a^2 / V_a + A_b^2 / V_b)`` of every cylinder of ``rig`` at the softest plausible
    bulk modulus (``BULK_MODULUS_PLAUSIBLE_PA[0]``: hoses, air and soft seals rarely bring an oil
    column lower), over the identified mass; None without the areas, the chamber volumes or the
    mass.  A log without flows whose rate is too low shows no integrated mode to identify, so
    only the rig can tell that its rate cannot resolve one."""
    mass = params.get("mass_kg", {}).get("value") if isinstance(params.get("mass_kg"), dict) else None
    if rig is None or mass is None or not float(mass) > 0:
        return None
    k = 0.0
    for c in (rig.cylinder_left, rig.cylinder_right) if dof == 2 else (rig.cylinder_left,):
        va, vb = c.chamber_volume_a_m3, c.chamber_volume_b_m3
        if not c.areas_known or not va or not vb:
            return None
        k += BULK_MODULUS_PLAUSIBLE_PA[0] * (float(c.piston_area_a_m2 or 0.0) ** 2 / va
                                            + float(c.piston_area_b_m2 or 0.0) ** 2 / vb)
    return float(np.sqrt(k / float(mass)) / (2.0 * np.pi))


def _rate(modes: dict, params: dict, rate_hz: float, span: tuple[float, float], log: str,
          floor_hz: float | None = None) -> list[DataFault]:
    freqs = [m["freq_hz"] for m in modes.get("integrated", []) if m.get("freq_hz") is not None]
    if freqs:
        f = max(freqs)
        if f <= rate_hz / SAMPLES_PER_PERIOD:
            return []
        why = (f"the sample rate {rate_hz:g} Hz gives {rate_hz / f:.1f} samples per period of the {f:.1f} Hz "
               f"integrated mode (at least {SAMPLES_PER_PERIOD:g} are needed)")
    elif floor_hz is not None and floor_hz > rate_hz / SAMPLES_PER_PERIOD:
        f = floor_hz
        why = (f"no integrated mode is seen, and the sample rate {rate_hz:g} Hz cannot show one: the rig's oil "
               f"columns (piston areas and chamber volumes of the rig file) at the softest plausible bulk modulus "
               f"({BULK_MODULUS_PLAUSIBLE_PA[0] / 1e9:g} GPa) on the identified mass put the integrated heave mode "
               f"at {f:.1f} Hz or above, {rate_hz / f:.1f} samples per period at most (at least "
               f"{SAMPLES_PER_PERIOD:g} are needed)")
    else:
        return []
    need = SAMPLES_PER_PERIOD * f
    why += f"; log at >= {need:.0f} Hz"
    for fam in ("integrated",):
        for m in modes.get(fam, []):
            if m.get("freq_hz") is not None:
                m.update(freq_hz=None, freq_std_hz=None, damping_ratio=None, reason=why)
    for name, p in params.items():
        spec = spec_of(name)
        if spec is not None and spec.hydraulic and isinstance(p, dict) and p.get("value") is not None:
            p.update(value=None, std=None, reason=why)
    return [DataFault(kind="low_rate", channel="t", channels=("t",), t_start_s=span[0], t_end_s=span[1],
                      detail=why, action="the integrated modes and the hydraulic numbers are left out (null); "
                      f"record again at >= {need:.0f} Hz", log=log)]


def _negatives(params: dict, dof: int, span: tuple[float, float], log: str) -> list[DataFault]:
    out = []
    for name, p in params.items():
        ch = _channel_for(name, dof)
        if not ch or not isinstance(p, dict) or p.get("value") is None:
            continue
        v, s = float(p["value"]), float(p.get("std") or 0.0)
        if v < -NEG_STD * s and v < 0:
            why = (f"identified as {v:.4g} +- {s:.2g}, negative beyond its error: a sensor fault, a sign or a channel "
                   "map is the likely cause (see data_faults)")
            p.update(value=None, std=None, reason=why)
            out.append(DataFault(kind="implausible_value", channel=ch, channels=(ch,), t_start_s=span[0],
                                 t_end_s=span[1], detail=f"{name} {why.split(':')[0]}",
                                 action=f"{name} is not reported; check the signs and the channel map of the "
                                        "sensors it is computed from", log=log))
    return out


def check_results(modes: dict, params: dict, *, rate_hz: float, dof: int, span: tuple[float, float],
                  log: str = "", faults: Sequence[DataFault] = (), rig: "RigDescription | None" = None
                  ) -> tuple[dict, dict, list[DataFault]]:
    """The identified modes and parameters checked against the sample rate and their signs.

    Parameters
    ----------
    modes, params : dict
        ``Identification.modes_json()`` and ``parameters_json()``; not modified.
    rate_hz : float
        The (lowest) sample rate of the logs.
    dof : int
        Degrees of freedom of the rig (for the channel names).
    span : (float, float)
        Start and end [s] of the log, for the findings.
    log : str
        Name of the log, for the findings.
    faults : sequence of DataFault
        Findings so far (a value already explained by a sensor fault still gets its own).
    rig : RigDescription or None
        The rig: with its piston areas and chamber volumes a log whose integrated mode is not
        identified is still checked against the lowest frequency it can have
        (:func:`column_floor_hz`).

    Returns
    -------
    (modes, params, findings)
        Copies with the affected numbers ``null`` and the reason; the new findings.
    """
    modes, params = copy.deepcopy(dict(modes)), copy.deepcopy(dict(params))
    found = _rate(modes, params, rate_hz, span, log, column_floor_hz(rig, params, dof))
    found += _negatives(params, dof, span, log)
    return modes, params, found


def exclude_spans(seg: "Segmentation", spans: Sequence[tuple[float, float]]) -> "Segmentation":
    """The segmentation without the bands that overlap a span [s] cut out for a sensor fault.

    Their samples get band ``-1`` (none) and are not steady, so no band metric, flag or operating
    window is computed from data a faulty sensor corrupted.
    """
    if not spans or seg.bands.empty:
        return seg
    b = seg.bands
    over = np.zeros(len(b), dtype=bool)
    for lo, hi in spans:
        over |= (b["t_start_s"].to_numpy() <= hi) & (b["t_stop_s"].to_numpy() >= lo)
    if not over.any():
        return seg
    dropped = b["band"].to_numpy()[over]
    bi = seg.band_index.copy()
    bi[np.isin(bi, dropped)] = -1
    note = (f"{int(over.sum())} band(s) between {float(b['f_lo_hz'][over].min()):.2f} and "
            f"{float(b['f_hi_hz'][over].max()):.2f} Hz left out: a sensor fault (see data_faults)")
    return dataclasses.replace(seg, bands=b[~over].reset_index(drop=True), band_index=bi,
                               steady=seg.steady & (bi >= 0), notes=(*seg.notes, note))
