"""Data problems: what is implausible in a log or in its identified numbers.

Two passes.  :func:`log_problems` looks at a loaded log before anything is estimated: the size
of the displacements, pressures and flows of the channels *without* a declared unit (a unit
that was lost: millimetres read as metres, bar read as pascal; a unit declared in the file's
header or the rig file's ``[units]`` table is trusted) and the sample rate against the commanded
frequencies (a time column in milliseconds read as seconds).  Such a problem touches every
number, so the log gets no result, only the problem.

:func:`result_problems` looks at the identified numbers.  A mass matrix that is not positive
definite or a mass of grams says the forces or units are wrong: a problem of the whole log.  A
bulk modulus that no oil has, a leakage, friction or spring stiffness negative beyond its
standard error, a mode above a quarter of the sample rate touch *that* value (and what is
computed from it): such a problem names its ``parameter`` or ``mode`` and
:func:`rigid.report.build.withhold_values` makes those values ``null`` with the reason; the
other values stay.

:func:`joint_problems` looks at the logs of a joint run identified one at a time
(:func:`rigid.joint.check_consistency`): logs that disagree on a parameter or a mode frequency
beyond their standard errors and beyond its relevance threshold are two states of the rig (a
log from another date, another rig state); blended, the numbers would describe neither, so the
joint run gets no result, only the disagreement and the advice to analyse the logs separately.

Each problem is ``{"kind": "units" | "sampling" | "physics" | "sensor" | "joint", "log": str,
"channel": str | None, "message": str, "fix": str}`` (plus ``"parameter"`` or ``"mode"`` for a
problem of one value, ``"disagreement"``, the parameter or mode-frequency name, for a joint
run's; ``sensor``: a dead command or a displacement gain error, see ``data_faults``);
:func:`problem_line` turns it into the one line the terminal shows.  The limits are module
constants, documented in ``docs/report.md``; a rig file's ``[plausibility]`` table sets the
ones that depend on the rig (:data:`PLAUSIBILITY_KEYS`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from rigid.parameters import BULK_MODULUS_POSSIBLE_PA, spec_of

if TYPE_CHECKING:  # pragma: no cover
    from rigid.io.sweeplog import SweepLog

__all__ = ["log_problems", "result_problems", "joint_problems", "area_problems", "problem_line", "log_wide", "Z_AMPLITUDE_MAX_M", "Z_AMPLITUDE_MIN_M",
           "Z_AMPLITUDE_MAX_1DOF_M", "PLAUSIBILITY_KEYS",
           "PRESSURE_PEAK_MIN_PA", "PRESSURE_PEAK_MAX_PA", "FLOW_PEAK_MAX_M3_PER_S", "SAMPLES_PER_CYCLE_MIN",
           "MASS_MIN_KG", "BULK_MODULUS_RANGE_PA", "MODE_RATE_FRACTION_MAX", "Z_BEYOND"]

#: half the peak-to-peak displacement above which a stroke is not a mold oscillator's [m]
Z_AMPLITUDE_MAX_M = 0.1
#: ... nor a 1-DoF drive's (a positioning drive or a press moves up to about a metre) [m]
Z_AMPLITUDE_MAX_1DOF_M = 2.0
#: ... and below which the cylinder does not move (or metres were labelled mm) [m]
Z_AMPLITUDE_MIN_M = 1e-5
#: a chamber pressure whose peak stays below 0.1 bar is not a loaded hydraulic chamber [Pa]
PRESSURE_PEAK_MIN_PA = 1e4
#: 10 000 bar: no servo cylinder runs at that [Pa]
PRESSURE_PEAK_MAX_PA = 1e9
#: 60 000 l/min [m^3/s]
FLOW_PEAK_MAX_M3_PER_S = 1.0
#: fewest samples per cycle of the highest commanded frequency: below it the rate cannot resolve
#: the excitation (the sampling theorem's 2, with a margin); a time column in ms read as seconds
#: gives a thousandth of that
SAMPLES_PER_CYCLE_MIN = 2.5
#: a mold and its table weigh tonnes; below this the forces or the units are wrong [kg]
MASS_MIN_KG = 1.0
#: the effective bulk modulus of hydraulic oil, aerated to stiff [Pa] (the registry's possible range)
BULK_MODULUS_RANGE_PA = BULK_MODULUS_POSSIBLE_PA
#: an identified mode above this fraction of the sample rate cannot be trusted
MODE_RATE_FRACTION_MAX = 0.25
#: "beyond its error": this many standard errors
Z_BEYOND = 3.0

#: the rig file's ``[plausibility]`` keys -> (what, the default of a 2-DoF and of a 1-DoF rig)
PLAUSIBILITY_KEYS: dict[str, tuple[str, float, float]] = {
    "stroke_max_m": ("largest plausible stroke amplitude [m]", Z_AMPLITUDE_MAX_M, Z_AMPLITUDE_MAX_1DOF_M),
    "stroke_min_m": ("smallest plausible stroke amplitude [m]", Z_AMPLITUDE_MIN_M, Z_AMPLITUDE_MIN_M),
    "pressure_peak_min_Pa": ("smallest plausible chamber pressure peak [Pa]", PRESSURE_PEAK_MIN_PA,
                             PRESSURE_PEAK_MIN_PA),
    "pressure_peak_max_Pa": ("largest plausible chamber pressure peak [Pa]", PRESSURE_PEAK_MAX_PA,
                             PRESSURE_PEAK_MAX_PA),
    "flow_peak_max_m3_per_s": ("largest plausible flow peak [m3/s]", FLOW_PEAK_MAX_M3_PER_S, FLOW_PEAK_MAX_M3_PER_S),
    "mass_min_kg": ("smallest plausible moving mass [kg]", MASS_MIN_KG, MASS_MIN_KG),
}

_UNIT_FIX = "declare the channel's unit in the file's header (e.g. {ch} [{u}]) or in the rig file's [units] table"


def _problem(kind: str, log: str, channel: str | None, message: str, fix: str, **of: str) -> dict[str, Any]:
    """One problem; ``of``: ``parameter=name`` or ``mode="family index"`` for a problem of one value."""
    return {"kind": kind, "log": log, "channel": channel, "message": message, "fix": fix, **of}


def log_wide(p: Mapping[str, Any]) -> bool:
    """Whether problem ``p`` touches the whole log (else only its ``parameter`` or ``mode``)."""
    return "parameter" not in p and "mode" not in p


def problem_line(p: Mapping[str, Any]) -> str:
    """``"<log>: channel <ch>: <message>; <fix>"`` in one line."""
    where = f"{p['log']}: " + (f"channel {p['channel']}: " if p.get("channel") else "")
    return f"{where}{p['message']}" + (f"; {p['fix']}" if p.get("fix") else "")


def plausibility(log: "SweepLog") -> dict[str, float]:
    """The plausibility limits of ``log``'s rig: the defaults of its degrees of freedom
    (:data:`PLAUSIBILITY_KEYS`), overridden by its rig file's ``[plausibility]`` table.

    Raises
    ------
    RigFileError
        An entry that is not one of the keys or not a positive number.
    """
    from rigid.exceptions import RigFileError

    out = {k: one_dof if log.dof == 1 else two_dof for k, (_, two_dof, one_dof) in PLAUSIBILITY_KEYS.items()}
    table = (log.rig.extra.get("plausibility") if log.rig is not None else None) or {}
    where = log.source.path if log.rig is None else "the rig file"
    if not isinstance(table, Mapping):
        raise RigFileError(where, "[plausibility] must be a table", "e.g. stroke_max_m = 0.5")
    for k, v in table.items():
        if k not in PLAUSIBILITY_KEYS:
            raise RigFileError(where, f"[plausibility] unknown key {k!r}", f"valid keys: {', '.join(PLAUSIBILITY_KEYS)}")
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not 0 < float(v) < float("inf"):
            raise RigFileError(where, f"[plausibility] {k} = {v!r} must be a positive number", PLAUSIBILITY_KEYS[k][0])
        out[k] = float(v)
    return out


def _unit_problems(log: "SweepLog") -> list[dict[str, Any]]:
    """The size of each displacement, pressure and flow *without a declared unit* against the
    rig's plausible range (a declared unit is trusted)."""
    from rigid.io.sweeplog import CHANNEL_QUANTITY

    lim = plausibility(log)
    machine = "a 1-DoF drive" if log.dof == 1 else "a mold oscillator"
    out = []
    for ch in log.channels:
        q = CHANNEL_QUANTITY.get(ch)
        if q not in ("length", "pressure", "flow") or log.units.get(ch):
            continue
        x = log.channel(ch)
        x = x[np.isfinite(x)]
        if x.size == 0:
            continue
        if q == "length" and not ch.startswith("z_ref"):
            amp = 0.5 * float(np.ptp(x))
            if amp > lim["stroke_max_m"]:
                out.append(_problem("units", log.name, ch, f"the stroke is ±{amp:.3g} m, implausible for {machine} "
                                    "(millimetres read as metres?)", _UNIT_FIX.format(ch=ch, u="mm")
                                    + " (or [plausibility] stroke_max_m for a longer stroke)"))
            elif amp < lim["stroke_min_m"]:
                out.append(_problem("units", log.name, ch, f"the stroke is ±{amp:.2g} m: the cylinder hardly moves "
                                    "(metres labelled as mm, or no excitation)", _UNIT_FIX.format(ch=ch, u="m")))
        peak = float(np.max(np.abs(x)))
        if q == "pressure" and peak < lim["pressure_peak_min_Pa"]:
            out.append(_problem("units", log.name, ch, f"the pressure peaks at {peak:.3g} Pa, implausible for a "
                                "hydraulic chamber (bar read as pascal?)", _UNIT_FIX.format(ch=ch, u="bar")))
        elif q == "pressure" and peak > lim["pressure_peak_max_Pa"]:
            out.append(_problem("units", log.name, ch, f"the pressure peaks at {peak:.3g} Pa (> 10 000 bar)",
                                _UNIT_FIX.format(ch=ch, u="Pa")))
        elif q == "flow" and peak > lim["flow_peak_max_m3_per_s"]:
            out.append(_problem("units", log.name, ch, f"the flow peaks at {peak:.3g} m3/s (l/min read as m3/s?)",
                                _UNIT_FIX.format(ch=ch, u="l/min")))
    return out


