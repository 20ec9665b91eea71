"""``diagnose``: from a sweep log to flagged bands and a recommended operating window.

DESIGN.md section 4 item 5; CONTRACT.md section 4 (``bands``, ``operating_window_hz``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd

from rigid.diagnose.flags import SEVERITIES, BandFlag, Thresholds, classify_region, flag_bands, mode_list
from rigid.diagnose.metrics import BandMetrics, band_metrics
from rigid.diagnose.segment import Segmentation, segment_sweep

if TYPE_CHECKING:  # pragma: no cover
    from rigid.io.sweeplog import SweepLog

__all__ = ["Diagnosis", "diagnose"]


@dataclass(frozen=True, slots=True, kw_only=True)
class Diagnosis:
    """Flagged bands of one sweep and the recommended operating window.

    Attributes
    ----------
    flags : tuple of BandFlag
        Sorted by frequency.
    operating_window_hz : tuple of (float, float) or None
        Recommended ``[lo, hi]`` [Hz] within the swept range, None when no band qualifies.
    operating_window_reason : str
        The rule's outcome in words.
    metrics : BandMetrics
        The band table (with a ``region`` column: the band against the modes, paper Tables 5–6).
    segmentation : Segmentation
    thresholds : Thresholds
    modes : list of (str, float)
        The modes used for the classification, ascending.
    notes : tuple of str
    """

    flags: tuple[BandFlag, ...]
    operating_window_hz: tuple[float, float] | None
    operating_window_reason: str
    metrics: BandMetrics
    segmentation: Segmentation
    thresholds: Thresholds
    modes: list[tuple[str, float]] = field(default_factory=list)
    notes: tuple[str, ...] = ()

    @property
    def table(self) -> pd.DataFrame:
        """The band-metric table (see :data:`rigid.diagnose.metrics.COLUMNS`, plus ``region``)."""
        return self.metrics.table

    def bands_json(self) -> list[dict[str, Any]]:
        """The report's ``bands`` list, exactly in the CONTRACT.md section 4 form."""
        return [f.to_json() for f in self.flags]

    def to_json(self) -> dict[str, Any]:
        """``{"bands": [...], "operating_window_hz": [lo, hi] | None, "operating_window_reason": str}``."""
        w = self.operating_window_hz
        return {"bands": self.bands_json(),
                "operating_window_hz": None if w is None else [round(w[0], 6), round(w[1], 6)],
                "operating_window_reason": self.operating_window_reason}

    def summary(self) -> str:
        seg = self.segmentation
        lines = [f"Diagnosis: {seg.kind} sweep, {len(seg.bands)} bands "
                 f"({self.table['f_lo_hz'].min():.2f}–{self.table['f_hi_hz'].max():.2f} Hz)"
                 if len(seg.bands) else "Diagnosis: no usable band"]
        for f in self.flags:
            lines.append(f"  [{f.severity:7s}] {f.kind:16s} {f.f_lo_hz:5.2f}–{f.f_hi_hz:5.2f} Hz  {f.side:5s}  {f.note}")
        w = self.operating_window_hz
        lines.append(f"  operating window: {'none' if w is None else f'{w[0]:.2f}–{w[1]:.2f} Hz'} — "
                     f"{self.operating_window_reason}")
        lines += [f"  note: {n}" for n in self.notes]
        return "\n".join(lines)


