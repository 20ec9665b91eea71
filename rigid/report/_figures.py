"""The HTML report's figures, each a function ``(log, diagnosis, modes) -> (figure, caption)``.

A figure (:class:`matplotlib.figure.Figure`, made by :func:`rigid.report._plot.new_figure`) is
drawn as inline SVG in the HTML report (:func:`rigid.report._plot.svg`), and as an SVG or PNG
file by ``rigid analyze --figures``.

Engineering units on the axes (mm, bar, Hz); SI inside.  A figure that the log cannot support
(no command, no pressure, no band) raises :class:`FigureSkipped` with the reason in words.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from rigid.identify.response import ModelFRF, SweptFRF, heave_and_command, sides_of, swept_coordinate, swept_frf
from rigid.report._plot import CYCLE, log_axis, new_figure, plain, plot_reduced, style

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from rigid.diagnose import Diagnosis
    from rigid.io.sweeplog import SweepLog

__all__ = ["FigureSkipped", "FIGURES", "fig_model_frf", "sides_of", "heave_and_command", "swept_coordinate", "demodulated",
           "fig_residual_acf"]

MM, BAR = 1e3, 1e-5
Modes = list[tuple[str, float]]


class FigureSkipped(Exception):
    """A figure cannot be drawn from this log (message: why, in words)."""


SEVERITY_COLOR = {"info": "#2ca02c", "warning": "#ff9f1c", "danger": "#d62728"}
SIDE_COLOR = {"left": "#1f77b4", "right": "#d62728", "single": "#1f77b4", "both": "#444444"}


def shade(ax: "Axes", spans: Sequence[tuple[float, float, str]]) -> None:
    """Shade ``(x0, x1, severity)`` spans."""
    for x0, x1, sev in spans:
        ax.axvspan(x0, x1, color=SEVERITY_COLOR.get(sev, "#999999"), alpha=0.15, lw=0)


def mode_lines(ax: "Axes", modes: Sequence[tuple[str, float]], lo: float, hi: float, *, label: bool = True,
               horizontal: bool = False, color: str | None = None) -> list[str]:
    """Dashed lines at the modes inside ``[lo, hi]``; returns the names of those outside."""
    outside = []
    for name, f in modes:
        if not lo <= f <= hi:
            outside.append(f"{name} {f:.2f} Hz")
            continue
        c = color or ("#7b2cbf" if "mechanical" in name else "#008080")
        ls: Any = "--" if name.startswith("1st") else (0, (1, 1.5))
        (ax.axhline if horizontal else ax.axvline)(f, color=c, ls=ls, lw=1.5,
                                                   label=f"{name} {f:.2f} Hz" if label else None)
    return outside


def off_plot(ax: "Axes", names: Sequence[str]) -> None:
    """Note the modes outside the plotted range in the axes' lower right corner."""
    if names:
        ax.text(0.995, 0.03, plain("off the plot: " + ", ".join(names)), transform=ax.transAxes, ha="right",
                va="bottom", color="#555555", fontsize=10, bbox={"facecolor": "white", "alpha": 0.8, "lw": 0},
                parse_math=False)


def colorbar(fig: "Figure", ax: "Axes", vmin: float, vmax: float, label: str, cmap: str = "viridis") -> "Axes":
    """A colour bar of ``cmap`` over ``[vmin, vmax]`` right of ``ax``: a gradient image (not
    matplotlib's colour bar, whose rasterised ramp would need a raster backend)."""
    box = ax.get_position()
    w = fig.get_figwidth() * 100
    cax = fig.add_axes((box.x1 + 12 / w, box.y0, 18 / w, box.height))
    cax.imshow(np.linspace(vmin, vmax, 256)[:, None], cmap=cmap, vmin=vmin, vmax=vmax, origin="lower", aspect="auto",
               interpolation="none", extent=(0.0, 1.0, vmin, vmax))
    cax.set_xticks([])
    cax.yaxis.tick_right()
    cax.yaxis.set_label_position("right")
    cax.set_ylabel(plain(label), fontsize=12, parse_math=False)
    cax.tick_params(labelsize=11)
    return cax


