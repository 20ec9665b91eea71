"""Equation-of-motion least squares: mass, inertia, stiffness, damping, Coulomb friction.

2-DoF (docs/design.md section 2.3), q = (z, theta), per log i:

    m z''  + k_zz z + k_zt th + c_zz z' + c_zt th' + F_cL sL + F_cR sR + F0_i = F_L + F_R
    J th'' + k_zt z + k_tt th + c_zt z' + c_tt th' - l1 F_cL sL + l2 F_cR sR + M0_i = -l1 F_L + l2 F_R

with s = tanh(v_piston / v_s) and F = A (P_B - P_A).  The constant offsets F0_i, M0_i carry
weight minus spring preload (unknown on real rigs).  Viscous friction and spring-pack damping
are both forces proportional to velocity: the equation sees only their sum, the damping
matrix C.  Both sides of the equations pass through the same low-pass (see
:func:`rigid.identify._regress.lowpass_decimate`).

1-DoF: m z'' + k z + c z' + F_c s + F0_i = A (P_B - P_A) (or the logged ``force``).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field, replace

import numpy as np
import numpy.typing as npt

from rigid.exceptions import IdentifiabilityWarning, IdentificationError
from rigid.identify._prep import V_S_GRID_M_S, Geometry, LogData
from rigid.identify._regress import N_BLOCKS, LSFit, fit_wls
from rigid.identify._stacked import Fallback, Stacked
from rigid.parameters import known_columns

__all__ = ["MechanicsFit", "fit_mechanics", "EXCITATION_THRESHOLD", "AT_SPEED_M_S", "AT_SPEED_NOTE",
           "split_uncertain"]

FloatArray = npt.NDArray[np.float64]

#: a direction (heave or pitch) counts as excited when its motion is at least this fraction of
#: the other's (pitch measured as l_ref * theta, in metres at the cylinders)
EXCITATION_THRESHOLD = 0.10

#: when the fit's viscous and Coulomb terms are this correlated, the split is re-solved on the
#: instants where every cylinder moves faster than :data:`AT_SPEED_M_S`
SPLIT_CORRELATION = 0.9
#: ... and only when a correlated damping column's standard error is above this share of it
SPLIT_DAMPING_REL = 0.1
#: ... or whatever that error, when they are this correlated: the split then rests on a few
#: per cent of the information, and a damping error that looks small is conditional on a
#: friction law the low-speed instants do not follow (a clean pitch sweep: r = -0.99, the pitch
#: mode 0.66 % off at z = 3.7 from the whole log; a 240-s heave sweep, r = -0.92, and a fixed
#: sine, r = -0.98, are kept whole: their at-speed solution is no better)
SPLIT_CORRELATION_ANYWAY = 0.985
#: "at speed": 4x the largest profiled Coulomb velocity scale; there the friction of a seal is
#: its sliding value (tanh saturated, Stribeck rise gone) and c v + F_c sign(v) is exact [m/s]
AT_SPEED_M_S = 0.032
#: the at-speed rows must be at least this share of the log and span a factor of speeds
AT_SPEED_MIN_SHARE = 0.05
AT_SPEED_MIN_SPAN = 2.0
#: the note that says the fit was taken from the instants at speed starts with this
AT_SPEED_NOTE = "viscous damping and Coulomb friction were strongly correlated over the whole log"
#: the note that says the whole-log fit was kept after the comparison with the at-speed one
WHOLE_LOG_NOTE = "the whole-log fit is kept"
#: the whole-log solution is refuted by the instants at speed when its distance to their own
#: solution (chi-square in the at-speed covariance) is beyond this upper quantile
SPLIT_REFUTED_P = 1e-3

#: a cylinder is at rest where its speed stays below this for at least :data:`REST_MIN_S` [m/s]:
#: there its friction is static, any force up to the breakaway one, not F_c tanh(v / v_s)
REST_SPEED_M_S = 1e-3
#: ... the shortest rest counted [s] (a sine's reversal passes below 1 mm/s in less time down to
#: 1 Hz at a 0.5-mm stroke)
REST_MIN_S = 0.1
#: the note that says the errors carry the friction at rest starts with this
REST_NOTE = "the drive is at rest"

#: a Coulomb friction is told from viscous damping by its saturation: tanh(v / v_s) reaches its
#: sliding value (96 %) at 2 v_s, so a log must move faster than twice the largest profiled
#: velocity scale (:data:`rigid.identify._prep.V_S_GRID_M_S`) somewhere for the split to rest
#: on the data rather than on the assumed friction shape [m/s]; see :func:`_below_sliding`
SLIDING_SPEED_M_S = 2.0 * max(V_S_GRID_M_S)
#: ... "somewhere": this percentile of every cylinder's speed (a few noise spikes are not motion)
SLIDING_PERCENTILE = 99.0
#: the reason a damping and a Coulomb friction below the sliding speed are not reported starts with this
BELOW_SLIDING_NOTE = "viscous damping and Coulomb friction not told apart"

#: report parameter name -> regression column (2-DoF, 1-DoF), from the registry; these names
#: (and the older 1-DoF ones, rigid.parameters.ALIASES) are the ones accepted under [known]
COLUMN_OF = {2: known_columns(2), 1: known_columns(1)}


@dataclass(frozen=True, slots=True, kw_only=True)
class MechanicsFit:
    """Result of the equation-of-motion regression.

    Attributes
    ----------
    dof : int
    fit : LSFit
        Values and Newey-West covariance of the free columns.
    known : dict
        Columns held at given values (from the rig's ``[known]``).
    undetermined : dict
        Column -> reason, for directions the logs do not excite.
    excitation : dict
        Per log: ``{"pitch_over_heave": ..., "heave_over_pitch": ...}``.
    excited_by : dict
        ``{"heave": [log names], "pitch": [log names]}``.
    smoothing_m_s : float
        Coulomb velocity scale v_s used [m/s] (the profile's best grid value, or the given one).
    notes : tuple of str
    smoothing_profile : tuple of (v_s, weighted RSS)
        The v_s profile (empty when v_s was given).
    rest_var : array or None
        Per column of ``fit``: the variance the static friction of the log's rests adds (see
        :meth:`with_rest`); None when the log does not rest.
    """

    dof: int
    fit: LSFit
    known: dict
    undetermined: dict
    excitation: dict
    excited_by: dict
    smoothing_m_s: float
    notes: tuple[str, ...] = field(default_factory=tuple)
    smoothing_profile: tuple[tuple[float, float], ...] = ()
    rest_var: FloatArray | None = field(default=None, repr=False)

    def with_rest(self) -> MechanicsFit:
        """The fit with :attr:`rest_var` added to its covariance (once: the result has none).

        Kept apart until then because the split of viscous damping and Coulomb friction is
        chosen by the fit's correlations, which that diagonal term would hide."""
        if self.rest_var is None:
            return self
        return replace(self, fit=replace(self.fit, cov=self.fit.cov + np.diag(self.rest_var)), rest_var=None)

    @property
    def at_speed(self) -> bool:
        """Solved on the instants at speed (viscous damping and Coulomb friction were strongly
        correlated over the whole log, and the instants at speed refuted the whole-log fit or
        determined the friction better: its note says so)."""
        return any(n.startswith(AT_SPEED_NOTE) and WHOLE_LOG_NOTE not in n for n in self.notes)

    @property
    def split_compared(self) -> bool:
        """The whole-log and the at-speed fits were both computed and one kept by evidence
        (:func:`_choose_split`); ``at_speed`` says which."""
        return any(n.startswith(AT_SPEED_NOTE) for n in self.notes)

    def value(self, col: str) -> tuple[float | None, float | None]:
        """(value, std) of a column; (value, 0.0) if known; (None, None) if undetermined."""
        if col in self.known:
            return float(self.known[col]), 0.0
        if col in self.undetermined:
            return None, None
        if col in self.fit.names:
            return self.fit.get(col)
        return None, None

    def matrices(self) -> tuple[FloatArray, FloatArray, FloatArray]:
        """M, K, C with undetermined entries set to NaN."""
        def g(c: str) -> float:
            v = self.value(c)[0]
            return float("nan") if v is None else v
        if self.dof == 1:
            return np.array([[g("m")]]), np.array([[g("k")]]), np.array([[g("c")]])
        M = np.diag([g("m"), g("J")])
        K = np.array([[g("kzz"), g("kzt")], [g("kzt"), g("ktt")]])
        C = np.array([[g("czz"), g("czt")], [g("czt"), g("ctt")]])
        return M, K, C


def _lag(data: list[LogData]) -> int:
    lags = [int(math.ceil(d.rate_hz / max(d.f_exc_hz[0], 0.2))) for d in data]
    return int(np.clip(max(lags), 5, 400))


def _excitation(data: list[LogData], geo: Geometry) -> tuple[dict[str, dict[str, float]], dict[str, list[str]]]:
    """Per log, pitch motion over heave motion (and back); which logs excite which direction."""
    excitation: dict[str, dict[str, float]] = {}
    excited_by: dict[str, list[str]] = {"heave": [], "pitch": []}
    if geo.dof != 2:
        excited_by["heave"] = [d.name for d in data]
        return excitation, excited_by
    for d in data:
        rz = float(np.sqrt(np.mean(d.cols["z"] ** 2)))
        rt = float(np.sqrt(np.mean((geo.l_ref_m * d.cols["th"]) ** 2)))
        po = rt / rz if rz > 0 else float("inf")
        ho = rz / rt if rt > 0 else float("inf")
        excitation[d.name] = {"pitch_over_heave": po, "heave_over_pitch": ho}
        if po >= EXCITATION_THRESHOLD:
            excited_by["pitch"].append(d.name)
        if ho >= EXCITATION_THRESHOLD:
            excited_by["heave"].append(d.name)
    return excitation, excited_by


def _undetermined(excitation: dict[str, dict[str, float]], excited_by: dict[str, list[str]], dof: int
                  ) -> dict[str, str]:
    """Column -> reason for the columns of a direction no log excites."""
    undetermined: dict[str, str] = {}
    if dof != 2:
        return undetermined
    if not excited_by["pitch"]:
        worst = max(v["pitch_over_heave"] for v in excitation.values())
        reason = (f"not excited: pitch motion is {100 * worst:.2g} % of heave in these logs (heave sweep); "
                  "run a pitch sweep (cylinders in anti-phase) and analyse both logs together")
        for c in ("J", "ktt", "ctt"):
            undetermined[c] = reason
    if not excited_by["heave"]:
        worst = max(v["heave_over_pitch"] for v in excitation.values())
        reason = (f"not excited: heave motion is {100 * worst:.2g} % of pitch in these logs (pitch sweep); "
                  "run a heave sweep and analyse both logs together")
        for c in ("m", "kzz", "czz"):
            undetermined[c] = reason
    return undetermined


def _single_frequency(data: list[LogData], dof: int) -> dict[str, str]:
    """Column -> reason for mass/inertia and stiffness when every log holds one and the same
    excitation frequency: there k z and m z'' are the same signal up to a factor -w^2, so only
    k - m w^2 is determined (damping, friction and the offsets still are)."""
    if not data or not all(d.steps_hz for d in data):
        return {}
    freqs = sorted(f for d in data for f in d.steps_hz)
    if freqs[-1] > 1.05 * freqs[0]:
        return {}
    reason = (f"one excitation frequency only ({freqs[0]:.3g} Hz): at a single frequency stiffness and mass act as "
              "one term (k - m w^2) and cannot be separated; run a sweep, or a second frequency, and analyse "
              "the logs together")
    cols = ("m", "kzz", "J", "ktt") if dof == 2 else ("m", "k")
    return {c: reason for c in cols}


@dataclass(frozen=True, slots=True, kw_only=True)
class _System:
    """The stacked equations of motion of all logs, one Coulomb regressor shape at a time."""

    data: list[LogData]
    geo: Geometry
    names: list[str]
    known_cols: dict[str, float]

    def equations(self, i: int, k: int) -> tuple[tuple[dict[str, FloatArray], FloatArray], ...]:
        """The terms (column -> regressor) and target of each equation of log i, v_s index k."""
        c = self.data[i].cols
        n = c["z"].size
        if self.geo.dof == 1:
            return (({"m": c["a"], "k": c["z"], "c": c["v"], "Fc": c[f"s{k}"], f"F0_{i}": np.ones(n)}, c["F"]),)
        l1, l2 = self.geo.arm_left_m, self.geo.arm_right_m
        sL, sR = c[f"sL{k}"], c[f"sR{k}"]
        heave = {"m": c["a"], "kzz": c["z"], "kzt": c["th"], "czz": c["v"], "czt": c["om"],
                 "FcL": sL, "FcR": sR, f"F0_{i}": np.ones(n)}
        pitch = {"J": c["al"], "kzt": c["z"], "ktt": c["th"], "czt": c["v"], "ctt": c["om"],
                 "FcL": -l1 * sL, "FcR": l2 * sR, f"M0_{i}": np.ones(n)}
        return (heave, c["FL"] + c["FR"]), (pitch, -l1 * c["FL"] + l2 * c["FR"])

    def terms(self, i: int, k: int) -> tuple[tuple[dict[str, list[tuple[str, float]]], list[tuple[str, float]]], ...]:
        """:meth:`equations` as linear combinations of log i's signals (``"1"``: a constant):
        column -> [(signal, coefficient)], and the target's."""
        if self.geo.dof == 1:
            return (({"m": [("a", 1.0)], "k": [("z", 1.0)], "c": [("v", 1.0)], "Fc": [(f"s{k}", 1.0)],
                      f"F0_{i}": [("1", 1.0)]}, [("F", 1.0)]),)
        l1, l2 = self.geo.arm_left_m, self.geo.arm_right_m
        heave = {"m": [("a", 1.0)], "kzz": [("z", 1.0)], "kzt": [("th", 1.0)], "czz": [("v", 1.0)],
                 "czt": [("om", 1.0)], "FcL": [(f"sL{k}", 1.0)], "FcR": [(f"sR{k}", 1.0)], f"F0_{i}": [("1", 1.0)]}
        pitch = {"J": [("al", 1.0)], "kzt": [("z", 1.0)], "ktt": [("th", 1.0)], "czt": [("v", 1.0)],
                 "ctt": [("om", 1.0)], "FcL": [(f"sL{k}", -l1)], "FcR": [(f"sR{k}", l2)], f"M0_{i}": [("1", 1.0)]}
        return (heave, [("FL", 1.0), ("FR", 1.0)]), (pitch, [("FL", -l1), ("FR", l2)])

    def build(self, k: int) -> tuple[FloatArray, FloatArray, np.ndarray, np.ndarray, np.ndarray]:
        """X, y, equation group, log index and time index of every row (v_s index k)."""
        X_rows, y_rows, groups, logs_of, tidx = [], [], [], [], []
        for i, d in enumerate(self.data):
            n = d.cols["z"].size
            for j, (terms, target) in enumerate(self.equations(i, k)):
                X = np.zeros((n, len(self.names)))
                y = target.copy()
                for col, x in terms.items():
                    if col in self.known_cols:
                        y = y - self.known_cols[col] * x
                    elif col in self.names:
                        X[:, self.names.index(col)] = x
                X_rows.append(X)
                y_rows.append(y)
                groups.append(np.full(n, 2 * i + j))
                logs_of.append(np.full(n, i))
                tidx.append(np.arange(n))
        return (np.vstack(X_rows), np.concatenate(y_rows), np.concatenate(groups), np.concatenate(logs_of),
                np.concatenate(tidx))


def _equation_weights(X: FloatArray, y: FloatArray, g: np.ndarray, names: list[str]) -> FloatArray:
    """Row weights 1 / (residual RMS of the row's equation) from an unweighted first fit."""
    first = fit_wls(X, y, names, lag=0, groups=g)
    e = y - X @ first.values
    w = np.ones_like(y)
    for gid in np.unique(g):
        m_ = g == gid
        s = float(np.sqrt(np.mean(e[m_] ** 2)))
        w[m_] = 1.0 / s if s > 0 else 1.0
    return w


def _profile_vs(system: _System, X0: FloatArray, k0: int, y: FloatArray, w: FloatArray, grid: tuple
                ) -> tuple[list[tuple[float, float]], list[FloatArray]]:
    """Weighted residual sum of squares (and solution) for each Coulomb velocity scale."""
    profile: list[tuple[float, float]] = []
    sols: list[FloatArray] = []
    for k in range(len(grid)):
        Xk = X0 if k == k0 else system.build(k)[0]
        Xw = Xk * w[:, None]
        sc = np.sqrt(np.sum(Xw**2, axis=0))
        sc[sc == 0] = 1.0
        b = np.linalg.lstsq(Xw / sc, y * w, rcond=None)[0] / sc
        sols.append(b)
        profile.append((float(grid[k]), float(np.sum((w * (y - Xk @ b)) ** 2))))
    return profile, sols


def _grid_cov(fit: LSFit, sols: list[FloatArray], kbest: int) -> LSFit:
    """Widen the covariance by the v_s grid's resolution.

    The grid resolves v_s to half a step (a factor sqrt 2): add, as a correlated error, half of
    each neighbour's parameter shift (the estimate's sensitivity to the shape of the Coulomb
    regressor, which is not known on a real rig).
    """
    extra = np.zeros_like(fit.cov)
    nb = [k for k in (kbest - 1, kbest + 1) if 0 <= k < len(sols)]
    for k in nb:
        d = 0.5 * (sols[k] - sols[kbest])
        extra += np.outer(d, d) / len(nb)
    return replace(fit, cov=fit.cov + extra)


def _friction_law_cov(fit: LSFit, system: _System, X: FloatArray, y: FloatArray, w: FloatArray, kbest: int
                      ) -> LSFit:
    """Widen the covariance by the estimate's sensitivity to the friction law.

    A real seal's friction is not tanh(v / v_s) times a constant: it changes with speed at low
    speed (Stribeck).  The equations are solved once more with a second Coulomb regressor whose
    velocity scale lies at the far end of the profiled grid (two tanh shapes together describe
    friction that varies with speed); the shift of every parameter (friction: the sum of both shapes, the friction
    at speed) is added as a correlated error.  With the right law the shift is at noise level.
    """
    kx = _friction_law_index(kbest, len(system.data[0].v_grid))
    fric = [i for i, n in enumerate(fit.names) if n in ("Fc", "FcL", "FcR")]
    if not fric or kx is None:
        return fit
    Xx = system.build(kx)[0][:, fric]
    Xa = np.hstack([X, Xx]) * w[:, None]
    sc = np.sqrt(np.sum(Xa**2, axis=0))
    sc[sc == 0] = 1.0
    b = np.linalg.lstsq(Xa / sc, y * w, rcond=None)[0] / sc
    p = len(fit.names)
    return _widened(fit, b[:p] - fit.values, b[p:], fric)


def _friction_law_index(kbest: int, n_grid: int) -> int | None:
    """The grid index of the second Coulomb regressor of :func:`_friction_law_cov` (None: none)."""
    kx = kbest + 4 if kbest + 4 < n_grid else kbest - 4
    if not 0 <= kx < n_grid or kx == kbest:
        kx = 0 if kbest != 0 else n_grid - 1
    return None if kx == kbest else kx


def _widened(fit: LSFit, shift: FloatArray, extra: FloatArray, fric: list[int]) -> LSFit:
    """``fit`` widened by the shift of its parameters to the two-shape solution (``extra``: the
    second shape's coefficients; friction at speed is the sum of both shapes)."""
    d = shift.copy()
    d[fric] += extra
    return replace(fit, cov=fit.cov + np.outer(d, d))


def _log_speeds(system: _System) -> list[FloatArray]:
    """Per log: the slowest cylinder's |velocity| around each instant (see :func:`_speeds`)."""
    from scipy.ndimage import minimum_filter1d

    out = []
    for d in system.data:
        c = d.cols
        if system.geo.dof == 1:
            sp = np.abs(c["v"])
        else:
            l1, l2 = system.geo.arm_left_m, system.geo.arm_right_m
            sp = np.minimum(np.abs(c["v"] - l1 * c["om"]), np.abs(c["v"] + l2 * c["om"]))
        guard = int(np.ceil(d.rate_hz / d.cutoff_hz))
        out.append(minimum_filter1d(sp, size=2 * guard + 1, mode="nearest"))
    return out


def _speeds(system: _System) -> FloatArray:
    """Per row of :meth:`_System.build`: the slowest cylinder's |velocity| at that instant and
    the instants around it within the common low-pass's response (one period of its cutoff on
    each side: the filter smears the stick and reversal forces that far) [m/s]."""
    n_eq = len(system.terms(0, 0))
    return np.concatenate([sp for sp in _log_speeds(system) for _ in range(n_eq)])


def split_uncertain(fit: LSFit) -> bool:
    """Whether a damping column and a Coulomb column of the fit are strongly correlated *and*
    that damping is uncertain (its standard error above :data:`SPLIT_DAMPING_REL` of it), or
    correlated beyond :data:`SPLIT_CORRELATION_ANYWAY` whatever its error.

    A long sweep's damping and friction can look correlated beyond 0.9 (the block jackknife's
    few blocks) while the damping is known to 1 %: solving it again at speed then only threw
    information away (a 240-s sweep's mass 12032 +- 14 kg against 12002 +- 3.1 from 60 s)."""
    r = fit.corr()
    damp = [i for i, n in enumerate(fit.names) if n in ("c", "czz", "ctt")]
    fric = [i for i, n in enumerate(fit.names) if n in ("Fc", "FcL", "FcR")]
    loose = [i for i in damp if fit.std[i] > SPLIT_DAMPING_REL * abs(fit.values[i])]
    return (any(abs(r[i, j]) >= SPLIT_CORRELATION for i in loose for j in fric)
            or any(abs(r[i, j]) >= SPLIT_CORRELATION_ANYWAY for i in damp for j in fric))


def _at_speed(fit: LSFit, system: _System, X: FloatArray, y: FloatArray, w: FloatArray, lg_: np.ndarray,
              ti: np.ndarray, lag: int, *, force: bool | None = None) -> tuple[LSFit, str | None]:
    """Re-solve the equations on the instants at speed when the viscous/Coulomb split is uncertain.

    Most of a pulse or step log is spent at low speed (holds, reversals), where a real seal's
    friction is not ``F_c tanh(v / v_s)``: it rises towards standstill (Stribeck) and sticks.
    The fit then trades viscous damping for Coulomb friction (both fit the low-speed force) and
    the two come out strongly correlated, the damping off by tens of percent.  At speed (every
    cylinder faster than :data:`AT_SPEED_M_S`) friction is its sliding value and the equation
    is exact; if those instants are numerous enough and span a range of speeds, the whole fit is
    taken from them (same weights and covariance).  ``force``: whatever the correlation.
    Returns the fit and a note (None: unchanged).
    """
    if not (force or split_uncertain(fit)):
        return fit, None
    sp = _speeds(system)
    keep = sp >= AT_SPEED_M_S
    if keep.mean() < AT_SPEED_MIN_SHARE or np.percentile(sp[keep], 90) < AT_SPEED_MIN_SPAN * AT_SPEED_M_S:
        return fit, None
    if np.any(np.linalg.svd(X[keep] * w[keep, None], compute_uv=False)[-1:] <= 0):
        return fit, None
    fast = fit_wls(X[keep], y[keep], fit.names, weights=w[keep], lag=lag, groups=lg_[keep], time_index=ti[keep],
                   blocks=N_BLOCKS)
    if not np.all(np.isfinite(fast.values)):
        return fit, None
    return fast, _at_speed_note(keep.mean())


def _at_speed_note(share: float) -> str:
    return (f"{AT_SPEED_NOTE}; the equations are solved on the {100 * share:.0f} % of instants with every cylinder "
            f"faster than {AT_SPEED_M_S * 1e3:.0f} mm/s, where friction is its sliding value")


def _choose_split(whole: LSFit, fast: LSFit, why: str) -> tuple[LSFit, str, bool]:
    """Keep the whole-log or the at-speed fit by evidence; returns (fit, note, at speed).

    Both solve the same equations; the at-speed one on the instants where the friction law is
    exact, the whole-log one also on the reversals and holds, which separate viscous from
    Coulomb friction when the friction law holds there too (a clean drive) and pull the two
    apart when it does not (Stribeck rise, sticking).  The evidence: the whole-log solution's
    distance to the at-speed one, a chi-square in the at-speed covariance over the physical
    columns (how much worse the whole-log parameters fit the instants at speed than their own
    solution, in its errors).  Beyond its :data:`SPLIT_REFUTED_P` quantile the instants at speed
    refute the whole-log fit: the at-speed fit is kept (the whole log's difference is the
    friction law's bias at low speed, not an uncertainty of it).  Otherwise the two agree and
    the one that determines damping and Coulomb friction more precisely is kept, the other's
    difference added to the covariance as a correlated error.
    """
    from scipy.stats import chi2

    phys = [i for i, n in enumerate(whole.names) if not n.startswith(("F0_", "M0_"))]
    d = fast.values - whole.values
    dp = d[phys]
    stat = float(dp @ np.linalg.pinv(fast.cov[np.ix_(phys, phys)]) @ dp)
    limit = float(chi2.isf(SPLIT_REFUTED_P, len(phys)))
    if stat > limit:
        return fast, f"{why} (the whole-log fit is refuted there: chi-square {stat:.3g} > {limit:.3g})", True
    fric = [i for i, n in enumerate(whole.names) if n in ("c", "czz", "ctt", "Fc", "FcL", "FcR")]
    vw, vf = np.diag(whole.cov)[fric], np.diag(fast.cov)[fric]
    ok = (vw > 0) & (vf > 0)
    keep_whole = bool(np.sum(np.log(vw[ok] / vf[ok])) <= 0) if np.any(ok) else True
    kept = whole if keep_whole else fast
    kept = replace(kept, cov=kept.cov + np.outer(d, d))
    if keep_whole:
        return kept, (f"{AT_SPEED_NOTE}; the fit on the instants at speed agrees with it (chi-square {stat:.3g} "
                      f"<= {limit:.3g}) and determines the friction less precisely: {WHOLE_LOG_NOTE} (the reversals "
                      "separate viscous from Coulomb friction), their difference added to the errors"), False
    return kept, f"{why} (it agrees with the whole-log fit, their difference added to the errors)", True


def _below_sliding(fit: LSFit, system: _System) -> dict[str, str]:
    """Column -> reason for the damping and Coulomb columns when the split is uncertain
    (:func:`split_uncertain`) and no cylinder moves faster than :data:`SLIDING_SPEED_M_S`.

    Below it a friction force of a velocity scale within or above the profiled grid has not
    reached its sliding value: ``c v`` and ``F_c tanh(v / v_s)`` are then nearly the same slope,
    and their split rests on the curvature of the assumed tanh (and on how the common low-pass
    smooths it), not on the log.  A press's damper with a 10 mm/s yield velocity driven by
    0.5-mm steps at up to 4.7 mm/s (99th percentile) gave damping 61773 +- 1.7e4 N s/m against
    1500 and its yield force 82 +- 130 N against 800 (r = -1.00; their sum at low speed,
    c + F_c / v_s, was right); with the true v_s given the damping's error is 2.9e5.  Only the
    not-profiled case (a v_s given by the caller is the caller's friction law) is judged.
    """
    if not split_uncertain(fit):
        return {}
    speeds = [_cylinder_speeds(system, d) for d in system.data]
    fastest = max(float(np.percentile(np.concatenate([sp[s] for sp in speeds]), SLIDING_PERCENTILE))
                  for s in range(len(speeds[0])))
    if fastest >= SLIDING_SPEED_M_S:
        return {}
    r = fit.corr()
    damp = [i for i, n in enumerate(fit.names) if n in ("c", "czz", "ctt")]
    fric = [i for i, n in enumerate(fit.names) if n in ("Fc", "FcL", "FcR")]
    worst = max((float(r[i, j]) for i in damp for j in fric), key=abs, default=0.0)
    reason = (f"{BELOW_SLIDING_NOTE}: the drive moves at {fastest * 1e3:.2g} mm/s at most "
              f"({SLIDING_PERCENTILE:g}th percentile), below the {SLIDING_SPEED_M_S * 1e3:.0f} mm/s where a friction "
              f"force of the velocity scales profiled (up to {max(V_S_GRID_M_S) * 1e3:g} mm/s) reaches its sliding "
              f"value, so the two act as one slope (r = {worst:+.2f}); a faster move (a larger stroke or a higher "
              "frequency) separates them")
    return {n: reason for n in ("c", "czz", "czt", "ctt", "Fc", "FcL", "FcR") if n in fit.names}


def _cylinder_speeds(system: _System, d: LogData) -> list[FloatArray]:
    """Each cylinder's piston speed |v| (1-DoF: the one; 2-DoF: left and right, heave and pitch
    combined at the arms) on one log's regression columns."""
    c = d.cols
    if system.geo.dof == 1:
        return [np.abs(c["v"])]
    l1, l2 = system.geo.arm_left_m, system.geo.arm_right_m
    return [np.abs(c["v"] - l1 * c["om"]), np.abs(c["v"] + l2 * c["om"])]


def _rests(system: _System) -> list[list[tuple[int, int, int]]]:
    """Per log: the rests of every cylinder, (cylinder index, first row, end row), where its
    speed stays below :data:`REST_SPEED_M_S` for at least :data:`REST_MIN_S`."""
    out = []
    for d in system.data:
        speeds = _cylinder_speeds(system, d)
        min_rows = max(2, int(math.ceil(REST_MIN_S * d.rate_hz)))
        runs = []
        for s, sp in enumerate(speeds):
            slow = np.concatenate(([False], sp < REST_SPEED_M_S, [False]))
            edges = np.flatnonzero(np.diff(slow.astype(np.int8)))
            runs += [(s, int(a), int(b)) for a, b in zip(edges[::2], edges[1::2]) if b - a >= min_rows]
        out.append(runs)
    return out


def _rest_friction_var(fit: LSFit, system: _System, k: int, w_eq: FloatArray) -> tuple[FloatArray | None, str | None]:
    """The variance the friction of the rests adds to every parameter, and a note (None, None:
    no rest).

    At rest a seal's friction is static: any force up to the breakaway one holds the piston
    wherever it stopped, while the regressor F_c tanh(v / v_s) says next to nothing there.  A
    log that rests much of the time (holds between pulses or steps, a force drive that sticks)
    then takes its stiffness from where the piston happened to stop: an open-loop force-step
    log of a 25-kg drive with 25 N of Coulomb friction, 80 % at rest, gave its stiffness -12 %
    at z = -35.  Each rest's friction is an unknown force within +-F_c (the fitted Coulomb
    friction of its cylinder); the bound of every parameter's shift, the sum of the rests'
    absolute shifts (the worst signs: in that log the friction held the drive beyond its
    equilibrium at every high hold), squared, is that variance (z = -0.8).  It is kept apart from
    the fit's covariance (:attr:`MechanicsFit.rest_var`) until the choices that read the fit's
    correlations are made.
    """
    rests = _rests(system)
    if not any(rests):
        return None, None
    names = list(fit.names)
    p = len(names)
    fric_cols = ("Fc",) if system.geo.dof == 1 else ("FcL", "FcR")
    mags = []
    for col in fric_cols:
        if col in system.known_cols:
            mags.append(abs(float(system.known_cols[col])))
        else:
            mags.append(abs(float(fit.values[names.index(col)])) if col in names else 0.0)
    if system.geo.dof == 1:
        coef = [[1.0]]  # equation j, cylinder s: the friction force's coefficient
    else:
        coef = [[1.0, 1.0], [-system.geo.arm_left_m, system.geo.arm_right_m]]
    n_eq = len(coef)
    A = np.zeros((p, p))
    per_log = []
    for i in range(len(system.data)):
        Xs = []
        for j, (terms, _) in enumerate(system.equations(i, k)):
            n = system.data[i].cols["z"].size
            X = np.zeros((n, p))
            for col, x in terms.items():
                if col in names:
                    X[:, names.index(col)] = x
            wij = float(w_eq[i * n_eq + j])
            A += wij**2 * (X.T @ X)
            Xs.append(wij**2 * X)
        per_log.append(Xs)
    try:
        Ainv = np.linalg.pinv(A)
    except np.linalg.LinAlgError:
        return None, None
    bound = np.zeros(p)
    rows = 0
    for i, runs in enumerate(rests):
        for s, a, b in runs:
            if mags[s] <= 0:
                continue
            u = sum(coef[j][s] * per_log[i][j][a:b].sum(axis=0) for j in range(n_eq))
            bound += np.abs(Ainv @ u) * mags[s]
            rows += b - a
    if not np.any(bound > 0):
        return None, None
    share = rows / sum(d.cols["z"].size * len(coef[0]) for d in system.data)
    note = (f"{REST_NOTE} (slower than {REST_SPEED_M_S * 1e3:g} mm/s for {REST_MIN_S:g} s or more) over "
            f"{100 * share:.0f} % of the log: there its friction is static, any force up to the breakaway one, and the "
            "errors carry that")
    return bound**2, note


def _fit_notes(fit: LSFit, undetermined: dict[str, str]) -> list[str]:
    notes: list[str] = []
    if fit.cond > 1e8:
        notes.append(f"The condition number is large ({fit.cond:.2g}): the regressors are nearly collinear.")
    for a, b, r in fit.collinear:
        if a.startswith(("F0_", "M0_")) or b.startswith(("F0_", "M0_")) or a in undetermined or b in undetermined:
            continue
        notes.append(f"{a} and {b} are strongly correlated (r = {r:+.2f}); their split is uncertain.")
    return notes


def _solve_rows(system: _System, grid: tuple, k0: int, lag: int, at_speed: bool | None
                ) -> tuple[LSFit, list[tuple[float, float]], int, tuple[LSFit, str | None], FloatArray]:
    """The fit on the explicit regressor matrix: (fit with the grid's and the friction law's
    widening, the v_s profile, the best grid index, the at-speed result of :func:`_at_speed`,
    the weight of each log's equations, log by log)."""
    X, y, g, lg_, ti = system.build(k0)
    w = _equation_weights(X, y, g, system.names)
    # profile the Coulomb velocity scale v_s: weighted residual sum of squares per grid value
    profile, sols = _profile_vs(system, X, k0, y, w, grid)
    kbest = int(np.argmin([r for _, r in profile]))
    if kbest != k0:
        X = system.build(kbest)[0]
    # covariance: scores of the heave and pitch equations at one instant summed (one log = one group)
    fit = fit_wls(X, y, system.names, weights=w, lag=lag, groups=lg_, time_index=ti, blocks=N_BLOCKS)
    if len(grid) > 1:
        fit = _grid_cov(fit, sols, kbest)
        fit = _friction_law_cov(fit, system, X, y, w, kbest)
    fast = _at_speed(fit, system, X, y, w, lg_, ti, lag, force=at_speed) if at_speed is not False else (fit, None)
    n_eq = len(system.terms(0, 0))
    w_eq = np.array([float(w[np.flatnonzero(g == 2 * i + j)[0]]) if np.any(g == 2 * i + j) else 1.0
                     for i in range(len(system.data)) for j in range(n_eq)])
    return fit, profile, kbest, fast, w_eq


def _solve_stacked(system: _System, grid: tuple, k0: int, lag: int, at_speed: bool | None
                   ) -> tuple[LSFit, list[tuple[float, float]], int, tuple[LSFit, str | None], FloatArray]:
    """:func:`_solve_rows` from the per-log signal Gram matrices (:mod:`rigid.identify._stacked`):
    the same solution and covariance, rounding aside; :class:`Fallback` when too ill-conditioned."""
    st = Stacked(system.data, system.terms, system.names, system.known_cols, N_BLOCKS)
    grams = st.grams()
    if not all(np.all(np.isfinite(G)) for gi in grams for G in gi):
        raise Fallback  # the explicit path names the non-finite regressors
    # row weights 1 / (residual RMS of the row's equation) from an unweighted first fit
    ones = np.ones(len(system.data) * st.n_eq)
    b0 = st.solve(st.normal(k0, ones, grams)).values
    sd = st.equation_rms(k0, b0)
    w = np.where(sd > 0, 1.0 / np.where(sd > 0, sd, 1.0), 1.0)
    profile: list[tuple[float, float]] = []
    for k in range(len(grid)):
        A = st.normal(k, w, grams)
        profile.append((float(grid[k]), st.rss(A, st.solve(A).values)))
    kbest = int(np.argmin([r for _, r in profile]))
    fit = st.fit(kbest, w, lag)
    if len(grid) > 1:
        # the neighbours' solutions as changes from this one (the grid widening is their difference)
        sols = [st.change(k, w) if abs(k - kbest) == 1 else np.zeros(len(fit.names)) for k in range(len(grid))]
        fit = _grid_cov(fit, sols, kbest)
        kx = _friction_law_index(kbest, len(system.data[0].v_grid))
        fric = [n for n in fit.names if n in ("Fc", "FcL", "FcR")]
        if fric and kx is not None:
            delta = st.change(kbest, w, {n: kx for n in fric})
            p = len(fit.names)
            fit = _widened(fit, delta[:p], delta[p:], [fit.names.index(n) for n in fric])
    if at_speed is False or not (at_speed or split_uncertain(fit)):
        return fit, profile, kbest, (fit, None), w
    return fit, profile, kbest, _at_speed_stacked(fit, system, st, w, kbest, lag), w


def _at_speed_stacked(fit: LSFit, system: _System, st: Stacked, w: FloatArray, kbest: int, lag: int
                      ) -> tuple[LSFit, str | None]:
    """:func:`_at_speed` (the split already found uncertain) from signal Gram matrices."""
    sps = _log_speeds(system)
    keep_i = [sp >= AT_SPEED_M_S for sp in sps]
    sp = np.concatenate([x for x in sps for _ in range(st.n_eq)])
    keep = sp >= AT_SPEED_M_S
    if keep.mean() < AT_SPEED_MIN_SHARE or np.percentile(sp[keep], 90) < AT_SPEED_MIN_SPAN * AT_SPEED_M_S:
        return fit, None
    A = st.normal(kbest, w, st.grams(keep_i))
    if np.any(np.diag(A)[:-1] <= 0):  # a regressor without a sample at speed: singular
        return fit, None
    fast = st.fit(kbest, w, lag, keep=keep_i)
    if not np.all(np.isfinite(fast.values)):
        return fit, None
    return fast, _at_speed_note(keep.mean())


def fit_mechanics(data: list[LogData], geo: Geometry, *, known: dict[str, float], smoothing_m_s: float | None,
                  at_speed: bool | None = None) -> MechanicsFit:
    """Stack every log's equations and solve them jointly (shared physics, per-log offsets).

    ``at_speed``: solve on the instants at speed only (see :func:`_at_speed`): None when the
    viscous/Coulomb split is uncertain, True whenever there are enough such instants, False never.
    """
    dof = geo.dof
    notes: list[str] = []
    excitation, excited_by = _excitation(data, geo)
    undetermined = _undetermined(excitation, excited_by, dof)
    for c, reason in _single_frequency(data, dof).items():
        undetermined.setdefault(c, reason)
    cols = ["m", "J", "kzz", "kzt", "ktt", "czz", "czt", "ctt", "FcL", "FcR"] if dof == 2 else ["m", "k", "c", "Fc"]
    known_cols = {COLUMN_OF[dof][k]: v for k, v in known.items() if k in COLUMN_OF[dof]}
    # undetermined columns stay in the regression as nuisance terms (dropping them would push
    # their small but real contribution into the coupling terms); they are reported as null
    free = [c for c in cols if c not in known_cols]
    nlog = len(data)
    offs = [f"F0_{i}" for i in range(nlog)] + ([f"M0_{i}" for i in range(nlog)] if dof == 2 else [])
    names = free + offs
    grid = data[0].v_grid or ((smoothing_m_s,) if smoothing_m_s is not None else ())
    if not grid:
        raise ValueError("fit_mechanics: the logs carry no Coulomb velocity scale and smoothing_m_s is None")
    system = _System(data=data, geo=geo, names=names, known_cols=known_cols)
    lag = _lag(data)
    k0 = int(np.argmin(np.abs(np.log(np.asarray(grid) / 1e-3))))
    try:
        fit, profile, kbest, (fast, why), w_eq = _solve_stacked(system, grid, k0, lag, at_speed)
    except Fallback:  # too ill-conditioned for the normal equations: the explicit regressors
        fit, profile, kbest, (fast, why), w_eq = _solve_rows(system, grid, k0, lag, at_speed)
    v_s = float(grid[kbest])  # the one scale given, or the profiled grid's best
    if len(grid) > 1 and kbest in (0, len(grid) - 1):
        notes.append(f"the Coulomb velocity scale v_s sits at the edge of the profiled grid "
                     f"({v_s * 1e3:.2g} mm/s); friction may be poorly described by tanh(v / v_s)")
    fast_kept = False
    if why is not None:
        if at_speed is None:  # both computed: keep one by evidence
            fit, why, fast_kept = _choose_split(fit, fast, why)
        else:
            fit, fast_kept = fast, True
        if fast_kept:
            notes = [n for n in notes if not n.startswith("the Coulomb velocity scale")]
        notes.append(why)
    if not fast_kept and len(grid) > 1:
        for c, reason in _below_sliding(fit, system).items():
            undetermined.setdefault(c, reason)
    rest_var, rest_note = (None, None) if fast_kept else _rest_friction_var(fit, system, kbest, w_eq)
    if rest_note is not None:  # (the instants at speed hold no rest)
        notes.append(rest_note)
    notes += _fit_notes(fit, undetermined)
    for n_ in notes:
        warnings.warn(n_, IdentifiabilityWarning, stacklevel=3)
    if not np.all(np.isfinite(fit.values)):
        raise IdentificationError("the equation-of-motion regression failed (non-finite result)")
    return MechanicsFit(dof=dof, fit=fit, known=known_cols, undetermined=undetermined, excitation=excitation,
                        excited_by=excited_by, smoothing_m_s=v_s, notes=tuple(notes),
                        smoothing_profile=tuple(profile), rest_var=rest_var)