def _pressure_minimum(table: pd.DataFrame, th: Thresholds, modes: list[tuple[str, float]]
                      ) -> tuple[BandFlag | None, float | None, str | None]:
    """The band(s) of lowest pressure variation per stroke, if interior to the sweep."""
    col = "dp_per_stroke_Pa_per_m"
    if col not in table or table[col].notna().sum() < 3:
        return None, None, "pressure minimum: fewer than 3 bands with pressure channels"
    tab = table[table[col].notna()].sort_values("f_center_hz").reset_index(drop=True)
    v = tab[col].to_numpy(dtype=float)
    fc = tab["f_center_hz"].to_numpy(dtype=float)
    i = int(np.argmin(v))
    if i == 0 or i == v.size - 1:
        edge = "lowest" if i == 0 else "highest"
        return None, None, (f"pressure variation per stroke is lowest at the {edge} band "
                            f"({fc[i]:.2f} Hz): the minimum may lie outside the swept range")
    # parabola through the minimum and its neighbours
    x, y = fc[i - 1:i + 2], v[i - 1:i + 2]
    a, b, _ = np.polyfit(x, y, 2)
    f_min = float(-b / (2 * a)) if a > 0 else float(fc[i])
    f_min = float(np.clip(f_min, x[0], x[2]))
    lo = hi = i
    lim = (1.0 + th.pressure_min_rel) * v[i]
    while lo > 0 and v[lo - 1] <= lim:
        lo -= 1
    while hi < v.size - 1 and v[hi + 1] <= lim:
        hi += 1
    region = classify_region(f_min, modes, th.near_mode_rel)
    where = f" ({region})" if region else ""
    note = (f"lowest pressure variation per stroke, {v[i] * 1e-5 * 1e-3:.3g} bar/mm near {f_min:.2f} Hz{where}: "
            "the spring carries the inertia here, the paper's safe region for operation")
    flag = BandFlag(kind="pressure_minimum", f_lo_hz=float(tab["f_lo_hz"][lo]), f_hi_hz=float(tab["f_hi_hz"][hi]),
                    severity="info", side="both", metric_name="dp_per_stroke_Pa_per_m", metric_value=float(v[i]),
                    threshold=None, note=note, bands=tuple(int(b) for b in tab["band"][lo:hi + 1]),
                    details={"f_min_hz": f_min})
    return flag, f_min, None


def _operating_window(table: pd.DataFrame, flags: Sequence[BandFlag], modes: list[tuple[str, float]],
                      th: Thresholds, f_anchor: float | None) -> tuple[tuple[float, float] | None, str]:
    """Contiguous run of the least-flagged bands, away from modes, around the anchor.

    Rule: (1) drop bands near a mode other than the 1st mechanical one; (2) rank each remaining
    band by the worst severity of the flags covering it (info counts as none); (3) keep the
    maximal runs of neighbouring bands at the best rank; (4) choose the run containing the anchor
    (1st mechanical mode if known and swept, else the pressure minimum), else the run nearest
    to it, else the widest run.
    """
    if table.empty:
        return None, "no band with enough steady samples"
    tab = table.sort_values("f_center_hz").reset_index(drop=True)
    rank = np.zeros(len(tab), dtype=int)
    why: list[set[str]] = [set() for _ in range(len(tab))]
    pos = {int(b): i for i, b in enumerate(tab["band"])}
    for f in flags:
        r = SEVERITIES.index(f.severity)
        for b in f.bands:
            if b in pos and r > 0:
                rank[pos[b]] = max(rank[pos[b]], r)
                why[pos[b]].add(f.kind)
    eligible = np.ones(len(tab), dtype=bool)
    avoid = [(n, fm) for n, fm in modes if n != "1st mechanical"]
    for n, fm in avoid:
        eligible &= ~(np.abs(tab["f_center_hz"].to_numpy() - fm) <= th.near_mode_rel * fm)
    if not eligible.any():
        return None, "every swept band lies near a natural frequency"
    best = int(rank[eligible].min())
    ok = eligible & (rank == best)
    runs: list[tuple[int, int]] = []
    i = 0
    while i < len(tab):
        if ok[i]:
            j = i
            while j + 1 < len(tab) and ok[j + 1]:
                j += 1
            runs.append((i, j))
            i = j + 1
        else:
            i += 1
    fc = tab["f_center_hz"].to_numpy()
    lo_hz, hi_hz = tab["f_lo_hz"].to_numpy(), tab["f_hi_hz"].to_numpy()

    def dist(run: tuple[int, int]) -> float:
        if f_anchor is None:
            return 0.0
        if lo_hz[run[0]] <= f_anchor <= hi_hz[run[1]]:
            return 0.0
        return float(min(abs(fc[run[0]] - f_anchor), abs(fc[run[1]] - f_anchor)))

    run = min(runs, key=lambda r: (dist(r), -(hi_hz[r[1]] - lo_hz[r[0]])))
    window = (float(lo_hz[run[0]]), float(hi_hz[run[1]]))
    parts = []
    if f_anchor is not None:
        parts.append(f"{'contains' if dist(run) == 0 else 'is the clean region nearest to'} "
                     f"{f_anchor:.2f} Hz (1st mechanical mode / pressure minimum, the paper's safe region)")
    else:
        parts.append("widest clean region (no mode or pressure minimum known to centre it)")
    if avoid:
        parts.append("bands near " + ", ".join(f"{n} ({fm:.2f} Hz)" for n, fm in avoid) + " excluded")
    if best > 0:
        kinds = sorted(set().union(*(why[k] for k in range(run[0], run[1] + 1))))
        parts.append(f"no band is free of warnings; this is the least severe region ({SEVERITIES[best]}: "
                     f"{', '.join(kinds)})")
    else:
        parts.append("no warning or danger flag in the window")
    return window, "; ".join(parts)


