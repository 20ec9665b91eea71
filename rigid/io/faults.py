"""Sensor faults seen in the signals alone: :func:`find_signal_faults`, :func:`repair`, :func:`split`.

Each case has one documented behaviour (see ``docs/formats.md``, "Sensor faults"); a finding is
a :class:`DataFault` that the report lists under ``data_faults``:

==========================  ==========================================  =======================================
kind                        found when                                  what the analysis does
==========================  ==========================================  =======================================
``stuck``                   >= :data:`STUCK_RUN` equal samples in a     the span is cut out of the analysis
                            measured channel (anywhere, not only at
                            its extremes), 5x the channel's longest
                            run elsewhere, the signal moving at an
                            edge (:data:`EDGE_SLOPE`)
``outlier``                 a sample (or up to :data:`OUTLIER_MAX`      the samples are replaced by linear
                            in a row) off its neighbours by more than   interpolation (like a short gap)
                            :data:`OUTLIER_K` robust (MAD) standard
                            deviations of the local sample-to-sample
                            scatter
``offset_step``             one jump of the first difference beyond     the shorter side of the step (the later
                            :data:`OUTLIER_K` robust standard           one on a tie) is cut out of the analysis
                            deviations, not undone within
                            :data:`STEP_SETTLE` samples
``sign_flip`` (position)    a displacement anti-correlated with its     the channel is negated back and the
                            command (correlation < -:data:`CORR_MIN`)   finding says so
``swapped`` (positions)     with a command per side: each displacement  swapped back
                            against its own command and with the
                            other's
==========================  ==========================================  =======================================

Commands (``z_ref*``) and ``t`` are not examined: a digital command may be constant. The
physics-based checks (flows against the piston velocity, chamber pressures against the flows,
the sample rate against the modes) are in :mod:`rigid.estimate.consistency`.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
import numpy.typing as npt

from rigid.io.sweeplog import CHANNEL_QUANTITY, SweepLog

__all__ = ["DataFault", "find_signal_faults", "repair", "split", "masked_spans", "STUCK_RUN", "OUTLIER_K", "REL_FLOOR",
           "EDGE_SLOPE",
           "OUTLIER_MAX", "STEP_SETTLE", "STEPS_MAX", "CORR_MIN", "MIN_PIECE_S", "MARGIN_S", "KINDS"]

FloatArray = npt.NDArray[np.float64]

STUCK_RUN = 20  #: shortest run of equal samples reported as a stuck sensor
OUTLIER_K = 12.0  #: robust standard deviations beyond which a sample (or a jump) is an outlier (a step)
OUTLIER_MAX = 3  #: longest run of outlying samples treated as isolated outliers
STEP_SETTLE = 10  #: samples within which a jump undone is a spike, not a step
#: more "steps" than this in one channel are the signal's own dynamics (a servo valve's flow
#: kinks at every reversal), not a sensor's zero jumping: a zero jump is a rare, single event
STEPS_MAX = 2
CORR_MIN = 0.5  #: |correlation| a sign test needs before it decides
MIN_PIECE_S = 2.0  #: a clean piece shorter than this [s] is not analysed
MARGIN_S = 0.02  #: added on each side of a cut span [s] (the smoother's reach)
_BLOCK = 250  #: samples per block of the local robust scale
REL_FLOOR = 1e-4  #: floor of the robust scale, relative to the channel's robust range
EDGE_SLOPE = 0.25  #: a stuck run's edges move by at least this times the typical step
KINDS = ("stuck", "outlier", "offset_step", "sign_flip", "swapped", "low_rate", "implausible_value")


@dataclass(frozen=True, slots=True, kw_only=True)
class DataFault:
    """One sensor fault found in a log.

    Attributes
    ----------
    kind : str
        One of :data:`KINDS`.
    channel : str
        The channel at fault (the first of ``channels``; ``"t"`` for the sample rate).
    channels : tuple of str
        Every channel concerned (both of a swapped pair).
    t_start_s, t_end_s : float or None
        The affected span [s] (log time); None: the whole log.
    detail : str
        What was seen, in words with numbers.
    action : str
        What the analysis did and what the user should do (one line).
    log : str
        The log's file name.
    cut : bool
        Whether the span is cut out of the analysis.
    fix : str
        The repair applied to the data: ``""``, ``"interpolate"``, ``"negate"`` or ``"swap"``.
    """

    kind: str
    channel: str
    channels: tuple[str, ...] = ()
    t_start_s: float | None = None
    t_end_s: float | None = None
    detail: str = ""
    action: str = ""
    log: str = ""
    cut: bool = False
    fix: str = ""
    extra: dict = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        """The ``data_faults`` entry of the report."""
        def t(v: float | None) -> float | None:
            return None if v is None else round(float(v), 6)
        return {"kind": self.kind, "channel": self.channel, "channels": list(self.channels or (self.channel,)),
                "t_start_s": t(self.t_start_s), "t_end_s": t(self.t_end_s), "detail": self.detail,
                "action": self.action, "log": self.log}


def _measured(log: SweepLog) -> list[str]:
    return [c for c in log.channels if CHANNEL_QUANTITY.get(c) in ("length", "pressure", "flow", "force")
            and not c.startswith("z_ref")]


def _runs(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    d = np.diff(np.concatenate(([0], mask.astype(np.int8), [0])))
    starts = np.flatnonzero(d == 1)
    return starts, np.flatnonzero(d == -1) - starts


def _stuck(log: SweepLog, name: str, x: FloatArray, t: FloatArray) -> list[DataFault]:
    """Runs of equal samples: a run of ``n`` equal diffs is ``n + 1`` equal samples."""
    from rigid.io._faults_kernels import longest_equal_run

    if longest_equal_run(x) < STUCK_RUN:
        return []  # the common case, in one pass: only the runs of a quantised signal, none long
    starts, lengths = _runs(np.diff(x) == 0)
    if not lengths.size:
        return []
    lengths = lengths + 1
    long_ = lengths >= STUCK_RUN
    if not long_.any():
        return []  # the common case: only the runs of a quantised signal, none long
    order = np.sort(lengths)
    typical = float(np.median(np.abs(np.diff(x))))
    out: list[DataFault] = []
    for s, n in zip(starts[long_], lengths[long_]):
        others = order[order != n] if np.count_nonzero(order == n) == 1 else order
        longest_else = int(others[-1]) if others.size else 1
        if n < 5 * longest_else:
            continue
        a, b = int(s), int(s + n - 1)
        # a sensor that sticks cuts a moving signal: just before the run or just after it (a
        # jump back) the channel moves by a typical step; a value held smoothly (a regulated
        # pressure in a noise-free simulation) starts and ends without one
        edge = max(abs(x[a] - x[a - 3]) / 3 if a >= 3 else 0.0, abs(x[b + 3] - x[b]) / 3 if b + 3 < x.size else 0.0)
        if edge <= EDGE_SLOPE * typical or edge <= REL_FLOOR * _span(x):
            continue
        where = (" at the channel's maximum (saturated)" if x[a] >= x.max() else
                 " at the channel's minimum (saturated)" if x[a] <= x.min() else "")
        out.append(DataFault(
            kind="stuck", channel=name, channels=(name,), t_start_s=float(t[a]), t_end_s=float(t[b]), log=log.name,
            detail=f"{n} equal samples ({float(x[a]):.6g}){where} from t = {t[a]:.3f} s to {t[b]:.3f} s (rows {a + 1}-{b + 1})",
            action="the span is left out of the analysis; check the sensor, its cable and the logger channel",
            cut=True))
    return out


def _span(x: FloatArray) -> float:
    """Robust range of a channel (1st to 99th percentile): what a spike cannot move."""
    lo, hi = np.percentile(x, [1.0, 99.0])
    return max(float(hi - lo), 1e-5 * float(np.max(np.abs(x))))  # and above float rounding


def _median(v: FloatArray) -> float:
    """``np.median(v)`` (the same value) of a long array without a full selection: the two
    middle order statistics are bracketed from a strided sample's sorted values, counted, and
    selected among the few values inside the bracket (the full selection when they miss it)."""
    n = v.size
    if n < 20_000 or np.isnan(v).any():
        return float(np.median(v))
    s = np.sort(v[::n // 4096])
    m, w = s.size // 2, 4 * int(np.sqrt(s.size))
    lo, hi = s[max(m - w, 0)], s[min(m + w, s.size - 1)]
    below = int(np.count_nonzero(v < lo))
    inner = v[(v >= lo) & (v <= hi)]
    k1, k2 = (n - 1) // 2 - below, n // 2 - below
    if k1 < 0 or k2 >= inner.size:
        return float(np.median(v))
    part = np.partition(inner, [k1, k2])
    return float(np.mean(part[k1:k2 + 1]))


def _block_medians(a: FloatArray, skip: np.ndarray) -> FloatArray:
    """Median of ``a`` in consecutive blocks of :data:`_BLOCK` samples, ``skip`` (and NaN) left
    out; NaN for a block with nothing left.  One sort of all the blocks (NaN sorts last), then
    the middle of each block's ``k`` valid values: the values :func:`numpy.nanmedian` gives
    per block, many times faster than it."""
    n = a.size
    nb = -(-n // _BLOCK)
    pad = np.full(nb * _BLOCK, np.nan)
    pad[:n] = np.where(skip, np.nan, a) if skip.any() else a
    blocks = np.sort(pad.reshape(nb, _BLOCK), axis=1)
    k = _BLOCK - np.count_nonzero(np.isnan(blocks), axis=1)
    rows = np.arange(nb)
    lo = blocks[rows, np.maximum((k - 1) // 2, 0)]
    hi = blocks[rows, k // 2]
    med = (lo + hi) / 2.0
    med[k == 0] = np.nan
    return med


def _robust_scale(r: FloatArray, skip: np.ndarray, span: float) -> FloatArray:
    """Local robust standard deviation (1.4826 MAD about zero) of ``r``: the median of ``|r|``
    in blocks of :data:`_BLOCK` samples (``skip`` left out), each sample taking the largest of
    its own and the two neighbouring blocks' (a block never judges its own edge alone); floored
    by the global one / 10, by the smallest nonzero value (quantisation) and by
    :data:`REL_FLOOR` of the channel's robust range (a noise-free signal has no scatter)."""
    return np.repeat(_block_scale(r, skip, span), _BLOCK)[:r.size]  # per block, then per sample


