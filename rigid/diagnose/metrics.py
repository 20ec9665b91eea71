"""Band metrics: stroke, left/right gap and phase, pressure variation, beating, distortion.

docs/design.md section 3, step 5; the quantities of the paper's Tables 5–6 and
section 4.4.  Everything is measured at the excitation frequency by least squares against the
excitation phase of :func:`rigid.diagnose.segment.segment_sweep`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt
import pandas as pd

from rigid.diagnose._envelope import envelope_modulation
from rigid.diagnose._fastfit import BandLookup, harmonic_amplitudes
from rigid.diagnose.segment import Segmentation, segment_sweep

if TYPE_CHECKING:  # pragma: no cover
    from rigid.io.sweeplog import SweepLog

__all__ = ["BandMetrics", "band_metrics", "COLUMNS"]

#: band-metric columns; ``<s>`` is ``left``/``right`` (2-DoF) or ``single`` (1-DoF)
COLUMNS: dict[str, str] = {
    "band": "band number",
    "f_lo_hz": "lower band edge [Hz]",
    "f_hi_hz": "upper band edge [Hz]",
    "f_center_hz": "mean excitation frequency in the band [Hz]",
    "duration_s": "steady samples used [s]",
    "stroke_<s>_m": "stroke amplitude (half peak-to-peak of the fundamental) [m]",
    "command_<s>_m": "commanded amplitude [m] (NaN without a command)",
    "gain_<s>": "stroke / command at the excitation frequency [-]",
    "phase_<s>_deg": "phase of the stroke against its command [deg], positive leads",
    "thd_<s>": "total harmonic distortion of the displacement, harmonics 2..K over the fundamental [-]",
    "thd_command_<s>": "THD of the command [-] (a distorted command explains a distorted stroke)",
    "pa_<s>_Pa": "pressure-variation amplitude of chamber A at the excitation frequency [Pa]",
    "pb_<s>_Pa": "pressure-variation amplitude of chamber B [Pa]",
    "dp_<s>_Pa": "amplitude of p_b - p_a at the excitation frequency [Pa]",
    "dp_per_stroke_<s>_Pa_per_m": "dp amplitude per unit stroke [Pa/m]",
    "mod_depth_<s>": "envelope modulation depth [-] (beating)",
    "beat_freq_<s>_hz": "beat frequency [Hz] (NaN when the depth is below the report level)",
    "stroke_gap_m": "stroke_left - stroke_right [m] (2-DoF)",
    "stroke_gap_pct": "|stroke gap| over the mean stroke [%] (2-DoF)",
    "short_side": "side with the smaller stroke (2-DoF)",
    "phase_gap_deg": "phase of left against right, each against its own command [deg] (2-DoF)",
    "lag_side": "side that lags (2-DoF)",
    "dp_higher_side": "side with the larger dp amplitude, the paper's 'Right > Left' rows (2-DoF)",
    "dp_ratio_left_right": "dp_left / dp_right [-] (2-DoF)",
    "dp_per_stroke_Pa_per_m": "mean over sides of dp_per_stroke_<s> [Pa/m]",
}

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True, slots=True, kw_only=True)
class BandMetrics:
    """Metrics per excitation band.

    Attributes
    ----------
    table : pandas.DataFrame
        One row per band, the columns of :data:`COLUMNS` (NaN where a channel is missing).
    sides : tuple of str
        ``("left", "right")`` or ``("single",)``.
    segmentation : Segmentation
    n_harmonics : int
        Harmonics fitted for the THD.
    notes : tuple of str
    """

    table: pd.DataFrame
    sides: tuple[str, ...]
    segmentation: Segmentation
    n_harmonics: int
    notes: tuple[str, ...] = field(default=())


def _float(row: dict[str, object], key: str) -> float:
    """A numeric entry of a band's row (NaN when absent)."""
    v = row.get(key, float("nan"))
    assert isinstance(v, float)  # band_metrics writes its numeric entries as floats
    return v


