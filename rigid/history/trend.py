"""Each parameter and mode of a rig against time: baseline, control limits, change
detection, growth rate and a forecast of when a limit is crossed.

Method (``docs/history.md`` has the derivations and the false-alarm rates):

- **Baseline**: the first ``baseline_logs`` values (default 8) or those up to a date.  Its
  level is the inverse-variance weighted mean of the values, with the reported standard
  errors; scatter beyond those errors (a random-effects variance ``tau^2``,
  DerSimonian-Laird) widens every later error: ``sigma_i^2 = std_i^2 + tau^2``.
  Control limits: level +- 3 sigma (median sigma).
- **Change detection**: a two-sided CUSUM of ``z_i = (x_i - level) / sigma_i`` with reference
  ``k = 0.5`` and decision interval ``h = 8``: in-control average run length about 9 500 logs
  per series (Siegmund's approximation, both sides).  The date of a step is the maximum
  likelihood change point (a two-level fit) before the alarm.
- **Growth**: weighted least squares of ``log(value)`` on time with the reported errors
  (covariance scaled up by the Birge ratio when the residuals scatter more); significant when
  ``|slope| / std > 4`` (two-sided 6e-5 per series).  A step and a growth are told apart by
  the smaller chi-square of the two fits.
- **Forecast**: where the fitted line reaches the limit, with the interval where its 95 %
  confidence band does (the baseline's uncertainty included for an ``Nx baseline`` limit).
- A change counts when it is also relevant (the thresholds of ``rigid.report``: 25 % for
  leakage, 20 % for friction, 2 % for a mode, ...).  Status per series and rig: ``act`` (a
  limit crossed, or forecast within 90 days), ``look at`` (a relevant change, a baseline that
  drifts), ``not assessed`` (the baseline not complete yet, nothing flagged), ``healthy``.
- The growth fit runs over every log, the baseline included; limits are checked from the
  first log (against the logs before the latest while the baseline is incomplete, against the
  growth line's as-new level when the values grow from the start).
"""

from __future__ import annotations

import datetime as _dt
import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from rigid.exceptions import RigidError

__all__ = ["trend", "RigTrend", "SeriesTrend", "growth_curve", "fleet_status", "fleet_trends", "parse_limit", "check_limits",
           "LimitsError", "rig_file_of", "cusum", "STATUS_RANK",
           "CUSUM_K", "CUSUM_H", "GROWTH_Z", "ACT_WITHIN_DAYS", "DEFAULT_BASELINE_LOGS"]

CUSUM_K = 0.5
CUSUM_H = 8.0
GROWTH_Z = 4.0
ACT_WITHIN_DAYS = 90.0
DEFAULT_BASELINE_LOGS = 8
MIN_BASELINE = 4
DAYS_PER_MONTH = 30.436875
Z95 = 1.959964
#: worst last; ``not assessed``: the baseline is not complete yet (or no log could be analysed) and
#: nothing is flagged - never shown as ``healthy``
STATUS_RANK = {"healthy": 0, "not assessed": 1, "look at": 2, "act": 3}

FArr = npt.NDArray[np.float64]


@dataclass(frozen=True, slots=True, kw_only=True)
class SeriesTrend:
    """The trend of one parameter or mode of one rig (see the module docstring).

    Attributes
    ----------
    name, label, unit : str
        Report name, words, SI unit.
    times : tuple of str
        ISO 8601 start time of each log with a value.
    values, stds : tuple of float
        The values and their reported standard errors (SI).
    logs : tuple of str
        The log files.
    baseline : dict
        ``n``, ``until``, ``level``, ``level_std``, ``tau`` (extra scatter), ``ucl``, ``lcl``.
    change : dict or None
        A detected step: ``date``, ``log``, ``index``, ``alarm_date``, ``ratio``, ``ratio_lo``, ``ratio_hi``.
    growth : dict or None
        ``rate_per_month`` (fraction), ``lo``, ``hi`` (95 %), ``z``, ``significant``, ``ratio_now``.
    limit : dict or None
        ``text`` (as in the rig file), ``value`` (SI), ``ratio`` (to the baseline level).
    forecast : dict or None
        ``date``, ``lo``, ``hi`` (ISO dates; ``hi`` may be None: not bounded) or ``crossed``.
    status : str
        ``healthy``, ``not assessed``, ``look at`` or ``act``.
    message : str
        One line in words ("" when healthy).
    reason : str
        Why there is no analysis (too few values), else "".
    """

    name: str
    label: str
    unit: str
    times: tuple[str, ...] = ()
    values: tuple[float, ...] = ()
    stds: tuple[float, ...] = ()
    logs: tuple[str, ...] = ()
    baseline: Mapping[str, Any] = field(default_factory=dict)
    change: Mapping[str, Any] | None = None
    growth: Mapping[str, Any] | None = None
    limit: Mapping[str, Any] | None = None
    forecast: Mapping[str, Any] | None = None
    status: str = "healthy"
    message: str = ""
    reason: str = ""

    def to_json(self) -> dict[str, Any]:
        """JSON-ready dict (every number finite or None)."""
        return _clean({
            "name": self.name, "label": self.label, "unit": self.unit, "status": self.status,
            "message": self.message, "reason": self.reason,
            "points": [{"time": t, "value": v, "std": s, "log": lg}
                       for t, v, s, lg in zip(self.times, self.values, self.stds, self.logs)],
            "baseline": dict(self.baseline), "change": _opt(self.change), "growth": _opt(self.growth),
            "limit": _opt(self.limit), "forecast": _opt(self.forecast)})


