"""Kalman filter + Rauch-Tung-Striebel smoother on the channels of a sweep log."""

from __future__ import annotations

import os
import warnings
from collections.abc import Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from types import MappingProxyType
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from rigid.estimate._fast import smooth_fast
from rigid.estimate._kinematic import MODELS, make_model
from rigid.estimate._lazy import LAZY_MIN_SAMPLES, HeavePitch, Lazy, Resmooth
from rigid.estimate._raw import CombinedVariance, CovSequence, RawSmooth
from rigid.estimate._reference import smooth_reference
from rigid.estimate.errors import WhitenessWarning
from rigid.estimate.noise import MAX_SAMPLES, NoiseParameters, _noise_normalised
from rigid.estimate.result import ChannelEstimate, DerivedEstimate, StateEstimate
from rigid.estimate.whiteness import check_whiteness
from rigid.exceptions import DataQualityError, MissingChannelError, ParameterError
from rigid.io.sweeplog import PRESSURES_1DOF, PRESSURES_2DOF, pressure_channels

if TYPE_CHECKING:  # pragma: no cover
    from rigid.io.sweeplog import SweepLog

__all__ = ["estimate_states", "default_channels", "analysis_channels", "smooth_channel"]

FloatArray = npt.NDArray[np.float64]

_UNITS = {"length": "m", "pressure": "Pa", "flow": "m3/s"}
_CH_2DOF = ("z_left", "z_right", *PRESSURES_2DOF, "q_left_a", "q_left_b", "q_right_a", "q_right_b")
_CH_1DOF = ("z", *PRESSURES_1DOF, "q_a", "q_b")


def _quantity(name: str) -> str:
    if name.startswith("z"):
        return "length"
    if name.startswith("p"):
        return "pressure"
    if name.startswith("q"):
        return "flow"
    return ""


def _n_workers(n_channels: int) -> int:
    """Threads for the channels: ``RIGID_ESTIMATE_THREADS`` if set, else the CPU count (<= 8)."""
    env = os.environ.get("RIGID_ESTIMATE_THREADS", "").strip()
    try:
        want = int(env) if env else min(os.cpu_count() or 1, 8)
    except ValueError:
        want = 1
    return max(1, min(want, n_channels))


def default_channels(log: "SweepLog") -> tuple[str, ...]:
    """Displacement, pressure and (when logged) flow channels of ``log``, canonical order: what
    :func:`estimate_states` smooths when not told (for the channels the analysis needs, see
    :func:`analysis_channels`)."""
    names = _CH_2DOF if log.dof == 2 else _CH_1DOF
    return tuple(n for n in names if log.has(n))


def analysis_channels(log: "SweepLog", *, flows: bool | None = None) -> list[str]:
    """The channels identification needs smoothed: the one rule ``analyze``, ``identify`` and
    ``calibrate`` share (docs/design.md section 4.3).

    The displacements (their velocity and acceleration) and, for the continuity fit, the chamber
    pressures (their rates); forces, the pressures of the equation of motion and the flows are
    used raw (through the common low-pass only).

    Parameters
    ----------
    log : SweepLog
    flows : bool, optional
        Whether the continuity fit will run (default: the log has flow channels).  ``identify``
        passes False when the rig file gives no chamber volume.

    Returns
    -------
    list of str
        Canonical names present in ``log``.
    """
    use_flows = log.has_flows if flows is None else flows
    names = ["z_left", "z_right"] if log.dof == 2 else ["z"]
    if use_flows:
        names += list(pressure_channels(log.dof))
    return [n for n in names if log.has(n)]


