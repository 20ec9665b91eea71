"""Validation of a sweep log: :func:`check_sweep`.

Each case has one documented behaviour (see ``docs/formats.md``):

==========================================  ==============================================
case                                        behaviour
==========================================  ==============================================
non-numeric cell                            SweepFormatError naming channel and 1-based row
required channel missing                    MissingChannelError listing missing and found
fewer than 100 samples (0, 1, ...)          DataQualityError saying how many
NaN in ``t``                                DataQualityError naming the row
duplicated time stamp                       DataQualityError naming the first such row
time going backwards                        DataQualityError naming the first such row
jitter <= 1e-6 of dt                        accepted as uniform
jitter < 10 % of the median dt              resampled (linear) onto a uniform grid, warning
jitter >= 10 %                              DataQualityError naming the rows
NaN gap <= 5 samples                        interpolated linearly (edges: nearest), warning
NaN gap > 5 samples                         DataQualityError naming channel and rows
optional channel entirely empty             dropped, warning
>= 20 equal samples at the channel's        warning (sensor saturation / clipping)
maximum or minimum
>= 6 samples at the maximum or minimum in   warning (a flat top: a saturating sensor on a
>= 3 runs, 3x any value just inside it      fast or random signal)
a chamber pressure: >= 4 samples at its     warning (a flat top: a pressure transducer
maximum or minimum, 3x the mean of the      saturating over the top few per cent of its
values just inside it                       range, which cuts only the highest peaks)
magnitude betraying a wrong unit            warning with the likely fix
sample rate outside 10 Hz - 100 kHz         DataQualityError (a wrong time unit)
==========================================  ==============================================
"""

from __future__ import annotations

import warnings
from typing import Iterable, Mapping, Sequence

import numpy as np
import pandas as pd

from rigid.exceptions import DataQualityError, DataQualityWarning, MissingChannelError, SweepFormatError
from rigid.io.rig import RigDescription
from rigid.io.sweeplog import CHANNEL_QUANTITY, PRESSURES_1DOF, REQUIRED_1DOF, REQUIRED_2DOF, Source, SweepLog

__all__ = ["check_sweep", "MIN_SAMPLES", "MAX_GAP", "MAX_JITTER", "CLIP_RUN", "CLIP_FLAT", "CLIP_RUNS", "CLIP_PILE",
           "CLIP_BELOW", "CLIP_FLAT_PRESSURE", "MIN_RATE_HZ", "MAX_RATE_HZ", "required_channels", "missing_channels"]

MIN_SAMPLES = 100  #: shortest analysable log
MAX_GAP = 5  #: longest NaN run [samples] that is interpolated
MAX_JITTER = 0.10  #: largest |dt - median(dt)| / median(dt) that is resampled
UNIFORM_JITTER = 1e-6  #: below this the sampling counts as uniform
CLIP_RUN = 20  #: run of equal extreme samples flagged as clipping
CLIP_FLAT = 6  #: samples at one extreme value, over several runs, that can be a flat top (clipping)
CLIP_RUNS = 3  #: separate runs at the extreme value a flat top needs (a signal cut at several peaks)
CLIP_PILE = 3.0  #: a flat top holds this many times the samples of any value just inside it
CLIP_BELOW = 5  #: distinct values just inside the extreme that it is compared with
#: samples at one extreme value of a chamber pressure that are a flat top, in any number of
#: runs, when they are :data:`CLIP_PILE` times the mean count of the values just inside it: an
#: oil column's pressure moves with the flow at its peak and has no plateau, so its extreme is
#: held by 1 sample (2 at most) on the clean corpus, 3 in 0.1 % of 0.1-s windows and 4 in one of
#: 56000; a transducer saturating over the top 2 % of the range cuts 4 or more samples on 25
#: of 35 plant logs (1 to 3 on the others: not told from a peak)
CLIP_FLAT_PRESSURE = 4
MIN_RATE_HZ = 10.0  #: slowest plausible sample rate of a test-rig log [Hz]
MAX_RATE_HZ = 100_000.0  #: fastest plausible sample rate of a test-rig log [Hz]


def required_channels(dof: int) -> tuple[str, ...]:
    """The channels a ``dof``-degree-of-freedom log must have (a 1-DoF log with a ``force``
    channel needs no pressures)."""
    return REQUIRED_2DOF if dof == 2 else REQUIRED_1DOF


