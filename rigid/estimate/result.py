"""Result objects of :func:`rigid.estimate.estimate_states`."""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt
import pandas as pd
from scipy.stats import norm

from rigid.estimate._lazy import Lazy
from rigid.estimate._raw import CombinedVariance, CovSequence
from rigid.estimate.noise import NoiseParameters
from rigid.estimate.whiteness import Whiteness
from rigid.exceptions import MissingChannelError, ParameterError

__all__ = ["ChannelEstimate", "DerivedEstimate", "StateEstimate"]

FloatArray = npt.NDArray[np.float64]


def _unit(base: str, order: int) -> str:
    return base if order == 0 else (f"{base}/s" if order == 1 else f"{base}/s^{order}")


class _Accessors:
    """Accessors shared by measured and derived channels (needs ``_xs``, ``_m``, ``_std``,
    ``unit``)."""

    __slots__ = ()

    def _xs(self) -> FloatArray:  # pragma: no cover - every subclass has its own
        raise NotImplementedError

    def _m(self) -> int:  # pragma: no cover - every subclass has its own
        raise NotImplementedError

    def _check_order(self, order: int) -> int:
        m = self._m()
        if not isinstance(order, (int, np.integer)) or not 0 <= order < m:
            raise ParameterError("order", order, f"an integer 0..{m - 1} (derivative order)")
        return int(order)

    @property
    def n_states(self) -> int:
        """Number of states (derivative orders 0..n_states-1)."""
        return self._m()

    @property
    def value(self) -> FloatArray:
        """Smoothed value [unit], shape (n,)."""
        return self._xs()[:, 0]

    @property
    def d1(self) -> FloatArray:
        """Smoothed first time derivative [unit/s]."""
        return self._xs()[:, 1]

    @property
    def d2(self) -> FloatArray:
        """Smoothed second time derivative [unit/s²]."""
        return self._xs()[:, 2]

    def derivative(self, order: int) -> FloatArray:
        """Smoothed derivative of ``order`` (0 = value) [unit/s^order]."""
        return self._xs()[:, self._check_order(order)]

    def std(self, order: int = 0) -> FloatArray:
        """Standard deviation of the smoothed derivative of ``order`` [unit/s^order]."""
        return self._std(self._check_order(order))  # type: ignore[attr-defined]

    def conf_int(self, order: int = 0, alpha: float = 0.05) -> FloatArray:
        """Pointwise Gaussian confidence band ``(n, 2)`` of the derivative of ``order``."""
        z = norm.ppf(1.0 - alpha / 2.0)
        x, s = self.derivative(order), self.std(order)
        return np.column_stack([x - z * s, x + z * s])

    def unit_of(self, order: int = 0) -> str:
        """SI unit of the derivative of ``order``, e.g. ``"m/s^2"``."""
        return _unit(self.unit, self._check_order(order))  # type: ignore[attr-defined]