def demodulated(t: np.ndarray, y: np.ndarray, rate_hz: float, *, f_cut_hz: float = 25.0
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Cycle-by-cycle envelope of an oscillating signal: ``(t, centre, lower, upper)``.

    The signal is low-passed at ``f_cut_hz`` (above the sweep, below the oil-column modes),
    cut into cycles at its upward crossings of a 2 s moving mean, and each cycle gives one
    point: its maximum, minimum and their mean, at the cycle's middle.  Unlike a min/max band
    of the samples this draws no moiré (the drawn waveform aliasing against the pixels, which
    looks like beating), and unlike a Hilbert magnitude it does not ripple with an offset; a
    real beating shows as a wavy envelope.
    """
    from scipy import signal as sp_signal
    from scipy.ndimage import uniform_filter1d

    y = np.asarray(y, dtype=float)
    t = np.asarray(t, dtype=float)
    if y.size < 64 or not np.all(np.isfinite(y)):
        return t, y, y, y
    m = float(np.mean(y))
    sos = sp_signal.butter(4, min(f_cut_hz / (0.5 * rate_hz), 0.9), output="sos")
    yf = sp_signal.sosfiltfilt(sos, y - m)
    x = yf - uniform_filter1d(yf, size=min(y.size, max(3, int(2 * rate_hz))), mode="nearest")
    up = np.flatnonzero((x[:-1] < 0) & (x[1:] >= 0)) + 1
    if up.size < 3:
        return t, y, y, y
    hi = np.maximum.reduceat(yf, up)[:-1] + m
    lo = np.minimum.reduceat(yf, up)[:-1] + m
    tc = 0.5 * (t[up[:-1]] + t[up[1:] - 1])
    return tc, 0.5 * (hi + lo), lo, hi


def _flag_spans_time(d: "Diagnosis | None") -> list[tuple[float, float, str]]:
    if d is None:
        return []
    bands = d.segmentation.bands.set_index("band")
    spans = []
    for f in d.flags:
        rows = bands.loc[[b for b in f.bands if b in bands.index]]
        if len(rows):
            spans.append((float(rows["t_start_s"].min()), float(rows["t_stop_s"].max()), f.severity))
    return spans


def fig_time(log: "SweepLog", d: "Diagnosis | None", modes: Modes) -> tuple["Figure", str]:
    sides = sides_of(log)
    if not sides:
        raise FigureSkipped("no displacement channel")
    has_p = all(log.has(s[2]) and log.has(s[3]) for s in sides)
    n = 2 + has_p if d is not None else 1 + has_p
    fig, ax = new_figure(n, 2.3 * n + 0.6)
    t = log.t
    spans = _flag_spans_time(d)
    for s, z, pa, pb in sides:
        tb, _, lo, hi = demodulated(t, log.channel(z) * MM, log.rate_hz)
        plot_reduced(ax[0], tb, hi, color=SIDE_COLOR[s], lw=1.4, label=f"{z} (envelope)")
        plot_reduced(ax[0], tb, lo, color=SIDE_COLOR[s], lw=1.4)
        if has_p:
            tb, _, lo, hi = demodulated(t, (log.channel(pb) - log.channel(pa)) * BAR, log.rate_hz)
            plot_reduced(ax[1], tb, hi, color=SIDE_COLOR[s], lw=1.4, label=f"{pb} − {pa} (envelope)")
            plot_reduced(ax[1], tb, lo, color=SIDE_COLOR[s], lw=1.4)
    style(ax[0], ylabel="displacement [mm]", legend=True,
          title="Time history (shaded: flagged bands — orange warning, red danger, green info)")
    if has_p:
        style(ax[1], ylabel="load pressure [bar]", legend=True)
    if d is not None:
        seg = d.segmentation
        idx = np.unique(np.linspace(0, t.size - 1, 2000).astype(int))
        ax[-1].plot(t[idx], np.where(seg.valid[idx], seg.f_exc_hz[idx], np.nan), color="#444444", lw=1.5)
        style(ax[-1], ylabel="excitation [Hz]")
    style(ax[-1], xlabel="time [s]")
    for a in ax:
        shade(a, spans)
    return fig, ("Envelope of the measured displacement and load pressure (the maximum and minimum of "
                         "each cycle) against time: a real beating shows as a wavy envelope; the bottom panel maps "
                         "time to the excitation frequency. Shaded spans are flagged bands.")


def _table(d: "Diagnosis | None") -> tuple["Diagnosis", Any]:
    """The diagnosis and its band table by frequency; FigureSkipped without a diagnosed band."""
    if d is None or d.table.empty:
        raise FigureSkipped("no diagnosed band")
    return d, d.table.sort_values("f_center_hz")


def fig_stroke(log: "SweepLog", diagnosis: "Diagnosis | None", modes: Modes) -> tuple["Figure", str]:
    d, tab = _table(diagnosis)
    sides = list(d.metrics.sides)
    two = sides == ["left", "right"] and "stroke_gap_pct" in tab
    fig, ax = new_figure(2, 5.4)
    f = tab["f_center_hz"].to_numpy(float)
    for s in sides:
        ax[0].plot(f, tab[f"stroke_{s}_m"] * MM, "o-", color=SIDE_COLOR[s], label=f"stroke {s}")
        if f"command_{s}_m" in tab and tab[f"command_{s}_m"].notna().any():
            ax[0].plot(f, tab[f"command_{s}_m"] * MM, ":", color=SIDE_COLOR[s], label=f"command {s}")
    lo, hi = float(tab["f_lo_hz"].min()), float(tab["f_hi_hz"].max())
    out = mode_lines(ax[0], modes, lo, hi)
    off_plot(ax[0], out)
    style(ax[0], ylabel="stroke amplitude [mm]", legend=True, title="Stroke against excitation frequency"
          )
    if two:
        gap = tab["stroke_gap_pct"].to_numpy(float) * np.where(tab["short_side"] == "left", -1.0, 1.0)
        ax[1].plot(f, gap, "s-", color="#444444", label="gap (left − right) / mean")
        w = 100 * d.thresholds.gap_warning
        for y in (w, -w):
            ax[1].axhline(y, color="#ff9f1c", lw=1.2, ls="-.", label="warning level" if y > 0 else None)
        style(ax[1], xlabel="excitation frequency [Hz]", ylabel="stroke gap L−R [%]", legend=True)
    else:
        for s in sides:
            ax[1].plot(f, tab[f"gain_{s}"], "o-", color=SIDE_COLOR[s], label=f"gain {s}")
        ax[1].axhline(1.0, color="#888888", lw=1)
        style(ax[1], xlabel="excitation frequency [Hz]", ylabel="stroke / command [-]", legend=True)
    mode_lines(ax[1], modes, lo, hi, label=False)
    if two:
        return fig, ("Stroke of each cylinder per band (dotted: the command) and the left−right stroke "
                             "gap; negative means the left strokes less. Dash-dotted: the warning level.")
    return fig, "Stroke per band (dotted: the command) and the gain stroke / command (1 = as commanded)."


def fig_pressure(log: "SweepLog", diagnosis: "Diagnosis | None", modes: Modes) -> tuple["Figure", str]:
    d, tab = _table(diagnosis)
    sides = list(d.metrics.sides)
    if not any(f"dp_{s}_Pa" in tab and tab[f"dp_{s}_Pa"].notna().any() for s in sides):
        raise FigureSkipped("no chamber pressures")
    fig, ax = new_figure(2, 5.4)
    f = tab["f_center_hz"].to_numpy(float)
    for s in sides:
        ax[0].plot(f, tab[f"dp_{s}_Pa"] * BAR, "o-", color=SIDE_COLOR[s], label=f"Δp {s}")
        ax[1].plot(f, tab[f"dp_per_stroke_{s}_Pa_per_m"] * BAR / MM, "o-", color=SIDE_COLOR[s], label=s)
    lo, hi = float(tab["f_lo_hz"].min()), float(tab["f_hi_hz"].max())
    out = mode_lines(ax[0], modes, lo, hi)
    mode_lines(ax[1], modes, lo, hi, label=False)
    off_plot(ax[0], out)
    style(ax[0], ylabel="pressure variation [bar]", legend=True, title="Pressure variation against frequency"
          )
    style(ax[1], xlabel="excitation frequency [Hz]", ylabel="per stroke [bar/mm]", legend=True)
    return fig, ("Amplitude of the load-pressure variation p_b − p_a per cylinder, and per mm of stroke. "
                         "Its minimum marks the 1st mechanical mode, the paper's safe operating region.")


def fig_frf(log: "SweepLog", d: "Diagnosis | None", modes: Modes, *, response: SweptFRF | None = None
            ) -> tuple["Figure", str]:
    """The FRF figure of ``response`` (the analysis's :func:`~rigid.identify.response.swept_frf`
    of ``log``, computed here when not given)."""
    sf = response if response is not None else swept_frf(log)
    if sf.frf is None:
        raise FigureSkipped(sf.reason)
    r, coord = sf.frf, sf.coordinate
    ok = (r.coherence >= 0.8) & (r.freq_hz >= 0.5)
    if not ok.any():
        raise FigureSkipped(f"the {coord.split(' ')[0]} displacement is not coherent with its command at any "
                            "frequency")
    # the command has no energy beyond the sweep: show up to twice the last coherent bin
    hi = min(0.5 * log.rate_hz, max(2.0 * float(r.freq_hz[ok].max()), 10.0))
    sel = (r.freq_hz >= 0.5) & (r.freq_hz <= hi)
    fq, mag, ph, coh = r.freq_hz[sel], r.mag[sel], np.degrees(np.unwrap(r.phase_rad[sel])), r.coherence[sel]
    ms, ps = r.mag_std[sel], np.degrees(r.phase_std_rad[sel])
    good = coh >= 0.8
    m_good = mag[good]
    fig, ax = new_figure(3, 7.2)
    ax[0].plot(fq, mag, color="#cccccc", lw=1)
    ax[0].fill_between(fq, np.where(good, np.maximum(mag - 2 * ms, 1e-12), np.nan), np.where(good, mag + 2 * ms, np.nan),
                       color="#1f77b4", alpha=0.25, lw=0, label="95 % band (from the coherence)")
    ax[0].plot(np.where(good, fq, np.nan), np.where(good, mag, np.nan), color="#1f77b4", lw=1.6,
                   label=f"|H| of the {coord.split(' ')[0]} (coherence ≥ 0.8)")
    ax[1].fill_between(fq, np.where(good, ph - 2 * ps, np.nan), np.where(good, ph + 2 * ps, np.nan),
                       color="#1f77b4", alpha=0.25, lw=0)
    ax[1].plot(fq, np.where(good, ph, np.nan), color="#1f77b4", lw=1.6)
    ax[2].plot(fq, coh, color="#444444", lw=1.2)
    lo_m, hi_m = float(m_good.min()), float(m_good.max())
    if hi_m > 20 * lo_m:
        log_axis(ax[0], "y")
        ax[0].set_ylim(lo_m / 3.0, hi_m * 3.0)
    else:
        ax[0].set_ylim(max(0.0, lo_m - 0.5 * (hi_m - lo_m) - 0.05 * hi_m), hi_m + 0.5 * (hi_m - lo_m) + 0.05 * hi_m)
    for a in ax:
        log_axis(a, "x")
    out = mode_lines(ax[0], modes, 0.5, hi)
    for a in ax[1:]:
        mode_lines(a, modes, 0.5, hi, label=False)
    off_plot(ax[0], out)
    style(ax[0], ylabel="|H| [mm/mm]", legend=True, title=f"Frequency response of the {coord} to its command")
    style(ax[1], ylabel="phase [deg]")
    ax[2].set_ylim(0.0, 1.05)
    style(ax[2], xlabel="frequency [Hz]", ylabel="coherence [-]")
    return fig, (f"H1 estimate of the {coord} against its command, with coherence; only bins with "
                         "coherence ≥ 0.8 are drawn in colour, with their 95 % band (random error from the coherence "
                         "and the number of averages) — outside the swept range the FRF is not reliable.")


#: m per m^3/s -> mm per l/min
MM_PER_L_MIN = 1e3 / 6e4


def fig_model_frf(mf: ModelFRF) -> tuple["Figure", str]:
    """MATLAB's ``bode(data, model)``: the measured response of the swept coordinate to the net
    entrance flow (coherence >= 0.8 in colour, with its 95 % band) and the identified model's
    (:class:`~rigid.identify.response.ModelFRF`, computed by the analysis), magnitude, phase and
    the coherence."""
    r = mf.measured
    if r is None:
        raise FigureSkipped(mf.reason)
    if mf.model is None:
        raise FigureSkipped(mf.reason or "no identified model")
    ok = (r.coherence >= 0.8) & (r.freq_hz >= 0.5)
    if not ok.any():
        raise FigureSkipped("the displacement is not coherent with the entrance flow at any frequency")
    hi = min(0.5 * r.rate_hz, max(2.0 * float(r.freq_hz[ok].max()), 10.0))
    sel = (r.freq_hz >= 0.5) & (r.freq_hz <= hi)
    fq, coh = r.freq_hz[sel], r.coherence[sel]
    good = coh >= 0.8
    mag, ms = r.mag[sel] * MM_PER_L_MIN, r.mag_std[sel] * MM_PER_L_MIN
    model = mf.model[sel]
    ph_model = np.degrees(np.unwrap(np.angle(model)))
    ph = ph_model + np.degrees(np.angle(r.H[sel] / model))   # the measured phase on the model's branch
    ps = np.degrees(r.phase_std_rad[sel])
    fig, ax = new_figure(3, 7.2)
    ax[0].fill_between(fq, np.where(good, np.maximum(mag - 2 * ms, 1e-12), np.nan), np.where(good, mag + 2 * ms, np.nan),
                       color="#1f77b4", alpha=0.25, lw=0, label="95 % band of the measurement")
    ax[0].plot(fq, mag, color="#cccccc", lw=1)
    ax[0].plot(np.where(good, fq, np.nan), np.where(good, mag, np.nan), color="#1f77b4", lw=1.6,
               label="measured (coherence ≥ 0.8)")
    ax[0].plot(fq, np.abs(model) * MM_PER_L_MIN, color="#d62728", lw=1.4, ls="--", label="identified model, linearised")
    ax[1].fill_between(fq, np.where(good, ph - 2 * ps, np.nan), np.where(good, ph + 2 * ps, np.nan),
                       color="#1f77b4", alpha=0.25, lw=0)
    ax[1].plot(fq, np.where(good, ph, np.nan), color="#1f77b4", lw=1.6)
    ax[1].plot(fq, ph_model, color="#d62728", lw=1.4, ls="--")
    ax[2].plot(fq, coh, color="#444444", lw=1.2)
    for a in ax:
        log_axis(a, "x")
    log_axis(ax[0], "y")
    shown = np.r_[mag[good], np.abs(model[good]) * MM_PER_L_MIN]
    ax[0].set_ylim(float(np.min(shown)) / 2.0, float(np.max(shown)) * 2.0)
    coord = mf.coordinate.split(" ")[0] or "displacement"
    style(ax[0], ylabel="|H| [mm per l/min]", legend=True,
          title=f"Model against measurement: {mf.coordinate} per net entrance flow (Q_B − Q_A) / 2")
    style(ax[1], ylabel="phase [deg]")
    ax[2].set_ylim(0.0, 1.05)
    style(ax[2], xlabel="frequency [Hz]", ylabel="coherence [-]")
    err = np.abs(model[good] / r.H[sel][good] - 1.0)
    return fig, (f"As MATLAB's bode(data, model): the measured frequency response of the {coord} to the net "
                 "entrance flow (H1 estimate, coloured where the coherence is at least 0.8, with its 95 % band) and "
                 "the identified model's, linearised about mid-stroke (Coulomb friction has no linear form and is "
                 f"left out). Over the coherent bins the model's magnitude is within {100 * float(np.median(err)):.1f} % "
                 f"of the measurement at the median and {100 * float(np.max(err)):.0f} % at worst.")


def spectrogram_columns(y: np.ndarray, fs: float, nper: int, *, max_columns: int = 1200
                        ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``scipy.signal.spectrogram(y, fs, nperseg=nper, noverlap=nper // 2, detrend="linear",
    scaling="spectrum")`` at every ``max(1, n_segments // max_columns)``-th segment only.

    The figure draws at most ``max_columns`` time columns: computing only those segments (one
    vectorised detrend, window and FFT) is what scipy's whole spectrogram followed by a column
    stride gives, without the segments that are not drawn (a segment-by-segment detrend loop,
    and a spectrum of every segment in memory on a long log).
    """
    from scipy.signal import get_window

    y = np.asarray(y, dtype=float)
    step = nper - nper // 2
    n_seg = (y.size - nper) // step + 1
    pick = np.arange(0, n_seg, max(1, n_seg // max_columns))
    frames = y[pick[:, None] * step + np.arange(nper)[None, :]]
    tc = np.arange(nper) - (nper - 1) / 2.0
    frames = frames - frames.mean(axis=1, keepdims=True) - np.outer(frames @ tc / (tc @ tc), tc)
    win = get_window(("tukey", 0.25), nper)
    X = np.fft.rfft(frames * win, axis=1)
    S = (X.real ** 2 + X.imag ** 2) / win.sum() ** 2
    S[:, 1:(-1 if nper % 2 == 0 else None)] *= 2.0              # one-sided
    return np.fft.rfftfreq(nper, 1.0 / fs), (pick * step + nper / 2) / fs, S.T


def fig_spectrogram(log: "SweepLog", d: "Diagnosis | None", modes: Modes) -> tuple["Figure", str]:
    sides = sides_of(log)
    s = next((x for x in sides if log.has(x[2]) and log.has(x[3])), None)
    if s is None:
        raise FigureSkipped("no chamber pressures")
    y = (log.channel(s[3]) - log.channel(s[2])) * BAR
    fs = log.rate_hz
    nper = int(min(2 ** int(np.round(np.log2(fs))), max(64, log.n_samples // 8)))
    hi = min(0.5 * fs, 120.0)
    f, t, S = spectrogram_columns(y, fs, nper, max_columns=1200)  # at most ~1200 time columns drawn
    k = f <= hi
    db = 10 * np.log10(np.maximum(S[k], 1e-30))
    top = float(np.nanmax(db))
    fig, ax = new_figure(1, 4.6, right_px=130.0)
    tt, ff = t + log.t[0], f[k]
    dt, dfq = (tt[1] - tt[0]) if tt.size > 1 else 1.0, ff[1] - ff[0]
    ax[0].imshow(db, cmap="viridis", vmin=top - 70.0, vmax=top, origin="lower", aspect="auto", interpolation="none",
                 extent=(tt[0] - dt / 2, tt[-1] + dt / 2, ff[0] - dfq / 2, ff[-1] + dfq / 2))
    colorbar(fig, ax[0], top - 70.0, top, "power [dB re 1 bar²]")
    ax[0].grid(False)
    integ = [(n, fm) for n, fm in modes if "integrated" in n]
    mode_lines(ax[0], integ, 0.0, hi, horizontal=True, color="#ff4d6d")
    style(ax[0], xlabel="time [s]", ylabel="frequency [Hz]", legend=True,
          title=f"Spectrogram of the {s[0]} load pressure {s[3]} − {s[2]}")
    return fig, ("Power of the load pressure over time and frequency. The sweep is the rising line and its "
                         "harmonics; a horizontal band that does not follow the sweep (the paper's 43–49 Hz peak) "
                         "is the integrated (oil-column) mode being excited.")


#: id, title, alt text, function — in report order
FIGURES: tuple[tuple[str, str, str, Any], ...] = (
    ("fig-time", "Time history", "displacement and load pressure against time with flagged bands shaded", fig_time),
    ("fig-stroke", "Stroke and left/right gap", "stroke per cylinder against frequency, with the left/right difference",
     fig_stroke),
    ("fig-pressure", "Pressure variation", "pressure variation per cylinder against frequency, modes marked",
     fig_pressure),
    ("fig-frf", "Frequency response", "FRF magnitude, phase and coherence of displacement against command", fig_frf),
    ("fig-spectrogram", "Spectrogram", "spectrogram of the load pressure, integrated modes marked", fig_spectrogram),
)


def fig_residual_acf(state: Any) -> tuple["Figure", str]:
    """Autocorrelation of the smoother's residuals (innovations) per channel with the band
    white noise would stay in (95 %), and the level above which rigid calls them coloured."""
    ests = {n: e for n, e in getattr(state, "estimates", {}).items() if getattr(e, "whiteness", None) is not None}
    if not ests:
        raise FigureSkipped("no smoothed channel")
    fig, ax = new_figure(1, 4.2)
    n_min = min(e.whiteness.n for e in ests.values())
    tol = max(e.whiteness.tol for e in ests.values())
    k = len(ests)
    n_lags = max(len(e.whiteness.lags) for e in ests.values())
    for j, (name, e) in enumerate(ests.items()):
        w = e.whiteness
        ax[0].bar(np.asarray(w.lags, float) + (j - (k - 1) / 2) * 0.8 / k, w.acf, width=0.8 / k,
                  color=CYCLE[j % 10], label=name)
    ax[0].set_xlim(0.2, n_lags + 0.8)
    band = 1.96 / np.sqrt(max(n_min, 1))
    ax[0].axhspan(-band, band, color="#2ca02c", alpha=0.25, lw=0, label="white-noise 95 % band")
    for y in (tol, -tol):
        ax[0].axhline(y, color="#ff9f1c", ls="-.", lw=1.2, label="rigid's tolerance" if y > 0 else None)
    style(ax[0], xlabel="lag [samples]", ylabel="autocorrelation [-]", legend=True,
          title="Autocorrelation of the smoother's residuals")
    worst = max(ests.items(), key=lambda kv: kv[1].whiteness.max_abs_acf)
    return fig, (
        "How much each residual of the state smoother (measurement minus prediction) resembles the previous ones. "
        "Bars inside the green band: noise-like residuals. Taller bars (here up to "
        f"{worst[1].whiteness.max_abs_acf:.2f} on {worst[0]}) mean the smoother's simple motion model does not "
        "follow part of the motion" + _period_words(ests, state) + ": the smoothed signals are still used, but "
        "the smoother's own error bars are too small. The identified values and their standard errors do not "
        "rest on them (they come from the regression residuals); act only if the model fit of that channel is "
        "poor too.")


def _period_words(ests: dict, state: Any) -> str:
    """", which repeats every 11.5 samples (about 43 Hz)" when the mean autocorrelation peaks
    again beyond lag 2 (a periodic component the smoother misses, e.g. the oil-column mode)."""
    acf = np.mean([e.whiteness.acf for e in ests.values()], axis=0)
    t = np.asarray(getattr(state, "t", []), dtype=float)
    if acf.size < 4 or t.size < 2:
        return ""
    k = int(np.argmax(acf[2:])) + 3            # lags start at 1
    n = min(e.whiteness.n for e in ests.values())
    if acf[k - 1] < 4.0 / np.sqrt(max(n, 1)) or k >= acf.size:
        return ""
    rate = 1.0 / float(np.median(np.diff(t)))
    return f", which repeats about every {k} samples (about {rate / k:.0f} Hz)"
