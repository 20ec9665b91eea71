"""``diagnose``: from a log to its tests, flagged bands and a recommended operating window.

Bands are a property of a sweep: a log without one (pulses, random, multisine, one fixed
frequency) has no flagged band and says why (``bands_reason``).  A log that holds several
tests is split into them (``tests``); each sweep test is measured and flagged on its own.

The operating window says what it knows: it is bounded above by the lowest measured mode
(other than the 1st mechanical one) or flag above its anchor, and where a mechanical mode that
could lie in it was not determined (a heave sweep does not excite the pitch mode) the window
stops at the region of the mode that was measured and ``operating_window_caveat`` says so.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd

from rigid.diagnose.flags import SEVERITIES, BandFlag, Thresholds, classify_region, flag_bands
from rigid.diagnose.metrics import BandMetrics, band_metrics
from rigid.diagnose.segment import Segmentation, segment_sweep
from rigid.diagnose.window import WindowMode, mode_limits

if TYPE_CHECKING:  # pragma: no cover
    from rigid.identify.spectra import InstantaneousFrequency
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
        The modes used for the classification, ascending, named in the rig's order (a pitch
        sweep's pitch mode is the 2nd mechanical mode even when the 1st was not determined).
    notes : tuple of str
    bands_reason : str
        Why the log has no flagged band ("" when it holds a sweep).
    operating_window_caveat : str
        What the window does not know ("" when nothing): e.g. "upper edge not established: 2nd
        mechanical (pitch) mode not excited; run a pitch sweep".
    tests : tuple of dict
        One entry per test of the log (:meth:`rigid.diagnose.segment.TestSpan.to_json` plus
        ``bands`` and ``operating_window_hz`` of that test).
    """

    flags: tuple[BandFlag, ...]
    operating_window_hz: tuple[float, float] | None
    operating_window_reason: str
    metrics: BandMetrics
    segmentation: Segmentation
    thresholds: Thresholds
    modes: list[tuple[str, float]] = field(default_factory=list)
    notes: tuple[str, ...] = ()
    bands_reason: str = ""
    operating_window_caveat: str = ""
    tests: tuple[dict[str, Any], ...] = ()

    @property
    def table(self) -> pd.DataFrame:
        """The band-metric table (see :data:`rigid.diagnose.metrics.COLUMNS`, plus ``region``)."""
        return self.metrics.table

    def bands_json(self) -> list[dict[str, Any]]:
        """The report's ``bands`` list, exactly in the docs/contract.md section 4 form."""
        return [f.to_json() for f in self.flags]

    def to_json(self) -> dict[str, Any]:
        """``{"bands": [...], "operating_window_hz": [lo, hi] | None, "operating_window_reason": str,
        "operating_window_caveat": str | None, "bands_reason": str | None, "tests": [...]}``."""
        return {"bands": self.bands_json(),
                "operating_window_hz": _window_json(self.operating_window_hz),
                "operating_window_reason": self.operating_window_reason,
                "operating_window_caveat": self.operating_window_caveat or None,
                "bands_reason": self.bands_reason or None,
                "tests": [dict(x) for x in self.tests]}

    def summary(self) -> str:
        seg = self.segmentation
        what = f"{seg.kind} sweep" if seg.sweep_tests and len(seg.tests) == 1 else (
            f"{len(seg.tests)} tests" if len(seg.tests) > 1 else f"{seg.kind} (not a sweep)")
        lines = [f"Diagnosis: {what}, {len(seg.bands)} bands "
                 f"({self.table['f_lo_hz'].min():.2f}–{self.table['f_hi_hz'].max():.2f} Hz)"
                 if len(seg.bands) else f"Diagnosis: {what}, no usable band"]
        for f in self.flags:
            lines.append(f"  [{f.severity:7s}] {f.kind:16s} {f.f_lo_hz:5.2f}–{f.f_hi_hz:5.2f} Hz  {f.side:5s}  {f.note}")
        w = self.operating_window_hz
        lines.append(f"  operating window: {'none' if w is None else f'{w[0]:.2f}–{w[1]:.2f} Hz'} — "
                     f"{self.operating_window_reason}")
        if self.operating_window_caveat:
            lines.append(f"  caveat: {self.operating_window_caveat}")
        if self.bands_reason:
            lines.append(f"  no bands: {self.bands_reason}")
        if len(self.tests) > 1:
            lines += [f"  test {x['index'] + 1}: {x['kind']} {x['t_start_s']:.1f}–{x['t_stop_s']:.1f} s, "
                      f"{len(x['bands'])} flags" for x in self.tests]
        lines += [f"  note: {n}" for n in self.notes]
        return "\n".join(lines)


