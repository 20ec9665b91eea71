"""``summary_text``: the report in terminal lines (the CLI adds where the files went).

Complete: every flag and drift of the verdict is printed, ranked, each with its action; lines
are wrapped (never cut) to the terminal width.
"""

from __future__ import annotations

import shutil
import textwrap
from collections.abc import Mapping
from typing import Any

from rigid.report._format import value_std_text
from rigid.report._names import label_of, mode_names
from rigid.report._verdict import _point, fits_by_log, verdict

__all__ = ["summary_text", "KEY_PARAMETERS", "terminal_width"]

#: parameters shown in the summary when present (``verbose`` shows them all)
KEY_PARAMETERS = ("mass_kg", "stiffness_heave_N_per_m", "bulk_modulus_Pa", "friction_coulomb_left_N",
                  "friction_coulomb_right_N", "friction_coulomb_N", "leakage_internal_left_m5_per_Ns",
                  "leakage_internal_right_m5_per_Ns", "leakage_internal_m5_per_Ns")


def terminal_width(default: int = 100) -> int:
    """The terminal's width in characters (``default`` when not a terminal), at least 40."""
    return max(40, shutil.get_terminal_size((default, 24)).columns)


def _wrap(text: str, width: int, first: str, rest: str) -> list[str]:
    return textwrap.wrap(text, width, initial_indent=first, subsequent_indent=rest, break_on_hyphens=False,
                         break_long_words=False) or [first]


def _source_line(report: Mapping[str, Any]) -> str:
    src = report["source"]
    n_logs = len(src.get("logs") or [src])
    return (f"rigid report: {src['path']}" + (f" (+{n_logs - 1} more logs)" if n_logs > 1 else "")
            + f"  [{src['samples']} samples, {src['rate_hz'] or 0:.0f} Hz, {src['duration_s'] or 0:.1f} s]")


def _mode_lines(report: Mapping[str, Any]) -> list[str]:
    out = []
    for fam in ("mechanical", "integrated"):
        ms = (report.get("modes") or {}).get(fam) or []
        if ms:
            names = mode_names(fam, ms)
            parts = [label_of(n).replace(f"{fam} ", "").replace(" mode", "") + " "
                     + value_std_text(m["freq_hz"], m.get("freq_std_hz")) for n, m in zip(names, ms)]
            out.append(f"  {fam} modes [Hz]: " + ", ".join(parts))
    return out


def _parameter_lines(report: Mapping[str, Any], verbose: bool) -> list[str]:
    params = report.get("parameters") or {}
    shown = list(params) if verbose else [n for n in KEY_PARAMETERS if n in params]
    done: set[str] = set()
    lines = []

    def val(p: Mapping[str, Any]) -> str:
        return value_std_text(p["value"], p.get("std"))

    for n in shown:
        if n in done:
            continue
        pair = n.replace("_left", "_right") if "_left" in n else None
        if pair in shown:  # left and right on one line
            done |= {n, pair}
            lbl = label_of(n).replace(" left", " left/right")
            lines.append(f"  {lbl:30s} {val(params[n])} / {val(params[pair])} {params[n]['unit']}")
        else:
            done.add(n)
            unit = "" if params[n]["value"] is None else f" {params[n]['unit']}"
            lines.append(f"  {label_of(n):30s} {val(params[n])}{unit}")
    if len(params) > len(shown):
        lines.append(f"  ({len(params) - len(shown)} more parameters in the report; -v shows them)")
    return lines


def _window_line(report: Mapping[str, Any], v: Mapping[str, Any]) -> str:
    """The verdict's window; without a window, why there is none."""
    why = str(report.get("operating_window_reason") or "")
    if report.get("operating_window_hz") or not why:
        return f"  {v['window']}"
    return f"  No recommended operating window: {why}" + str(v["window"]).removeprefix("No recommended operating window")


