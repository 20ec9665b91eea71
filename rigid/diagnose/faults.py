"""Checks of the identified numbers against the data that made them: :func:`check_results`.

Each case (see ``docs/report.md``, ``data_faults``):

==========================================  ==================================================
case                                        what the report does
==========================================  ==================================================
an identified integrated mode above         ``low_rate`` finding on ``t``; the integrated
rate / :data:`SAMPLES_PER_PERIOD`           modes, bulk modulus, hydraulic stiffness and
                                            leakage are ``null`` with the reason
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
from rigid.parameters import PARAMETERS, spec_of


if TYPE_CHECKING:  # pragma: no cover
    from rigid.diagnose.segment import Segmentation

__all__ = ["check_results", "exclude_spans", "SAMPLES_PER_PERIOD", "NEG_STD", "HYDRAULIC", "NON_NEGATIVE"]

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


def _rate(modes: dict, params: dict, rate_hz: float, span: tuple[float, float], log: str
          ) -> list[DataFault]:
    freqs = [m["freq_hz"] for m in modes.get("integrated", []) if m.get("freq_hz") is not None]
    if not freqs or max(freqs) <= rate_hz / SAMPLES_PER_PERIOD:
        return []
    f = max(freqs)
    need = SAMPLES_PER_PERIOD * f
    why = (f"the sample rate {rate_hz:g} Hz gives {rate_hz / f:.1f} samples per period of the {f:.1f} Hz integrated "
           f"mode (at least {SAMPLES_PER_PERIOD:g} are needed); log at >= {need:.0f} Hz")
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
                  log: str = "", faults: Sequence[DataFault] = ()) -> tuple[dict, dict, list[DataFault]]:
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

    Returns
    -------
    (modes, params, findings)
        Copies with the affected numbers ``null`` and the reason; the new findings.
    """
    modes, params = copy.deepcopy(dict(modes)), copy.deepcopy(dict(params))
    found = _rate(modes, params, rate_hz, span, log)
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
