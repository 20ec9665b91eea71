"""Time offsets of channel groups against the displacements (acquisition skew).

A plant often logs its pressures (or flows, or a load cell) on a second acquisition card whose
clock or buffer runs a few milliseconds behind the displacement card, and every transducer
has a bandwidth: a first-order transducer of corner ``f_c`` lags by ``1 / (2 pi f_c)`` at low
frequency (1 ms at 150 Hz).  In the 1-7 Hz band the two are one and the same phase lag, and
the equation of motion reads it as damping (``F(t - d) ~ F(t) - d dF/dt``: a damping error of
``-d k``, 10 kN s/m at 3 ms on the plant) and Coulomb friction of the wrong sign.

**Estimate.**  Each group's offset ``d`` is a coefficient of a linear regression on the
common-low-passed, decimated log: the group's signal (per cylinder the piston force
``A (p_b - p_a)``, or the load cell; per chamber its entrance flow) is regressed on the
displacements' smoothed kinematics (value, velocity, acceleration of every cylinder), a
Coulomb regressor ``tanh(v / v_s)`` per cylinder and a constant (for a flow: the side's
velocity, the chamber pressures and their rates, the pressure rate times the displacement,
a constant), plus its own time derivative, whose coefficient is ``-d``
(``y(t) = y_true(t - d)``, so ``y_true = y + d dy/dt``).  What the delay adds, ``d m dF/dt``
through the jerk, is in no other column, so ``d`` is determined however the nuisance columns
are correlated (Frisch-Waugh: the derivative's residual after the other columns).  The shift
is then applied (a fractional delay by FFT phase) and the regression repeated, so that the
linearisation is exact at convergence.  The standard error is the Newey-West (Bartlett,
a few lags of the decimated rate) one of that coefficient, combined with the shift of the
estimate when the band is doubled and, for the force, when more friction shapes (several
``v_s``, a Stribeck hump) are added (model misfit moves it with the band and the friction law).

**Apply.**  An offset beyond 3 standard errors and beyond :data:`MIN_OFFSET_SAMPLES` of a sample
is corrected: the group's channels are shifted onto the displacements' time base
(:func:`align`).  An offset consistent with zero is reported and not applied.  A
transducer's first-order lag is, in the band, the same phase as a delay and is corrected with
it; its amplitude droop (at most ``1 - 1 / sqrt(1 + (2 pi f d)^2)`` if all of ``d`` were a lag)
is reported as ``lag_gain_error`` at the top of the band.

The command is not aligned: its lag against the displacements is the position loop's own.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from functools import partial
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from rigid.estimate._linalg import RCOND, one_blas_thread

if TYPE_CHECKING:  # pragma: no cover
    from rigid.estimate.result import StateEstimate
    from rigid.io import SweepLog

__all__ = ["GroupOffset", "AcquisitionOffsets", "estimate_offsets", "align", "lag_bound", "shift_signal",
           "restore_lag_gain", "SIGNIFICANCE_Z",
           "MIN_OFFSET_SAMPLES"]

FloatArray = npt.NDArray[np.float64]

#: an offset is corrected when it is beyond this many standard errors of zero ...
SIGNIFICANCE_Z = 3.0
#: ... and beyond this fraction of a sample interval (a smaller shift moves nothing reported)
MIN_OFFSET_SAMPLES = 0.05
#: Coulomb regressor velocity scales of the nuisance model [m/s] (a seal's friction law is unknown:
#: the shapes of several scales and a Stribeck hump, exp(-(v / v_st)^2) sign(v), span it)
_V_S = (0.5e-3, 2e-3, 8e-3)
_V_ST = (5e-3, 2e-2)
#: Newey-West lags at the decimated rate (about 4 samples a cutoff period)
_HAC_LAGS = 8
#: regression passes: estimate, shift, estimate the rest
_PASSES = 3


@dataclass(frozen=True, slots=True, kw_only=True)
class GroupOffset:
    """The time offset of one channel group against the displacements.

    ``offset_s`` > 0: the group's samples are late (they show what happened ``offset_s``
    earlier).  ``applied``: the channels were shifted by it (beyond :data:`SIGNIFICANCE_Z`
    standard errors and :data:`MIN_OFFSET_SAMPLES` of a sample); else it is consistent with
    zero and left alone.  ``lag_gain_error``: the amplitude droop at the top of the band were
    all of the offset a first-order transducer lag (1 - |H|).
    """

    group: str
    channels: tuple[str, ...]
    offset_s: float
    std_s: float
    applied: bool
    band_hz: tuple[float, float]
    lag_gain_error: float = 0.0

    @property
    def z(self) -> float:
        return self.offset_s / self.std_s if self.std_s > 0 else math.inf

    def to_json(self) -> dict[str, Any]:
        return {"group": self.group, "channels": list(self.channels), "offset_s": self.offset_s,
                "std_s": self.std_s, "applied": self.applied, "band_hz": list(self.band_hz),
                "lag_gain_error": self.lag_gain_error}

    def line(self) -> str:
        what = "corrected" if self.applied else "consistent with zero, not applied"
        return (f"{self.group} {1e3 * self.offset_s:+.2f} +- {1e3 * self.std_s:.2f} ms against the displacements "
                f"({what})")


@dataclass(frozen=True, slots=True, kw_only=True)
class AcquisitionOffsets:
    """The offsets of one log's channel groups (pressure or force, flow)."""

    log: str
    groups: tuple[GroupOffset, ...] = ()
    notes: tuple[str, ...] = field(default_factory=tuple)

    @property
    def any_applied(self) -> bool:
        return any(g.applied for g in self.groups)

    def to_json(self) -> dict[str, Any]:
        return {"log": self.log, "reference": "displacement", "groups": [g.to_json() for g in self.groups]}


