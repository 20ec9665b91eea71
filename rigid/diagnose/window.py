"""The operating-window rule on the modes, one for ``rigid analyze`` and ``rigid whatif``.

Rule (paper section 5): the 1st mechanical mode is the safe region (lowest pressure for a given
stroke) and anchors the window; every other mode is a hazard with a keep-out band of
+-``margin`` (10 %) around it; the window stops below the first hazard above the anchor.  A
mechanical mode that was not determined (a heave sweep does not excite the pitch mode) could lie
anywhere above: the window then stops at the region of the mode that was measured (the 1st
mechanical mode + ``margin``) and says so in its caveat.

:func:`mode_limits` is the rule; ``rigid analyze`` (:mod:`rigid.diagnose.diagnosis`) applies
it to the measured bands (and their flags), ``rigid whatif`` (:func:`mode_window`, through
:func:`rigid.calibrate.window_from_modes`) to a model's modes over the swept range.  An edge
that rests on a mode which itself rests on a stand-in value of a calibrated model is marked
(:func:`window_text`: ``1.0–5.0* Hz``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

__all__ = ["NEAR_MODE_REL", "WindowMode", "ModeLimits", "ModeWindow", "mode_limits", "mode_window", "window_text"]

#: keep-out half-width around a hazardous mode, relative to its frequency
NEAR_MODE_REL = 0.10


@dataclass(frozen=True, slots=True, kw_only=True)
class WindowMode:
    """One mode as the window rule sees it.

    ``name``: ``"1st mechanical"``, ``"2nd mechanical"``, ``"1st integrated"``, ...; ``dof``:
    ``"heave"`` / ``"pitch"`` (or ""); ``freq_hz``: None when not determined; ``stand_in``: the
    stand-in values the mode rests on ("" for a measured or given mode).
    """

    name: str
    dof: str = ""
    freq_hz: float | None = None
    stand_in: str = ""

    @property
    def words(self) -> str:
        """``"2nd mechanical (pitch) mode"``."""
        return f"{self.name}{f' ({self.dof})' if self.dof else ''} mode"


@dataclass(frozen=True, slots=True, kw_only=True)
class ModeLimits:
    """What the modes allow: the upper edge ``cap_hz`` (inf: none) with why and the mode it rests
    on, the keep-out bands ``(lo, hi, mode)`` of the hazardous modes, and the caveats (edges the
    modes could not establish)."""

    cap_hz: float = math.inf
    cap_why: str = ""
    cap_mode: WindowMode | None = None
    keep_out: tuple[tuple[float, float, WindowMode], ...] = ()
    caveats: tuple[str, ...] = ()


def mode_limits(modes: Sequence[WindowMode], anchor_hz: float | None, *, margin: float = NEAR_MODE_REL,
                swept: str | None = None) -> ModeLimits:
    """The rule: the cap above the anchor, the keep-out bands and the caveats.

    ``anchor_hz``: the 1st mechanical mode (or, without it, the band of lowest pressure); without
    an anchor a measured mechanical mode still caps.  ``swept``: the direction the log excites
    (``"heave"`` / ``"pitch"``): a mode of that direction that is not determined was excited but
    not resolved; one of the other direction was not excited (its sweep would help).  None for a
    model (every mode known or a stand-in).
    """
    known = [m for m in modes if m.freq_hz is not None]
    cap, why, cap_mode = math.inf, "", None
    below = anchor_hz if anchor_hz is not None else 0.0
    for m in sorted(known, key=lambda x: float(x.freq_hz or 0.0)):
        fm = float(m.freq_hz or 0.0)
        if m.name != "1st mechanical" and fm > below and fm * (1 - margin) < cap:
            if anchor_hz is not None or m.name.endswith("mechanical"):
                cap, why, cap_mode = fm * (1 - margin), f"stops below the {m.name} mode ({fm:.2f} Hz)", m
    caveats: list[str] = []
    mech1 = next((float(m.freq_hz) for m in known if m.name == "1st mechanical" and m.freq_hz is not None), None)
    for m in modes:
        if m.freq_hz is not None or not m.name.endswith("mechanical"):
            continue  # an oil-column mode lies far above the mechanical ones
        edge = "lower" if m.name == "1st mechanical" else "upper"
        if swept is not None and m.dof == swept:
            caveats.append(f"{edge} edge not established: {m.words} not determined by this {swept} sweep")
        elif swept is None:
            caveats.append(f"{edge} edge not established: {m.words} not determined by the logs the model was "
                           "calibrated on (a stand-in value)")
        elif m.name == "1st mechanical":
            other = "pitch" if m.dof == "heave" else "heave"
            caveats.append(f"lower edge not established: {m.words} not excited; run a {m.dof or other} sweep")
        else:
            caveats.append(f"upper edge not established: {m.words} not excited; run a {m.dof or 'pitch'} sweep")
        if m.name == "1st mechanical":
            continue
        base = mech1 if mech1 is not None else anchor_hz
        if base is not None and base * (1 + margin) < cap:
            cap, cap_mode = base * (1 + margin), None
            why = f"stops at the region of the mode that was measured ({base:.2f} Hz): the {m.words} was not determined"
    keep = tuple((float(m.freq_hz or 0.0) * (1 - margin), float(m.freq_hz or 0.0) * (1 + margin), m)
                 for m in known if m.name != "1st mechanical")
    return ModeLimits(cap_hz=cap, cap_why=why, cap_mode=cap_mode, keep_out=keep, caveats=tuple(caveats))


@dataclass(frozen=True, slots=True, kw_only=True)
class ModeWindow:
    """The window the modes allow over a swept range: ``window`` ``(lo, hi)`` [Hz] or None, the
    reason, the modes its edges rest on (None: the swept range's edge) and the caveat."""

    window: tuple[float, float] | None
    reason: str
    lo_mode: WindowMode | None = None
    hi_mode: WindowMode | None = None
    caveat: str = ""

    @property
    def stand_in_edges(self) -> tuple[WindowMode, ...]:
        """The modes resting on stand-in values that an edge rests on."""
        return tuple(m for m in (self.lo_mode, self.hi_mode) if m is not None and m.stand_in)

    def text(self) -> str:
        """``"1.0–5.0* Hz"`` (``*``: the edge rests on a stand-in mode), or ``"none"``."""
        return window_text(self.window, lo_stand_in=bool(self.lo_mode and self.lo_mode.stand_in),
                           hi_stand_in=bool(self.hi_mode and self.hi_mode.stand_in))


def window_text(window: Sequence[float] | None, *, lo_stand_in: bool = False, hi_stand_in: bool = False) -> str:
    """An operating window as the reports print it: ``"1.0–5.0 Hz"`` (en dash, one decimal), an
    edge resting on a stand-in mode followed by ``*``; ``"none"`` without a window."""
    if window is None:
        return "none"
    lo, hi = float(window[0]), float(window[1])
    return f"{lo:.1f}{'*' if lo_stand_in else ''}–{hi:.1f}{'*' if hi_stand_in else ''} Hz"


def mode_window(modes: Sequence[WindowMode], sweep_hz: tuple[float, float], *,
                margin: float = NEAR_MODE_REL) -> ModeWindow:
    """The rule of :func:`mode_limits` on a model's modes over ``sweep_hz`` (no bands, no flags):
    the part of the swept range free of keep-out bands and below the cap that contains the 1st
    mechanical mode, else the widest such part."""
    lo, hi = float(sweep_hz[0]), float(sweep_hz[1])
    mech1 = next((float(m.freq_hz) for m in modes if m.name == "1st mechanical" and m.freq_hz is not None), None)
    lim = mode_limits(modes, mech1, margin=margin)
    caveat = "; ".join(lim.caveats)
    if mech1 is None and any(m.name.endswith("mechanical") and m.freq_hz is None for m in modes):
        return ModeWindow(window=None, reason="no mechanical mode is known and none anchors a window", caveat=caveat)
    top = min(hi, lim.cap_hz)
    cuts = sorted((a, b, m) for a, b, m in lim.keep_out if a < top and b > lo)
    free: list[tuple[float, float, WindowMode | None, WindowMode | None]] = []
    start, start_mode = lo, None
    for a, b, m in cuts:
        if a > start:
            free.append((start, min(a, top), start_mode, m if a < top else None))
        if b > start:
            start, start_mode = b, m
    if start < top:
        free.append((start, top, start_mode, lim.cap_mode if top < hi else None))
    if not free:
        return ModeWindow(window=None, reason=f"every part of the swept range is within {margin:.0%} of a mode",
                          caveat=caveat)
    inside = [w for w in free if mech1 is not None and w[0] <= mech1 <= w[1]]
    if inside:
        w = inside[0]
        parts = [f"contains the 1st mechanical mode {mech1:.2f} Hz (the paper's safe region)"]
    else:
        w = max(free, key=lambda x: x[1] - x[0])
        parts = [f"the widest part of the swept range {margin:.0%} away from every mode"]
    if w[1] < hi and w[1] >= lim.cap_hz - 1e-9 and lim.cap_why:
        parts.append(lim.cap_why)
    elif w[3] is not None:
        parts.append(f"stops below the {w[3].name} mode ({float(w[3].freq_hz or 0.0):.2f} Hz)")
    if w[2] is not None:
        parts.append(f"starts above the {w[2].name} mode ({float(w[2].freq_hz or 0.0):.2f} Hz)")
    return ModeWindow(window=(w[0], w[1]), reason="; ".join(parts), lo_mode=w[2], hi_mode=w[3], caveat=caveat)