@dataclass(frozen=True, slots=True, kw_only=True)
class RigTrend:
    """Every series of one rig.

    Attributes
    ----------
    rig : str
    series : tuple of SeriesTrend
    status : str
        The worst series status.
    n_logs, n_failed : int
        Logs recorded for the rig, and how many could not be analysed.
    first, last : str
        ISO times of the first and the last log.
    """

    rig: str
    series: tuple[SeriesTrend, ...]
    status: str
    n_logs: int = 0
    n_failed: int = 0
    first: str = ""
    last: str = ""
    failed: tuple[tuple[str, str], ...] = ()
    #: why the rig could not be assessed (``"<rig file>: <entry>: <what to do>"``), else ""
    problem: str = ""
    #: why the status is ``not assessed`` (a baseline not complete yet, every log failed), else ""
    reason: str = ""

    def flagged(self) -> list[SeriesTrend]:
        """The series that are flagged (``look at`` or ``act``), worst first."""
        return sorted((s for s in self.series if STATUS_RANK[s.status] > STATUS_RANK["not assessed"]),
                      key=lambda s: -STATUS_RANK[s.status])

    def get(self, name: str) -> SeriesTrend:
        """The series named ``name`` (KeyError when absent)."""
        for s in self.series:
            if s.name == name:
                return s
        raise KeyError(name)

    def summary(self) -> str:
        """A few lines in words: status and what changed."""
        span = f" {self.first[:10]} .. {self.last[:10]}" if self.n_logs else ""
        lines = [f"{self.rig}: {self.status.upper()} ({self.n_logs} logs{span}"
                 + (f", {self.n_failed} could not be analysed" if self.n_failed else "") + ")"]
        lines += [f"  {s.status}: {s.message}" for s in self.flagged()]
        if self.problem:
            lines.append(f"  look at: {self.problem}")
        if self.reason:
            lines.append(f"  not assessed: {self.reason}")
        if len(lines) == 1:
            lines.append("  nothing changed beyond its errors")
        return "\n".join(lines)

    def to_json(self) -> dict[str, Any]:
        return {"rig": self.rig, "status": self.status, "problem": self.problem, "reason": self.reason,
                "n_logs": self.n_logs,
                "n_failed": self.n_failed,
                "first": self.first, "last": self.last,
                "failed": [{"log": p, "error": e} for p, e in self.failed],
                "method": {"cusum_k": CUSUM_K, "cusum_h": CUSUM_H, "growth_z": GROWTH_Z,
                           "act_within_days": ACT_WITHIN_DAYS},
                "series": [s.to_json() for s in self.series]}


def _opt(d: Mapping[str, Any] | None) -> dict[str, Any] | None:
    return None if d is None else dict(d)