def _names(log: "SweepLog", side: str) -> dict[str, str]:
    if side == "single":
        return {"z": "z", "pa": "p_a", "pb": "p_b", "cmd": "z_ref"}
    return {"z": f"z_{side}", "pa": f"p_{side}_a", "pb": f"p_{side}_b",
            "cmd": f"z_ref_{side}" if log.has(f"z_ref_{side}") else "z_ref"}


def band_metrics(log: "SweepLog", segmentation: Segmentation | None = None, *, n_harmonics: int = 5,
                 envelope_periods: float = 1.0, beat_report_depth: float = 0.03) -> BandMetrics:
    """Measure each band of a sweep (paper Tables 5–6 quantities).

    Parameters
    ----------
    log : SweepLog
    segmentation : Segmentation, optional
        Default: :func:`segment_sweep` with its defaults.
    n_harmonics : int
        Harmonics of the excitation fitted per band (THD uses 2..n_harmonics).
    envelope_periods : float
        Lock-in window of the envelope [excitation periods].
    beat_report_depth : float
        Below this modulation depth the beat frequency is not reported (NaN): it would be noise.

    Returns
    -------
    BandMetrics

    Notes
    -----
    Per band, each channel is fitted by least squares with
    ``c0 + c1 t + Σ_k Re(Y_k e^{ikφ})`` (k = 1..K), φ the excitation phase.  The stroke is
    ``|Y_1|`` of the displacement, the pressure variation ``|Y_1|`` of a chamber pressure or of
    ``p_b - p_a``.  ``dp_per_stroke`` is the pressure variation needed per metre of stroke: for a
    mass-spring system ``A Δp = (k − m ω² + i c ω) S``, smallest at the mechanical natural
    frequency (the paper's "lowest pressure to oscillate the same stroke", section 4.4).
    """
    seg = segment_sweep(log) if segmentation is None else segmentation
    sides: tuple[str, ...] = ("left", "right") if log.dof == 2 else ("single",)
    t = np.asarray(log.t)
    fs = seg.rate_hz
    notes: list[str] = []
    cache: dict[str, FloatArray] = {}

    def ch(name: str | None) -> FloatArray | None:
        if name is None or not log.has(name):
            return None
        if name not in cache:
            cache[name] = np.asarray(log.channel(name))
        return cache[name]

    rows = []
    nan = float("nan")
    lookup = BandLookup(seg.band_index)
    for _, b in seg.bands.iterrows():
        k = int(b["band"])
        idx = lookup.samples(k)
        run = lookup.run(k)
        ph, tt = seg.phase_rad[idx], t[idx]
        row: dict[str, object] = {c: b[c] for c in ("band", "f_lo_hz", "f_hi_hz", "f_center_hz", "duration_s")}
        Y1: dict[str, complex] = {}
        # one least-squares fit per band for all channels (one design matrix)
        series: dict[str, FloatArray] = {}
        for s in sides:
            nm = _names(log, s)
            for key in ("z", "cmd", "pa", "pb"):
                arr = ch(nm[key])
                if arr is not None:
                    series[nm[key]] = arr[idx]
            pa_, pb_ = ch(nm["pa"]), ch(nm["pb"])
            if pa_ is not None and pb_ is not None:
                series[f"dp_{s}"] = pb_[idx] - pa_[idx]
        names = list(series)
        Yall = harmonic_amplitudes(np.stack([series[c] for c in names], axis=1), ph, tt, n_harmonics) if names else None
        fit = {c: Yall[:, j] for j, c in enumerate(names)} if Yall is not None else {}
        for s in sides:
            nm = _names(log, s)
            z = ch(nm["z"])
            cmd = ch(nm["cmd"])
            if z is None:
                row.update({f"stroke_{s}_m": nan, f"thd_{s}": nan, f"mod_depth_{s}": nan,
                            f"beat_freq_{s}_hz": nan})
                continue
            Yz = fit[nm["z"]]
            stroke = float(abs(Yz[0]))
            row[f"stroke_{s}_m"] = stroke
            with np.errstate(divide="ignore", invalid="ignore"):
                row[f"thd_{s}"] = float(np.sqrt(np.sum(np.abs(Yz[1:]) ** 2)) / stroke) if stroke > 0 else nan
            if cmd is not None:
                Yc = fit[nm["cmd"]]
                ac = float(abs(Yc[0]))
                row[f"command_{s}_m"] = ac
                ok = ac > 0
                row[f"gain_{s}"] = stroke / ac if ok else nan
                row[f"phase_{s}_deg"] = float(np.degrees(np.angle(Yz[0] / Yc[0]))) if ok else nan
                row[f"thd_command_{s}"] = float(np.sqrt(np.sum(np.abs(Yc[1:]) ** 2)) / ac) if ok else nan
                Y1[s] = complex(Yz[0] / Yc[0]) if ok else complex(Yz[0])
            else:
                row.update({f"command_{s}_m": nan, f"gain_{s}": nan, f"phase_{s}_deg": nan,
                            f"thd_command_{s}": nan})
                Y1[s] = complex(Yz[0])
            pa, pb = ch(nm["pa"]), ch(nm["pb"])
            for key, p in (("pa", pa), ("pb", pb)):
                row[f"{key}_{s}_Pa"] = float(abs(fit[nm[key]][0])) if p is not None else nan
            if pa is not None and pb is not None:
                dp = float(abs(fit[f"dp_{s}"][0]))
                row[f"dp_{s}_Pa"] = dp
                row[f"dp_per_stroke_{s}_Pa_per_m"] = dp / stroke if stroke > 0 else nan
            else:
                row[f"dp_{s}_Pa"] = nan
                row[f"dp_per_stroke_{s}_Pa_per_m"] = nan
            depth, fb = nan, nan
            if run is not None:
                sl = slice(*run)
                depth, fb = envelope_modulation(z[sl], seg.phase_rad[sl], t[sl], float(b["f_center_hz"]), fs,
                                                periods=envelope_periods)
            row[f"mod_depth_{s}"] = depth
            row[f"beat_freq_{s}_hz"] = fb if np.isfinite(depth) and depth >= beat_report_depth else nan
        if len(sides) == 2:
            sl_, sr_ = _float(row, "stroke_left_m"), _float(row, "stroke_right_m")
            gap = sl_ - sr_
            mean = 0.5 * (sl_ + sr_)
            row["stroke_gap_m"] = gap
            row["stroke_gap_pct"] = 100.0 * abs(gap) / mean if mean > 0 else nan
            row["short_side"] = ("left" if gap < 0 else "right") if np.isfinite(gap) else None
            if "left" in Y1 and "right" in Y1 and abs(Y1["right"]) > 0:
                pg = float(np.degrees(np.angle(Y1["left"] / Y1["right"])))
                row["phase_gap_deg"] = pg
                row["lag_side"] = "left" if pg < 0 else "right"
            else:
                row["phase_gap_deg"], row["lag_side"] = nan, None
            dl, dr = _float(row, "dp_left_Pa"), _float(row, "dp_right_Pa")
            if np.isfinite(dl) and np.isfinite(dr) and dr > 0:
                row["dp_ratio_left_right"] = dl / dr
                row["dp_higher_side"] = "left" if dl > dr else "right"
            else:
                row["dp_ratio_left_right"], row["dp_higher_side"] = nan, None
        vals = [_float(row, f"dp_per_stroke_{s}_Pa_per_m") for s in sides]
        vals = [v for v in vals if np.isfinite(v)]
        row["dp_per_stroke_Pa_per_m"] = float(np.mean(vals)) if vals else nan
        rows.append(row)
    table = pd.DataFrame(rows)
    if seg.reference == "displacement":
        notes.append("no command: gain and phase against the command are not available")
    return BandMetrics(table=table, sides=sides, segmentation=seg, n_harmonics=n_harmonics,
                       notes=tuple(notes) + seg.notes)