def _window_json(w: tuple[float, float] | None) -> list[float] | None:
    return None if w is None else [round(w[0], 6), round(w[1], 6)]


_DOF_RANK = {"heave": 0, "pitch": 1}
_ORDINALS = ("1st", "2nd", "3rd", "4th")


def ordinal(i: int) -> str:
    """1 -> "1st", 2 -> "2nd", ..."""
    return _ORDINALS[i - 1] if 1 <= i <= len(_ORDINALS) else f"{i}th"


def named_modes(modes: Mapping[str, Sequence[Mapping[str, Any]]] | None
                ) -> tuple[list[tuple[str, float]], list[tuple[str, str]]]:
    """Determined modes ``[(name, freq_hz), ...]`` ascending and undetermined ones ``[(name, dof)]``.

    Names follow the rig's order: within a family, modes are ranked by frequency when all are
    determined, else by degree of freedom (heave before pitch), so a pitch sweep that did not
    determine the heave mode calls its pitch mode "2nd mechanical".
    """
    known: list[tuple[str, float]] = []
    unknown: list[tuple[str, str]] = []
    for family in ("mechanical", "integrated"):
        entries = list((modes or {}).get(family) or [])

        def freq(m: Mapping[str, Any]) -> float | None:
            f = m.get("freq_hz")
            return float(f) if f is not None and np.isfinite(float(f)) else None

        if all(freq(m) is not None for m in entries):
            entries.sort(key=lambda m: freq(m) or 0.0)
        else:
            entries.sort(key=lambda m: (_DOF_RANK.get(str(m.get("dof")), 9), freq(m) or 0.0))
        for i, m in enumerate(entries, start=1):
            name = f"{ordinal(i)} {family}"
            f = freq(m)
            if f is None:
                unknown.append((name, str(m.get("dof") or "")))
            else:
                known.append((name, f))
    return sorted(known, key=lambda x: x[1]), unknown


def _is_pitch_sweep(log: "SweepLog") -> bool:
    """Whether the cylinders were commanded in anti-phase (a pitch sweep)."""
    if not (log.has("z_ref_left") and log.has("z_ref_right")):
        return False
    a, b = np.asarray(log.channel("z_ref_left")), np.asarray(log.channel("z_ref_right"))
    if np.std(a) == 0 or np.std(b) == 0:
        return False
    return bool(np.corrcoef(a, b)[0, 1] < -0.5)


def _pressure_minimum(table: pd.DataFrame, th: Thresholds, modes: list[tuple[str, float]], *,
                      pitch: bool = False) -> tuple[BandFlag | None, float | None, str | None]:
    """The band(s) of lowest pressure variation per stroke, if interior to the sweep.

    The returned frequency anchors the window only when the minimum can be the 1st mechanical
    mode: not in a pitch sweep, and not near another measured mode.
    """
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
    other = region.startswith("near ") and region != "near 1st mechanical"
    head = f"lowest pressure variation per stroke, {v[i] * 1e-5 * 1e-3:.3g} bar/mm near {f_min:.2f} Hz{where}: "
    if pitch:
        note = head + ("in a pitch sweep this is the pitch (2nd mechanical) mode, not the heave safe region; "
                       "do not operate there")
    elif other:
        note = head + "it marks that mode, not the paper's safe region"
    else:
        note = head + "the spring carries the inertia here, the paper's safe region for operation"
    flag = BandFlag(kind="pressure_minimum", f_lo_hz=float(tab["f_lo_hz"][lo]), f_hi_hz=float(tab["f_hi_hz"][hi]),
                    severity="info", side="both", metric_name="dp_per_stroke_Pa_per_m", metric_value=float(v[i]),
                    threshold=None, note=note, bands=tuple(int(b) for b in tab["band"][lo:hi + 1]),
                    details={"f_min_hz": f_min})
    return flag, (None if pitch or other else f_min), None


def _window_modes(modes: list[tuple[str, float]], unknown: list[tuple[str, str]]) -> list[WindowMode]:
    """The determined ``(name, freq)`` and undetermined ``(name, dof)`` modes for the window rule."""
    return ([WindowMode(name=n, freq_hz=fm) for n, fm in modes]
            + [WindowMode(name=n, dof=dof) for n, dof in unknown])