def diagnose(log: "SweepLog", *, modes: Mapping[str, Sequence[Mapping[str, Any]]] | None = None,
             thresholds: Thresholds = Thresholds(), band_width_hz: float = 0.5, kind: str = "auto",
             n_harmonics: int = 5, exclude_s: Sequence[tuple[float, float]] = ()) -> Diagnosis:
    """Segment a sweep, measure every band, raise flags and recommend an operating window.

    Parameters
    ----------
    log : SweepLog
        A sweep (2-DoF: ``z_left``, ``z_right`` and the four chamber pressures; 1-DoF: ``z``,
        ``p_a``, ``p_b``), ideally with its command ``z_ref`` / ``z_ref_left``.
    modes : mapping, optional
        ``{"mechanical": [{"freq_hz": 2.5, "dof": "heave"}, ...], "integrated": [...]}`` from the
        identification; entries with ``freq_hz`` None are ignored.  Used to label each band's
        region (paper Tables 5–6), to exclude bands near modes from the operating window and to
        anchor it at the 1st mechanical mode.
    thresholds : Thresholds
    band_width_hz : float
        Band width of a chirp [Hz] (a stepped sine has one band per dwell).
    kind : {"auto", "chirp", "stepped"}
    n_harmonics : int
        Harmonics fitted per band (THD).
    exclude_s : sequence of (float, float)
        Time spans [s] a sensor fault corrupted (``rigid.io.faults.masked_spans``); the bands
        overlapping them are left out (:func:`rigid.diagnose.faults.exclude_spans`).

    Returns
    -------
    Diagnosis

    Examples
    --------
    >>> d = diagnose(log)                                     # doctest: +SKIP
    >>> d.bands_json()[0]["kind"], d.operating_window_hz      # doctest: +SKIP
    ('pressure_minimum', (2.0, 4.5))
    """
    seg = segment_sweep(log, band_width_hz=band_width_hz, kind=kind)
    if exclude_s:
        from rigid.diagnose.faults import exclude_spans

        seg = exclude_spans(seg, exclude_s)
    metrics = band_metrics(log, seg, n_harmonics=n_harmonics)
    ml = mode_list(modes)
    notes = list(metrics.notes)
    table = metrics.table.copy()
    if not table.empty:
        table["region"] = [classify_region(float(f), ml, thresholds.near_mode_rel) for f in table["f_center_hz"]]
    metrics = BandMetrics(table=table, sides=metrics.sides, segmentation=seg, n_harmonics=n_harmonics,
                          notes=metrics.notes)
    flags = flag_bands(table, metrics.sides, thresholds)
    pm, f_min, pm_note = _pressure_minimum(table, thresholds, ml) if not table.empty else (None, None, None)
    if pm is not None:
        flags = sorted([*flags, pm], key=lambda f: (f.f_lo_hz, f.kind))
    if pm_note:
        notes.append(pm_note)
    anchor = f_min
    mech1 = [fm for n, fm in ml if n == "1st mechanical"]
    if mech1 and not table.empty and table["f_lo_hz"].min() <= mech1[0] <= table["f_hi_hz"].max():
        anchor = mech1[0]
    window, reason = _operating_window(table, flags, ml, thresholds, anchor)
    return Diagnosis(flags=tuple(flags), operating_window_hz=window, operating_window_reason=reason,
                     metrics=metrics, segmentation=seg, thresholds=thresholds, modes=ml, notes=tuple(notes))