def command_top_hz(x: np.ndarray, rate_hz: float, *, power: float = 0.99) -> float | None:
    """The highest frequency a command holds [Hz]: where its power spectrum (a periodogram of
    the whole log, mean removed) has gathered ``power`` of the total; None for a constant
    command.  A spectrum, not zero crossings: a multisine crosses its mean at every sample
    without holding such frequencies."""
    from scipy.signal import periodogram

    s = np.asarray(x, dtype=float)
    if s.size < 16 or not np.isfinite(s).all() or not float(np.ptp(s)) > 0:
        return None
    f, pxx = periodogram(s, fs=rate_hz, window="hann", detrend="constant")
    c = np.cumsum(pxx[1:])
    if not c.size or not c[-1] > 0:
        return None
    return float(f[1:][int(np.searchsorted(c, power * c[-1]))])


def _rate_problems(log: "SweepLog") -> list[dict[str, Any]]:
    ch = next((c for c in ("z_ref", "z_ref_left", "z", "z_left") if log.has(c)), None)
    rate = log.rate_hz
    if ch is None or not np.isfinite(rate) or rate <= 0:
        return []
    f = command_top_hz(log.channel(ch), rate)
    if f is None or rate >= SAMPLES_PER_CYCLE_MIN * f:
        return []
    return [_problem("sampling", log.name, "t", f"{rate:.3g} Hz is too low a sample rate for the sweep, which reaches "
                     f"{f:.3g} Hz in {ch} (fewer than {SAMPLES_PER_CYCLE_MIN:g} samples per cycle: the rate cannot "
                     "resolve it; a time column in ms read as seconds?)", "check the time column's unit (e.g. "
                     f"t [ms]) or record at {SAMPLES_PER_CYCLE_MIN * f:.0f} Hz or more")]