# ------------------------------------------------------------------------------------------ shift
def _spectral(x: npt.ArrayLike, rate_hz: float, pad_s: float, response: Callable[[FloatArray], Any]) -> FloatArray:
    """``x`` through the frequency response ``response(f)`` (FFT), the ends padded by odd reflection
    (value and slope continuous) so that no step is wrapped into the log."""
    # numpy's FFT, not scipy.fft's: scipy's pocketfft keeps a plan for every length it has
    # transformed (about 16 bytes per sample of a log's length, for the rest of the process)
    from numpy.fft import irfft, rfft, rfftfreq
    from scipy.fft import next_fast_len

    y = np.asarray(x, dtype=np.float64)
    pad = min(y.size - 1, int(math.ceil(pad_s * rate_hz)) + 64)
    z = np.pad(y, pad, mode="reflect", reflect_type="odd")
    n = next_fast_len(z.size, real=True)
    spec = rfft(z, n) * response(np.asarray(rfftfreq(n, 1.0 / rate_hz), dtype=np.float64))
    return np.asarray(irfft(spec, n)[pad:pad + y.size], dtype=np.float64)


def shift_signal(x: npt.ArrayLike, shift_s: float, rate_hz: float) -> FloatArray:
    """``x`` advanced by ``shift_s`` (``y(t) = x(t + shift_s)``): a fractional delay by FFT phase.

    The samples within the shift of either end are the padding's, as no sample was logged there.
    """
    y = np.asarray(x, dtype=np.float64)
    if shift_s == 0.0 or y.size < 4:
        return y.copy()
    return _spectral(y, rate_hz, abs(shift_s), lambda f: np.exp(2j * np.pi * f * shift_s))


def restore_lag_gain(x: npt.ArrayLike, lag_s: float, rate_hz: float, up_to_hz: float) -> FloatArray:
    """``x`` with the amplitude droop of a first-order transducer of time constant ``lag_s`` put
    back (zero phase: gain ``sqrt(1 + (2 pi f lag_s)^2)``, held at its ``up_to_hz`` value above)."""
    y = np.asarray(x, dtype=np.float64)
    if lag_s == 0.0 or y.size < 4:
        return y.copy()
    w = 2 * np.pi * lag_s
    return _spectral(y, rate_hz, 0.0, lambda f: np.sqrt(1.0 + (w * np.minimum(f, up_to_hz)) ** 2))


def lag_bound(log: SweepLog, offsets: AcquisitionOffsets) -> SweepLog:
    """``log`` (already :func:`align`-ed) with each applied group read as if all of its offset were
    a first-order transducer lag: the gain droop that lag would leave restored up to the
    regression band's edge.  What moves between this and the pure delay bounds the lag's effect."""
    return _each_applied(log, offsets, lambda x, g: restore_lag_gain(x, abs(g.offset_s), log.rate_hz, g.band_hz[1]))


