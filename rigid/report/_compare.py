"""The "measured against model" figure: the replayed segments of a log
(:class:`rigid.identify.response.Comparison`, computed by the analysis) beside the measurement,
with the fit percentage per channel

    fit = 100 (1 - ||y - y_model|| / ||y - mean(y)||)

(100 % a perfect match, 0 % no better than the mean).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from rigid.report._plot import new_figure, plot_reduced, style

if TYPE_CHECKING:  # pragma: no cover
    from rigid.identify.response import Comparison

__all__ = ["fig_compare", "segment_axis"]

MM, BAR = 1e3, 1e-5


def segment_axis(ts: list[np.ndarray], gap: float = 0.06
                 ) -> tuple[list[np.ndarray], tuple[tuple[float, str], ...], list[float]]:
    """Segments of a log side by side on one axis: each segment's x positions (its own time,
    shifted to follow the previous segment after ``gap`` of the total shown length), ticks at
    each segment's start and end labelled with the log's time, and the positions of the cuts."""
    span = float(sum(t[-1] - t[0] for t in ts)) or 1.0
    xs, ticks, cuts, at = [], [], [], 0.0
    for j, t in enumerate(ts):
        if j:
            cuts.append(at + gap * span / 2)
            at += gap * span
        x = t - t[0] + at
        xs.append(x)
        ticks += [(float(x[0]), f"{t[0]:.2f}"), (float(x[-1]), f"{t[-1]:.2f}")]
        at = float(x[-1])
    return xs, tuple(ticks), cuts


def fig_compare(c: Comparison, *, n_show: int = 3) -> tuple[Any, str]:
    """Measured and model traces of a few segments, one panel per channel, fit % in the legend."""
    k = min(n_show, c.t.shape[0])
    pick = np.unique(np.linspace(0, c.t.shape[0] - 1, k).round().astype(int))
    fig, ax = new_figure(len(c.channels), 1.9 * len(c.channels) + 0.8, sharex=False)
    x, ticks, cuts = segment_axis([c.t[s] for s in pick])
    for i, ch in enumerate(c.channels):
        scale, unit = (MM, "mm") if ch.startswith("z") else (BAR, "bar")
        for j, s in enumerate(pick):
            plot_reduced(ax[i], x[j], c.measured[s, :, i] * scale, color="#444444", lw=1.4,
                         label="measured" if j == 0 else None)
            plot_reduced(ax[i], x[j], c.model[s, :, i] * scale, color="#d62728", lw=1.2, ls="--",
                         label=f"model (fit {c.fit_pct[ch]:.1f} %)" if j == 0 else None)
        for cut in cuts:
            ax[i].axvline(cut, color="#999999", lw=1.0, ls=":")
        style(ax[i], ylabel=f"{ch} [{unit}]", legend=True,
              title=f"Measured against model — {c.log}" if i == 0 else None)
        ax[i].set_xticks([v for v, _ in ticks], [lb for _, lb in ticks])
        ax[i].set_xlim(float(x[0][0]), float(x[-1][-1]))
    style(ax[-1], xlabel=f"time of the log [s] ({len(pick)} segments side by side, dotted: a jump in time)")
    worst = min(c.fit_pct, key=lambda ch: c.fit_pct[ch] - np.nan_to_num(c.fit_noise_pct[ch], nan=100.0))
    lim = c.fit_noise_pct[worst]
    lim_txt = f" (sensor noise alone would leave about {lim:.1f} %)" if np.isfinite(lim) else ""
    return fig, (
        "The refined model replayed from the measured state at the start of short segments, driven by the "
        "logged " + ("flows" if any(ch.startswith("p") for ch in c.channels) else "cylinder forces")
        + ", against the measurement (as MATLAB's compare). Fit = 100 (1 − |measured − model| / |measured − mean|): "
        f"100 % is a perfect match; sensor noise alone leaves less. Furthest below what noise alone would leave: "
        f"{worst} at {c.fit_pct[worst]:.1f} %{lim_txt}. A fit well below that value means the model misses "
        "something on that channel: read the parameters it drives with care.")
