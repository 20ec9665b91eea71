"""``summary_text``: the report in 10–20 terminal lines (the CLI adds where the files went)."""

from __future__ import annotations

import textwrap
from collections.abc import Mapping
from typing import Any

from rigid.report._names import label_of, ordinal
from rigid.report._verdict import verdict

__all__ = ["summary_text", "KEY_PARAMETERS"]

#: parameters shown in the summary when present (the rest are in the JSON/HTML)
KEY_PARAMETERS = ("mass_kg", "stiffness_heave_N_per_m", "bulk_modulus_Pa", "friction_coulomb_left_N",
                  "friction_coulomb_right_N", "friction_coulomb_N", "leakage_internal_left_m5_per_Ns",
                  "leakage_internal_right_m5_per_Ns", "leakage_internal_m5_per_Ns")


def _g(v: float) -> str:
    return f"{v:.5g}" if 1e-3 <= abs(v) < 1e6 else f"{v:.4g}"


def summary_text(report: Mapping[str, Any], *, width: int = 100) -> str:
    """A short plain-text summary of ``report``.

    Lines: source; verdict; modes with standard errors; key parameters; flag counts by
    severity; operating window; fit quality; health drifts (when a baseline was given).
    """
    src = report["source"]
    n_logs = len(src.get("logs") or [src])
    lines = [f"rigid report: {src['path']}" + (f" (+{n_logs - 1} more logs)" if n_logs > 1 else "")
             + f"  [{src['samples']} samples, {src['rate_hz'] or 0:.0f} Hz, {src['duration_s'] or 0:.1f} s]"]
    v = verdict(report)
    lines.append(f"  verdict: {v['headline']}")
    for fam in ("mechanical", "integrated"):
        ms = (report.get("modes") or {}).get(fam) or []
        if ms:
            parts = [f"{ordinal(i)} " + ("n/d" if m["freq_hz"] is None else
                     f"{m['freq_hz']:.3f}" + (f" ± {m['freq_std_hz']:.3f}" if m.get("freq_std_hz") is not None else ""))
                     for i, m in enumerate(ms, 1)]
            lines.append(f"  {fam} modes [Hz]: " + ", ".join(parts))
    params = report.get("parameters") or {}
    shown = [n for n in KEY_PARAMETERS if n in params]
    done: set[str] = set()

    def val(p: Mapping[str, Any]) -> str:
        if p["value"] is None:
            return "n/d"
        return _g(p["value"]) + (f" ± {p['std']:.2g}" if p.get("std") is not None else "")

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
        lines.append(f"  ({len(params) - len(shown)} more parameters in the report)")
    counts = {s: sum(b.get("severity") == s for b in report.get("bands") or []) for s in ("danger", "warning", "info")}
    lines.append("  flags: " + ", ".join(f"{c} {s}" for s, c in counts.items()))
    for p in v["points"][:3]:
        lines += textwrap.wrap(p, width, initial_indent="    - ", subsequent_indent="      ", max_lines=2,
                               placeholder=" …")
    lines.append(f"  {v['window']}")
    fit = [(ch, e.get("nrmse")) for ch, e in (report.get("fit") or {}).items()]
    if fit:
        worst = max((x for x in fit if x[1] is not None), key=lambda x: x[1], default=None)
        lines.append(f"  fit: {len(fit)} channels" + (f", worst NRMSE {worst[1]:.3f} ({worst[0]})" if worst else ""))
    h = report.get("health")
    if h:
        sig = sum(bool(c.get("significant")) for c in (h.get("changes") or {}).values())
        lines.append(f"  health vs {h['baseline']}: {sig} significant change(s), {len(h.get('flags') or [])} drift flag(s)")
    for f in report.get("data_faults") or []:  # a sensor fault, not the machine: what was done
        span = "" if f.get("t_start_s") is None else f" {f['t_start_s']:.2f}-{f['t_end_s']:.2f} s"
        lines.append(textwrap.fill(f"  SENSOR FAULT: {f['kind']} in {', '.join(f.get('channels') or [f['channel']])}"
                                   f"{span}: {f['action']}", width=100, subsequent_indent="      "))
    if report.get("warnings"):
        lines.append(f"  warnings: {len(report['warnings'])} (see the report)")
    return "\n".join(lines)