def align(log: SweepLog, offsets: AcquisitionOffsets, *, scale: float = 1.0, extra_std: float = 0.0) -> SweepLog:
    """``log`` with every applied group's channels shifted onto the displacements' time base:
    advanced by ``scale * offset_s + extra_std * std_s`` (the defaults: by the offset; ``scale=0,
    extra_std=1`` moves an aligned log by one standard error, a sensitivity to the offset's error)."""
    return _each_applied(log, offsets,
                         lambda x, g: shift_signal(x, scale * g.offset_s + extra_std * g.std_s, log.rate_hz))


def _each_applied(log: SweepLog, offsets: AcquisitionOffsets,
                  change: Callable[[FloatArray, GroupOffset], FloatArray]) -> SweepLog:
    """``log`` with ``change(channel, group)`` applied to every channel of each applied group."""
    from dataclasses import replace

    todo = [g for g in offsets.groups if g.applied]
    if not todo:
        return log
    data = log.data.copy()
    for g in todo:
        for c in g.channels:
            data[c] = change(log.channel(c), g)
    return replace(log, data=data)


# ------------------------------------------------------------------------------------------ estimate
def _band(x: FloatArray, rate_hz: float) -> tuple[float, float]:
    """Band where the displacement's PSD is within 20 dB of its peak (the excitation)."""
    from scipy.signal import welch

    nper = int(min(x.size, max(256, 8 * rate_hz)))
    f, p = welch(x, rate_hz, nperseg=nper)
    f, p = f[1:], p[1:]
    keep = p >= p.max() * 0.01
    return float(f[keep].min()), float(f[keep].max())