def smooth_channel(
    y: FloatArray,
    dt_s: float,
    *,
    name: str = "y",
    unit: str = "",
    model: str = "constant_jerk",
    noise: tuple[float, float] | NoiseParameters | None = None,
    fast: bool = True,
    whiteness_tol: float = 0.1,
    lazy: bool = False,
) -> ChannelEstimate:
    """Filter and smooth one uniformly sampled signal.

    Parameters
    ----------
    y : (n,) array
        Samples [unit].
    dt_s : float
        Sample interval [s].
    name, unit : str
        For the result and messages.
    model, noise, fast, whiteness_tol, lazy
        As in :func:`estimate_states`; ``noise`` is ``(r, q)`` or None (estimated); ``lazy``
        True or False (no automatic choice here).

    Returns
    -------
    ChannelEstimate
    """
    if model not in MODELS:
        raise ParameterError("model", model, "'constant_jerk' or 'constant_acceleration'")
    m = MODELS[model]
    y = np.asarray(y, dtype=np.float64)
    if not np.all(np.isfinite(y)):
        bad = int(np.flatnonzero(~np.isfinite(y))[0])
        raise DataQualityError(name, "non-finite sample", "repair or drop it before estimation",
                               row=bad + 1, channel=name)
    if y.size < 20 * m:
        raise DataQualityError(name, f"only {y.size} samples; estimation needs >= {20 * m}",
                               channel=name)
    s = float(np.std(y))
    mu = float(np.mean(y))
    if noise is None:
        if s == 0.0:  # the message of estimate_noise
            raise DataQualityError(name or "<array>", "channel is constant; noise cannot be "
                                   "estimated", channel=name or None)
        yn = (y - mu) / s
        npar = _noise_normalised(yn, s, dt_s, m=m, model=model, method="steady", channel=name,
                                 max_samples=MAX_SAMPLES, stacklevel=2)
        del yn
    else:
        if isinstance(noise, NoiseParameters):
            npar = noise
        else:
            try:
                r, q = (float(v) for v in noise)
            except (TypeError, ValueError):
                raise ParameterError(f"noise[{name!r}]", noise, "a pair (r, q) of positive floats") from None
            if not (np.isfinite(r) and np.isfinite(q) and r > 0 and q > 0):
                raise ParameterError(f"noise[{name!r}]", noise, "a pair (r, q) of positive floats")
            npar = NoiseParameters(channel=name, model=model, r=r, q=q, source="user",
                                   n_samples=int(y.size))
        s = s if s > 0 else 1.0
    r_n = npar.r / s**2
    q_n = npar.q * dt_s ** (2 * m - 1) / s**2
    # lazy: the smoothed states are rebuilt on access, this pass needs only the innovations
    raw, x = _smooth_scaled(y, dt_s, mu, s, m, r_n, q_n, fast, states=not lazy)
    scale: FloatArray = np.asarray(s / dt_s ** np.arange(m), dtype=np.float64)
    innov, S, Ps, Pf, n_tr, n_tail = raw.innov, raw.S, raw.Ps, raw.Pf, raw.n_transient, raw.n_tail
    del raw
    # the innovations and their variances are read by no later stage (their whiteness is taken
    # here): they are rebuilt on demand from the samples (bit for bit the same), and so are the
    # states of a lazy estimate; a short log's states are held
    kept: dict = {"_lazy": Lazy(Resmooth(y, dt_s, mu, s, m, r_n, q_n, fast))}
    if not lazy:
        kept["_x"] = x
    del x
    nu = np.sqrt(S[m:])
    np.divide(innov[m:], nu, out=nu)  # innov / sqrt(S), one full-rate temporary
    wh = check_whiteness(nu, tol=whiteness_tol)
    del nu, innov, S
    return ChannelEstimate(
        name=name, unit=unit, model=model, dt_s=float(dt_s), noise=npar, whiteness=wh,
        path="fast" if fast else "reference", n_transient=n_tr, n_tail=n_tail,
        _scale=scale, _Ps=Ps, _Pf=Pf, **kept,
    )


def _smooth_scaled(y: FloatArray, dt_s: float, mu: float, s: float, m: int, r_n: float, q_n: float,
                   fast: bool, states: bool = True) -> tuple[RawSmooth, FloatArray | None]:
    """Filter and smooth ``(y - mu) / s`` with normalised noise levels ``r_n``, ``q_n``; the raw
    output and its states in SI units (the same computation for a first pass and a rebuild).
    ``states`` False (fast path): no smoothed states (None), the rest bit for bit the same."""
    yn = (y - mu) / s
    cm = make_model(m, r_n, q_n, yn)
    raw = smooth_fast(yn, cm, states=states) if fast else smooth_reference(yn, cm)
    del yn
    if raw.xs.shape[0] != raw.innov.shape[0]:
        return raw, None
    scale: FloatArray = np.asarray(s / dt_s ** np.arange(m), dtype=np.float64)
    x = raw.xs  # private to this call: scaled in place (saves an (n, m) copy)
    x *= scale
    x[:, 0] += mu
    return raw, x