def log_problems(log: "SweepLog") -> list[dict[str, Any]]:
    """What is implausible in a loaded log before any estimation (units, sample rate)."""
    return _unit_problems(log) + _rate_problems(log)


def _beyond_below(p: Mapping[str, Any], limit: float) -> bool:
    """The value is below ``limit`` by more than :data:`Z_BEYOND` standard errors."""
    v, s = p.get("value"), p.get("std")
    return v is not None and v + Z_BEYOND * (s or 0.0) < limit


#: what to check when the mass matrix comes out negative: the channels the forces came from
SIGN_CHECK_PRESSURES = "check the sign of the pressures (chambers A and B swapped?) and the piston areas"
SIGN_CHECK_FORCE = "check the sign of the force channel (load cell) against the displacement's"


def _param_problems(params: Mapping[str, Mapping[str, Any]], name: str, mass_min_kg: float = MASS_MIN_KG,
                    *, load_cell: bool = False) -> list[dict[str, Any]]:
    from rigid.report._format import value_std_text
    from rigid.report._names import label_of

    out = []
    for n, p in params.items():
        v, s = p.get("value"), p.get("std")
        if v is None:
            continue
        spec = spec_of(n)
        if spec is None:
            continue
        shown = f"{label_of(n)} = {value_std_text(v, s)} {p.get('unit', '')}".rstrip()
        possible = spec.possible_range
        if spec.quantity in ("mass", "inertia") and v <= 0:
            out.append(_problem("physics", name, None, f"{shown}: the mass matrix is not positive definite",
                                SIGN_CHECK_FORCE if load_cell else SIGN_CHECK_PRESSURES))
        elif spec.quantity == "mass" and _beyond_below(p, mass_min_kg):
            units = "the force in kN read as N?" if load_cell else "pressures in bar read as pascal?"
            out.append(_problem("physics", name, None, f"{shown}: a mass of grams, not a mold ({units} "
                                "displacements in mm read as metres?)",
                                "check the units of every channel (or [plausibility] mass_min_kg for a light rig)"))
        elif possible is not None and (_beyond_below(p, possible[0]) or v - Z_BEYOND * (s or 0.0) > possible[1]):
            out.append(_problem("physics", name, None, f"{shown}: no hydraulic oil has this bulk modulus "
                                "(0.1 kbar to 100 kbar)", "check the pressure and flow units and the chamber volumes",
                                parameter=n))
        elif spec.non_negative and spec.quantity != "hydraulic_stiffness" and _beyond_below(p, 0.0):
            # (a hydraulic stiffness is its bulk modulus's: judged there)
            check = ("the sign of the force channel (load cell)" if load_cell else
                     "the chamber assignment (A/B), the sign of the flows and the piston areas")
            out.append(_problem("physics", name, None, f"{shown}: negative beyond its standard error",
                                f"a direction the excitation barely moves, or check {check}", parameter=n))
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
    load_cell = all(lg.dof == 1 and lg.has("force") and not (lg.has("p_a") and lg.has("p_b")) for lg in logs)
    out = _param_problems(parameters, name, min(plausibility(lg)["mass_min_kg"] for lg in logs), load_cell=load_cell)
    rate = min(lg.rate_hz for lg in logs)
    for fam in ("mechanical", "integrated"):
        for i, m in enumerate(modes.get(fam) or []):
            f = m.get("freq_hz")
            if f is not None and np.isfinite(rate) and f > MODE_RATE_FRACTION_MAX * rate:
                out.append(_problem("sampling", name, "t", f"the {fam} {m.get('dof', '')} mode at {f:.3g} Hz is above "
                                    f"a quarter of the sample rate ({rate:.3g} Hz)",
                                    f"record at {f / MODE_RATE_FRACTION_MAX:.0f} Hz or more", mode=f"{fam} {i}"))
    return out


