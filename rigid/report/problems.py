"""Data problems: a log whose units or physics are implausible gets no result, only the problem.

Two passes.  :func:`log_problems` looks at a loaded log before anything is estimated: the size
of the displacements, pressures and flows (a unit that was lost or mislabelled: millimetres read
as metres, bar read as pascal) and the sample rate against the commanded frequencies (a time
column in milliseconds read as seconds).  :func:`result_problems` looks at the identified numbers:
a mass matrix that is not positive definite, a mass of grams, a bulk modulus that no oil has,
leakage, friction or spring stiffness negative beyond its standard error, a mode above a quarter
of the sample rate.

Each problem is ``{"kind": "units" | "sampling" | "physics" | "sensor", "log": str, "channel": str | None,
"message": str, "fix": str}``; :func:`problem_line` turns it into the one line the terminal shows.
The limits are module constants, documented in ``docs/report.md``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    from rigid.io.sweeplog import SweepLog

__all__ = ["log_problems", "result_problems", "problem_line", "Z_AMPLITUDE_MAX_M", "Z_AMPLITUDE_MIN_M",
           "PRESSURE_PEAK_MIN_PA", "PRESSURE_PEAK_MAX_PA", "FLOW_PEAK_MAX_M3_PER_S", "SAMPLES_PER_CYCLE_MIN",
           "MASS_MIN_KG", "BULK_MODULUS_RANGE_PA", "MODE_RATE_FRACTION_MAX", "Z_BEYOND"]

#: half the peak-to-peak displacement above which a stroke is not a mold oscillator's [m]
Z_AMPLITUDE_MAX_M = 0.1
#: ... and below which the cylinder does not move (or metres were labelled mm) [m]
Z_AMPLITUDE_MIN_M = 1e-5
#: a chamber pressure whose peak stays below 0.1 bar is not a loaded hydraulic chamber [Pa]
PRESSURE_PEAK_MIN_PA = 1e4
#: 10 000 bar: no servo cylinder runs at that [Pa]
PRESSURE_PEAK_MAX_PA = 1e9
#: 60 000 l/min [m^3/s]
FLOW_PEAK_MAX_M3_PER_S = 1.0
#: fewest samples per cycle of the highest commanded frequency
SAMPLES_PER_CYCLE_MIN = 10.0
#: a mold and its table weigh tonnes; below this the forces or the units are wrong [kg]
MASS_MIN_KG = 1.0
#: the effective bulk modulus of hydraulic oil, aerated to stiff [Pa]
BULK_MODULUS_RANGE_PA = (1e7, 1e10)
#: an identified mode above this fraction of the sample rate cannot be trusted
MODE_RATE_FRACTION_MAX = 0.25
#: "beyond its error": this many standard errors
Z_BEYOND = 3.0

#: identified quantities that cannot be negative (the coupling stiffness can)
_NON_NEGATIVE = ("leakage", "friction_coulomb", "stiffness_heave", "stiffness_pitch")
_UNIT_FIX = "declare the channel's unit in the file's header (e.g. {ch} [{u}]) or in the rig file's [units] table"


def _problem(kind: str, log: str, channel: str | None, message: str, fix: str) -> dict[str, Any]:
    return {"kind": kind, "log": log, "channel": channel, "message": message, "fix": fix}


def problem_line(p: Mapping[str, Any]) -> str:
    """``"<log>: channel <ch>: <message>; <fix>"`` in one line."""
    where = f"{p['log']}: " + (f"channel {p['channel']}: " if p.get("channel") else "")
    return f"{where}{p['message']}" + (f"; {p['fix']}" if p.get("fix") else "")


def _unit_problems(log: "SweepLog") -> list[dict[str, Any]]:
    from rigid.io.sweeplog import CHANNEL_QUANTITY

    out = []
    for ch in log.channels:
        q = CHANNEL_QUANTITY.get(ch)
        if q not in ("length", "pressure", "flow"):
            continue
        x = log.channel(ch)
        x = x[np.isfinite(x)]
        if x.size == 0:
            continue
        if q == "length" and not ch.startswith("z_ref"):
            amp = 0.5 * float(np.ptp(x))
            if amp > Z_AMPLITUDE_MAX_M:
                out.append(_problem("units", log.name, ch, f"the stroke is ±{amp:.3g} m, implausible for a mold "
                                    "oscillator (millimetres read as metres?)", _UNIT_FIX.format(ch=ch, u="mm")))
            elif amp < Z_AMPLITUDE_MIN_M:
                out.append(_problem("units", log.name, ch, f"the stroke is ±{amp:.2g} m: the cylinder hardly moves "
                                    "(metres labelled as mm, or no excitation)", _UNIT_FIX.format(ch=ch, u="m")))
        peak = float(np.max(np.abs(x)))
        if q == "pressure" and peak < PRESSURE_PEAK_MIN_PA:
            out.append(_problem("units", log.name, ch, f"the pressure peaks at {peak:.3g} Pa, implausible for a "
                                "hydraulic chamber (bar read as pascal?)", _UNIT_FIX.format(ch=ch, u="bar")))
        elif q == "pressure" and peak > PRESSURE_PEAK_MAX_PA:
            out.append(_problem("units", log.name, ch, f"the pressure peaks at {peak:.3g} Pa (> 10 000 bar)",
                                _UNIT_FIX.format(ch=ch, u="Pa")))
        elif q == "flow" and peak > FLOW_PEAK_MAX_M3_PER_S:
            out.append(_problem("units", log.name, ch, f"the flow peaks at {peak:.3g} m3/s (l/min read as m3/s?)",
                                _UNIT_FIX.format(ch=ch, u="l/min")))
    return out


def command_top_hz(x: np.ndarray, rate_hz: float) -> float | None:
    """The highest frequency a swept signal reaches [Hz] (95th percentile of the half-period
    frequencies between crossings of its median, with a hysteresis of 0.3 standard deviations)."""
    s = x - np.median(x)
    a = float(np.std(s))
    if not np.isfinite(a) or a == 0:
        return None
    lab = np.where(s > 0.3 * a, 1, np.where(s < -0.3 * a, -1, 0))
    idx = np.flatnonzero(lab)
    if idx.size < 3:
        return None
    change = idx[1:][np.diff(lab[idx]) != 0]
    if change.size < 3:
        return None
    half = np.diff(change) / rate_hz
    return float(np.percentile(1.0 / (2.0 * half), 95))


def _rate_problems(log: "SweepLog") -> list[dict[str, Any]]:
    ch = next((c for c in ("z_ref", "z_ref_left", "z", "z_left") if log.has(c)), None)
    rate = log.rate_hz
    if ch is None or not np.isfinite(rate) or rate <= 0:
        return []
    f = command_top_hz(log.channel(ch), rate)
    if f is None or rate >= SAMPLES_PER_CYCLE_MIN * f:
        return []
    return [_problem("sampling", log.name, "t", f"{rate:.3g} Hz is too low a sample rate for the sweep, which reaches "
                     f"{f:.3g} Hz in {ch} (fewer than {SAMPLES_PER_CYCLE_MIN:.0f} samples per cycle; a time column in "
                     "ms read as seconds?)", "check the time column's unit (e.g. t [ms]) or record at "
                     f"{SAMPLES_PER_CYCLE_MIN * f:.0f} Hz or more")]


def log_problems(log: "SweepLog") -> list[dict[str, Any]]:
    """What is implausible in a loaded log before any estimation (units, sample rate)."""
    return _unit_problems(log) + _rate_problems(log)


def _beyond_below(p: Mapping[str, Any], limit: float) -> bool:
    """The value is below ``limit`` by more than :data:`Z_BEYOND` standard errors."""
    v, s = p.get("value"), p.get("std")
    return v is not None and v + Z_BEYOND * (s or 0.0) < limit


def _param_problems(params: Mapping[str, Mapping[str, Any]], name: str) -> list[dict[str, Any]]:
    from rigid.report._format import value_std_text
    from rigid.report._names import label_of

    out = []
    for n, p in params.items():
        v, s = p.get("value"), p.get("std")
        if v is None:
            continue
        shown = f"{label_of(n)} = {value_std_text(v, s)} {p.get('unit', '')}".rstrip()
        if n.startswith(("mass", "inertia")) and v <= 0:
            out.append(_problem("physics", name, None, f"{shown}: the mass matrix is not positive definite",
                                "check the sign of the pressures (chambers A and B swapped?) and the piston areas"))
        elif n.startswith("mass") and _beyond_below(p, MASS_MIN_KG):
            out.append(_problem("physics", name, None, f"{shown}: a mass of grams, not a mold (pressures in bar read "
                                "as pascal? displacements in mm read as metres?)", "check the units of every channel"))
        elif n.startswith("bulk_modulus") and (_beyond_below(p, BULK_MODULUS_RANGE_PA[0])
                                               or v - Z_BEYOND * (s or 0.0) > BULK_MODULUS_RANGE_PA[1]):
            out.append(_problem("physics", name, None, f"{shown}: no hydraulic oil has this bulk modulus "
                                "(0.1 kbar to 100 kbar)", "check the pressure and flow units and the chamber volumes"))
        elif n.startswith(_NON_NEGATIVE) and _beyond_below(p, 0.0):
            out.append(_problem("physics", name, None, f"{shown}: negative beyond its standard error",
                                "check the chamber assignment (A/B), the sign of the flows and the piston areas"))
    return out


def result_problems(logs: Sequence["SweepLog"], parameters: Mapping[str, Mapping[str, Any]],
                    modes: Mapping[str, Sequence[Mapping[str, Any]]]) -> list[dict[str, Any]]:
    """What is physically implausible in the identified numbers.

    Parameters
    ----------
    logs : sequence of SweepLog
        The analysed logs (names and sample rates).
    parameters : mapping
        ``{name: {"value", "std", "unit"}}`` as in the report (SI).
    modes : mapping
        ``{"mechanical": [mode, ...], "integrated": [...]}`` as in the report.
    """
    name = logs[0].name if len(logs) == 1 else f"{logs[0].name} (+{len(logs) - 1} more)"
    out = _param_problems(parameters, name)
    rate = min(lg.rate_hz for lg in logs)
    for fam in ("mechanical", "integrated"):
        for m in modes.get(fam) or []:
            f = m.get("freq_hz")
            if f is not None and np.isfinite(rate) and f > MODE_RATE_FRACTION_MAX * rate:
                out.append(_problem("sampling", name, "t", f"the {fam} {m.get('dof', '')} mode at {f:.3g} Hz is above "
                                    f"a quarter of the sample rate ({rate:.3g} Hz)",
                                    f"record at {f / MODE_RATE_FRACTION_MAX:.0f} Hz or more"))
    return out