@dataclass(frozen=True, slots=True, kw_only=True)
class ChannelEstimate(_Accessors):
    """Kalman/RTS estimate of one measured channel.

    Attributes
    ----------
    name : str
        Channel, e.g. ``"z_left"``.
    unit : str
        SI unit of the value (``"m"``, ``"Pa"``, ``"m3/s"``).
    model : str
        Kinematic model.
    dt_s : float
        Sample interval [s].
    noise : NoiseParameters
        Noise levels used (estimated or given).
    whiteness : Whiteness
        Whiteness of the standardised innovations.
    path : str
        ``"fast"`` or ``"reference"`` (filterpy).
    n_transient : int
        Samples run with exact time-varying gains at the start (fast path).
    n_tail : int
        Samples at the end with exact time-varying smoothed covariance (fast path).

    Notes
    -----
    The innovations and their variances are never held (their whiteness is measured in the
    first pass), and for a long log (``estimate_states(lazy=...)``) neither are the full-rate
    states: each access recomputes them from the channel's samples with the same recursions
    (the same numbers, bit for bit), and an array is shared between accesses as long as a
    caller holds it.  Hold ``est.states`` (or ``value``) while reading several
    derivatives of a long log's channel.
    """

    name: str
    unit: str
    model: str
    dt_s: float
    noise: NoiseParameters
    whiteness: Whiteness
    path: str
    n_transient: int
    n_tail: int
    _scale: FloatArray = field(repr=False)
    _Ps: CovSequence = field(repr=False)
    _Pf: CovSequence = field(repr=False)
    #: the full-rate arrays, or None when they are rebuilt on demand by ``_lazy``
    _x: FloatArray | None = field(default=None, repr=False)
    _innov: FloatArray | None = field(default=None, repr=False)
    _S: FloatArray | None = field(default=None, repr=False)
    _lazy: Lazy | None = field(default=None, repr=False, compare=False)

    def _xs(self) -> FloatArray:
        return self._x if self._x is not None else self._lazy.get(0)  # type: ignore[union-attr]

    def _m(self) -> int:
        return int(self._scale.size)

    def _innovations(self) -> tuple[FloatArray, FloatArray]:
        if self._innov is not None:
            return self._innov, self._S  # type: ignore[return-value]
        return self._lazy.get(1), self._lazy.get(2)  # type: ignore[union-attr]

    def _std(self, order: int) -> FloatArray:
        return np.sqrt(np.clip(self._Ps.element(order, order), 0.0, None)) * self._scale[order]

    @property
    def lazy(self) -> bool:
        """Whether the full-rate arrays are rebuilt on demand instead of held (long logs)."""
        return self._x is None

    @property
    def states(self) -> FloatArray:
        """All smoothed states ``(n, n_states)``: value and derivatives in SI."""
        return self._xs()

    def cov(self, k: int) -> FloatArray:
        """Smoothed state covariance at sample ``k``, ``(n_states, n_states)``, SI."""
        return self._Ps[k] * np.outer(self._scale, self._scale)

    def filtered_cov(self, k: int) -> FloatArray:
        """Filtered (causal) state covariance at sample ``k``, SI."""
        return self._Pf[k] * np.outer(self._scale, self._scale)

    def filtered_std(self, order: int = 0) -> FloatArray:
        """Standard deviation of the filtered (causal) derivative of ``order``."""
        order = self._check_order(order)
        return np.sqrt(np.clip(self._Pf.element(order, order), 0.0, None)) * self._scale[order]

    @property
    def innovations(self) -> FloatArray:
        """Innovations ``y_k - y_hat_{k|k-1}`` [unit]."""
        return self._innovations()[0] * self._scale[0]

    @property
    def innovation_std(self) -> FloatArray:
        """Predicted standard deviation of each innovation [unit]."""
        return np.sqrt(self._innovations()[1]) * self._scale[0]

    @property
    def standardized_innovations(self) -> FloatArray:
        """Innovations divided by their predicted standard deviation (N(0, 1) if the model fits)."""
        innov, S = self._innovations()
        return innov / np.sqrt(S)

    def summary(self) -> str:
        """Noise levels, whiteness and typical uncertainties, one paragraph."""
        mid = self._Ps.n // 2
        stds = ", ".join(f"{self._std(i)[mid]:.3g} {self.unit_of(i)}" for i in range(self.n_states))
        lines = [
            f"{self.name} [{self.unit}] ({self.model}, {self.path} path, "
            f"{self.n_transient} exact start samples)",
            f"  noise: {self.noise.summary()}",
            f"  innovations: {self.whiteness.summary()}",
            f"  steady std of value and derivatives: {stds}",
        ]
        if not self.whiteness.white:
            lines.append("  note: innovations are far from white; the model does not fit this "
                         "channel well and the stds may be optimistic.")
        return "\n".join(lines)


@dataclass(frozen=True, slots=True, kw_only=True)
class DerivedEstimate(_Accessors):
    """A linear combination of measured channels (heave, pitch), with propagated variance.

    Attributes
    ----------
    name : str
        ``"heave"`` [m] or ``"pitch"`` [rad].
    unit : str
        SI unit of the value.
    definition : str
        The formula, e.g. ``"(l_h2 z_left + l_h1 z_right) / (l_h1 + l_h2)"``.
    weights : Mapping[str, float]
        Channel -> coefficient.
    """

    name: str
    unit: str
    definition: str
    weights: Mapping[str, float]
    #: (n, m) variances, or a compact CombinedVariance evaluated per derivative on demand
    _var: FloatArray | CombinedVariance = field(repr=False)
    #: the (n, m) states, or None when ``_lazy.get(_index)`` rebuilds them on demand
    _x: FloatArray | None = field(default=None, repr=False)
    _lazy: Lazy | None = field(default=None, repr=False, compare=False)
    _index: int = field(default=0, repr=False)

    def _xs(self) -> FloatArray:
        return self._x if self._x is not None else self._lazy.get(self._index)  # type: ignore[union-attr]

    def _m(self) -> int:
        return int(self._var.shape[1])

    def _std(self, order: int) -> FloatArray:
        return np.sqrt(np.clip(self._var[:, order], 0.0, None))

    @property
    def states(self) -> FloatArray:
        """Value and derivatives ``(n, n_states)``."""
        return self._xs()

    def summary(self) -> str:
        mid = self._var.shape[0] // 2
        stds = ", ".join(f"{self._std(i)[mid]:.3g} {self.unit_of(i)}" for i in range(self.n_states))
        return f"{self.name} [{self.unit}] = {self.definition}\n  std mid-log: {stds}"