def _in_eng(name: str, value: float, std: float) -> str:
    """``value ± std`` in the parameter's engineering unit (a mode frequency in Hz)."""
    from rigid.report._format import value_std_text
    from rigid.report._names import unit_of

    spec = spec_of(name)
    if spec is None:
        return f"{value_std_text(value, std)} {unit_of(name)}".rstrip()
    return f"{value_std_text(spec.to_eng(value), spec.to_eng(std))} {spec.eng_unit}"


def area_problems(logs: Sequence["SweepLog"], checks: Sequence[Any]) -> list[dict[str, Any]]:
    """The rig file's piston areas the dynamic force balance contradicts (the
    :class:`rigid.identify.areas.AreaCheck` that ``contradicts``): a problem of the whole log,
    naming the cylinder (every force, the mass and the friction rest on the areas)."""
    name = logs[0].name if len(logs) == 1 else f"{logs[0].name} (+{len(logs) - 1} more)"
    dof = logs[0].dof
    out = []
    for c in checks:
        if not c.contradicts:
            continue
        sides = ("left", "right") if c.side == "both" else (c.side,)
        table = " and ".join(f"[cylinder.{s}]" for s in sides) if dof == 2 else "[cylinder]"
        channels = ", ".join(f"p_{s}_{ch}" if dof == 2 else f"p_{ch}" for s in sides for ch in ("a", "b"))
        out.append(_problem("physics", name, channels, c.message,
                            f"give each chamber's piston area under {table} (a single-rod cylinder: "
                            "piston_area_a_m2 and piston_area_b_m2, or bore_m with rod_a_m or rod_b_m), "
                            "or check that chambers A and B are logged as named"))
    return out


