"""Band flags (docs/contract.md section 4 ``bands``), their thresholds, and mode regions.

A flag is raised per band from the band metrics, then neighbouring bands with
the same kind, side and severity are merged into one flag over their joint frequency range.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from rigid.exceptions import ParameterError

__all__ = ["Thresholds", "thresholds_from_rig", "BandFlag", "flag_bands", "mode_list", "classify_region", "SEVERITIES",
           "KINDS"]

SEVERITIES = ("info", "warning", "danger")
KINDS = ("pressure_minimum", "beating", "imbalance", "resonance", "distortion")
_ORD = ("1st", "2nd", "3rd", "4th")


@dataclass(frozen=True, slots=True, kw_only=True)
class Thresholds:
    """Where a band metric becomes a warning or a danger.

    Fractions are dimensionless (0.02 = 2 %).  A healthy, symmetric oscillator under a stiff
    position loop has a stroke gap and a phase gap at the noise level (< 0.1 % and < 0.1° with
    3 µm LVDT noise on a 3 mm stroke), a gain of 1 and a THD well below 1 %; none of the
    warning levels below is reached.  A 3 % stroke gap or a 20 % envelope modulation is.

    Attributes
    ----------
    gap_warning, gap_danger : float
        Left/right stroke gap over the mean stroke [-] (default 1.5 %, 5 %): a few percent is
        already a tilting mold (paper section 4.4: "the left cylinder was always displaced less";
        the ``plant`` preset reproduces it with a 1.9–2.0 % gap, which 1.5 % flags with margin,
        while sensor noise on a healthy rig gives < 0.1 %).
    phase_warning_deg, phase_danger_deg : float
        Left/right phase gap, each side against its own command [deg] (3°, 10°).
    beating_warning, beating_danger : float
        Envelope modulation depth [-] (10 %, 30 %).
    distortion_warning, distortion_danger : float
        THD of the displacement [-] (3 %, 10 %): friction at velocity reversal.
    resonance_warning, resonance_danger : float
        Stroke over command at the excitation frequency [-] (1.15, 1.5): the mold overshoots
        what the servo asked for.
    pressure_min_rel : float
        Bands whose pressure variation per stroke is within this fraction of the lowest one,
        next to it, belong to the ``pressure_minimum`` band (25 %).
    near_mode_rel : float
        A band is "near" a mode when its centre is within this fraction of the mode's
        frequency (10 %).
    """

    gap_warning: float = 0.015
    gap_danger: float = 0.05
    phase_warning_deg: float = 3.0
    phase_danger_deg: float = 10.0
    beating_warning: float = 0.10
    beating_danger: float = 0.30
    distortion_warning: float = 0.03
    distortion_danger: float = 0.10
    resonance_warning: float = 1.15
    resonance_danger: float = 1.5
    pressure_min_rel: float = 0.25
    near_mode_rel: float = 0.10

    def __post_init__(self) -> None:
        for name in ("gap", "phase", "beating", "distortion", "resonance"):
            w = getattr(self, f"{name}_warning" if name != "phase" else "phase_warning_deg")
            d = getattr(self, f"{name}_danger" if name != "phase" else "phase_danger_deg")
            if not (np.isfinite(w) and np.isfinite(d) and 0 < w <= d):
                raise ParameterError(f"{name} thresholds", (w, d), "finite, positive, warning <= danger",
                                     "Thresholds")
        if not self.resonance_warning > 1.0:
            raise ParameterError("resonance_warning", self.resonance_warning, "a gain above 1", "Thresholds")
        for name in ("pressure_min_rel", "near_mode_rel"):
            if not 0 < getattr(self, name) < 1:
                raise ParameterError(name, getattr(self, name), "a fraction in (0, 1)", "Thresholds")


def thresholds_from_rig(rig: Any, path: str = "<rig>") -> tuple[Thresholds, tuple[str, ...]]:
    """The :class:`Thresholds` of a rig file's ``[thresholds]`` table (defaults for the rest).

    Parameters
    ----------
    rig : RigDescription or None
        Its ``extra["thresholds"]`` table, e.g. ``{gap_warning = 0.02, beating_danger = 0.25}``.
    path : str
        The rig file or log, for messages.

    Returns
    -------
    (Thresholds, tuple of str)
        The thresholds and the names the rig file set.

    Raises
    ------
    RigFileError
        An unknown name (the message lists the valid ones), a value that is not a number, or
        values out of range (warning <= danger, fractions in (0, 1), resonance gain > 1).
    """
    from dataclasses import fields

    from rigid.exceptions import RigFileError

    table = (getattr(rig, "extra", None) or {}).get("thresholds") if rig is not None else None
    if not table:
        return Thresholds(), ()
    if not isinstance(table, Mapping):
        raise RigFileError(path, "[thresholds] must be a table of name = number", "e.g. gap_warning = 0.02")
    valid = [f.name for f in fields(Thresholds)]
    for k, v in table.items():
        if k not in valid:
            raise RigFileError(path, f"[thresholds] unknown name {k!r}", f"valid names: {', '.join(valid)}")
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v):
            raise RigFileError(path, f"[thresholds] {k} = {v!r} must be a finite number")
    try:
        return Thresholds(**{k: float(v) for k, v in table.items()}), tuple(table)
    except ParameterError as e:
        raise RigFileError(path, f"[thresholds] {e.name} = {e.value!r} is out of range: {e.expected}",
                           "fix the [thresholds] table of the rig file") from None


@dataclass(frozen=True, slots=True, kw_only=True)
class BandFlag:
    """One entry of the report's ``bands`` list.

    Attributes
    ----------
    kind : str
        One of :data:`KINDS`.
    f_lo_hz, f_hi_hz : float
        Frequency range [Hz].
    severity : str
        ``"info"``, ``"warning"`` or ``"danger"``.
    side : str
        ``"left"``, ``"right"`` or ``"both"``.
    metric_name : str
    metric_value : float or None
        Worst value over the merged bands (None when not finite).
    threshold : float or None
        The threshold that raised the flag (None for ``pressure_minimum``), in the metric's unit.
    note : str
        An engineer's sentence.
    bands : tuple of int
        Band numbers merged into this flag.
    details : dict
        Extra numbers (e.g. ``beat_freq_hz``, ``f_min_hz``); not part of the JSON contract.
    """

    kind: str
    f_lo_hz: float
    f_hi_hz: float
    severity: str
    side: str
    metric_name: str
    metric_value: float | None
    threshold: float | None
    note: str
    bands: tuple[int, ...] = ()
    details: Mapping[str, Any] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        """The docs/contract.md section 4 form: kind, f_lo_hz, f_hi_hz, severity, side, metric, note."""
        v = self.metric_value
        return {"kind": self.kind, "f_lo_hz": _num(self.f_lo_hz), "f_hi_hz": _num(self.f_hi_hz),
                "severity": self.severity, "side": self.side,
                "metric": {"name": self.metric_name, "value": _num(v)}, "note": self.note}


def _num(v: Any) -> float | None:
    if v is None:
        return None
    v = float(v)
    return round(v, 6) if np.isfinite(v) else None


def _sev(value: float, warning: float, danger: float) -> int:
    """0 none, 1 warning, 2 danger."""
    if not np.isfinite(value):
        return 0
    return 2 if value >= danger else 1 if value >= warning else 0


def _get(row: pd.Series, col: str) -> float:
    v = row.get(col, np.nan)
    try:
        return float(v)
    except (TypeError, ValueError):
        return float("nan")


def _side_of(hit: Sequence[str], sides: Sequence[str]) -> str:
    return "both" if len(hit) == len(sides) or sides == ("single",) else hit[0]


def mode_list(modes: Mapping[str, Sequence[Mapping[str, Any]]] | None) -> list[tuple[str, float]]:
    """``[(name, freq_hz), ...]`` ascending, e.g. ``("1st mechanical", 2.5)``; modes with
    ``freq_hz`` None (not determined by the log) are skipped."""
    out: list[tuple[str, float]] = []
    for family in ("mechanical", "integrated"):
        entries = (modes or {}).get(family) or []
        # mechanical modes: heave before pitch (the 1st mechanical mode, the safe region, is the
        # heave mode even when a pitch-only log found the pitch mode alone)
        found = sorted(((0 if family == "integrated" or m.get("dof", "heave") == "heave" else 1), float(m["freq_hz"]))
                       for m in entries if m.get("freq_hz") is not None and np.isfinite(float(m["freq_hz"])))
        first = 1 if family == "mechanical" and found and found[0][0] == 1 else 0  # pitch alone: the 2nd
        out += [(f"{_ORD[min(i + first, 3)]} {family}", f) for i, (_, f) in enumerate(found)]
    return sorted(out, key=lambda x: x[1])


def classify_region(f_hz: float, modes: list[tuple[str, float]], near_rel: float) -> str:
    """The paper's Table 5–6 column for an excitation frequency: "below 1st mechanical",
    "near 2nd mechanical", "between 1st mechanical and 2nd mechanical", "above ...";
    "" when no mode is known."""
    if not modes:
        return ""
    for name, fm in modes:
        if abs(f_hz - fm) <= near_rel * fm:
            return f"near {name}"
    if f_hz < modes[0][1]:
        return f"below {modes[0][0]}"
    for (n1, f1), (n2, f2) in zip(modes[:-1], modes[1:]):
        if f1 < f_hz < f2:
            return f"between {n1} and {n2}"
    return f"above {modes[-1][0]}"


def _raw_flags(table: pd.DataFrame, sides: tuple[str, ...], th: Thresholds) -> list[dict[str, Any]]:
    out: list[dict[str, Any]] = []
    pct = 100.0
    for _, r in table.iterrows():
        base = {"band": int(r["band"]), "f_lo_hz": float(r["f_lo_hz"]), "f_hi_hz": float(r["f_hi_hz"])}
        if sides == ("left", "right"):
            gap = _get(r, "stroke_gap_pct") / pct
            pg = abs(_get(r, "phase_gap_deg"))
            sg = _sev(gap, th.gap_warning, th.gap_danger)
            sp = _sev(pg, th.phase_warning_deg, th.phase_danger_deg)
            if max(sg, sp) > 0:
                if sg >= sp:
                    out.append(base | {"kind": "imbalance", "sev": sg, "side": str(r["short_side"]),
                                       "metric": "stroke_gap_pct", "value": gap * pct,
                                       "threshold": pct * (th.gap_danger if sg == 2 else th.gap_warning)})
                else:
                    out.append(base | {"kind": "imbalance", "sev": sp, "side": str(r["lag_side"]),
                                       "metric": "phase_gap_deg", "value": pg,
                                       "threshold": th.phase_danger_deg if sp == 2 else th.phase_warning_deg})
        for kind, col, w, d, metric, scale in (
                ("beating", "mod_depth_{s}", th.beating_warning, th.beating_danger, "mod_depth_pct", pct),
                ("distortion", "thd_{s}", th.distortion_warning, th.distortion_danger, "thd_pct", pct),
                ("resonance", "gain_{s}", th.resonance_warning, th.resonance_danger, "gain_vs_command", 1.0)):
            vals = {s: _get(r, col.format(s=s)) for s in sides}
            sev = {s: _sev(v, w, d) for s, v in vals.items()}
            top = max(sev.values())
            if top == 0:
                continue
            hit = [s for s in sides if sev[s] == top]
            worst = max(hit, key=lambda s: vals[s])
            extra = {}
            if kind == "beating":
                extra["beat_freq_hz"] = _get(r, f"beat_freq_{worst}_hz")
            out.append(base | {"kind": kind, "sev": top, "side": _side_of(hit, sides), "metric": metric,
                               "value": vals[worst] * scale, "threshold": (d if top == 2 else w) * scale,
                               **extra})
    return out


_NOTES = {
    "imbalance": "{side} cylinder strokes {value:.1f} % less than the other ({sev} at {threshold:g} %): the "
                 "mold tilts; check the entrance flow and servo gain of the {side} side",
    "imbalance_phase": "{side} cylinder lags the other by {value:.1f}° ({sev} at {threshold:g}°): the mold "
                       "twists each stroke; check the {side} servo valve and oil column",
    "beating": "displacement envelope modulated by {value:.0f} % ({sev} at {threshold:g} %) at a beat "
               "frequency of {beat}: a free mode close to the excitation is ringing",
    "distortion": "displacement THD {value:.1f} % ({sev} at {threshold:g} %): distortion at velocity "
                  "reversal, the fingerprint of friction",
    "resonance": "stroke {value:.2f}× the command ({sev} at {threshold:g}×): the mold overshoots near a "
                 "natural frequency",
}


def _merge(raw: list[dict[str, Any]], band_order: list[int]) -> list[dict[str, Any]]:
    pos = {b: i for i, b in enumerate(band_order)}
    raw = sorted(raw, key=lambda x: (x["kind"], x["metric"], x["side"], x["sev"], pos[x["band"]]))
    merged: list[dict[str, Any]] = []
    for x in raw:
        m = merged[-1] if merged else None
        if (m is not None and m["kind"] == x["kind"] and m["metric"] == x["metric"] and m["side"] == x["side"]
                and m["sev"] == x["sev"] and pos[x["band"]] == pos[m["bands"][-1]] + 1):
            m["bands"].append(x["band"])
            m["f_lo_hz"] = min(m["f_lo_hz"], x["f_lo_hz"])
            m["f_hi_hz"] = max(m["f_hi_hz"], x["f_hi_hz"])
            if x["value"] > m["value"]:
                m.update({k: x[k] for k in x if k not in ("bands", "f_lo_hz", "f_hi_hz", "band")})
        else:
            merged.append(dict(x, bands=[x["band"]]))
    return merged


def flag_bands(table: pd.DataFrame, sides: tuple[str, ...], thresholds: Thresholds) -> list[BandFlag]:
    """Warning/danger flags (imbalance, beating, distortion, resonance) from band metrics.

    Neighbouring bands with the same kind, metric, side and severity are merged; the merged
    flag carries the worst value.  ``pressure_minimum`` is added by
    :func:`rigid.diagnose.diagnosis.diagnose` (it needs the whole sweep).
    """
    if table.empty:
        return []
    order = [int(b) for b in table.sort_values("f_center_hz")["band"]]
    flags: list[BandFlag] = []
    for m in _merge(_raw_flags(table, sides, thresholds), order):
        key = "imbalance_phase" if m["metric"] == "phase_gap_deg" else m["kind"]
        bf = m.get("beat_freq_hz", float("nan"))
        beat = f"{bf:.2f} Hz" if np.isfinite(bf) else "(not resolved)"
        note = _NOTES[key].format(side=m["side"], value=m["value"], threshold=m["threshold"], beat=beat,
                                  sev=SEVERITIES[m["sev"]])
        details = {"beat_freq_hz": float(bf)} if m["kind"] == "beating" and np.isfinite(bf) else {}
        flags.append(BandFlag(kind=m["kind"], f_lo_hz=m["f_lo_hz"], f_hi_hz=m["f_hi_hz"],
                              severity=SEVERITIES[m["sev"]], side=m["side"], metric_name=m["metric"],
                              metric_value=float(m["value"]), threshold=float(m["threshold"]), note=note,
                              bands=tuple(m["bands"]), details=details))
    return sorted(flags, key=lambda f: (f.f_lo_hz, f.kind))