@dataclass(frozen=True, slots=True, kw_only=True)
class StateEstimate:
    """Smoothed states of a sweep log, per channel, with covariances.

    Index it by channel: ``est["z_left"].d1`` is the smoothed left piston velocity [m/s],
    ``est["z_left"].std(2)`` the standard deviation of its acceleration [m/s²];
    ``est["heave"]``, ``est["pitch"]`` for a 2-DoF log.

    Attributes
    ----------
    t : (n,) array
        Time [s].
    estimates : Mapping[str, ChannelEstimate | DerivedEstimate]
        Per channel, measured ones first.
    model : str
        Kinematic model.
    fast : bool
        Whether the fast path was used.
    l_h_left_m, l_h_right_m : float or None
        Lever arms used for heave/pitch (2-DoF).
    notes : tuple of str
        Diagnostics (rig missing, non-white innovations, noise at a bound...).
    """

    t: FloatArray = field(repr=False)
    estimates: Mapping[str, ChannelEstimate | DerivedEstimate]
    model: str
    fast: bool
    l_h_left_m: float | None = None
    l_h_right_m: float | None = None
    notes: tuple[str, ...] = ()

    def __getitem__(self, name: str) -> ChannelEstimate | DerivedEstimate:
        try:
            return self.estimates[name]
        except KeyError:
            raise MissingChannelError("state estimate", [name], list(self.estimates),
                                      fix="pass it in channels= to estimate_states") from None

    def measured(self, name: str) -> ChannelEstimate:
        """The estimate of the measured channel ``name`` (with its noise model and whiteness)."""
        e = self[name]
        if not isinstance(e, ChannelEstimate):
            raise MissingChannelError("state estimate", [name], list(self.channels),
                                      fix=f"{name} is derived from measured channels; name a measured one")
        return e

    def __contains__(self, name: object) -> bool:
        return name in self.estimates

    def __iter__(self) -> Iterator[str]:
        return iter(self.estimates)

    def __len__(self) -> int:
        return len(self.estimates)

    @property
    def channels(self) -> tuple[str, ...]:
        """Measured channels that were filtered."""
        return tuple(k for k, v in self.estimates.items() if isinstance(v, ChannelEstimate))

    def noise_table(self) -> pd.DataFrame:
        """One row per measured channel: sigma, r, q, their log standard errors, whiteness."""
        rows = []
        for k in self.channels:
            e = self.estimates[k]
            if not isinstance(e, ChannelEstimate):  # pragma: no cover - channels() filters
                continue
            rows.append({"channel": k, "unit": e.unit, "sigma": e.noise.sigma, "r": e.noise.r,
                         "q": e.noise.q, "log_r_std": e.noise.log_r_std,
                         "log_q_std": e.noise.log_q_std, "source": e.noise.source,
                         "max_abs_acf": e.whiteness.max_abs_acf,
                         "ljung_box_p": e.whiteness.p_value, "white": e.whiteness.white})
        return pd.DataFrame(rows).set_index("channel")

    def to_frame(self, *, std: bool = False) -> pd.DataFrame:
        """Columns ``<name>``, ``<name>_d1``, ``<name>_d2`` (and ``_std``, ``_d1_std``, ...)."""
        cols: dict[str, FloatArray] = {"t": self.t}
        for k, e in self.estimates.items():
            for i in range(min(3, e.n_states)):
                suffix = "" if i == 0 else f"_d{i}"
                cols[k + suffix] = e.derivative(i)
                if std:
                    cols[k + suffix + "_std"] = e.std(i)
        return pd.DataFrame(cols)

    def summary(self) -> str:
        """Text report: model, per-channel noise and whiteness, notes."""
        parts = [f"StateEstimate: {len(self.t)} samples, model {self.model}, "
                 f"{'fast' if self.fast else 'reference (filterpy)'} path"]
        parts += [self.estimates[k].summary() for k in self.estimates]
        if self.notes:
            parts.append("Notes:")
            parts += [f"  [{i + 1}] {n}" for i, n in enumerate(self.notes)]
        return "\n".join(parts)