def joint_problems(joint: Mapping[str, Any] | None) -> list[dict[str, Any]]:
    """The disagreements of a joint run as data problems of the whole run, one per parameter or
    mode frequency, naming every log involved with its value ± standard error and start time.

    ``joint`` is the ``"joint"`` record of :func:`rigid.joint.check_consistency` (``{}`` or None
    for a single log: no problem).
    """
    from rigid.report._names import label_of, relevance_of

    by_name: dict[str, list[Mapping[str, Any]]] = {}
    for e in (joint or {}).get("inconsistent") or []:
        by_name.setdefault(str(e["parameter"]), []).append(e)
    out = []
    for name, pairs in by_name.items():
        seen: dict[str, tuple[float, float, str]] = {}
        for e in pairs:
            for lg, v, sd, t in zip(e["logs"], e["values"], e["stds"], e.get("start_times") or ("", "")):
                seen.setdefault(str(lg), (float(v), float(sd), str(t or "")))
        order = [str(n) for n in (joint or {}).get("logs") or []]
        names = sorted(seen, key=lambda n: order.index(n) if n in order else len(order))  # the analysis's order
        logs = ", ".join(f"{lg}{f' (started {seen[lg][2]})' if seen[lg][2] else ''} {_in_eng(name, *seen[lg][:2])}"
                         for lg in names)
        worst = max(pairs, key=lambda e: abs(float(e["z"])))
        out.append(_problem(
            "joint", ", ".join(names[:-1]) + " and " + names[-1], None,
            f"the logs disagree on {label_of(name)} beyond their errors: {logs} (x{float(worst['ratio']):.2f}, "
            f"z = {float(worst['z']):.1f}); they are not one rig in one state (another date? a repair?), and "
            "values blended from " + ("both would describe neither" if len(names) == 2 else "them would describe none"),
            "analyse them separately (the older log first, then the newer one with --baseline OLD.json)",
            disagreement=name))
    return sorted(out, key=lambda p: -max(abs(float(e["ratio"]) - 1) / relevance_of(str(e["parameter"]))
                                          for e in by_name[p["disagreement"]]))