def _operating_window(table: pd.DataFrame, flags: Sequence[BandFlag], modes: list[tuple[str, float]],
                      th: Thresholds, f_anchor: float | None, unknown: list[tuple[str, str]] | None = None,
                      swept: str | None = None) -> tuple[tuple[float, float] | None, str, str]:
    """Contiguous run of the least-flagged bands, away from modes, around the anchor.

    Rule: (1) drop bands near a mode other than the 1st mechanical one, and bands above the
    cap: the first measured mode above the anchor (less the near-mode margin) or, when a
    mechanical mode that could lie in the window was not determined, the region of the mode
    that was (1st mechanical mode + margin); (2) rank each remaining band by the worst severity
    of the flags covering it (info counts as none); (3) keep the maximal runs of neighbouring
    bands at the best rank; (4) choose the run containing the anchor (1st mechanical mode if
    known and swept, else the pressure minimum), else the run nearest to it, else the widest.
    Returns (window, reason, caveat).
    """
    lim = mode_limits(_window_modes(modes, list(unknown or [])), f_anchor, margin=th.near_mode_rel, swept=swept)
    cap, cap_why = lim.cap_hz, lim.cap_why
    caveat = "; ".join(lim.caveats)
    if table.empty:
        return None, "no band with enough steady samples", caveat
    if unknown and any(n.endswith("mechanical") for n, _ in unknown) and f_anchor is None and not any(
            n.endswith("mechanical") for n, _ in modes):
        return None, "no mechanical mode was measured and none anchors a window", caveat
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
    eligible = tab["f_lo_hz"].to_numpy() < cap
    avoid = [(n, fm) for n, fm in modes if n != "1st mechanical"]
    fc_all = tab["f_center_hz"].to_numpy()
    for k_lo, k_hi, _m in lim.keep_out:  # the rule's keep-out bands: +-near_mode_rel around each hazard
        eligible &= ~((fc_all >= k_lo) & (fc_all <= k_hi))
    if not eligible.any():
        return None, "every swept band lies near a natural frequency or above an unmeasured one", caveat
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
    lo_hz, hi_hz = tab["f_lo_hz"].to_numpy(), np.minimum(tab["f_hi_hz"].to_numpy(), cap)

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
    if cap_why and window[1] >= cap - 1e-9:
        parts.append(cap_why)
    if avoid:
        parts.append("bands near " + ", ".join(f"{n} ({fm:.2f} Hz)" for n, fm in avoid) + " excluded")
    if best > 0:
        kinds = sorted(set().union(*(why[k] for k in range(run[0], run[1] + 1))))
        parts.append(f"no band is free of warnings; this is the least severe region ({SEVERITIES[best]}: "
                     f"{', '.join(kinds)})")
    else:
        parts.append("no warning or danger flag in the window")
    return window, "; ".join(parts), caveat


@dataclass(frozen=True, slots=True)
class _TestResult:
    flags: list[BandFlag]
    window: tuple[float, float] | None
    reason: str
    caveat: str
    notes: list[str]


def _diagnose_test(table: pd.DataFrame, sides: tuple[str, ...], th: Thresholds, ml: list[tuple[str, float]],
                   unknown: list[tuple[str, str]], pitch: bool) -> _TestResult:
    """Flags, pressure minimum and window of one sweep test's bands."""
    flags = flag_bands(table, sides, th)
    notes: list[str] = []
    pm, f_min, pm_note = _pressure_minimum(table, th, ml, pitch=pitch) if not table.empty else (None, None, None)
    if pm is not None:
        flags = sorted([*flags, pm], key=lambda f: (f.f_lo_hz, f.kind))
    if pm_note:
        notes.append(pm_note)
    anchor = f_min
    mech1 = [fm for n, fm in ml if n == "1st mechanical"]
    if mech1 and not table.empty and table["f_lo_hz"].min() <= mech1[0] <= table["f_hi_hz"].max():
        anchor = mech1[0]
    window, reason, caveat = _operating_window(table, flags, ml, th, anchor, unknown,
                                               swept="pitch" if pitch else "heave")
    return _TestResult(flags=flags, window=window, reason=reason, caveat=caveat, notes=notes)


def _no_window_reason(seg: Segmentation) -> str:
    if any(x.kind == "fixed" for x in seg.tests):
        return "a single excitation frequency claims no window: the window needs a sweep"
    return "no sweep in the log: " + (seg.bands_reason or "no band")


