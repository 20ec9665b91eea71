"""Sensor faults seen in the signals: :func:`find_signal_faults`, :func:`repair`, :func:`split`.

A finding is evidence that a *sensor* misreports, never that the signal is fast: every test
asks the other channels and the command too.  Each case has one documented behaviour (see
``docs/formats.md``, "Sensor faults"); a finding is a :class:`DataFault` that the report lists
under ``data_faults`` with the number of samples the analysis changed (``samples_changed``):

==========================  ==========================================  =======================================
kind                        found when                                  what the analysis does
==========================  ==========================================  =======================================
``stuck``                   >= :data:`STUCK_RUN` equal samples in a     the span is cut out of the analysis
                            measured channel, 5x the channel's longest
                            run elsewhere (standstills left out) or
                            cutting a fast motion (:data:`STUCK_MOVE`),
                            the signal moving at an
                            edge (:data:`EDGE_SLOPE`), while a command
                            moves (equal samples while every command
                            is constant are a standstill, not a fault)
``outlier``                 1-:data:`OUTLIER_MAX` samples off the       the samples are replaced by the
                            smooth trend of their :data:`SPIKE_REACH`   trend of their neighbours (certain:
                            neighbours on each side by more than        an isolated spike that no coupled
                            :data:`OUTLIER_K` robust standard           channel shows)
                            deviations and by :data:`ISOLATION` times
                            the neighbours' own misfit, off the
                            one-sided extrapolation from both sides
                            (the signal returns to its trend), while
                            every other measured channel is quiet there
                            (within :data:`SIBLING_K` of its own scale)
``offset_step``             one jump of the first difference beyond     the shorter side of the step (the later
                            :data:`OUTLIER_K` robust standard           one on a tie) is cut out of the analysis
                            deviations, not undone within
                            :data:`STEP_SETTLE` samples (the levels
                            about it compared less the local slope),
                            that no other measured channel shows (by
                            its trend, or by a jump of its own there)
``offset_step`` (pressure)  a chamber pressure's jump beyond            as above when the balance steps by
                            :data:`BALANCE_K` robust standard           :data:`BALANCE_SURE` times its misfit
                            deviations, the other chambers and the      elsewhere; below that reported, the
                            displacements not jumping there, that the   data left as they are
                            cylinder's force balance (fitted on the
                            motion of both sides, a step at that row)
                            shows by the same amount and by
                            :data:`BALANCE_RATIO` times its largest
                            step-like misfit elsewhere
``sign_flip`` (position)    a displacement anti-correlated with its     the channel is negated back
                            command (correlation < -:data:`CORR_MIN`)
``sign_flip`` (pressure)    a chamber pressure whose median is below    the channel is negated back
                            -:data:`PRESSURE_NEG_PA` (no oil column
                            holds a vacuum deeper than -1 bar)
``swapped`` (positions)     with a command per side: each displacement  swapped back
                            against its own command and with the
                            other's
``gain``                    left and right disagree in amplitude        reported, the data left as they are;
                            against their commands (the regression      a data problem: no result is computed
                            slopes of z on the command differ by more   (every number and the left/right
                            than :data:`GAIN_TOL`); named on the side   band metrics would carry the wrong
                            farther from 1                              amplitude)
``drift``                   a displacement's tracking error (z minus    reported, the data left as they are;
                            its command) trends over the log (Theil-Sen the physics checks that would read
                            slope of :data:`DRIFT_WINDOWS` window       it as a swap are not made
                            means) by more than :data:`DRIFT_FRAC` of
                            the command's amplitude beyond the other
                            side's (one cylinder: not tested, an open
                            loop wanders by itself)
``dead``                    a command (``z_ref*``) constant while the   reported; a data problem: no result
                            displacement it commands moves by more      is computed from a log whose command
                            than :data:`DEAD_MOVE` of its own range     is lost (the bands need it)
``dead`` (pressure)         a chamber pressure that is noise about a    reported, the data left as they are;
                            constant (:data:`DEAD_WHITE`) while the     a data problem: no result is computed
                            other chamber of its cylinder swings        (the force balance needs the channel)
                            (:data:`DEAD_SWING`) and the cylinder moves
==========================  ==========================================  =======================================

``t`` is not examined here.  The physics-based checks (flows against the piston velocity,
chamber pressures against the flows, the sample rate against the modes) are in
:mod:`rigid.estimate.consistency` and :mod:`rigid.diagnose.faults`.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
import numpy.typing as npt

from rigid.io.sweeplog import CHANNEL_QUANTITY, SweepLog

__all__ = ["DataFault", "find_signal_faults", "repair", "split", "masked_spans", "sensor_problems", "STUCK_RUN", "STUCK_MOVE",
           "OUTLIER_K", "REL_FLOOR", "EDGE_SLOPE", "OUTLIER_MAX", "SPIKE_REACH", "ISOLATION", "SIBLING_K",
           "STEP_SETTLE", "STEPS_MAX", "BALANCE_K", "BALANCE_HZ", "BALANCE_WINDOW_S", "BALANCE_RATIO", "BALANCE_SURE",
           "BALANCE_AGREE", "CORR_MIN", "GAIN_TOL", "DRIFT_FRAC", "DRIFT_WINDOWS", "DEAD_MOVE", "DEAD_WHITE", "DEAD_SWING",
           "PRESSURE_NEG_PA", "MIN_PIECE_S", "MARGIN_S", "KINDS", "LEFT_IN_DATA"]

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

STUCK_RUN = 20  #: shortest run of equal samples reported as a stuck sensor
#: a run of equal samples whose both edges move this many quantisation steps per the run's
#: length is a sensor stuck mid-motion, however long the channel's other runs are
STUCK_MOVE = 200.0
OUTLIER_K = 12.0  #: robust standard deviations beyond which a sample (or a jump) is an outlier (a step)
OUTLIER_MAX = 2  #: longest run of samples that is an isolated outlier (a spike returns within 1-2 samples)
SPIKE_REACH = 5  #: neighbours on each side whose smooth trend (a cubic) a spike is judged against
ISOLATION = 4.0  #: a spike stands this many times above its neighbours' misfit of that trend
#: a coupled channel whose residual from its own smooth trend near the spike exceeds this many of
#: its robust scales shows the event too: a physical transient, not a sensor fault
SIBLING_K = 5.0
STEP_SETTLE = 10  #: samples within which a jump undone is a spike, not a step
#: more "steps" than this in one channel are the signal's own dynamics (a servo valve's flow
#: kinks at every reversal), not a sensor's zero jumping: a zero jump is a rare, single event
STEPS_MAX = 2
#: a chamber pressure's jump (against its local slope) beyond this many robust standard
#: deviations is put to the force balance of its cylinder (:func:`_balance_steps`)
BALANCE_K = 5.0
BALANCE_HZ = 40.0  #: low-pass [Hz] of the force balance (its accelerations are the displacements' second derivative)
BALANCE_WINDOW_S = 0.2  #: the windows [s] whose mean balance residuals, before and after a row, measure a step there
#: the force balance steps by the chamber's jump at least this many times its largest step-like
#: misfit anywhere else in the log (0.2 at most on the clean corpus, 2.2 or more for a 5-bar zero
#: step): a sensor's zero jumped, reported ...
BALANCE_RATIO = 1.5
BALANCE_SURE = 3.0  #: ... and from this many times certain: the span is cut out of the analysis
BALANCE_AGREE = 2.0  #: the balance's step and the chamber's own jump agree within this factor
CORR_MIN = 0.5  #: |correlation| a sign test needs before it decides
GAIN_TOL = 0.10  #: relative left/right disagreement of the displacement-on-command slopes that is a gain fault
DRIFT_FRAC = 0.02  #: trend of a tracking error over the log, as a fraction of the command amplitude, that is a drift
DRIFT_WINDOWS = 20  #: windows whose mean tracking errors the drift's slope is fitted to
DEAD_MOVE = 1e-5  #: a command is dead when it is constant while its displacement moves more than this [m]
#: a chamber pressure is dead when at least this share of its variance is sample-to-sample
#: noise (white noise: 1; a pressure that follows the machine: a few per cent at most) ...
DEAD_WHITE = 0.5
#: ... while the other chamber's part that is not noise swings by more than this many times the
#: dead channel's noise (standard deviations)
DEAD_SWING = 3.0
PRESSURE_NEG_PA = 1e5  #: a chamber pressure whose median is below minus this is sign-flipped [Pa]
MIN_PIECE_S = 2.0  #: a clean piece shorter than this [s] is not analysed
MARGIN_S = 0.02  #: added on each side of a cut span [s] (the smoother's reach)
_BLOCK = 250  #: samples per block of the local robust scale
REL_FLOOR = 1e-4  #: floor of the robust scale, relative to the channel's robust range
EDGE_SLOPE = 0.25  #: a stuck run's edges move by at least this times the typical step
KINDS = ("stuck", "outlier", "offset_step", "sign_flip", "swapped", "gain", "drift", "dead", "low_rate",
         "implausible_value")
#: kinds whose data are left as they are: a physics check that reads the channels they concern is
#: not trusted to decide a swap or a sign on them
LEFT_IN_DATA = ("gain", "drift", "dead")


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
    samples_changed : int
        How many samples (over all its channels) the repair changes; 0 when the data are left.
    extra : dict
        Numbers the scan keeps for itself (not reported).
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
    samples_changed: int = 0
    extra: dict[str, Any] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        """The ``data_faults`` entry of the report."""
        def t(v: float | None) -> float | None:
            return None if v is None else round(float(v), 6)
        return {"kind": self.kind, "channel": self.channel, "channels": list(self.channels or (self.channel,)),
                "t_start_s": t(self.t_start_s), "t_end_s": t(self.t_end_s), "detail": self.detail,
                "action": self.action, "log": self.log, "samples_changed": int(self.samples_changed)}


def _measured(log: SweepLog) -> list[str]:
    return [c for c in log.channels if CHANNEL_QUANTITY.get(c) in ("length", "pressure", "flow", "force")
            and not c.startswith("z_ref")]


def _commands(log: SweepLog) -> list[str]:
    return [c for c in log.channels if c.startswith("z_ref")]


def _runs(mask: npt.NDArray[np.bool_]) -> tuple[IntArray, IntArray]:
    d = np.diff(np.concatenate(([0], mask.astype(np.int8), [0])))
    starts = np.flatnonzero(d == 1)
    return starts, np.flatnonzero(d == -1) - starts


def _standstill(log: SweepLog, a: int, b: int) -> bool:
    """Whether every command of ``log`` holds one value over the first or the last half of rows
    ``a..b`` (the drive stands still; the response lags the command)."""
    cmds = [log.channel(c) for c in _commands(log)]
    h = max((b - a + 1) // 2, 1)
    return bool(cmds) and any(all(float(np.ptp(c[s:s + h])) == 0.0 for c in cmds) for s in (a, b + 1 - h))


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
    # the channel's own runs, the drive standing still left out (a channel at rest reads one
    # value for as long as the rest lasts: that says nothing of how long a moving signal holds one)
    at_rest = np.zeros(lengths.size, bool)
    for i in np.flatnonzero(lengths * 5 >= STUCK_RUN):
        at_rest[i] = _standstill(log, int(starts[i]), int(starts[i] + lengths[i] - 1))
    order = np.sort(lengths[~at_rest])
    steps = np.abs(np.diff(x))
    typical = float(np.median(steps))
    quantum = float(np.min(steps, where=steps > 0, initial=np.inf))
    out: list[DataFault] = []
    for s, n in zip(starts[long_], lengths[long_]):
        others = order[order != n] if np.count_nonzero(order == n) <= 1 else order
        longest_else = int(others[-1]) if others.size else 1
        a, b = int(s), int(s + n - 1)
        if n < 5 * longest_else and not _cuts_motion(x, a, b, quantum):
            continue
        if _standstill(log, a, b):
            continue  # the drive stands still: a channel at rest reads one value, it is not stuck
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
            detail=f"{n} equal samples ({float(x[a]):.6g}){where} from t = {t[a]:.3f} s to {t[b]:.3f} s (rows {a + 1}-{b + 1}) "
                   "while the command moves",
            action="the span is left out of the analysis; check the sensor, its cable and the logger channel",
            cut=True))
    return out


def _cuts_motion(x: FloatArray, a: int, b: int, quantum: float) -> bool:
    """Whether the run ``a..b`` of equal samples cuts a moving signal: on *both* sides the
    channel moves so fast that, at that speed, the run lasts :data:`STUCK_MOVE` times as long
    as the signal needs to cross one quantisation step (a signal slowing to a turn, or sticking
    by friction at a reversal, enters its rest slowly; a sensor that sticks mid-motion does not,
    and the reading jumps back to the moving signal when it frees)."""
    if a < 3 or b + 3 >= x.size or not np.isfinite(quantum):
        return False
    slow = min(abs(x[a] - x[a - 3]), abs(x[b + 3] - x[b])) / 3.0
    return bool(slow * (b - a + 1) >= STUCK_MOVE * quantum)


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
    med: FloatArray = (lo + hi) / 2.0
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



def _scale_of(x: FloatArray, skip: npt.NDArray[np.bool_], span: float) -> tuple[FloatArray, FloatArray]:
    """The residual of every sample against the cubic through its neighbours two and four
    samples away (``x - 2/3 (x[-2] + x[+2]) + 1/6 (x[-4] + x[+4])``: a pair of spikes does not
    hide itself, and a signal's own curvature, which a fast or coarsely sampled motion puts in
    a straight line's residual, cancels) and its local robust scale per block
    (:func:`_block_scale`)."""
    r = np.zeros(x.size)
    if x.size >= 9:
        r[4:-4] = x[4:-4] - (2.0 / 3.0) * (x[2:-6] + x[6:-2]) + (1.0 / 6.0) * (x[:-8] + x[8:])
    return r, _block_scale(r, np.ascontiguousarray(skip), span)


def _hits(r: FloatArray, skip: npt.NDArray[np.bool_], per_block: FloatArray) -> IntArray:
    """The samples of ``r`` beyond :data:`OUTLIER_K` local robust scales (outside ``skip``)."""
    from rigid.io._faults_kernels import hits_beyond

    return np.asarray(hits_beyond(r, np.ascontiguousarray(skip), OUTLIER_K * per_block, _BLOCK), dtype=np.int64)


@dataclass(frozen=True, slots=True)
class _Trend:
    """The linear maps of one window geometry: a run of ``k`` samples amid :data:`SPIKE_REACH`
    neighbours on each side (``L = 2 W + k`` samples, the run at ``W .. W + k - 1``)."""

    k: int
    two_sided: FloatArray  #: (L, 2W): the cubic through the neighbours, at every position
    left: FloatArray  #: (k, W): the parabola through the left neighbours, at the run
    right: FloatArray  #: (k, W): the parabola through the right neighbours, at the run
    full: FloatArray  #: (L, L): residual of the cubic through the whole window (a sibling's roughness)

    @property
    def offsets(self) -> IntArray:
        return np.arange(-SPIKE_REACH, SPIKE_REACH + self.k, dtype=np.int64)


def _trend(k: int) -> _Trend:
    w = SPIKE_REACH
    n = 2 * w + k
    u = (np.arange(n) - (n - 1) / 2.0) / w
    nb = np.r_[0:w, w + k:n]
    run = np.arange(w, w + k)
    cubic = np.vander(u, 4, increasing=True)
    lin = np.vander(u, 3, increasing=True)  # a parabola: a fast or coarsely sampled signal curves within 5 samples
    return _Trend(k=k, two_sided=cubic @ np.linalg.pinv(cubic[nb]),
                  left=lin[run] @ np.linalg.pinv(lin[:w]), right=lin[run] @ np.linalg.pinv(lin[w + k:]),
                  full=np.eye(n) - cubic @ np.linalg.pinv(cubic))


_TRENDS = {k: _trend(k) for k in range(1, OUTLIER_MAX + 1)}


def _windows(x: FloatArray, starts: IntArray, tr: _Trend) -> FloatArray:
    """The windows of ``x`` whose run starts at each of ``starts`` (rows), as an (m, L) array."""
    return np.asarray(x[starts[:, None] + tr.offsets[None, :]])


def _roughness(y: FloatArray, per_block: FloatArray, starts: IntArray, tr: _Trend) -> FloatArray:
    """How far ``y`` strays from its own smooth trend over each window, in its robust scales."""
    res = np.abs(_windows(y, starts, tr) @ tr.full.T).max(axis=1)
    return np.asarray(res / per_block[starts // _BLOCK])


def _spike_runs(x: FloatArray, hits: IntArray, per_block: FloatArray) -> list[tuple[int, int, float]]:
    """The isolated spikes among ``hits``: ``(first row, samples, size in robust scales)``.

    A run of ``k`` samples is a spike when it stands off the cubic trend of its neighbours by
    more than :data:`OUTLIER_K` scales and :data:`ISOLATION` times the neighbours' own misfit,
    and off the parabola continued from each side alone, in the same direction (the signal
    returns to where its trend puts it; a kink or a step is on one of those curves)."""
    n = x.size
    found: dict[int, tuple[int, int, float]] = {}
    taken = np.zeros(n, bool)
    for k, tr in _TRENDS.items():
        w = SPIKE_REACH
        starts = np.unique(np.concatenate([hits - j for j in range(k)]))
        starts = starts[(starts >= w) & (starts + k + w <= n)]
        if not starts.size:
            continue
        win = _windows(x, starts, tr)
        nb = np.r_[0:w, w + k:2 * w + k]
        resid = win - win[:, nb] @ tr.two_sided.T
        dev = resid[:, w:w + k]
        mis = np.abs(resid[:, nb]).max(axis=1)
        sc = per_block[starts // _BLOCK]
        one_l = win[:, w:w + k] - win[:, :w] @ tr.left.T
        one_r = win[:, w:w + k] - win[:, w + k:] @ tr.right.T
        ok = np.ones(starts.size, bool)
        for j in range(k):  # every sample of the run is off, the same way, by every measure
            d = dev[:, j]
            ok &= (np.abs(d) > OUTLIER_K * sc) & (np.abs(d) > ISOLATION * mis)
            ok &= (np.sign(one_l[:, j]) == np.sign(d)) & (np.sign(one_r[:, j]) == np.sign(d))
            ok &= np.minimum(np.abs(one_l[:, j]), np.abs(one_r[:, j])) > 0.5 * OUTLIER_K * sc
        for i in np.flatnonzero(ok):
            s = int(starts[i])
            if taken[max(s - 1, 0):s + k + 1].any():
                continue  # a shorter run already explains it (or a neighbour's run)
            taken[s:s + k] = True
            found[s] = (s, k, float(np.abs(dev[i]).max() / sc[i]))
    return [found[s] for s in sorted(found)]


def _outliers(log: SweepLog, name: str, x: FloatArray, t: FloatArray, hits: IntArray, per_block: FloatArray,
              siblings: dict[str, tuple[FloatArray, FloatArray]]) -> tuple[list[DataFault], npt.NDArray[np.bool_]]:
    """Isolated spikes of ``x`` that no coupled channel shows; the findings and the mask of their
    samples (``siblings``: channel -> (samples, robust scale per block); with none, a spike is
    reported but not repaired)."""
    bad = np.zeros(x.size, bool)
    runs = _spike_runs(x, hits, per_block) if hits.size else []
    if not runs:
        return [], bad
    out: list[DataFault] = []
    for k in sorted({r[1] for r in runs}):
        mine = [r for r in runs if r[1] == k]
        starts = np.array([r[0] for r in mine], dtype=np.int64)
        quiet = np.ones(starts.size, bool)
        loud: list[str] = ["" for _ in mine]
        for sib, (y, pb) in siblings.items():
            rough = _roughness(y, pb, starts, _TRENDS[k])
            for i in np.flatnonzero((rough >= SIBLING_K) & quiet):
                loud[i] = sib
            quiet &= rough < SIBLING_K
        for (s, n, size), q in zip(mine, quiet):
            if not q:
                continue  # a coupled channel moves too: a physical transient, not a sensor fault
            a, b = s, s + n - 1
            certain = bool(siblings)
            bad[a:b + 1] = True
            peak = float(x[a:b + 1][np.argmax(np.abs(x[a:b + 1] - np.median(x[max(a - 4, 0):b + 5])))])
            why = (f"{n} sample(s) at t = {t[a]:.4f} s (row {a + 1}) = {peak:.6g}, {size:.0f} robust std off the "
                   f"smooth trend of its neighbours, back on it the next sample, and no other channel "
                   f"({', '.join(siblings) or 'none logged'}) moves there")
            out.append(DataFault(
                kind="outlier", channel=name, channels=(name,), t_start_s=float(t[a]), t_end_s=float(t[b]),
                log=log.name, detail=why,
                action=("replaced by linear interpolation between its neighbours; check the sensor's cable and the logger (spikes)"
                        if certain else "left in the data (no coupled channel to confirm it); check the sensor's "
                        "cable and the logger (spikes)"),
                fix="interpolate" if certain else "", samples_changed=n if certain else 0))
    return out, bad


def _quiet_elsewhere(j: int, siblings: dict[str, tuple[FloatArray, FloatArray]]) -> bool:
    """Whether every coupled channel is quiet around row ``j`` (a step only one channel makes)."""
    tr = _TRENDS[1]
    s = np.array([j], dtype=np.int64)
    for y, pb in siblings.values():
        if j - SPIKE_REACH < 0 or j + 1 + SPIKE_REACH > y.size:
            return False
        if float(_roughness(y, pb, s, tr)[0]) >= SIBLING_K:
            return False
    return True


def _level_shift(x: FloatArray, d: FloatArray, j: int, gap: int, w: int) -> float:
    """How far the level of ``x`` after the jump ``d[j]`` (between rows ``j`` and ``j + 1``)
    stands from the level before it: the median of the ``w`` rows from ``j + 1 + gap`` minus
    the median of the ``w`` rows up to ``j - gap``, less the local slope (the median first
    difference over both, the jump and its neighbours left out) times the distance of the
    windows' centres.  Symmetric windows cancel the signal's curvature; a spike, a kink or a
    ramp give about 0, an offset that stays gives the offset."""
    n = x.size
    a0, a1 = max(j - gap - w + 1, 0), j - gap + 1
    b0, b1 = j + 1 + gap, min(j + 1 + gap + w, n)
    if a1 <= a0 or b1 <= b0:
        return 0.0
    lo, hi = max(a0, 0), min(b1 - 1, d.size)
    near = np.r_[lo:max(j - 1, lo), min(j + 2, hi):hi]
    slope = float(np.median(d[near])) if near.size else 0.0
    centres = 0.5 * (b0 + b1 - 1) - 0.5 * (a0 + a1 - 1)
    return float(np.median(x[b0:b1])) - float(np.median(x[a0:a1])) - slope * centres


#: a jump whose neighbouring jump (both against the local slope) is opposite and at least this
#: share of its size is one edge of a one-sample spike, not a step (a spike's edges: 1, a
#: step's neighbours: 0.5)
SPIKE_EDGE_RATIO = 0.75


class _Jumps:
    """Every channel's jump statistic (its first difference against the local slope, in robust
    scales per block), computed on first use: a sibling that jumps at the same row as a
    channel's step shows the event too (a servo valve's flows, both chambers, at a reversal)."""

    def __init__(self, chans: dict[str, tuple[FloatArray, float]]) -> None:
        self._chans = chans
        self._done: dict[str, tuple[FloatArray, FloatArray]] = {}

    def _of(self, name: str) -> tuple[FloatArray, FloatArray]:
        if name not in self._done:
            x, width = self._chans[name]
            d = np.diff(x)
            r = np.zeros_like(d)
            r[1:-1] = d[1:-1] - 0.5 * (d[:-2] + d[2:])
            self._done[name] = (r, _block_scale(r, np.zeros(r.size, bool), width))
        return self._done[name]

    def loud(self, j: int, siblings: dict[str, Any]) -> bool:
        """Whether a sibling's jump statistic within a row of ``j`` exceeds :data:`SIBLING_K`."""
        for name in siblings:
            if name not in self._chans:
                continue
            r, pb = self._of(name)
            a, b = max(j - 1, 0), min(j + 2, r.size)
            if a < b and float(np.max(np.abs(r[a:b]))) >= SIBLING_K * float(pb[min(j // _BLOCK, pb.size - 1)]):
                return True
        return False


def _steps(log: SweepLog, name: str, x: FloatArray, t: FloatArray, skip: npt.NDArray[np.bool_],
           siblings: dict[str, tuple[FloatArray, FloatArray]], width: float | None = None,
           jumps: _Jumps | None = None) -> list[DataFault]:
    """Single jumps of the level that stay (a spike comes back within :data:`STEP_SETTLE`) and
    that no coupled channel shows, by its trend or by a jump of its own at the same row
    (``width``: :func:`_span` of ``x`` when the caller has it; ``jumps``: the siblings' jump
    statistics)."""
    from rigid.io._faults_kernels import hits_beyond

    n = x.size
    if n < 4 * STEP_SETTLE:
        return []
    d = np.diff(x)
    r = np.zeros_like(d)
    r[1:-1] = d[1:-1] - 0.5 * (d[:-2] + d[2:])  # the jump against the local slope
    sk = np.ascontiguousarray(skip[1:] | skip[:-1])
    per_block = _block_scale(r, sk, _span(x) if width is None else width)
    hits = hits_beyond(r, sk, OUTLIER_K * per_block, _BLOCK)
    out: list[DataFault] = []
    for j in hits:
        if float(np.abs(r[max(j - 2, 0):j + 3]).max()) > abs(float(r[j])):
            continue  # the edge of a larger jump next to it (a spike's return, a step's own neighbours)
        if any(0 <= k < r.size and r[k] * r[j] < 0 and abs(float(r[k])) >= SPIKE_EDGE_RATIO * abs(float(r[j]))
               for k in (j - 1, j + 1)):
            # one edge of a one-sample spike: against the local slope a spike's rise and return
            # are equal and opposite (a step's neighbours are half its size); on a fast
            # transient the return can be the larger edge (a 10-bar spike on a stepped sine's
            # 6-bar fall at 500 Hz was taken for an offset step and the log cut there)
            continue
        jump = d[j] - 0.5 * (d[j - 1] + d[j + 1]) if 0 < j < d.size - 1 else d[j]
        # the level moved by about the jump, and stays moved a settling time later: the medians
        # of windows placed symmetrically about the jump, less what the signal's own slope
        # there moves them apart (on a fast ramp the plain difference of the medians is the
        # ramp's rise, and a spike or a kink would pass for a step)
        level = _level_shift(x, d, int(j), 0, STEP_SETTLE)
        later = _level_shift(x, d, int(j), STEP_SETTLE, 2 * STEP_SETTLE)
        if abs(level) < 0.5 * abs(jump) or np.sign(later) != np.sign(jump) or abs(later) < 0.5 * abs(jump):
            continue
        if out and abs(out[-1].extra["t_step_s"] - t[j + 1]) < STEP_SETTLE / log.rate_hz:
            continue  # the same step seen twice
        if not _quiet_elsewhere(int(j), siblings) or (jumps is not None and jumps.loud(int(j), siblings)):
            continue  # the other channels jump too: the machine moved
        ts = float(t[j + 1])
        late = ts >= 0.5 * (t[0] + t[-1])
        span = (ts, float(t[-1])) if late else (float(t[0]), ts)
        out.append(DataFault(
            kind="offset_step", channel=name, channels=(name,), t_start_s=span[0], t_end_s=span[1], log=log.name,
            detail=f"the level steps by {jump:+.4g} (SI) at t = {ts:.3f} s (row {j + 2}), "
                   f"{abs(jump) / per_block[j // _BLOCK]:.0f} robust std of the sample-to-sample scatter, and stays; "
                   "no other channel moves there",
            action=("the part after the step is left out of the analysis" if late else
                    "the part before the step is left out of the analysis")
            + "; check the sensor's zero (an offset jump) and re-record",
            cut=True, extra={"t_step_s": ts, "jump": float(jump)}))
    return out if len(out) <= STEPS_MAX else []


def _cylinders(log: SweepLog) -> list[tuple[str, str, float]]:
    """(chamber A's pressure, chamber B's, A_b / A_a) of every cylinder whose two chamber
    pressures are logged (the ratio 1 for a symmetric cylinder or without the areas)."""
    rig = log.rig
    sides = (("p_left_a", "p_left_b", "left"), ("p_right_a", "p_right_b", "right")) if log.dof == 2 \
        else (("p_a", "p_b", "left"),)
    out = []
    for a, b, side in sides:
        if not (log.has(a) and log.has(b)):
            continue
        cyl = getattr(rig, f"cylinder_{side}", None) if rig is not None else None
        ratio = (float(cyl.piston_area_b_m2 / cyl.piston_area_a_m2)
                 if cyl is not None and cyl.areas_known and cyl.piston_area_a_m2 else 1.0)
        out.append((a, b, ratio))
    return out


def _lowpass(x: FloatArray, rate: float, fc: float) -> FloatArray:
    from scipy.signal import butter, sosfiltfilt

    return np.asarray(sosfiltfilt(butter(4, min(fc / (0.5 * rate), 0.8), output="sos"), x), dtype=np.float64)


def _motion_basis(log: SweepLog, zs: list[str], fc: float, step: int) -> FloatArray:
    """The regressors of a cylinder's force balance: a constant and, of every displacement, its
    position, velocity, acceleration and the sign of its velocity (Coulomb friction, smoothed
    over 5 % of the velocity's spread), all low-passed at ``fc`` (both sides: the frame couples
    them through its mass, inertia and springs), at every ``step``-th row (the signals are
    low-passed: a long log holds one full-rate column at a time)."""
    rate = log.rate_hz
    cols = [np.ones(-(-log.n_samples // step))]
    for name in zs:
        z = _lowpass(log.channel(name), rate, fc)
        v = np.gradient(z, 1.0 / rate)
        sv = float(np.std(v))
        cols += [z[::step] - z.mean(), v[::step], np.gradient(v, 1.0 / rate)[::step],
                 np.tanh(v[::step] / (0.05 * sv)) if sv > 0 else np.zeros(cols[0].size)]
        del z, v
    return np.column_stack(cols)


def _window_steps(r: FloatArray, w: int) -> FloatArray:
    """At every row ``j`` (a jump between rows ``j`` and ``j + 1``): the mean of ``r`` over the
    ``w`` rows after it minus that over the ``w`` rows up to it; NaN within ``w`` of an end."""
    n = r.size
    c = np.concatenate(([0.0], np.cumsum(r)))
    out = np.full(n - 1, np.nan)
    j = np.arange(w - 1, n - w)
    out[j] = (c[j + 1 + w] - 2.0 * c[j + 1] + c[j + 1 - w]) / w
    return out


def _balance_steps(log: SweepLog, t: FloatArray, seen: dict[str, tuple[FloatArray, npt.NDArray[np.bool_]]],
                   jumps: _Jumps, found: list[DataFault]) -> list[DataFault]:
    """Zero steps of one chamber's pressure transducer that the force balance of its cylinder
    shows (``seen``: every scanned channel past its spikes and its masked rows; ``found``: the
    findings so far, a step found already is not reported twice).

    ``A_a p_a - A_b p_b`` equals the load the frame puts on the cylinder (its mass and inertia
    accelerated, its damping, springs and friction: a least-squares fit on the motion of both
    sides, :func:`_motion_basis`).  A zero step of one transducer is a step of that balance
    which no motion explains, at the row where the chamber's reading jumps while the other
    chamber, the other cylinder and the displacements show no jump there; a real load change
    moves both chambers and the motion, so the balance stays.  The single-jump test
    (:func:`_steps`) needs about 12 robust standard deviations of the sample-to-sample scatter
    (4-5 bar at 0.2 bar of noise, more where the pressure moves fast); the balance averages
    :data:`BALANCE_WINDOW_S` on each side of the row and tells a 5-bar step by more than ten times
    its misfit on most logs."""
    cyls = [c for c in _cylinders(log) if c[0] in seen and c[1] in seen]
    zs = [z for z in (("z_left", "z_right") if log.dof == 2 else ("z",)) if log.has(z)]
    rate = log.rate_hz
    n = t.size
    w = int(round(BALANCE_WINDOW_S * rate))
    if not cyls or not zs or n < 8 * w or w < 5:
        return []
    pressures = [p for c in cyls for p in c[:2]]
    cands: dict[str, list[tuple[int, float, float]]] = {}
    for a, b, ratio in cyls:
        for name, sign in ((a, 1.0), (b, -ratio)):
            r, pb = jumps._of(name)
            skip = seen[name][1]
            limit = BALANCE_K * np.repeat(pb, _BLOCK)[:r.size]
            over = np.flatnonzero(np.abs(r) > limit)
            siblings = [o for o in (*pressures, *zs) if o != name]
            for j in over[(over >= w) & (over < n - 1 - w)].tolist():
                if skip[max(j - 2, 0):j + 3].any() or float(np.abs(r[j - 2:j + 3]).max()) > abs(float(r[j])):
                    continue  # masked, or the edge of a larger jump next to it
                if any(f.kind == "offset_step" and f.channel == name and
                       abs(f.extra.get("t_step_s", np.inf) - t[j + 1]) < STEP_SETTLE / rate for f in found):
                    continue  # the single-jump test found it
                if jumps.loud(j, {o: None for o in siblings}):
                    continue  # another chamber or a displacement jumps too: the machine moved
                cands.setdefault(name, []).append((j, float(r[j]), sign))
    if not cands:
        return []
    fc = min(BALANCE_HZ, 0.4 * rate)
    step = max(1, int(rate // (5.0 * fc)))  # the low-passed signals at every step-th row
    ws = max(w // step, 3)
    basis = _motion_basis(log, zs, fc, step)
    out: list[DataFault] = []
    for a, b, ratio in cyls:
        mine = {name: cands[name] for name in (a, b) if name in cands}
        if not mine:
            continue
        y = _lowpass(seen[a][0] - ratio * seen[b][0], rate, fc)[::step].copy()
        coef = np.linalg.lstsq(basis, y, rcond=None)[0]
        steps0 = _window_steps(y - basis @ coef, ws)
        for name, rows in mine.items():
            other = b if name == a else a
            hits: list[DataFault] = []
            for j, jump, sign in rows:
                want = sign * jump  # the step of the balance a zero step of ``jump`` makes
                k = min((j + 1) // step, steps0.size - 1)  # the decimated rows about the jump
                near = steps0[max(k - 1, 0):k + 1]
                if not np.any((near / want >= 1.0 / BALANCE_AGREE) & (near / want <= BALANCE_AGREE)):
                    continue  # the balance does not step there by the jump (a cheap look first)
                h = np.zeros(n)
                h[j + 1:] = 1.0
                full = np.column_stack([basis, _lowpass(h, rate, fc)[::step]])
                del h
                coef_s = np.linalg.lstsq(full, y, rcond=None)[0]
                s_hat = float(coef_s[-1])
                if not 1.0 / BALANCE_AGREE <= s_hat / want <= BALANCE_AGREE:
                    continue
                misfit = np.abs(_window_steps(y - full @ coef_s, ws))
                del full
                far = np.abs(np.arange(misfit.size) - k) > 2 * ws
                worst = float(np.nanmax(misfit[far])) if np.any(far & np.isfinite(misfit)) else np.inf
                ratio_seen = abs(s_hat) / worst if worst > 0 else np.inf
                if ratio_seen < BALANCE_RATIO:
                    continue
                hits.append(_balance_fault(log, t, name, other, j, jump, s_hat / sign,
                                           abs(jump) / float(jumps._of(name)[1][j // _BLOCK]), ratio_seen))
            out += hits if len(hits) <= STEPS_MAX else []  # more "steps" than that: the signal's own dynamics
    return out


def _balance_fault(log: SweepLog, t: FloatArray, name: str, other: str, j: int, jump: float, step: float,
                   k: float, ratio: float) -> DataFault:
    """The ``offset_step`` finding of :func:`_balance_steps` (``step``: the balance's step as a
    step of ``name`` [Pa]; ``k``: the jump in robust standard deviations; ``ratio``: the step
    over the balance's largest misfit elsewhere)."""
    ts = float(t[j + 1])
    late = ts >= 0.5 * (t[0] + t[-1])
    span = (ts, float(t[-1])) if late else (float(t[0]), ts)
    sure = ratio >= BALANCE_SURE
    part = "after" if late else "before"
    return DataFault(
        kind="offset_step", channel=name, channels=(name,), t_start_s=span[0], t_end_s=span[1], log=log.name,
        detail=f"the level of {name} steps by {jump / 1e5:+.3g} bar at t = {ts:.3f} s (row {j + 2}), {k:.0f} robust "
               f"std of its sample-to-sample scatter, and the force balance of its cylinder (A_a p_a - A_b p_b "
               f"against the motion of the frame, fitted to the log) steps by {step / 1e5:+.3g} bar of {name} there, "
               f"{ratio:.1f} times its largest step-like misfit elsewhere, while {other}, the other chambers and the "
               "displacements do not jump: the sensor's zero jumped",
        action=(f"the part {part} the step is left out of the analysis; " if sure else
                f"left in the data (the balance shows the step only {ratio:.1f} times its misfit elsewhere); ")
        + "check the sensor's zero (an offset jump) and re-record",
        cut=sure, extra={"t_step_s": ts, "jump": float(jump), "balance_ratio": float(ratio)})


def _corr(a: FloatArray, b: FloatArray) -> float:
    a = a - np.mean(a)
    b = b - np.mean(b)
    den = float(np.sqrt((a @ a) * (b @ b)))
    return float(a @ b) / den if den > 0 else 0.0  # a constant channel: no sign to tell


def _sides(log: SweepLog) -> list[tuple[str | None, str, str]]:
    """(side, displacement, command channel) of every side that has both, the command moving."""
    sides: tuple[tuple[str | None, str], ...] = (("left", "z_left"), ("right", "z_right")) if log.dof == 2 \
        else ((None, "z"),)
    out = []
    for side, name in sides:
        cmd = f"z_ref_{side}" if side is not None and log.has(f"z_ref_{side}") else "z_ref"
        if log.has(cmd) and log.has(name) and np.ptp(log.channel(cmd)) > 0:
            out.append((side, name, cmd))
    return out


def _sign_vs_command(log: SweepLog, t: FloatArray) -> list[DataFault]:
    """Displacements against their commands: anti-correlated is a sign flip; with a command per
    side (a pitch sweep), both sides against their own and with the other's is a swap."""
    cmds = {name: log.channel(cmd) for _s, name, cmd in _sides(log)}
    c = {n: _corr(log.channel(n), cmd) for n, cmd in cmds.items()}
    t0, t1 = float(t[0]), float(t[-1])
    if len(c) == 2 and all(v < -CORR_MIN for v in c.values()):
        cross = (_corr(log.channel("z_left"), cmds["z_right"]), _corr(log.channel("z_right"), cmds["z_left"]))
        if min(cross) > CORR_MIN:
            return [DataFault(
                kind="swapped", channel="z_left", channels=("z_left", "z_right"), log=log.name, t_start_s=t0,
                t_end_s=t1, samples_changed=2 * t.size,
                detail=f"z_left and z_right each follow the other side's command (correlations {cross[0]:+.2f}, "
                       f"{cross[1]:+.2f}) and run against their own",
                action="z_left and z_right were swapped back for the analysis; fix the channel map ([channels] in "
                       "the rig file) or the wiring", fix="swap")]
    return [DataFault(kind="sign_flip", channel=name, channels=(name,), log=log.name, t_start_s=t0, t_end_s=t1,
                      detail=f"{name} is anti-correlated with its command (correlation {v:+.2f})",
                      action=f"{name} was negated back for the analysis; fix the sensor's sign in the logger",
                      fix="negate", samples_changed=t.size)
            for name, v in c.items() if v < -CORR_MIN]


def _pressure_signs(log: SweepLog, t: FloatArray) -> list[DataFault]:
    """Chamber pressures that sit below a vacuum: logged with the wrong sign."""
    out = []
    for name in log.channels:
        if CHANNEL_QUANTITY.get(name) != "pressure":
            continue
        med = float(np.median(log.channel(name)))
        if med < -PRESSURE_NEG_PA:
            out.append(DataFault(
                kind="sign_flip", channel=name, channels=(name,), log=log.name, t_start_s=float(t[0]),
                t_end_s=float(t[-1]), fix="negate", samples_changed=t.size,
                detail=f"{name} has a median of {med / 1e5:.4g} bar: no oil column holds a vacuum below "
                       f"{-PRESSURE_NEG_PA / 1e5:.0f} bar, the sensor is logged with the wrong sign",
                action=f"{name} was negated back for the analysis; fix the sensor's sign in the logger"))
    return out


def _theil_sen_drift(x: FloatArray, cmd: FloatArray, t: FloatArray) -> float:
    """The change over the log of the slow trend of ``x``'s tracking error: the part of
    ``x - cmd`` that the command and its rate (a gain, a lag) do not explain, as the Theil-Sen
    slope of its means in :data:`DRIFT_WINDOWS` equal spans of time, times the duration (a
    start-up transient in one or two of them does not move it)."""
    if t.size < 4 * DRIFT_WINDOWS:
        return 0.0
    e = x - cmd
    basis = np.column_stack([np.ones_like(cmd), cmd - cmd.mean(), np.gradient(cmd)])
    e = e - basis @ np.linalg.lstsq(basis, e, rcond=None)[0]
    edges = np.linspace(t[0], t[-1], DRIFT_WINDOWS + 1)
    k = np.clip(np.searchsorted(edges, t, side="right") - 1, 0, DRIFT_WINDOWS - 1)
    cnt = np.bincount(k, minlength=DRIFT_WINDOWS)
    use = cnt > 0
    em = np.bincount(k, weights=e, minlength=DRIFT_WINDOWS)[use] / cnt[use]
    tm = np.bincount(k, weights=t, minlength=DRIFT_WINDOWS)[use] / cnt[use]
    if em.size < 3:
        return 0.0
    i, j = np.triu_indices(em.size, 1)
    return float(np.median((em[j] - em[i]) / (tm[j] - tm[i]))) * float(t[-1] - t[0])


def _gain(x: FloatArray, cmd: FloatArray) -> float:
    c = cmd - cmd.mean()
    return float((x - x.mean()) @ c / (c @ c))


def _amplitude_faults(log: SweepLog, t: FloatArray, signs: list[DataFault],
                      keep: npt.NDArray[np.bool_]) -> list[DataFault]:
    """Displacements whose amplitude (gain) or slow level (drift) disagree with their commands
    and the other side (the position loop holds each side on its command); judged on the
    samples ``keep`` (not cut out) of the displacements with the sign flips and swaps ``signs``
    put right."""
    sides = _sides(log)
    z = {name: log.channel(name)[keep] for _s, name, _c in sides}
    for f in signs:
        if f.fix == "negate":
            z.update({c: -z[c] for c in f.channels if c in z})
        elif f.fix == "swap" and all(c in z for c in f.channels):
            a, b = f.channels
            z[a], z[b] = z[b], z[a]
    cmds = {name: log.channel(cmd)[keep] for _s, name, cmd in sides}
    sides = [sd for sd in sides if np.ptp(cmds[sd[1]]) > 0]
    out: list[DataFault] = []
    t0, t1 = float(t[0]), float(t[-1])
    tk = t[keep]
    gains = {name: _gain(z[name], cmds[name]) for _s, name, _c in sides}
    amp = {name: 0.5 * float(np.ptp(cmds[name])) for _s, name, _c in sides}
    drift = {name: _theil_sen_drift(z[name], cmds[name], tk) for _s, name, _c in sides}
    if len(sides) == 2 and all(g > 0 for g in gains.values()):
        (na, ga), (nb, gb) = gains.items()
        if abs(ga / gb - 1.0) > GAIN_TOL:
            bad, good = (na, nb) if abs(np.log(ga)) >= abs(np.log(gb)) else (nb, na)
            out.append(DataFault(
                kind="gain", channel=bad, channels=(bad,), log=log.name, t_start_s=t0, t_end_s=t1,
                detail=f"{bad} moves {gains[bad]:.3g} times its command, {good} {gains[good]:.3g} times its own "
                       f"({100 * abs(ga / gb - 1):.0f} % apart; the position loop holds both on their commands): "
                       f"the gain of {bad}'s sensor is wrong",
                action=f"no result is computed from a displacement with the wrong gain; calibrate {bad} (its gain "
                       "in the logger or [units] of the rig file) and re-record"))
    for _s, name, _cmd in sides if len(sides) == 2 else ():  # one side: an open loop wanders by itself
        others = [drift[o] for o in drift if o != name]
        rel = drift[name] - others[0]
        if abs(rel) > DRIFT_FRAC * amp[name] and all(abs(drift[name]) >= abs(o) for o in others):
            out.append(DataFault(
                kind="drift", channel=name, channels=(name,), log=log.name, t_start_s=t0, t_end_s=t1,
                detail=f"{name} minus its command trends by {drift[name] * 1e3:+.3g} mm over the log "
                       f"({rel * 1e3:+.3g} mm beyond the other side, {100 * abs(rel) / amp[name]:.0f} % of the "
                       "command's amplitude): the sensor's zero drifts",
                action=f"left in the data; the swap tests of the physics checks are not made; check {name}'s "
                       "sensor (temperature, mounting) and re-record"))
    return out


def _dead_commands(log: SweepLog, t: FloatArray) -> list[DataFault]:
    """Commands that hold one value while the displacements they command move."""
    out = []
    for cmd in _commands(log):
        c = log.channel(cmd)
        if np.ptp(c) > 0:
            continue
        side = cmd[len("z_ref_"):] if cmd.startswith("z_ref_") else None
        zs = [f"z_{side}"] if side else (["z_left", "z_right"] if log.dof == 2 else ["z"])
        zs = [z for z in zs if log.has(z) and not (side is None and log.has(f"z_ref_{z[2:]}"))]
        moving = [z for z in zs if _span(log.channel(z)) > DEAD_MOVE]
        if not moving:
            continue
        out.append(DataFault(
            kind="dead", channel=cmd, channels=(cmd,), log=log.name, t_start_s=float(t[0]), t_end_s=float(t[-1]),
            detail=f"{cmd} holds {float(c[0]):.6g} over the whole log while {', '.join(moving)} move(s) by "
                   f"{max(_span(log.channel(z)) for z in moving) * 1e3:.3g} mm: the command channel is dead",
            action=f"no result is computed (the bands and the excitation are read from the command); check "
                   f"{cmd}'s logger channel and its wiring, and re-record"))
    return out


def _white_share(x: FloatArray) -> tuple[float, float]:
    """(share of ``x``'s variance that is sample-to-sample noise, that noise's standard
    deviation): ``var(diff x) / (2 var x)`` is about 1 for white noise and far below it for a
    signal that moves with the machine (its variance sits at the motion's frequencies)."""
    v = float(np.var(x))
    noise = float(np.var(np.diff(x))) / 2.0
    return (1.0 if v == 0.0 else noise / v), float(np.sqrt(noise))


def _dead_pressures(log: SweepLog, t: FloatArray) -> list[DataFault]:
    """Chamber pressures that read only noise about a constant while the other chamber of the
    same cylinder swings with the motion and the cylinder's displacement moves: a double-acting
    cylinder that moves changes the pressure of both its chambers (the oil column's
    compression, the flow through the valve), so one that stays at its noise has a broken
    sensor, cable or logger channel."""
    cyl = (("p_left_a", "p_left_b", "z_left"), ("p_right_a", "p_right_b", "z_right")) if log.dof == 2 \
        else (("p_a", "p_b", "z"),)
    out = []
    for a, b, z in cyl:
        if not (log.has(a) and log.has(b) and log.has(z)) or _span(log.channel(z)) <= DEAD_MOVE:
            continue
        stats = {c: _white_share(log.channel(c)) for c in (a, b)}
        for name, other in ((a, b), (b, a)):
            share, noise = stats[name]
            o_share = stats[other][0]
            o = log.channel(other)
            swing = float(np.std(o)) * float(np.sqrt(max(1.0 - o_share, 0.0)))  # its part that is not noise
            if share < DEAD_WHITE or o_share >= DEAD_WHITE or swing <= DEAD_SWING * max(noise, 1e-300):
                continue
            x = log.channel(name)
            out.append(DataFault(
                kind="dead", channel=name, channels=(name,), log=log.name, t_start_s=float(t[0]),
                t_end_s=float(t[-1]),
                detail=f"{name} reads only noise about {float(np.median(x)) / 1e5:.4g} bar (standard deviation "
                       f"{float(np.std(x)) / 1e5:.3g} bar, {100 * min(share, 1.0):.0f} % of it sample-to-sample "
                       f"noise) while {other} swings by {swing / 1e5:.3g} bar (standard deviation) and {z} moves "
                       f"by {_span(log.channel(z)) * 1e3:.3g} mm: a moving cylinder changes the pressure of both "
                       f"chambers, the sensor of {name} is dead",
                action=f"no result is computed (the force balance and the oil columns need {name}); check "
                       f"{name}'s sensor, its cable and the logger channel, and re-record"))
    return out


def find_signal_faults(log: SweepLog) -> list[DataFault]:
    """Stuck segments, isolated spikes, offset steps, signs, gains and drifts against the
    commands, and dead commands.

    Parameters
    ----------
    log : SweepLog
        A validated log (uniform ``t``, no NaN).

    Returns
    -------
    list of DataFault
        In channel order, then time; then the whole-log findings.
    """
    t = log.t
    out: list[DataFault] = []
    names = [n for n in _measured(log) if np.ptp(log.channel(n)) > 1e-7 * np.max(np.abs(log.channel(n)))]
    # every channel's residual and scale first: each is a sibling of the others
    chans: dict[str, tuple[FloatArray, FloatArray, IntArray, list[DataFault], float]] = {}
    for name in names:
        x = log.channel(name)
        stuck = _stuck(log, name, x, t)
        skip = np.zeros(x.size, bool)
        for a, b in masked_spans(stuck, log):
            skip[(t >= a) & (t <= b)] = True
        width = _span(x)
        r, per_block = _scale_of(x, skip, width)
        chans[name] = (x, per_block, _hits(r, skip, per_block), stuck, width)
        del r
    jumps = _Jumps({o: (v[0], v[4]) for o, v in chans.items()})
    seen: dict[str, tuple[FloatArray, npt.NDArray[np.bool_]]] = {}  # each channel past its spikes, its masked rows
    for name, (x, per_block, hits, stuck, width) in chans.items():
        skip = np.zeros(x.size, bool)
        for a, b in masked_spans(stuck, log):
            skip[(t >= a) & (t <= b)] = True
        siblings = {o: (v[0], v[1]) for o, v in chans.items() if o != name}
        spikes, bad = _outliers(log, name, x, t, hits, per_block, siblings)
        y = x  # the step test sees past every spike, repaired or not
        if bad.any():
            y = _interpolate(x, t, bad)
        out += stuck + spikes + _steps(log, name, y, t, skip | bad, siblings, None if bad.any() else width, jumps)
        seen[name] = (y, skip | bad)
    out += _balance_steps(log, t, seen, jumps, out)
    signs = _sign_vs_command(log, t)
    keep = np.ones(t.size, bool)
    for a, b in masked_spans(out, log):
        keep &= ~((t >= a) & (t <= b))
    amplitude = _amplitude_faults(log, t, signs, keep) if keep.sum() >= 4 * DRIFT_WINDOWS else []
    return out + _pressure_signs(log, t) + signs + amplitude + _dead_commands(log, t) + _dead_pressures(log, t)


def _interpolate(x: FloatArray, t: FloatArray, bad: npt.NDArray[np.bool_]) -> FloatArray:
    """``x`` with the ``bad`` samples replaced by the line through the good ones around them."""
    y = np.array(x, dtype=np.float64)
    y[bad] = np.interp(t[bad], t[~bad], x[~bad])
    return y


def sensor_problems(faults: list[DataFault]) -> list[dict[str, Any]]:
    """The data problems (``report["data_problems"]``) among ``faults``: a dead command leaves
    nothing to analyse the bands against; a displacement with the wrong gain would carry its
    error into every number and make a band blame the machine (one cylinder "stroking short")."""
    return [{"kind": "sensor", "log": f.log, "channel": f.channel, "message": f.detail, "fix": f.action}
            for f in faults if f.kind in ("dead", "gain")]


def repair(log: SweepLog, faults: list[DataFault]) -> SweepLog:
    """A copy of ``log`` with the outliers interpolated, flipped channels negated and swapped
    pairs swapped back (the cut spans are left to :func:`split`; the findings left in the data
    change nothing)."""
    todo = [f for f in faults if f.fix and f.log in ("", log.name)]
    if not todo:
        return log
    df = log.data.copy()
    t = df["t"].to_numpy()
    for f in todo:
        if f.fix == "interpolate":
            x = df[f.channel].to_numpy(dtype=np.float64)
            df[f.channel] = _interpolate(x, t, (t >= f.t_start_s) & (t <= f.t_end_s))
        elif f.fix == "negate":
            for c in f.channels:
                df[c] = -df[c].to_numpy(dtype=np.float64)
        elif f.fix == "swap":
            a, b = f.channels
            df[a], df[b] = df[b].to_numpy(), df[a].to_numpy()
    notes = tuple(f"{log.source.path}: {f.kind} in {', '.join(f.channels)}: {f.action} ({f.samples_changed} "
                  "samples changed)" for f in todo)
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