def _block_scale(r: FloatArray, skip: np.ndarray, span: float) -> FloatArray:
    """:func:`_robust_scale` once per block of :data:`_BLOCK` samples (the same values)."""
    ab = np.abs(r)
    nb = -(-ab.size // _BLOCK)
    med = _block_medians(ab, skip)
    good = ab[~skip] if skip.any() else ab
    glob = _median(good) if good.size else 0.0
    med = np.where(np.isnan(med), glob, med)
    med = np.maximum(med, np.maximum(np.roll(med, 1), np.roll(med, -1))) if nb > 2 else med
    nz_min = float(np.min(good, where=good > 0, initial=np.inf))  # the smallest nonzero value
    floor = max(0.1 * glob, float(nz_min) if np.isfinite(nz_min) else 0.0, REL_FLOOR * span, 1e-300)
    return 1.4826 * np.maximum(med, floor)


def _hits(r: FloatArray, skip: np.ndarray, span: float) -> tuple[np.ndarray, FloatArray | None]:
    """The samples of ``r`` beyond :data:`OUTLIER_K` local robust scales (outside ``skip``) and,
    when there are any, the scale per sample (:func:`_robust_scale`)."""
    from rigid.io._faults_kernels import hits_beyond

    skip = np.ascontiguousarray(skip)
    per_block = _block_scale(r, skip, span)
    idx = hits_beyond(r, skip, OUTLIER_K * per_block, _BLOCK)
    return idx, (np.repeat(per_block, _BLOCK)[:r.size] if idx.size else None)


def _outliers(log: SweepLog, name: str, x: FloatArray, t: FloatArray,
              skip: np.ndarray, width: float | None = None) -> tuple[list[DataFault], np.ndarray]:
    """Samples far from the line through their neighbours; returns the findings and the mask
    (``width``: :func:`_span` of ``x`` when the caller has it)."""
    n = x.size
    bad = np.zeros(n, bool)
    if n < 8:
        return [], bad
    # residual against the mean of the neighbours two samples away (robust to a pair of spikes)
    r = np.zeros(n)
    r[2:-2] = x[2:-2] - 0.5 * (x[:-4] + x[4:])
    idx, scale = _hits(r, skip, _span(x) if width is None else width)
    if scale is None:
        return [], bad
    # a spike at i makes r large at i (full) and at i +- 2 (half): accept the candidates
    # largest first, each tested again with the ones already accepted replaced
    y = x.copy()
    for i in idx[np.argsort(-np.abs(r[idx]))]:
        if i < 2 or i > n - 3:
            continue
        ri = y[i] - 0.5 * (y[i - 2] + y[i + 2])
        if abs(ri) > OUTLIER_K * scale[i]:
            bad[i] = True
            y[i] = 0.5 * (y[i - 2] + y[i + 2])
    starts, lengths = _runs(bad)
    out = []
    for s, k in zip(starts, lengths):
        if k > OUTLIER_MAX:
            bad[s:s + k] = False  # a longer excursion is not an isolated outlier (a step or a burst)
            continue
        a, b = int(s), int(s + k - 1)
        peak = float(x[a:b + 1][np.argmax(np.abs(x[a:b + 1] - np.median(x)))])
        out.append(DataFault(
            kind="outlier", channel=name, channels=(name,), t_start_s=float(t[a]), t_end_s=float(t[b]), log=log.name,
            detail=f"{k} sample(s) at t = {t[a]:.4f} s (row {a + 1}) = {peak:.6g}, "
                   f"{abs(peak - float(np.median(x[max(a - 4, 0):b + 5]))) / scale[a]:.0f} robust std off the neighbours",
            action="replaced by linear interpolation; check the sensor's cable and the logger (spikes)",
            fix="interpolate"))
    return out, bad


def _steps(log: SweepLog, name: str, x: FloatArray, t: FloatArray, skip: np.ndarray,
           width: float | None = None) -> list[DataFault]:
    """Single jumps of the level that stay (a spike comes back within :data:`STEP_SETTLE`;
    ``width``: :func:`_span` of ``x`` when the caller has it)."""
    n = x.size
    if n < 4 * STEP_SETTLE:
        return []
    d = np.diff(x)
    r = np.zeros_like(d)
    r[1:-1] = d[1:-1] - 0.5 * (d[:-2] + d[2:])  # the jump against the local slope
    sk = skip[1:] | skip[:-1]
    hits, scale = _hits(r, sk, _span(x) if width is None else width)
    out: list[DataFault] = []
    if scale is None:
        return out
    for j in hits:
        a, b = max(j - STEP_SETTLE, 0), min(j + 1 + STEP_SETTLE, n)
        before, after = float(np.median(x[a:j + 1])), float(np.median(x[j + 1:b]))
        jump = d[j] - 0.5 * (d[j - 1] + d[j + 1]) if 0 < j < d.size - 1 else d[j]
        level = after - before
        # the level moved by about the jump, and stays moved a settling time later
        later = float(np.median(x[min(j + 1 + STEP_SETTLE, n - 1):min(j + 1 + 3 * STEP_SETTLE, n)])) - before
        if abs(level) < 0.5 * abs(jump) or np.sign(later) != np.sign(jump) or abs(later) < 0.5 * abs(jump):
            continue
        if out and abs(out[-1].extra["t_step_s"] - t[j + 1]) < STEP_SETTLE / log.rate_hz:
            continue  # the same step seen twice
        ts = float(t[j + 1])
        late = ts >= 0.5 * (t[0] + t[-1])
        span = (ts, float(t[-1])) if late else (float(t[0]), ts)
        out.append(DataFault(
            kind="offset_step", channel=name, channels=(name,), t_start_s=span[0], t_end_s=span[1], log=log.name,
            detail=f"the level steps by {jump:+.4g} (SI) at t = {ts:.3f} s (row {j + 2}), "
                   f"{abs(jump) / scale[j]:.0f} robust std of the sample-to-sample scatter, and stays",
            action=("the part after the step is left out of the analysis" if late else
                    "the part before the step is left out of the analysis")
            + "; check the sensor's zero (an offset jump) and re-record",
            cut=True, extra={"t_step_s": ts, "jump": float(jump)}))
    return out if len(out) <= STEPS_MAX else []


def _corr(a: FloatArray, b: FloatArray) -> float:
    a = a - np.mean(a)
    b = b - np.mean(b)
    den = float(np.sqrt((a @ a) * (b @ b)))
    return float(a @ b) / den if den > 0 else 0.0  # a constant channel: no sign to tell


def _sign_vs_command(log: SweepLog, t: FloatArray) -> list[DataFault]:
    """Displacements against their commands: anti-correlated is a sign flip; with a command per
    side (a pitch sweep), both sides against their own and with the other's is a swap."""
    sides = (("left", "z_left"), ("right", "z_right")) if log.dof == 2 else ((None, "z"),)
    cmds: dict[str, FloatArray] = {}
    for side, name in sides:
        cmd = log.command(side)
        if cmd is not None and log.has(name) and np.ptp(cmd) > 0:
            cmds[name] = cmd
    c = {n: _corr(log.channel(n), cmd) for n, cmd in cmds.items()}
    t0, t1 = float(t[0]), float(t[-1])
    if len(c) == 2 and all(v < -CORR_MIN for v in c.values()):
        cross = (_corr(log.channel("z_left"), cmds["z_right"]), _corr(log.channel("z_right"), cmds["z_left"]))
        if min(cross) > CORR_MIN:
            return [DataFault(
                kind="swapped", channel="z_left", channels=("z_left", "z_right"), log=log.name, t_start_s=t0,
                t_end_s=t1,
                detail=f"z_left and z_right each follow the other side's command (correlations {cross[0]:+.2f}, "
                       f"{cross[1]:+.2f}) and run against their own",
                action="z_left and z_right were swapped back for the analysis; fix the channel map ([channels] in "
                       "the rig file) or the wiring", fix="swap")]
    return [DataFault(kind="sign_flip", channel=name, channels=(name,), log=log.name, t_start_s=t0, t_end_s=t1,
                      detail=f"{name} is anti-correlated with its command (correlation {v:+.2f})",
                      action=f"{name} was negated back for the analysis; fix the sensor's sign in the logger",
                      fix="negate")
            for name, v in c.items() if v < -CORR_MIN]


def find_signal_faults(log: SweepLog) -> list[DataFault]:
    """Stuck segments, isolated outliers, offset steps and sign flips against the command.

    Parameters
    ----------
    log : SweepLog
        A validated log (uniform ``t``, no NaN).

    Returns
    -------
    list of DataFault
        In channel order, then time.
    """
    t = log.t
    out: list[DataFault] = []
    for name in _measured(log):
        x = log.channel(name)
        if np.ptp(x) <= 1e-7 * np.max(np.abs(x)):
            continue  # a constant channel (to float rounding): validation already says so
        stuck = _stuck(log, name, x, t)
        skip = np.zeros(x.size, bool)
        for a, b in masked_spans(stuck, log):
            skip[(t >= a) & (t <= b)] = True
        width: float | None = _span(x)
        spikes, bad = _outliers(log, name, x, t, skip, width)
        y = x
        if bad.any():
            y = x.copy()
            y[bad] = np.interp(t[bad], t[~bad], x[~bad])
            width = None  # the repaired channel's own range
        out += stuck + spikes + _steps(log, name, y, t, skip | bad, width)
    return out + _sign_vs_command(log, t)


def repair(log: SweepLog, faults: list[DataFault]) -> SweepLog:
    """A copy of ``log`` with the outliers interpolated, flipped channels negated and swapped
    pairs swapped back (the cut spans are left to :func:`split`)."""
    todo = [f for f in faults if f.fix and f.log in ("", log.name)]
    if not todo:
        return log
    df = log.data.copy()
    t = df["t"].to_numpy()
    for f in todo:
        if f.fix == "interpolate":
            x = df[f.channel].to_numpy(dtype=np.float64).copy()
            bad = (t >= f.t_start_s) & (t <= f.t_end_s)
            x[bad] = np.interp(t[bad], t[~bad], x[~bad])
            df[f.channel] = x
        elif f.fix == "negate":
            for c in f.channels:
                df[c] = -df[c].to_numpy(dtype=np.float64)
        elif f.fix == "swap":
            a, b = f.channels
            df[a], df[b] = df[b].to_numpy(), df[a].to_numpy()
    notes = tuple(f"{log.source.path}: {f.kind} in {', '.join(f.channels)}: {f.action}" for f in todo)
    return replace(log, data=df, warnings=log.warnings + notes)


def masked_spans(faults: list[DataFault], log: SweepLog) -> list[tuple[float, float]]:
    """The merged spans [s] cut out of ``log`` (each widened by :data:`MARGIN_S`)."""
    spans = sorted((f.t_start_s - MARGIN_S, f.t_end_s + MARGIN_S) for f in faults
                   if f.cut and f.log in ("", log.name) and f.t_start_s is not None and f.t_end_s is not None)
    merged: list[tuple[float, float]] = []
    for a, b in spans:
        if merged and a <= merged[-1][1]:
            merged[-1] = (merged[-1][0], max(merged[-1][1], b))
        else:
            merged.append((a, b))
    return merged


def split(log: SweepLog, faults: list[DataFault]) -> list[SweepLog]:
    """The clean pieces of ``log`` between the cut spans, each at least :data:`MIN_PIECE_S` long
    (``[log]`` itself when nothing is cut; ``[]`` when nothing long enough is left)."""
    spans = masked_spans(faults, log)
    if not spans:
        return [log]
    t = log.t
    keep = np.ones(t.size, bool)
    for a, b in spans:
        keep &= ~((t >= a) & (t <= b))
    starts, lengths = _runs(keep)
    pieces = []
    for s, n in zip(starts, lengths):
        if n < 2 or t[s + n - 1] - t[s] < MIN_PIECE_S:
            continue
        df = log.data.iloc[s:s + n].reset_index(drop=True)
        pieces.append(replace(log, data=df))
    return pieces