def _required(names: Iterable[str], rig: RigDescription | None) -> list[str]:
    """``t`` and :func:`required_channels` of a log with channels ``names``: the degrees of
    freedom from ``rig``, else from the displacement names; a 1-DoF log with a ``force``
    channel (a load cell) needs no chamber pressures."""
    have = set(names)
    dof = rig.dof if rig is not None else (2 if ("z_left" in have or "z_right" in have) else 1)
    required = list(required_channels(dof))
    if dof == 1 and "force" in have:
        required = [c for c in required if c not in PRESSURES_1DOF]
    return list(dict.fromkeys(["t", *required]))


def missing_channels(names: Iterable[str], rig: RigDescription | None) -> list[str]:
    """The required channels (see :func:`check_sweep`) not among ``names``, in their order."""
    have = set(names)
    return [c for c in _required(have, rig) if c not in have]


def _runs(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Start indices and lengths of the True runs of a boolean array."""
    d = np.diff(np.concatenate(([0], mask.view(np.int8), [0])).astype(np.int8))
    starts = np.flatnonzero(d == 1)
    ends = np.flatnonzero(d == -1)
    return starts, ends - starts


def _rows(idx: Iterable[int], limit: int = 5) -> str:
    idx = list(idx)
    s = ", ".join(str(i + 1) for i in idx[:limit])
    return s + (f" (+{len(idx) - limit} more)" if len(idx) > limit else "")


def _numeric(path: str, name: str, col: np.ndarray, header: str) -> np.ndarray:
    if col.dtype.kind == "f":
        return col.astype(np.float64, copy=False)
    if col.dtype.kind in "iub":
        return col.astype(np.float64)
    coerced = pd.to_numeric(pd.Series(col), errors="coerce").to_numpy(dtype=np.float64)
    bad = np.isnan(coerced) & ~pd.isna(pd.Series(col)).to_numpy()
    if bad.any():
        r = int(np.flatnonzero(bad)[0])
        where = f" (column {header!r})" if header != name else ""
        raise SweepFormatError(path, f"non-numeric value {col[r]!r}{where}",
                               "every cell must be a number; leave it empty for a missing sample",
                               row=r + 1, channel=name)
    return coerced


#: samples per block of the cache-blocked passes (256 KiB of float64: the second pass over a
#: block is served from the CPU cache, not from memory)
_BLOCK = 1 << 15


def _blocks(n: int, overlap: int = 0) -> range:
    return range(0, max(n - overlap, 1), _BLOCK)


def channel_stats(x: np.ndarray) -> tuple[bool, float, float, int, int]:
    """``(has_nan, max, min, count == max, count == min)`` of a non-empty float64 channel.

    What validation needs of a channel, in one pass over memory: block by block (cache-sized)
    the maximum (which propagates NaN, so it also tells whether there are gaps; then the other
    entries are meaningless) and the minimum; the extremes are then counted only in the blocks
    that hold them.
    """
    n = x.size
    if n <= 2 * _BLOCK:
        hi = float(x.max())
        if hi != hi:
            return True, hi, hi, 0, 0
        lo = float(x.min())
        return False, hi, lo, int(np.count_nonzero(x == hi)), int(np.count_nonzero(x == lo))
    starts = _blocks(n)
    bmax = np.empty(len(starts))
    bmin = np.empty(len(starts))
    for i, a in enumerate(starts):
        blk = x[a : a + _BLOCK]
        bmax[i] = blk.max()
        bmin[i] = blk.min()
    hi = float(bmax.max())
    if hi != hi:
        return True, hi, hi, 0, 0
    lo = float(bmin.min())
    n_hi = sum(int(np.count_nonzero(x[starts[i] : starts[i] + _BLOCK] == hi)) for i in np.flatnonzero(bmax == hi))
    n_lo = sum(int(np.count_nonzero(x[starts[i] : starts[i] + _BLOCK] == lo)) for i in np.flatnonzero(bmin == lo))
    return False, hi, lo, n_hi, n_lo


def _step_range(t: np.ndarray) -> tuple[float, float]:
    """``(min, max)`` of ``np.diff(t)`` (NaN when ``t`` has one), block by block: no full-length
    array of steps is made."""
    lo, hi = np.inf, -np.inf
    for a in _blocks(t.size, overlap=1):
        d = np.diff(t[a : a + _BLOCK + 1])
        dlo, dhi = float(d.min()), float(d.max())
        if dlo != dlo or dhi != dhi:
            return np.nan, np.nan
        lo, hi = min(lo, dlo), max(hi, dhi)
    return lo, hi


#: what :func:`inspect_column` found: ("steps", (min, max) of the time steps) for the time
#: column, ("stats", :func:`channel_stats`) for another one
Facts = tuple[str, tuple]


def inspect_column(x: np.ndarray, is_time: bool) -> Facts:
    """What validation needs of a float64 column, computed once, e.g. by a reader that shares a
    large file's columns out between threads (:func:`rigid.io.load_sweep` passes them to the
    checks)."""
    return ("steps", _step_range(x)) if is_time else ("stats", channel_stats(x))


def _known(inspected: Mapping[str, tuple[np.ndarray, Facts]] | None, name: str, x: np.ndarray,
           kind: str) -> tuple | None:
    """The facts a reader found for channel ``name``, when they are of ``kind`` and were found in
    exactly the array ``x`` (not in the values before a unit conversion, a repair or a copy)."""
    got = inspected.get(name) if inspected else None
    if got is None or got[0] is not x or got[1][0] != kind:
        return None
    return got[1][1]


def _fill_gaps(path: str, name: str, t: np.ndarray, x: np.ndarray, notes: list[str]) -> np.ndarray:
    nan = np.isnan(x)
    if not nan.any():
        return x
    starts, lengths = _runs(nan)
    long_ = lengths > MAX_GAP
    if long_.any():
        i = int(np.flatnonzero(long_)[0])
        a, n = int(starts[i]), int(lengths[i])
        raise DataQualityError(path, f"gap of {n} missing samples (rows {a + 1}-{a + n}); at most {MAX_GAP} are interpolated",
                               "cut the log or re-record it", channel=name)
    good = ~nan
    filled = x.copy()
    filled[nan] = np.interp(t[nan], t[good], x[good])  # edges: nearest value
    notes.append(f"{path}: channel {name}: {int(nan.sum())} missing samples in {len(starts)} gap(s) of "
                 f"<= {int(lengths.max())} samples interpolated linearly (first at row {int(starts[0]) + 1})")
    return filled


def _check_time(path: str, t: np.ndarray, notes: list[str],
                steps: tuple[float, float] | None = None) -> tuple[bool, float]:
    """Check ``t``; returns (needs resampling, dt: the median step, which the resampling uses).
    ``steps``: ``_step_range(t)`` when already known."""
    if t.size > 1:
        # exact-spacing test first: NaN or a step <= 0 make dmin NaN or <= 0 (then the full checks
        # below name the row); steps within 0.5e-6 of each other are uniform whatever the median
        dmin, dmax = steps if steps is not None else _step_range(t)
        if dmin > 0 and dmax - dmin <= 0.5 * UNIFORM_JITTER * dmin:
            return False, 0.5 * (dmin + dmax)  # within 0.5e-6 of the median; not used
    dt = np.diff(t)
    nan = np.flatnonzero(np.isnan(t))
    if nan.size:
        raise DataQualityError(path, "time stamp missing", "every row needs a time stamp", row=int(nan[0]) + 1, channel="t")
    bad = np.flatnonzero(dt <= 0)
    if bad.size:
        r = int(bad[0]) + 1  # 0-based index of the offending sample
        if dt[bad[0]] == 0:
            raise DataQualityError(path, f"duplicated time stamp t = {t[r]!r} s (same as the row before)",
                                   "remove the duplicated rows", row=r + 1, channel="t")
        raise DataQualityError(path, f"time goes backwards (t = {t[r]!r} s after {t[r - 1]!r} s)",
                               "sort the log by time or fix the time column", row=r + 1, channel="t")
    med = float(np.median(dt))
    dev = np.abs(dt - med)
    worst = float(dev.max()) / med
    if worst <= UNIFORM_JITTER:
        return False, med
    if worst >= MAX_JITTER:
        rows = np.flatnonzero(dev >= MAX_JITTER * med) + 1
        raise DataQualityError(path, f"irregular sampling: time steps deviate from the median dt = {med:.6g} s by up to "
                               f"{100 * worst:.0f}% at rows {_rows(rows)}; at most {100 * MAX_JITTER:.0f}% is resampled",
                               "split the log at the gaps or re-record it with a fixed rate", channel="t")
    notes.append(f"{path}: irregular sampling (time steps deviate up to {100 * worst:.2g}% from dt = {med:.6g} s); "
                 "resampled onto a uniform grid by linear interpolation")
    return True, med


def _check_rate(path: str, dt: float, unit: str | None) -> None:
    """DataQualityError when ``1/dt`` is outside [MIN_RATE_HZ, MAX_RATE_HZ]: a wrong time unit
    (seconds labelled ``t [us]`` gives 1 GHz) would otherwise make the analysis work on
    millions of frequency bands."""
    rate = 1.0 / dt if dt > 0 else float("inf")
    if MIN_RATE_HZ <= rate <= MAX_RATE_HZ:
        return
    label = f"t [{unit}]" if unit else "t (no unit: seconds)"
    what = "fast" if rate > MAX_RATE_HZ else "slow"
    raise DataQualityError(path, f"sample rate {rate:.3g} Hz (time step {dt:.3g} s read from {label}) is implausibly "
                           f"{what} for a test-rig log (expected {MIN_RATE_HZ:g} Hz to {MAX_RATE_HZ:g} Hz)",
                           "check the unit of the time column: write t [s], t [ms] or t [us] as the values are",
                           channel="t")


def _plausibility(path: str, name: str, peak: float, unit: str | None, notes: list[str]) -> None:
    q = CHANNEL_QUANTITY.get(name)
    if q is None:
        return
    label = f"[{unit}]" if unit else "without a unit (SI)"
    if q == "pressure" and 0 < peak < 1000.0:
        notes.append(f"{path}: channel {name}: max |p| = {peak:.3g} Pa labelled {label} is implausibly small for "
                     f"a hydraulic pressure; looks like bar or MPa; write the unit as {name} [bar]")
    elif q == "pressure" and peak > 1e9:
        notes.append(f"{path}: channel {name}: max |p| = {peak:.3g} Pa labelled {label} is implausibly large; "
                     f"looks like Pa labelled as a larger unit; write the unit as {name} [Pa]")
    elif q == "length" and peak > 1.0:
        notes.append(f"{path}: channel {name}: max |z| = {peak:.3g} m labelled {label} is implausibly large for a "
                     f"cylinder stroke; looks like mm; write the unit as {name} [mm]")
    elif q == "flow" and peak > 1.0:
        notes.append(f"{path}: channel {name}: max |q| = {peak:.3g} m3/s labelled {label} is implausibly large; "
                     f"looks like l/min; write the unit as {name} [l/min]")


def _still(commands: Sequence[np.ndarray], start: int, n: int) -> bool:
    """Whether every command holds one value over the first or the last half of the ``n``
    samples from ``start`` (the drive stands still; the response lags the command)."""
    h = max(n // 2, 1)
    return any(all(np.ptp(c[a:a + h]) == 0 for c in commands) for a in (start, start + n - h))


def _clipping(path: str, name: str, x: np.ndarray, hi: float, lo: float, notes: list[str],
              n_hi: int, n_lo: int, commands: Sequence[np.ndarray] = ()) -> None:
    """Clipping warnings; ``n_hi``/``n_lo``: how many samples equal ``hi``/``lo``.  A command
    (``z_ref*``) holding its extreme is a hold, and a measured channel at its extreme while every
    command holds one value (``commands``) is a drive standing still: neither is clipping."""
    if x.size < CLIP_RUN:
        return
    if hi == lo:
        notes.append(f"{path}: channel {name} is constant ({hi!r}); sensor disconnected or saturated?")
        return
    if name.startswith("z_ref"):
        return
    for what, v, count in (("maximum", hi, n_hi), ("minimum", lo, n_lo)):
        if count < min(CLIP_RUN, CLIP_FLAT, CLIP_FLAT_PRESSURE):  # cheap test first: usually the extreme is unique
            continue
        starts, lengths = _runs(x == v)
        if commands and lengths.size:  # a standstill: every command constant over half the run or more
            still = np.array([_still(commands, int(s), int(n)) for s, n in zip(starts, lengths)])
            lengths = np.where(still, 0, lengths)
        if lengths.size and lengths.max() >= CLIP_RUN:
            i = int(np.argmax(lengths))
            notes.append(f"{path}: channel {name}: {int(lengths[i])} equal samples at its {what} {v!r} "
                         f"from row {int(starts[i]) + 1}; the sensor looks saturated (clipped)")
            continue
        _flat_top(path, name, x, what, v, count, commands, notes)


def _flat_top(path: str, name: str, x: np.ndarray, what: str, v: float, count: int,
              commands: Sequence[np.ndarray], notes: list[str]) -> None:
    """A sensor saturating on a fast or random signal: many short runs at one extreme value
    (every peak above the sensor's full scale cut at it), :data:`CLIP_PILE` times more samples
    than any of the :data:`CLIP_BELOW` distinct values just inside it hold (a signal that only
    passes its extreme, quantised or not, holds it about as long as the values next to it).  A
    chamber pressure needs only :data:`CLIP_FLAT_PRESSURE` samples, in any number of runs, and
    :data:`CLIP_PILE` times the *mean* count of the values just inside (no plateau at a
    pressure's peak: a transducer cut a little below the highest peaks holds only a few)."""
    pressure = CHANNEL_QUANTITY.get(name) == "pressure"
    if count < (CLIP_FLAT_PRESSURE if pressure else CLIP_FLAT):
        return
    starts, lengths = _runs(x == v)
    if commands and lengths.size:  # a run at a standstill: every command constant about it
        h = CLIP_RUN // 2
        still = np.array([all(np.ptp(c[max(int(s) - h, 0):int(s) + int(n) + h]) == 0 for c in commands)
                          for s, n in zip(starts, lengths)])
        starts, lengths = starts[~still], lengths[~still]
    n = int(lengths.sum())
    if pressure:
        if n < CLIP_FLAT_PRESSURE:
            return
    elif lengths.size < CLIP_RUNS or n < CLIP_FLAT:
        return
    y = x if what == "maximum" else -x
    m = min(y.size, 50 * count + 100)  # the top values, few, without a full sort
    top = y[y >= np.partition(y, y.size - m)[y.size - m]]
    vals, cnt = np.unique(top, return_counts=True)
    inside = cnt[:-1][-CLIP_BELOW:]
    near = (float(inside.mean()) if pressure else float(inside.max())) if inside.size else 1.0
    if inside.size and n < CLIP_PILE * near:
        return
    notes.append(f"{path}: channel {name}: {n} samples in {lengths.size} separate run(s) at its {what} {v!r} "
                 f"(the first from row {int(starts[0]) + 1}), {n / max(near, 1.0):.0f} times as many as "
                 f"{'the values just inside it hold on average' if pressure else 'any value just inside it holds'}: "
                 "a flat top, the sensor looks saturated (clipped)")


def _check(data: pd.DataFrame | Mapping[str, np.ndarray], *, rig: RigDescription | None = None,
           source: Source | None = None, units: Mapping[str, str | None] | None = None,
           headers: Mapping[str, str] | None = None, required: Iterable[str] | None = None,
           prior: Iterable[str] = (), stacklevel: int = 3,
           inspected: Mapping[str, tuple[np.ndarray, Facts]] | None = None) -> SweepLog:
    """Validate ``data`` (a DataFrame, or the loader's columns as arrays: no frame is built
    before the checks) and build the log.  ``inspected``: channel -> (array, its
    :func:`inspect_column` facts) found by the reader; used only for that very array."""
    source = source or Source()
    path = source.path
    units = dict(units or {})
    headers = dict(headers or {})
    notes: list[str] = list(prior)
    n_prior = len(notes)
    if isinstance(data, pd.DataFrame):
        names = [str(c) for c in data.columns]
        cols = {n: _numeric(path, n, data[n].to_numpy(), headers.get(n, n)) for n in names}
    else:
        names = list(data)
        cols = {n: _numeric(path, n, np.asarray(data[n]), headers.get(n, n)) for n in names}
    required = _required(cols, rig) if required is None else list(dict.fromkeys(["t", *required]))
    missing = [c for c in required if c not in cols]
    if missing:
        raise MissingChannelError(path, missing, names)
    n = len(cols["t"])
    if n < MIN_SAMPLES:
        what = "no data rows" if n == 0 else ("only one data row" if n == 1 else f"only {n} samples")
        raise DataQualityError(path, f"{what}; at least {MIN_SAMPLES} samples are needed", "record a longer sweep")
    t = cols["t"]
    resample, dt = _check_time(path, t, notes, _known(inspected, "t", t, "steps"))
    _check_rate(path, dt, units.get("t"))
    # one fused pass per channel: NaN?, max, min and how often each extreme occurs
    stats: dict[str, tuple] = {}
    for name in names:
        if name == "t":
            continue
        x = cols[name]
        st = _known(inspected, name, x, "stats") or channel_stats(x)
        if not st[0]:
            stats[name] = st
            continue
        if name not in required and np.isnan(x).all():
            notes.append(f"{path}: channel {name} is entirely empty; dropped")
            del cols[name]
            continue
        cols[name] = _fill_gaps(path, name, t, x, notes)
    if resample:
        grid = t[0] + dt * np.arange(int(round((t[-1] - t[0]) / dt)) + 1)
        grid = grid[grid <= t[-1] + 0.5 * dt]
        for name in list(cols):
            if name != "t":
                cols[name] = np.interp(grid, t, cols[name])
        cols["t"] = grid
        stats.clear()
    commands = [x for name, x in cols.items() if name.startswith("z_ref")]
    for name, x in cols.items():
        if name != "t":
            st = stats.get(name) or channel_stats(x)
            _, hi, lo, n_hi, n_lo = st
            _plausibility(path, name, max(abs(hi), abs(lo)), units.get(name), notes)
            _clipping(path, name, x, hi, lo, notes, n_hi, n_lo, commands)
    if "t" in cols and names[0] != "t":
        cols = {"t": cols.pop("t"), **cols}
    df = pd.DataFrame(cols, copy=False)
    for m in notes[n_prior:]:
        warnings.warn(m, DataQualityWarning, stacklevel=stacklevel)
    return SweepLog(data=df, rig=rig, source=source, warnings=tuple(notes),
                    units={k: u for k, u in units.items() if u and k in df.columns})


def check_sweep(data_or_log: SweepLog | pd.DataFrame, *, rig: RigDescription | None = None, path: str | None = None,
                units: Mapping[str, str | None] | None = None, required: Iterable[str] | None = None) -> SweepLog:
    """Validate (and where documented, repair) a sweep log.

    Parameters
    ----------
    data_or_log : SweepLog or pandas.DataFrame
        Canonical channel names, SI units.
    rig : RigDescription, optional
        Decides the degrees of freedom (else the channels do); defaults to the log's rig.
    path : str, optional
        Name used in messages (defaults to the log's source path or ``"<memory>"``).
    units : Mapping, optional
        Units the channels were labelled with in the file, for the wrong-unit hints.
    required : iterable of str, optional
        Channels that must be present (default: the set for the log's degrees of freedom).

    Returns
    -------
    SweepLog
        A new log: gaps interpolated, resampled if needed, warnings recorded in ``warnings``.

    Raises
    ------
    SweepFormatError, MissingChannelError, DataQualityError
        See the module docstring for which case raises which.

    Examples
    --------
    >>> import numpy as np, pandas as pd
    >>> t = np.arange(1000) / 1000.0
    >>> df = pd.DataFrame({"t": t, "z": 0.01 * np.sin(2 * np.pi * 3 * t),
    ...                    "p_a": 5e6 + 1e5 * np.sin(6 * t), "p_b": 5e6 - 1e5 * np.sin(6 * t)})
    >>> check_sweep(df).n_samples
    1000
    """
    if isinstance(data_or_log, SweepLog):
        log = data_or_log
        source = log.source if path is None else Source(path=path, sha256=log.source.sha256, format=log.source.format)
        return _check(log.data, rig=rig if rig is not None else log.rig, source=source,
                      units={**log.units, **(units or {})}, required=required, prior=log.warnings)
    if not isinstance(data_or_log, pd.DataFrame):
        raise TypeError(f"check_sweep needs a SweepLog or a pandas.DataFrame, not {type(data_or_log).__name__}")
    return _check(data_or_log, rig=rig, source=Source(path=path or "<memory>"), units=units, required=required)