def _clean(x: Any) -> Any:
    if isinstance(x, dict):
        return {k: _clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    if isinstance(x, (float, np.floating)):
        return float(x) if math.isfinite(x) else None
    if isinstance(x, np.integer):
        return int(x)
    return x


# -- statistics ------------------------------------------------------------------------------
def cusum(z: Sequence[float], k: float = CUSUM_K, h: float = CUSUM_H) -> tuple[int | None, int]:
    """Two-sided CUSUM on standardised values.

    Parameters
    ----------
    z : sequence of float
        ``(x_i - level) / sigma_i``.
    k, h : float
        Reference value and decision interval (in sigma).

    Returns
    -------
    (int or None, int)
        Index of the first alarm (None: none) and the direction (+1 up, -1 down, 0).
    """
    hi = lo = 0.0
    for i, zi in enumerate(z):
        hi = max(0.0, hi + zi - k)
        lo = max(0.0, lo - zi - k)
        if hi > h:
            return i, 1
        if lo > h:
            return i, -1
    return None, 0


def _wmean(x: FArr, s: FArr) -> tuple[float, float]:
    w = 1.0 / s**2
    return float(np.sum(w * x) / np.sum(w)), float(1.0 / math.sqrt(np.sum(w)))


def _tau2(x: FArr, s: FArr) -> float:
    """DerSimonian-Laird between-log variance beyond the reported errors."""
    w = 1.0 / s**2
    mu = np.sum(w * x) / np.sum(w)
    q = float(np.sum(w * (x - mu) ** 2))
    denom = float(np.sum(w) - np.sum(w**2) / np.sum(w))
    return max(0.0, (q - (x.size - 1)) / denom) if denom > 0 else 0.0


def _best_split(y: FArr, s: FArr, last: int) -> tuple[int, float]:
    """Change point ``j`` (first index of the new level, 1 <= j <= last) of a two-level fit."""
    w = 1.0 / s**2
    best, best_chi = 1, math.inf
    for j in range(1, max(2, last + 1)):
        if j >= y.size:
            break
        chi = 0.0
        for part in (slice(0, j), slice(j, None)):
            m = np.sum(w[part] * y[part]) / np.sum(w[part])
            chi += float(np.sum(w[part] * (y[part] - m) ** 2))
        if chi < best_chi:
            best, best_chi = j, chi
    return best, best_chi


def _wls_line(t: FArr, y: FArr, s: FArr) -> tuple[FArr, FArr, float]:
    """Weighted line ``y = a + b t``: params, covariance (Birge-scaled when > 1), chi-square."""
    A = np.column_stack([np.ones_like(t), t]) / s[:, None]
    coef, *_ = np.linalg.lstsq(A, y / s, rcond=None)
    chi2 = float(np.sum((A @ coef - y / s) ** 2))
    cov = np.linalg.inv(A.T @ A)
    dof = max(1, t.size - 2)
    return coef, cov * max(1.0, chi2 / dof), chi2


# -- limits ----------------------------------------------------------------------------------
class LimitsError(RigidError):
    """A ``[limits]`` entry of a rig file that is not a limit, or names no parameter of the rig.

    Its text is ``"<rig file>: <entry>: <what to do>"``.
    """

    def __init__(self, file: str, entry: str, fix: str) -> None:
        self.file, self.entry, self.fix = file, entry, fix
        super().__init__(f"{file}: {entry}: {fix}")


_LIMIT_FORMS = "write e.g. \"3x baseline\", \"+50 %\" or a number in the parameter's SI unit"


_X_BASELINE = re.compile(r"^\s*([0-9.eE+-]+)\s*(?:x|×|times)\s*(?:the\s+)?baseline\s*$", re.IGNORECASE)
_PCT = re.compile(r"^\s*([+-][0-9.eE]+)\s*%\s*(?:baseline)?\s*$", re.IGNORECASE)


def parse_limit(text: Any, level: float, *, where: str = "[limits]") -> float:
    """A limit of the rig file as an absolute value (SI).

    Parameters
    ----------
    text : str or float
        ``"3x baseline"``, ``"+50 %"`` (relative to the baseline level) or a number in the
        parameter's SI unit.
    level : float
        The baseline level.
    where : str
        Names the rig and key in the error.

    Raises
    ------
    RigidError
        The limit is not one of these forms.
    """
    if isinstance(text, (int, float)) and not isinstance(text, bool) and math.isfinite(text):
        return float(text)
    if isinstance(text, str):
        m = _X_BASELINE.match(text)
        if m:
            try:
                return float(m.group(1)) * level
            except ValueError:
                pass
        m = _PCT.match(text)
        if m:
            try:
                return (1.0 + float(m.group(1)) / 100.0) * level
            except ValueError:
                pass
    raise RigidError(f"{where} = {text!r}: not a limit; {_LIMIT_FORMS}")


def _limit_for(name: str, limits: Mapping[str, Any]) -> tuple[str, Any] | None:
    from rigid.report._names import _suffix

    short = name[: -len(_suffix(name))] if _suffix(name) else name
    for key in (name, short):
        if key in limits:
            return key, limits[key]
    return None


def rig_file_of(history: Any, rig: str) -> str:
    """The rig file of ``rig``'s latest recorded log (``<log stem>.rig.toml`` beside it), or
    words naming the rig when that file is gone."""
    import os

    from rigid.io import sidecar_rig_path

    logs = history.logs(rig)
    for path in reversed([str(p) for p in logs["path"]] if len(logs) else []):
        side = sidecar_rig_path(path)
        if os.path.isfile(side):
            return side
    return f"the rig file of rig {rig!r}"


def check_limits(limits: Mapping[str, Any], names: Sequence[str], file: str) -> None:
    """Every ``[limits]`` entry names a parameter or mode of the rig and is a limit.

    Raises
    ------
    LimitsError
        The first bad entry, with the rig file ``file`` and what to write instead.
    """
    from rigid.report._names import PARAMETER_ORDER, _suffix

    known = set(names) | set(PARAMETER_ORDER)
    short = {n[: -len(_suffix(n))] if _suffix(n) else n for n in known}
    for key in sorted(limits):
        text = limits[key]
        if key not in known and key not in short:
            raise LimitsError(file, f"[limits] {key}", "not a parameter of this rig; use a report parameter name "
                              "such as leakage_internal_left or friction_coulomb_right")
        try:
            parse_limit(text, 1.0)
        except RigidError:
            raise LimitsError(file, f"[limits] {key} = {text!r}", f"not a limit; {_LIMIT_FORMS}") from None


# -- one series ------------------------------------------------------------------------------
#: the dates a forecast is told within (a crossing later than the last one: "9999-12-31")
_FIRST_DAY, _LAST_DAY = _dt.date(1, 1, 2), _dt.date(9999, 12, 30)


def _iso_date(epoch_s: float) -> str:
    """The UTC date of ``epoch_s``, held to the years 1-9999 (a forecast crossing in year 30000,
    or a far-future start time, is not an error)."""
    if not math.isfinite(epoch_s):
        return (_LAST_DAY if epoch_s > 0 else _FIRST_DAY).isoformat()
    try:
        return _dt.datetime.fromtimestamp(epoch_s, tz=_dt.timezone.utc).date().isoformat()
    except (OverflowError, OSError, ValueError):
        return (_LAST_DAY if epoch_s > 0 else _FIRST_DAY).isoformat()


@dataclass(slots=True)
class _Data:
    t: FArr  # epoch seconds
    x: FArr
    s: FArr
    times: list[str]
    logs: list[str]


def _baseline(d: _Data, nb: int) -> dict[str, Any]:
    xb, sb = d.x[:nb], d.s[:nb]
    tau2 = _tau2(xb, sb)
    level, level_std = _wmean(xb, np.sqrt(sb**2 + tau2))
    sig = float(np.median(np.sqrt(d.s**2 + tau2)))
    return {"n": nb, "until": d.times[nb - 1], "level": level, "level_std": level_std, "tau": math.sqrt(tau2),
            "ucl": level + 3 * sig, "lcl": level - 3 * sig}


def _step(d: _Data, base: Mapping[str, Any], alarm: int, nb: int) -> dict[str, Any]:
    seff = np.sqrt(d.s**2 + base["tau"] ** 2)
    j, _ = _best_split(d.x, seff, alarm)
    j = max(j, 1)
    after, after_std = _wmean(d.x[j:], seff[j:])
    level, level_std = base["level"], base["level_std"]
    ratio = after / level if level != 0 else math.nan
    r_std = abs(ratio) * math.hypot(after_std / after if after else math.inf, level_std / level if level else math.inf)
    return {"index": j, "date": _iso_date(d.t[j]), "log": d.logs[j], "alarm_date": _iso_date(d.t[alarm]),
            "level_after": after, "ratio": ratio, "ratio_lo": ratio - Z95 * r_std, "ratio_hi": ratio + Z95 * r_std}


#: a growth rate needs logs spread over at least this many days
MIN_SPAN_DAYS = 7.0


def _per_month(rate_per_day: float) -> float:
    try:
        return math.expm1(rate_per_day * DAYS_PER_MONTH)
    except OverflowError:
        return math.inf


def _growth(d: _Data, base: Mapping[str, Any]) -> dict[str, Any] | None:
    """The growth fit, or None: a value <= 0 (no logarithm) or logs within a week of each other."""
    if np.any(d.x <= 0) or d.x.size < 4 or (d.t[-1] - d.t[0]) / 86400.0 < MIN_SPAN_DAYS:
        return None
    days = (d.t - d.t[0]) / 86400.0
    y, sy = np.log(d.x), d.s / d.x
    coef, cov, chi2 = _wls_line(days, y, sy)
    b, sb = float(coef[1]), math.sqrt(cov[1, 1])
    per_month = _per_month
    level = base["level"]
    return {"rate_per_month": per_month(b), "lo": per_month(b - Z95 * sb), "hi": per_month(b + Z95 * sb),
            "z": b / sb if sb > 0 else math.inf, "significant": bool(sb > 0 and abs(b) / sb > GROWTH_Z),
            "ratio_now": math.exp(coef[0] + b * days[-1]) / level if level > 0 else math.nan,
            "span_change": _per_month(b * days[-1] / DAYS_PER_MONTH), "chi2": chi2,
            # the fitted line itself, for a page to draw (growth_curve): log(value) = a + b days since t0
            "t0": d.times[0], "log_intercept": float(coef[0]), "log_slope_per_day": b,
            "log_cov": [[float(cov[0, 0]), float(cov[0, 1])], [float(cov[1, 0]), float(cov[1, 1])]],
            "_coef": coef, "_cov": cov}


def _step_chi2(d: _Data, alarm: int) -> float:
    if np.any(d.x <= 0):
        return -math.inf  # no growth model: a step it is
    return _best_split(np.log(d.x), d.s / d.x, alarm)[1]


def _forecast(d: _Data, g: Mapping[str, Any], limit: float, base: Mapping[str, Any], relative: bool) -> dict | None:
    coef, cov = g["_coef"], g["_cov"]
    a, b = float(coef[0]), float(coef[1])
    c = math.log(limit)
    vl = (base["level_std"] / base["level"]) ** 2 if relative else 0.0
    days_last = (d.t[-1] - d.t[0]) / 86400.0
    now = a + b * days_last
    up = limit > base["level"]
    if (now >= c) if up else (now <= c):
        return {"crossed": True, "date": _iso_date(d.t[0] + (c - a) / b * 86400.0) if b else d.times[-1][:10],
                "lo": None, "hi": None}
    if b == 0 or (b > 0) != up:
        return None
    tstar = (c - a) / b
    z2 = Z95**2
    qa, qb, qc = b * b - z2 * cov[1, 1], 2 * (b * (a - c) - z2 * cov[0, 1]), (a - c) ** 2 - z2 * (cov[0, 0] + vl)
    lo = hi = None
    disc = qb * qb - 4 * qa * qc
    if qa > 0 and disc >= 0:
        r1, r2 = sorted(((-qb - math.sqrt(disc)) / (2 * qa), (-qb + math.sqrt(disc)) / (2 * qa)))
        lo, hi = r1, r2
    elif disc >= 0 and qa < 0:  # the slope is not known well enough for an upper bound
        lo = max((-qb - math.sqrt(disc)) / (2 * qa), (-qb + math.sqrt(disc)) / (2 * qa))
    to_date = lambda days: _iso_date(d.t[0] + days * 86400.0)  # noqa: E731 - one expression, local to this table
    return {"crossed": False, "date": to_date(tstar), "days_from_last": tstar - days_last,
            "lo": to_date(lo) if lo is not None else None, "hi": to_date(hi) if hi is not None else None}


def _head(d: _Data, n: int) -> _Data:
    return _Data(t=d.t[:n], x=d.x[:n], s=d.s[:n], times=d.times[:n], logs=d.logs[:n])


def _relevant_growth(g: Mapping[str, Any] | None, relevance: float) -> bool:
    return g is not None and bool(g["significant"]) and abs(g["span_change"]) > relevance


def _analyse(d: _Data, nb: int, wanted: int, complete: bool, limit_spec: tuple[str, Any] | None, relevance: float,
             where: str) -> dict[str, Any]:
    """Baseline (provisional while ``complete`` is False), growth over every log, baseline
    stability, CUSUM after a complete and stable baseline, the limit from the first log."""
    base = _baseline(d, max(1, min(nb, d.x.size)))
    base["complete"], base["wanted"] = complete, wanted
    g = _growth(d, base)
    # a baseline that itself drifts: its mean is no as-new level, and its control limits mean nothing
    drift = _growth(_head(d, nb), base) if complete and nb >= MIN_BASELINE else None
    drift = drift if _relevant_growth(drift, relevance) else None
    # the as-new level that relative limits and ratios refer to: the growth line at the first log
    # when the values grow from the start, else the baseline's weighted mean
    reference = dict(base)
    grows_early = drift if drift is not None else (g if not complete and _relevant_growth(g, relevance) else None)
    if grows_early is not None:
        reference["level"] = math.exp(float(grows_early["_coef"][0]))
        reference["level_std"] = reference["level"] * math.sqrt(float(grows_early["_cov"][0, 0]))
        reference["from"] = "the growth line at the first log"
        base["stable"] = drift is None
        if g is not None:
            g = dict(g, ratio_now=math.exp(float(g["_coef"][0]) + float(g["_coef"][1]) * (d.t[-1] - d.t[0]) / 86400.0)
                     / reference["level"])
    else:
        base["stable"] = True if complete else None
        if not complete and d.x.size >= 2:  # the latest log against the ones before it
            reference["level"], reference["level_std"] = _wmean(d.x[:-1], d.s[:-1])
            reference["from"] = "the logs before the latest"
    change = None
    kind = ""
    if complete and drift is None and d.x.size > nb:
        seff = np.sqrt(d.s**2 + base["tau"] ** 2)
        alarm, _ = cusum((d.x[nb:] - base["level"]) / seff[nb:])
        if alarm is not None:
            alarm += nb
            kind = "growth" if g is not None and g["chi2"] <= _step_chi2(d, alarm) else "step"
            if kind == "step":
                change = _step(d, base, alarm, nb)
                if not abs(change["ratio"] - 1.0) > relevance:
                    change, kind = None, ""
    if kind != "step" and _relevant_growth(g, relevance):
        kind = "growth"
    elif kind == "growth":
        kind = ""
    out: dict[str, Any] = {"baseline": base, "reference": reference, "drift": drift, "change": change,
                           "growth": g, "kind": kind, "limit": None, "forecast": None}
    if limit_spec is not None:
        key, text = limit_spec
        value = parse_limit(text, reference["level"], where=f"{where} [limits] {key}")
        out["limit"] = {"key": key, "text": str(text), "value": value,
                        "ratio": value / reference["level"] if reference["level"] else None}
        relative = isinstance(text, str)
        if g is not None and kind == "growth" and value > 0:
            out["forecast"] = _forecast(d, g, value, reference, relative)
    return out


def _status_and_message(label: str, d: _Data, r: Mapping[str, Any]) -> tuple[str, str]:
    lim, fc, g, ch = r["limit"], r["forecast"], r["growth"], r["change"]
    base, drift = r["baseline"], r["drift"]
    level = r["reference"]["level"]
    last = float(d.x[-1])
    beyond = lim is not None and ((last > lim["value"]) if lim["value"] > level else (last < lim["value"]))
    parts: list[str] = []
    if drift is not None:
        parts.append(f"the baseline is not stable: {label} {'grew' if drift['rate_per_month'] > 0 else 'fell'} "
                     f"{float(drift['span_change']) + 1.0:.2g}x over its {base['n']} logs")
    if r["kind"] == "growth" and g is not None:
        verb = "growing" if g["rate_per_month"] > 0 else "falling"
        rate, lo, hi = (100.0 * float(g[k]) for k in ("rate_per_month", "lo", "hi"))
        fmt = _digits(rate, hi - lo)
        what = "the as-new level" if r["reference"].get("from", "").startswith("the growth") else "baseline"
        parts.append(f"{label}: {g['ratio_now']:.2g}x {what}, {verb} {abs(rate):{fmt}} %/month "
                     f"({lo:{fmt}} to {hi:{fmt}})")
    elif r["kind"] == "step" and ch is not None:
        verb = "up" if ch["ratio"] > 1 else "down"
        parts.append(f"{label}: stepped {verb} to {ch['ratio']:.3g}x baseline ({ch['ratio_lo']:.3g} to "
                     f"{ch['ratio_hi']:.3g}) on {ch['date']} ({_base(ch['log'])})")
    if lim is not None and fc is not None:
        if fc.get("crossed"):
            parts.append(f"crossed the {lim['text']} limit around {fc['date'][:7]}")
        else:
            span = f"{fc['lo'][:7] if fc['lo'] else '?'}...{fc['hi'][:7] if fc['hi'] else 'not bounded'}"
            parts.append(f"reaches the {lim['text']} limit around {fc['date'][:7]} ({span})")
    elif beyond:
        parts.append(f"{label}: {last / level:.3g}x baseline, beyond the {lim['text']} limit" if level
                     else f"{label}: beyond the {lim['text']} limit")
    soon = fc is not None and not fc.get("crossed") and fc.get("days_from_last", math.inf) <= ACT_WITHIN_DAYS
    if beyond or (fc is not None and fc.get("crossed")) or soon:
        status = "act"
    elif r["kind"] or drift is not None:
        status = "look at"
    elif not base["complete"]:
        status = "not assessed"
        parts.append(f"{label}: not assessed yet ({d.x.size} of the {base['wanted']} logs its baseline needs)")
    else:
        status = "healthy"
    if status not in ("healthy", "not assessed") and not parts:
        parts.append(f"{label}: beyond the {lim['text']} limit")
    return status, ", ".join(parts)


def _digits(value: float, width: float) -> str:
    """A format that shows ``value`` and an interval of ``width`` apart (2 significant digits
    of the interval, at least 2 of the value)."""
    if not (math.isfinite(value) and math.isfinite(width)) or width <= 0 or value == 0:
        return ".2g"
    return f".{max(2, min(6, int(math.floor(math.log10(abs(value) / width))) + 2))}g"


def _base(path: str) -> str:
    import os

    return os.path.basename(path)


def series_trend(name: str, df: Any, *, baseline_logs: int | None = DEFAULT_BASELINE_LOGS,
                 baseline_until: str | None = None, limits: Mapping[str, Any] | None = None,
                 rig: str = "") -> SeriesTrend:
    """The trend of one series (a :meth:`History.series` frame); see the module docstring."""
    from rigid.report._names import label_of, relevance_of, unit_of

    ok = df["value"].notna() & df["std"].notna()
    ok &= df["std"].astype(float).gt(0) if len(df) else ok
    sub = df[ok]
    unit = str(sub["unit"].iloc[0]) if len(sub) else (unit_of(name) or "")
    label = label_of(name)
    t = sub["time"].map(lambda ts: ts.timestamp()).to_numpy(dtype=float) if len(sub) else np.zeros(0)
    d = _Data(t=t, x=sub["value"].to_numpy(dtype=float), s=sub["std"].to_numpy(dtype=float),
              times=[ts.isoformat() for ts in sub["time"]], logs=[str(p) for p in sub["path"]])
    common: dict[str, Any] = dict(name=name, label=label, unit=unit, times=tuple(d.times),
                                  values=tuple(map(float, d.x)), stds=tuple(map(float, d.s)), logs=tuple(d.logs))
    nb, wanted, complete = _n_baseline(d, baseline_logs, baseline_until)
    if d.x.size == 0:
        why = "no analysed log gave this value with a standard error"
        return SeriesTrend(**common, status="not assessed", message=f"{label}: not assessed ({why})", reason=why)
    spec = _limit_for(name, limits or {})
    r = _analyse(d, nb, wanted, complete, spec, relevance_of(name), f"rig {rig!r}")
    status, message = _status_and_message(label, d, r)
    g = None if r["growth"] is None else {k: v for k, v in r["growth"].items() if not k.startswith("_")}
    if g is not None:
        g["finding"] = r["kind"] == "growth"   # the growth is what the status rests on (a page draws its line)
    why = "" if complete else (f"the baseline is not complete yet: {d.x.size} of the {wanted} logs it needs "
                               "(--baseline-logs sets how many)")
    return SeriesTrend(**common, baseline=r["baseline"], change=r["change"], growth=g, limit=r["limit"],
                       forecast=r["forecast"], status=status, message=message, reason=why)


def growth_curve(s: SeriesTrend, until: str | None = None, n: int = 80) -> dict[str, list] | None:
    """The fitted growth line of ``s`` and its 95 % confidence band, from the first log to
    ``until`` (an ISO date or time; default the last log), as ``{"times": [datetime], "value",
    "lo", "hi": [float, SI]}``; None when ``s`` has no growth fit.

    The line is the one the trend fitted (``growth["log_intercept"]``, ``["log_slope_per_day"]``
    and their covariance ``["log_cov"]``, Birge-scaled): nothing is fitted again here.  The band
    is ``exp(a + b d +- 1.96 sqrt(var(a + b d)))``, the band whose crossing of a limit is the
    forecast interval (without a relative limit's baseline uncertainty).
    """
    g = s.growth
    if not g or "log_intercept" not in g:
        return None
    t0 = _dt.datetime.fromisoformat(str(g["t0"]))
    end = _dt.datetime.fromisoformat(until) if until else _dt.datetime.fromisoformat(s.times[-1])
    if end.tzinfo is None:
        end = end.replace(tzinfo=_dt.timezone.utc)
    span = max((end - t0).total_seconds() / 86400.0, 0.0)
    days = np.linspace(0.0, span, n)
    a, b = float(g["log_intercept"]), float(g["log_slope_per_day"])
    cov = np.asarray(g["log_cov"], dtype=float)
    mid = a + b * days
    sd = np.sqrt(np.maximum(cov[0, 0] + 2 * days * cov[0, 1] + days**2 * cov[1, 1], 0.0))
    with np.errstate(over="ignore"):
        return {"times": [t0 + _dt.timedelta(days=float(x)) for x in days], "value": np.exp(mid).tolist(),
                "lo": np.exp(mid - Z95 * sd).tolist(), "hi": np.exp(mid + Z95 * sd).tolist()}


def _n_baseline(d: _Data, n: int | None, until: str | None) -> tuple[int, int, bool]:
    """``(nb, wanted, complete)``: the values that form the baseline so far, how many it needs,
    and whether it is complete (the N logs are there, or the date has passed with at least
    :data:`MIN_BASELINE` values before it)."""
    if until:
        try:
            end = _dt.datetime.fromisoformat(until)
        except ValueError:
            raise RigidError(f"--baseline-until {until!r}: not a date; write e.g. 2026-03-31") from None
        if end.tzinfo is None:
            end = end.replace(tzinfo=_dt.timezone.utc)
        if len(until) <= 10:  # a date: the whole day
            end += _dt.timedelta(days=1)
        nb = int(np.sum(d.t < end.timestamp()))
        closed = nb < d.x.size or _dt.datetime.now(_dt.timezone.utc) >= end
        complete = closed and nb >= MIN_BASELINE
        return nb, max(nb, MIN_BASELINE), complete
    wanted = max(MIN_BASELINE, int(n or DEFAULT_BASELINE_LOGS))
    return min(wanted, d.x.size), wanted, d.x.size >= wanted


def trend(history: Any, rig: str, *, baseline_logs: int | None = DEFAULT_BASELINE_LOGS,
          baseline_until: str | None = None) -> RigTrend:
    """Every parameter and mode of one rig against time.

    Parameters
    ----------
    history : History
        An open history database.
    rig : str
        The rig's name.
    baseline_logs : int, optional
        The first N logs with a value form the baseline (default 8).
    baseline_until : str, optional
        Instead: the logs up to this date (ISO 8601) form the baseline.

    Returns
    -------
    RigTrend

    Raises
    ------
    RigidError
        Unknown rig; :class:`LimitsError` for a ``[limits]`` entry that is not a limit.
    """
    limits = history.limits(rig)
    names = history.names(rig)
    if limits:
        check_limits(limits, names, rig_file_of(history, rig))
    series = tuple(series_trend(n, history.series(rig, n), baseline_logs=baseline_logs,
                                baseline_until=baseline_until, limits=limits, rig=rig) for n in names)
    logs = history.logs(rig)
    failed = logs[logs["status"] == "error"]
    ok = logs[logs["status"] == "ok"]
    status = max((s.status for s in series), key=STATUS_RANK.__getitem__, default="not assessed")
    return RigTrend(rig=rig, series=series, status=status, n_logs=int(len(ok)), n_failed=int(len(failed)),
                    reason=_not_assessed_reason(series, int(len(ok)), int(len(failed))) if status == "not assessed"
                    else "",
                    first=str(ok["start_time"].iloc[0]) if len(ok) else "",
                    last=str(ok["start_time"].iloc[-1]) if len(ok) else "",
                    failed=tuple(zip(failed["path"].astype(str), failed["error"].astype(str))))


def _not_assessed_reason(series: Sequence[SeriesTrend], n_ok: int, n_failed: int) -> str:
    if n_ok == 0:
        return ({0: "no analysed log", 1: "its only log could not be analysed"}.get(n_failed)
                or f"none of its {n_failed} logs could be analysed")
    waiting = [s for s in series if s.status == "not assessed"]
    if waiting and all(s.baseline for s in waiting):
        have = max(len(s.values) for s in waiting)
        return f"its baseline is not complete yet ({have} of {waiting[0].baseline['wanted']} logs)"
    return "; ".join(dict.fromkeys(s.reason for s in waiting if s.reason)) or "nothing could be assessed"


def fleet_trends(history: Any, rigs: Sequence[str] | None = None, **kw: Any) -> list[RigTrend]:
    """The trend of every rig (or of ``rigs``); a rig whose rig file has a bad ``[limits]``
    entry is ``look at`` with the entry and what to do (:attr:`RigTrend.problem`), and the
    other rigs are assessed as usual."""
    out = []
    for r in rigs if rigs is not None else history.rigs():
        try:
            out.append(trend(history, r, **kw))
        except RigidError as e:  # a LimitsError: "<rig file>: <entry>: <what to do>"
            logs = history.logs(r)
            ok = logs[logs["status"] == "ok"]
            out.append(RigTrend(rig=r, series=(), status="look at", n_logs=int(len(ok)),
                                n_failed=int(len(logs) - len(ok)), problem=str(e),
                                first=str(ok["start_time"].iloc[0]) if len(ok) else "",
                                last=str(ok["start_time"].iloc[-1]) if len(ok) else ""))
    return out


def fleet_status(history: Any, rigs: Sequence[str] | None = None, **kw: Any) -> dict[str, str]:
    """Status of every rig (or of ``rigs``): ``{rig: "healthy" | "not assessed" | "look at" | "act"}``."""
    return {t.rig: t.status for t in fleet_trends(history, rigs, **kw)}