def _tail_lines(report: Mapping[str, Any], v: Mapping[str, Any], verbose: bool, width: int) -> list[str]:
    lines = [_window_line(report, v)]
    by_log = fits_by_log(report)
    parts = []
    for lg, fit_of in by_log.items():  # every log of a joint run, each named
        fit = [(ch, e.get("nrmse")) for ch, e in fit_of.items()]
        worst = max((x for x in fit if x[1] is not None), key=lambda x: x[1], default=None)
        parts.append((f"{lg}: " if len(by_log) > 1 else "") + f"{len(fit)} channels"
                     + (f", worst NRMSE {worst[1]:.3f} ({worst[0]})" if worst else ""))
    if parts:
        lines += _wrap("fit: " + "; ".join(parts), width, "  ", "    ")
    h = report.get("health")
    if h and not h.get("refused"):
        sig = sum(bool(c.get("significant")) for c in (h.get("changes") or {}).values())
        lines.append(f"  health vs {h['baseline']}: {sig} significant change(s) of {len(h.get('changes') or {})} "
                     "compared")
    for f in report.get("data_faults") or []:  # a sensor fault, not the machine: what was done
        span = "" if f.get("t_start_s") is None else f" {f['t_start_s']:.2f}-{f['t_end_s']:.2f} s"
        chans = ", ".join(f.get("channels") or [f["channel"]])
        n = f.get("samples_changed")
        changed = "" if n is None else f" ({n} sample{'' if n == 1 else 's'} changed)"
        lines += _wrap(f"SENSOR FAULT: {f['kind']} in {chans}{span}: {f['action']}{changed}", width, "  ", "      ")
    warns = report.get("warnings") or []
    if verbose:
        for w in warns:
            lines += _wrap(w, width, "  warning: ", "    ")
    elif warns:
        lines.append(f"  notes from validation: {len(warns)} (in the report; -v prints them)")
    return lines


def _acquisition_lines(report: Mapping[str, Any], width: int) -> list[str]:
    """One line per corrected channel-group offset (``acquisition``); none when nothing was corrected."""
    lines: list[str] = []
    for o in (report.get("acquisition") or {}).get("offsets", []):
        if o.get("applied"):
            where = o["log"] + (f", {o['piece']}" if o.get("piece") else "")
            late = "behind" if o["offset_s"] > 0 else "ahead of"
            lines += _wrap(f"acquisition: {o['group']} channels {1e3 * abs(o['offset_s']):.2f} +- {1e3 * o['std_s']:.2f} "
                           f"ms {late} the displacements ({where}); corrected, the errors widened for a transducer lag",
                           width, "  ", "    ")
    return lines


def summary_text(report: Mapping[str, Any], *, width: int | None = None, quiet: bool = False,
                 verbose: bool = False) -> str:
    """A plain-text summary of ``report``.

    Parameters
    ----------
    report : mapping
        A ``rigid.report/1`` document.
    width : int, optional
        Wrap lines to this many characters (default: the terminal's width).
    quiet : bool
        Only the verdict: headline, every flag and drift with its action, the window.
    verbose : bool
        Also every parameter and every validation note.

    Notes
    -----
    A data problem puts ``Data problem: ...`` on the first line and prints no mode or parameter.
    Otherwise: source; verdict headline; modes with standard errors (named by degree of freedom);
    key parameters; flag counts; every verdict item, ranked, each with its action; operating
    window; fit; health; validation notes.
    """
    width = width or terminal_width()
    v = verdict(report)
    points = [_point(it) for it in v["items"]]
    if v["status"] == "data_problem":
        lines = _wrap(v["headline"], width, "", "  ")
        lines += [_source_line(report)] if not quiet else []
        for i, p in enumerate(points, 1):
            lines += _wrap(p, width, f"  {i}. ", "     ")
        lines.append("  The modes and parameters are withheld: fix the data, then analyse again.")
        return "\n".join(_fit_width(lines, width))
    lines = [] if quiet else [_source_line(report)]
    lines += _wrap(f"verdict: {v['headline']}", width, "  ", "    ")
    if not quiet:
        lines += _mode_lines(report) + _parameter_lines(report, verbose) + _acquisition_lines(report, width)
        # the headline's counts: a band raised by several logs of a joint run is one flag
        lines.append("  flags: " + ", ".join(f"{c} {s}" for s, c in v["flag_counts"].items()))
    for i, p in enumerate(points, 1):
        lines += _wrap(p, width, f"    {i}. ", "       ")
    lines += [_window_line(report, v)] if quiet else _tail_lines(report, v, verbose, width)
    return "\n".join(_fit_width(lines, width))


def _fit_width(lines: list[str], width: int) -> list[str]:
    """Wrap any line still wider than ``width`` under its own indentation (never cut)."""
    out = []
    for line in lines:
        if len(line) <= width:
            out.append(line)
            continue
        indent = " " * (len(line) - len(line.lstrip()))
        out += _wrap(line.strip(), width, indent, indent + "    ")
    return out