def diagnose(log: "SweepLog", *, modes: Mapping[str, Sequence[Mapping[str, Any]]] | None = None,
             thresholds: Thresholds = Thresholds(), band_width_hz: float = 0.5, kind: str = "auto",
             n_harmonics: int = 5, exclude_s: Sequence[tuple[float, float]] = (),
             reference_frequency: "InstantaneousFrequency | None" = None) -> Diagnosis:
    """Split a log into its tests, measure every band, raise flags and recommend an operating window.

    Parameters
    ----------
    log : SweepLog
        A log (2-DoF: ``z_left``, ``z_right`` and the four chamber pressures; 1-DoF: ``z``,
        ``p_a``, ``p_b``), ideally with its command ``z_ref`` / ``z_ref_left``.
    modes : mapping, optional
        ``{"mechanical": [{"freq_hz": 2.5, "dof": "heave"}, ...], "integrated": [...]}`` from the
        identification; entries with ``freq_hz`` None are modes the logs did not determine: they
        bound the window and raise its caveat.  Used to label each band's region (paper Tables
        5–6), to exclude bands near modes from the operating window and to anchor it at the 1st
        mechanical mode.
    thresholds : Thresholds
    band_width_hz : float
        Band width of a chirp [Hz] (a stepped sine has one band per dwell).
    kind : {"auto", "chirp", "stepped"}
        ``"auto"`` splits the log into tests; a forced kind treats it as one sweep.
    n_harmonics : int
        Harmonics fitted per band (THD).
    exclude_s : sequence of (float, float)
        Time spans [s] a sensor fault corrupted (``rigid.io.faults.masked_spans``); the bands
        overlapping them are left out (:func:`rigid.diagnose.faults.exclude_spans`).
    reference_frequency : InstantaneousFrequency, optional
        The instantaneous frequency of the whole log's excitation reference
        (:func:`rigid.diagnose.segment.excitation_reference`) when the caller has it already.

    Returns
    -------
    Diagnosis
        For a log without a sweep: no flag, no window, ``bands_reason`` saying why.  With
        several sweep tests the window is the first sweep's; every test's own flags and window
        are in ``tests``.

    Examples
    --------
    >>> d = diagnose(log)                                     # doctest: +SKIP
    >>> d.bands_json()[0]["kind"], d.operating_window_hz      # doctest: +SKIP
    ('pressure_minimum', (2.0, 4.5))
    """
    seg = segment_sweep(log, band_width_hz=band_width_hz, kind=kind, reference_frequency=reference_frequency)
    if exclude_s:
        from rigid.diagnose.faults import exclude_spans

        seg = exclude_spans(seg, exclude_s)
    metrics = band_metrics(log, seg, n_harmonics=n_harmonics)
    ml, unknown = named_modes(modes)
    notes = list(metrics.notes)
    table = metrics.table.copy()
    if not table.empty:
        table["region"] = [classify_region(float(f), ml, thresholds.near_mode_rel) for f in table["f_center_hz"]]
    metrics = BandMetrics(table=table, sides=metrics.sides, segmentation=seg, n_harmonics=n_harmonics,
                          notes=metrics.notes)
    pitch = _is_pitch_sweep(log)
    test_band = dict(zip(seg.bands["band"].astype(int), seg.bands["test"].astype(int))) if len(seg.bands) else {}
    flags: list[BandFlag] = []
    tests_json: list[dict[str, Any]] = []
    window, reason, caveat = None, _no_window_reason(seg), ""
    first = True
    for test in seg.tests:
        sub = table[[test_band.get(int(b), -1) == test.index for b in table["band"]]] if not table.empty else table
        n_bands = len(sub)
        entry = test.to_json(n_bands)
        if test.is_sweep:
            res = _diagnose_test(sub, metrics.sides, thresholds, ml, unknown, pitch)
            flags += res.flags
            notes += res.notes
            entry.update(bands=[f.to_json() for f in res.flags], operating_window_hz=_window_json(res.window),
                         operating_window_reason=res.reason, operating_window_caveat=res.caveat or None)
            if first:
                window, reason, caveat, first = res.window, res.reason, res.caveat, False
        else:
            entry.update(bands=[], operating_window_hz=None, operating_window_reason=test.reason,
                         operating_window_caveat=None)
        tests_json.append(entry)
    if len(seg.sweep_tests) > 1:
        reason = f"from the first sweep (test {seg.sweep_tests[0].index + 1}); each test's own window is in tests: " \
                 + reason
    flags = sorted(flags, key=lambda f: (f.f_lo_hz, f.kind))
    return Diagnosis(flags=tuple(flags), operating_window_hz=window, operating_window_reason=reason,
                     metrics=metrics, segmentation=seg, thresholds=thresholds, modes=ml, notes=tuple(notes),
                     bands_reason=seg.bands_reason, operating_window_caveat=caveat, tests=tuple(tests_json))