def estimate_states(
    log: "SweepLog",
    *,
    model: str = "constant_jerk",
    noise: Mapping[str, tuple[float, float]] | None = None,
    fast: bool = True,
    channels: Sequence[str] | None = None,
    whiteness_tol: float = 0.1,
    lazy: bool | None = None,
) -> StateEstimate:
    """Smoothed values, derivatives and their uncertainties for every channel of a log.

    Each channel is filtered independently with a Kalman filter on a kinematic chain and
    smoothed with the Rauch-Tung-Striebel smoother; noise levels are learned from the data
    by maximum likelihood unless given.

    Parameters
    ----------
    log : SweepLog
        The log (uniform time base).
    model : {"constant_jerk", "constant_acceleration"}
        ``"constant_jerk"`` (default): 4 states ``[y, y', y'', y''']`` driven by white snap.
        ``"constant_acceleration"``: 3 states driven by white jerk.  Identification needs a
        good second derivative of displacement: with white jerk the acceleration is a random
        walk, its smoothed estimate is only once-integrated noise and comes out ragged, and
        its frequency response falls off earlier (the smoother is a lower-order low-pass);
        with white snap the acceleration is itself integrated twice, so at the same noise it
        is smoother and less attenuated in the excitation band.  3-state remains available
        for channels whose second derivative is not needed.
    noise : mapping, optional
        ``{channel: (r, q)}`` overriding the estimate: measurement variance ``r``
        [unit²] and process intensity ``q`` (PSD of the white driving derivative) [unit²
        s^(1-2m)].  Channels not listed are estimated.
    fast : bool
        ``True``: exact time-varying start, steady-state middle as compiled recursions,
        exact end (fast path).  ``False``: filterpy ``KalmanFilter.batch_filter`` +
        ``rts_smoother`` (reference, about 1000x slower).  Both give the same states to
        ~1e-11 relative (tested to 1e-9).  The noise likelihood uses the steady-state filter
        in both cases.
    channels : sequence of str, optional
        Channels to filter; default :func:`default_channels` (displacements, pressures and
        flows present).
    whiteness_tol : float
        Largest innovation autocorrelation (lags 1..20) accepted as white; beyond it a
        :class:`~rigid.estimate.WhitenessWarning` is issued.
    lazy : bool, optional
        True: the full-rate states are not held but rebuilt from the log's samples on each
        access (as the innovations and their variances always are, and heave and pitch from
        the two displacement estimates) (the same numbers, bit for bit; an array is
        shared between accesses while a caller holds it), so a long log's estimate takes
        little memory beyond the log.  Default: True for logs of at least
        ``LAZY_MIN_SAMPLES`` (2 M) samples.

    Returns
    -------
    StateEstimate
        Per channel a :class:`ChannelEstimate`; for a 2-DoF log with both displacements also
        ``"heave"`` [m] and ``"pitch"`` [rad] as :class:`DerivedEstimate`.

    Notes
    -----
    Heave and pitch (docs/design.md section 2.3, ``z_hL = z - l_h1 theta``, ``z_hR = z + l_h2
    theta``): ``z = (l_h2 z_L + l_h1 z_R) / (l_h1 + l_h2)``, ``theta = (z_R - z_L) /
    (l_h1 + l_h2)``, for every derivative; the two displacement channels are filtered
    independently (independent sensors), so the variances add with squared weights.
    Without a rig description ``l_h1 = l_h2 = 1 m`` is used and a note says so.

    Examples
    --------
    >>> import numpy as np, pandas as pd
    >>> from rigid.io import SweepLog
    >>> t = np.arange(5000) / 1000.0
    >>> rng = np.random.default_rng(0)
    >>> z = 1e-3 * np.sin(2 * np.pi * 2 * t) + 2e-6 * rng.standard_normal(t.size)
    >>> est = estimate_states(SweepLog(data=pd.DataFrame({"t": t, "z": z})))
    >>> v = est["z"].d1   # smoothed velocity [m/s]
    >>> bool(np.max(np.abs(v[500:-500] - 2e-3 * np.pi * 2 * np.cos(2 * np.pi * 2 * t[500:-500]))) < 5e-4)
    True
    """
    if model not in MODELS:
        raise ParameterError("model", model, "'constant_jerk' or 'constant_acceleration'")
    names = tuple(channels) if channels is not None else default_channels(log)
    if not names:
        raise MissingChannelError(log.source.path, ["z_left/z_right or z"], list(log.channels))
    missing = [n for n in names if not log.has(n)]
    if missing:
        raise MissingChannelError(log.source.path, missing, list(log.channels))
    noise = dict(noise or {})
    unknown = sorted(set(noise) - set(names))
    if unknown:
        raise ParameterError("noise", unknown, f"keys among the filtered channels {list(names)}")
    dt = log.dt_s
    notes: list[str] = []
    out: dict[str, ChannelEstimate | DerivedEstimate] = {}
    # columns are read here, in this thread (pandas access is not guaranteed thread-safe)
    columns = {name: log.channel(name) for name in names}

    lazy = log.n_samples >= LAZY_MIN_SAMPLES if lazy is None else bool(lazy)

    def run(name: str) -> ChannelEstimate:
        return smooth_channel(columns[name], dt, name=name, unit=_UNITS.get(_quantity(name), ""),
                              model=model, noise=noise.get(name), fast=fast,
                              whiteness_tol=whiteness_tol, lazy=lazy)

    workers = _n_workers(len(names)) if fast else 1
    if workers > 1:
        # channels are independent; the compiled recursions and large numpy operations
        # release the GIL.  Results (and the first error, in channel order) as serially.
        with ThreadPoolExecutor(max_workers=workers) as ex:
            futures = [ex.submit(run, name) for name in names]
            results = [f.result() for f in futures]
    else:
        results = [run(name) for name in names]
    for name, est in zip(names, results):
        if not est.whiteness.white:
            msg = est.whiteness.plain_words(name)
            warnings.warn(msg, WhitenessWarning, stacklevel=2)
            notes.append(msg)
        if not est.noise.success:
            notes.append(f"{name}: noise estimation: {est.noise.message}")
        out[name] = est
    l1 = l2 = None
    if log.dof == 2 and "z_left" in out and "z_right" in out:
        rig = log.rig
        l1 = getattr(rig, "l_h_left_m", None) if rig is not None else None
        l2 = getattr(rig, "l_h_right_m", None) if rig is not None else None
        if l1 is None or l2 is None:
            l1 = l2 = 1.0
            notes.append("no rig geometry (l_h_left_m, l_h_right_m): heave and pitch use "
                         "l_h1 = l_h2 = 1 m; heave is then the mean of left and right and "
                         "pitch is scaled by 1/(2 m)")
        # heave and pitch: one fused pass over the two displacement estimates, made on access
        # (no later stage reads them; holding them would add 8 full-rate columns)
        out.update(_heave_pitch(out["z_left"], out["z_right"], float(l1), float(l2), lazy=True))
    return StateEstimate(t=log.t, estimates=MappingProxyType(out), model=model, fast=fast,
                         l_h_left_m=l1, l_h_right_m=l2, notes=tuple(notes))