class _Filter:
    """Zero-phase 4th-order Butterworth low-pass to ``cutoff_hz``, ends trimmed, decimated to ~4x the cutoff."""

    def __init__(self, rate_hz: float, cutoff_hz: float) -> None:
        from scipy.signal import butter

        self.sos = butter(4, min(cutoff_hz / (0.5 * rate_hz), 0.95), output="sos")
        self.q = max(1, int(rate_hz // (4.0 * cutoff_hz)))
        self.trim = int(0.5 * rate_hz)
        self.rate_d = rate_hz / self.q
        self.key = (float(rate_hz), float(cutoff_hz))

    def __call__(self, x: FloatArray) -> FloatArray:
        from scipy.signal import sosfiltfilt

        trim = min(self.trim, x.size // 10)
        # a copy of the kept samples, not a view that keeps the whole full-rate output alive
        return np.array(sosfiltfilt(self.sos, x)[trim:x.size - trim:self.q], dtype=np.float64)


class _Projector:
    """Residuals after least squares on the columns of ``X`` (pivoted QR, dependent columns dropped)."""

    def __init__(self, X: FloatArray) -> None:
        from scipy.linalg import qr

        scale = np.maximum(np.sqrt(np.mean(X**2, axis=0)), 1e-300)
        with one_blas_thread():
            q, r, _ = qr(X / scale, mode="economic", pivoting=True)
        d = np.abs(np.diag(r))
        self.q = q[:, : int(np.sum(d > RCOND * d[0]))] if d.size and d[0] > 0 else q[:, :0]

    def __call__(self, v: FloatArray) -> FloatArray:
        with one_blas_thread():
            return np.asarray(v - self.q @ (self.q.T @ v), dtype=np.float64)


def _coefficient(y: FloatArray, P: _Projector, dy: FloatArray) -> tuple[float, float]:
    """Coefficient of ``dy`` in ``y ~ X b + g dy`` (``P`` projects out ``X``) and its Newey-West
    standard error."""
    ry, rd = P(y), P(dy)
    sdd = float(rd @ rd)
    if not sdd > 0:
        return 0.0, math.inf
    g = float(rd @ ry) / sdd
    e = ry - g * rd
    u = rd * e
    s = float(u @ u)
    for lag in range(1, min(_HAC_LAGS, u.size - 1) + 1):
        s += 2.0 * (1.0 - lag / (_HAC_LAGS + 1)) * float(u[lag:] @ u[:-lag])
    return g, math.sqrt(max(s, 0.0)) / sdd


def _friction_shape(v: FloatArray, v_s: float, v_st: float | None) -> FloatArray:
    """tanh(v / v_s), times a Stribeck hump exp(-(v / v_st)^2) when ``v_st`` is given."""
    out = np.tanh(v / v_s)
    if v_st is not None:
        out *= np.exp(-(v / v_st) ** 2)
    return np.asarray(out, dtype=np.float64)


def _times_rate(z: FloatArray, p: FloatArray, rate_hz: float) -> FloatArray:
    """z dp/dt."""
    return np.asarray(z * _derivative(p, rate_hz), dtype=np.float64)


def _derivative(x: FloatArray, rate_hz: float) -> FloatArray:
    return np.asarray(np.gradient(x, 1.0 / rate_hz), dtype=np.float64)


class _Col:
    """A nuisance column, low-passed and decimated once per filter (:class:`_Filter`): given
    already filtered, or built by ``make`` when first asked (full rate, let go at once), so that
    a long log never holds its nuisance columns at the full rate."""

    __slots__ = ("make", "done")

    def __init__(self, make: Callable[[], FloatArray] | None = None,
                 done: dict[tuple[float, float], FloatArray] | None = None) -> None:
        self.make, self.done = make, dict(done or {})

    def by(self, filt: _Filter) -> FloatArray:
        if filt.key not in self.done:
            assert self.make is not None, "a column given filtered only is asked for another filter"
            self.done[filt.key] = filt(self.make())
        return self.done[filt.key]


def _kinematics(log: SweepLog, states: StateEstimate, filters: Sequence[_Filter]
                ) -> tuple[list[_Col], list[FloatArray], list[FloatArray]]:
    """Per cylinder: [z, v, a] of the smoothed displacement filtered by each of ``filters``, and
    its displacement and velocity at the full rate (one cylinder's states held at a time)."""
    names = ["z_left", "z_right"] if log.dof == 2 else ["z"]
    cols: list[_Col] = []
    zs: list[FloatArray] = []
    vel: list[FloatArray] = []
    for n in names:
        x = states[n].states  # type: ignore[union-attr]
        cols += [_Col(done={f.key: f(np.asarray(x[:, i], dtype=np.float64)) for f in filters}) for i in range(3)]
        zs.append(np.array(x[:, 0], dtype=np.float64))
        vel.append(np.array(x[:, 1], dtype=np.float64))
        del x
    return cols, zs, vel


def _group_offset(targets: Sequence[FloatArray], nuisance: Sequence[Sequence[_Col]], filt: _Filter,
                  rate_hz: float) -> tuple[float, float]:
    """The common offset of ``targets`` (each with its own nuisance columns), iterated to its fixed point."""
    total = 0.0
    std = math.inf
    Ps = [_Projector(np.column_stack([c.by(filt) for c in cols] + [np.ones(cols[0].by(filt).size)]))
          for cols in nuisance]
    for _ in range(_PASSES):
        num = 0.0
        den = 0.0
        for y, P in zip(targets, Ps):
            ys = shift_signal(y, total, rate_hz) if total else y
            g, s = _coefficient(filt(ys), P, filt(_derivative(ys, rate_hz)))
            if math.isfinite(s) and s > 0:
                num += -g / s**2
                den += 1.0 / s**2
        if den == 0:
            return 0.0, math.inf
        step = num / den
        std = 1.0 / math.sqrt(den)
        total += step
        if abs(step) < 0.01 * std:
            break
    return total, std


def _pressure_targets(log: SweepLog) -> tuple[str, list[tuple[str, ...]], list[FloatArray]] | None:
    """The force group: its name, the channels of each target and each target's signal."""
    if log.dof == 1 and log.has("force"):
        return "force", [("force",)], [np.asarray(log.channel("force"))]
    sides = [("left", "p_left_a", "p_left_b"), ("right", "p_right_a", "p_right_b")] if log.dof == 2 else \
        [("left", "p_a", "p_b")]
    if not all(log.has(a) and log.has(b) for _, a, b in sides):
        return None
    return "pressure", [(a, b) for _, a, b in sides], [_piston_force(log, side, a, b) for side, a, b in sides]


def _piston_force(log: SweepLog, side: str, a: str, b: str) -> FloatArray:
    """The chambers' force per unit of chamber A's area, ``p_b A_b / A_a - p_a``: ``p_b - p_a`` for a
    symmetric cylinder; a single-rod one (areas per chamber in the rig file) weighs its chambers
    by their areas, or the pressure difference is not the force the displacements answer."""
    cyl = None if log.rig is None else log.rig.cylinder_left if side == "left" else log.rig.cylinder_right
    ratio = 1.0
    if cyl is not None and cyl.piston_area_a_m2 and cyl.piston_area_b_m2:
        ratio = cyl.piston_area_b_m2 / cyl.piston_area_a_m2
    pb = log.channel(b)
    return (ratio * pb if ratio != 1.0 else pb) - log.channel(a)


def _flow_targets(log: SweepLog, zs: list[FloatArray], vel: list[FloatArray]
                  ) -> tuple[list[str], list[FloatArray], list[list[_Col]]] | None:
    if not log.has_flows:
        return None
    rate = log.rate_hz
    sides = ("left", "right") if log.dof == 2 else ("",)
    names: list[str] = []
    ys: list[FloatArray] = []
    nuis: list[list[_Col]] = []
    for i, s in enumerate(sides):
        pre = f"_{s}" if s else ""
        pa, pb = log.channel(f"p{pre}_a"), log.channel(f"p{pre}_b")
        z, v = zs[i], vel[i]
        cpa, cpb, cv = _Col(partial(np.asarray, pa)), _Col(partial(np.asarray, pb)), _Col(partial(np.asarray, v))
        for ch, p in (("a", pa), ("b", pb)):
            names.append(f"q{pre}_{ch}")
            ys.append(np.asarray(log.channel(f"q{pre}_{ch}")))
            nuis.append([cv, _Col(partial(_derivative, p, rate)), _Col(partial(_times_rate, z, p, rate)), cpa, cpb])
    return names, ys, nuis


#: a log longer than this many windows of :data:`WINDOW_S` is estimated on that many windows
#: spread over it (an acquisition offset is one for the whole log; a few minutes determine it
#: to a small fraction of a sample, and every window costs full-rate filters and shifts)
N_WINDOWS = 6
WINDOW_S = 20.0


@dataclass(frozen=True)
class _Held:
    """One channel's smoothed states over a window (what :func:`_estimate_offsets` reads)."""

    states: FloatArray

    @property
    def value(self) -> FloatArray:
        return self.states[:, 0]


class _HeldStates:
    """A window's displacement states (``states[name].states`` / ``.value``), copied out of the
    log's once (a long log's states are rebuilt on demand: one rebuild per cylinder)."""

    def __init__(self, states: dict[str, FloatArray]) -> None:
        self._held = states

    def __getitem__(self, name: str) -> _Held:
        return _Held(self._held[name])


def estimate_offsets(log: SweepLog, states: StateEstimate) -> AcquisitionOffsets:
    """The time offsets of ``log``'s pressure (or load-cell) and flow groups against its
    displacements, from the smoothed displacement states ``states``; see the module docstring.

    A group the log lacks is left out; a log too short to low-pass gives no group.  A log
    longer than :data:`N_WINDOWS` windows of :data:`WINDOW_S` is estimated on that many windows
    spread evenly over it, each group's offset their inverse-variance mean, its standard error
    the larger of the combined one and the windows' scatter (standard error of their mean).
    """
    from dataclasses import replace

    rate = log.rate_hz
    w = int(WINDOW_S * rate)
    if log.n_samples <= N_WINDOWS * w:
        return _estimate_offsets(log, states)
    names = [n for n in (("z_left", "z_right") if log.dof == 2 else ("z",)) if log.has(n)]
    starts = np.linspace(0, log.n_samples - w, N_WINDOWS).astype(int)
    held: list[dict[str, FloatArray]] = [{} for _ in starts]
    for n in names:  # one cylinder's (rebuilt) states at a time
        x = states[n].states  # type: ignore[union-attr]
        for k, a in enumerate(starts):
            held[k][n] = np.array(x[a:a + w], dtype=np.float64)
        del x
    found = [_estimate_offsets(replace(log, data=log.data.iloc[a:a + w].reset_index(drop=True)),
                               _HeldStates(h))  # type: ignore[arg-type]
             for a, h in zip(starts, held)]
    groups: list[GroupOffset] = []
    for g0 in found[0].groups:
        same = [g for f in found for g in f.groups if g.group == g0.group and math.isfinite(g.std_s) and g.std_s > 0]
        if not same:
            groups.append(replace(g0, applied=False))
            continue
        wts = np.array([1.0 / g.std_s**2 for g in same])
        ds = np.array([g.offset_s for g in same])
        d = float(np.sum(wts * ds) / np.sum(wts))
        sd = float(1.0 / math.sqrt(float(np.sum(wts))))
        if len(same) > 1:
            sd = max(sd, float(np.std(ds, ddof=1)) / math.sqrt(len(same)))
        band = (min(g.band_hz[0] for g in same), max(g.band_hz[1] for g in same))
        groups.append(_judged(g0.group, g0.channels, d, sd, rate, band, band[1]))
    return AcquisitionOffsets(log=log.name, groups=tuple(groups))


def _estimate_offsets(log: SweepLog, states: StateEstimate) -> AcquisitionOffsets:
    """:func:`estimate_offsets` of one stretch of log."""
    rate = log.rate_hz
    zname = "z_left" if log.dof == 2 else "z"
    if not log.has(zname):
        return AcquisitionOffsets(log=log.name)
    f_lo, f_hi = _band(np.asarray(states[zname].value, dtype=np.float64), rate)  # type: ignore[union-attr]
    fc = min(max(3.0 * f_hi, 5.0), 0.4 * rate)
    if log.n_samples < 20 * rate / fc:
        return AcquisitionOffsets(log=log.name)
    kin, zs, vel = _kinematics(log, states, [_Filter(rate, fc), _Filter(rate, min(2.0 * fc, 0.4 * rate))])
    groups: list[GroupOffset] = []
    tanh = [_Col(partial(_friction_shape, v, _V_S[1], None)) for v in vel]
    shapes = [_Col(partial(_friction_shape, v, vs, None)) for v in vel for vs in _V_S[::2]] + \
        [_Col(partial(_friction_shape, v, _V_S[0], vst)) for v in vel for vst in _V_ST]
    found = _pressure_targets(log)
    p_shift = 0.0
    if found is not None:
        group, chans, ys = found
        d, s = _offset_with_band(ys, [kin + tanh] * len(ys), rate, fc)
        # a friction law the one tanh does not describe moves the estimate: solved again with more
        # friction shapes (scales, a Stribeck hump), the whole shift added to the error
        d_f, _ = _group_offset(ys, [kin + tanh + shapes] * len(ys), _Filter(rate, fc), rate)
        s = math.hypot(s, d_f - d)
        g = _judged(group, tuple(c for cs in chans for c in cs), d, s, rate, (f_lo, f_hi), fc)
        groups.append(g)
        if g.applied and group == "pressure":
            p_shift = g.offset_s
    flows = _flow_targets(_shifted_pressures(log, p_shift), zs, vel)
    if flows is not None:
        names, ys, nuis = flows
        d, s = _offset_with_band(ys, nuis, rate, fc)
        groups.append(_judged("flow", tuple(names), d, s, rate, (f_lo, f_hi), fc))
    return AcquisitionOffsets(log=log.name, groups=tuple(groups))


def _shifted_pressures(log: SweepLog, shift_s: float) -> SweepLog:
    if shift_s == 0.0:
        return log
    chans = [c for c in ("p_left_a", "p_left_b", "p_right_a", "p_right_b", "p_a", "p_b") if log.has(c)]
    return align(log, AcquisitionOffsets(log=log.name, groups=(GroupOffset(
        group="pressure", channels=tuple(chans), offset_s=shift_s, std_s=0.0, applied=True, band_hz=(0.0, 0.0)),)))


def _offset_with_band(ys: Sequence[FloatArray], nuis: Sequence[Sequence[_Col]], rate: float, fc: float
                      ) -> tuple[float, float]:
    """The offset on the band to ``fc`` and its std, widened by its shift on twice the band."""
    d, s = _group_offset(ys, nuis, _Filter(rate, fc), rate)
    fc2 = min(2.0 * fc, 0.4 * rate)
    if fc2 > 1.2 * fc and math.isfinite(s):
        d2, _ = _group_offset(ys, nuis, _Filter(rate, fc2), rate)
        s = math.hypot(s, d2 - d)
    return d, s


def _judged(group: str, channels: tuple[str, ...], d: float, s: float, rate: float, band: tuple[float, float],
            fc: float) -> GroupOffset:
    applied = bool(math.isfinite(s) and abs(d) > SIGNIFICANCE_Z * s and abs(d) * rate > MIN_OFFSET_SAMPLES)
    droop = 1.0 - 1.0 / math.sqrt(1.0 + (2 * math.pi * band[1] * d) ** 2) if applied else 0.0
    return GroupOffset(group=group, channels=channels, offset_s=float(d), std_s=float(s), applied=applied,
                       band_hz=(band[0], fc), lag_gain_error=float(droop))