def _variance_parts(e: ChannelEstimate | DerivedEstimate) -> tuple[CovSequence, FloatArray]:
    """Compact smoothed covariances and squared state scales of a channel (for a derived one,
    its variances wrapped as a covariance sequence with unit scales)."""
    if isinstance(e, ChannelEstimate):
        return e._Ps, e._scale**2
    m = e.n_states
    v = np.column_stack([e.std(i) ** 2 for i in range(m)])
    n = v.shape[0]
    head = np.zeros((n, m, m))
    head[:, np.arange(m), np.arange(m)] = v
    return CovSequence(head=head, steady=head[-1], tail=np.zeros((0, m, m)), n=n), np.ones(m)


def _heave_pitch(zl: ChannelEstimate | DerivedEstimate, zr: ChannelEstimate | DerivedEstimate,
                 l1: float, l2: float, *, lazy: bool = False) -> dict[str, DerivedEstimate]:
    L = l1 + l2
    wl_h, wr_h = l2 / L, l1 / L
    # states in one fused pass (or that pass on demand, when lazy); variances wl² v_L + wr² v_R
    # and (v_L + v_R) / L² kept compact (evaluated per derivative on demand, like
    # ChannelEstimate.std)
    run = HeavePitch(zl, zr, wl_h, wr_h, L)
    if lazy:
        both = Lazy(run)
        xs: list[dict] = [{"_lazy": both, "_index": 0}, {"_lazy": both, "_index": 1}]
    else:
        xh, xp = run()
        xs = [{"_x": xh}, {"_x": xp}]
    (Pl, s2l), (Pr, s2r) = _variance_parts(zl), _variance_parts(zr)
    vh = CombinedVariance(Pl, s2l, Pr, s2r, wl_h**2, wr_h**2, 1.0)
    vp = CombinedVariance(Pl, s2l, Pr, s2r, 1.0, 1.0, L**2)
    heave = DerivedEstimate(
        name="heave", unit="m", definition="(l_h2 z_left + l_h1 z_right) / (l_h1 + l_h2)",
        weights=MappingProxyType({"z_left": wl_h, "z_right": wr_h}), _var=vh, **xs[0])
    pitch = DerivedEstimate(
        name="pitch", unit="rad", definition="(z_right - z_left) / (l_h1 + l_h2)",
        weights=MappingProxyType({"z_left": -1.0 / L, "z_right": 1.0 / L}), _var=vp, **xs[1])
    return {"heave": heave, "pitch": pitch}
