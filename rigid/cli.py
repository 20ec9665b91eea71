"""The ``rigid`` command line (docs/contract.md section 3).  Thin: it parses arguments, calls the
stages and turns every :class:`~rigid.exceptions.RigidError` into one line on stderr.

Exit status: 0 success, 1 an input that cannot be analysed (or a data problem), 2 bad usage,
3 an internal error (a bug in rigid: please report it), 4 ``rigid analyze --fail-on LEVEL``: the
verdict reached LEVEL (``rigid batch``/``trend``/``fleet``: a rig is not healthy).
"""

from __future__ import annotations

import argparse
import datetime as _dt
import difflib
import json
import math
import os
import re
import sys
import time
import typing
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from rigid.exceptions import RigidError

if TYPE_CHECKING:  # pragma: no cover
    from rigid.model import Oscillator1DoF, Oscillator2DoF

__all__ = ["main", "build_parser", "reached", "FAIL_ON", "EXIT_OK", "EXIT_INPUT", "EXIT_USAGE", "EXIT_INTERNAL",
           "EXIT_REACHED"]

#: exit status: success; input that cannot be analysed or a data problem; bad usage; internal error;
#: the verdict reached ``rigid analyze --fail-on`` (as ``rigid trend``'s "not healthy")
EXIT_OK, EXIT_INPUT, EXIT_USAGE, EXIT_INTERNAL, EXIT_REACHED = 0, 1, 2, 3, 4


class UsageError(RigidError):
    """Bad command-line usage (exit status 2)."""


_LEN = {"m": 1.0, "mm": 1e-3, "um": 1e-6, "µm": 1e-6}


def _length(text: str, *, default_unit: str = "mm") -> float:
    """'6', '6mm', '0.006m', '600um' -> metres (plain numbers are in ``default_unit``)."""
    m = re.fullmatch(r"\s*([-+0-9.eE]+)\s*([a-zµ]*)\s*", text)
    if not m:
        raise UsageError(f"cannot read length {text!r}; write e.g. 6mm or 0.006m")
    unit = m.group(2) or default_unit
    if unit not in _LEN:
        raise UsageError(f"unknown length unit {unit!r} in {text!r}; use m, mm or um")
    try:
        v = float(m.group(1)) * _LEN[unit]
    except ValueError:
        raise UsageError(f"cannot read length {text!r}") from None
    if not math.isfinite(v) or v <= 0:
        raise UsageError(f"length {text!r} must be positive")
    return v


def _range_hz(text: str) -> tuple[float, float]:
    try:
        a, b = (float(x) for x in text.split(":"))
    except ValueError:
        raise UsageError(f"--sweep {text!r}: expected F0:F1 in Hz, e.g. 1:7") from None
    if not (math.isfinite(a) and math.isfinite(b) and a > 0 and b > 0):
        raise UsageError(f"--sweep {text!r}: frequencies must be positive")
    return a, b


def _positive(text: str, what: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise UsageError(f"{what} {text!r} is not a number") from None
    if not (math.isfinite(v) and v > 0):
        raise UsageError(f"{what} must be positive, not {text!r}")
    return v


def _model(args: argparse.Namespace):  # noqa: ANN202 - an Oscillator; rigid.model is imported inside (CLI start-up)
    from rigid.model import get_preset
    from rigid.model.paramfile import read_params

    if args.preset:
        return get_preset(args.preset)
    return read_params(args.params)


# -- commands -------------------------------------------------------------------------------
def cmd_presets(args: argparse.Namespace) -> int:
    from rigid.model import get_preset, list_presets, modes

    for name, doc in list_presets():
        ms = modes(get_preset(name))
        freqs = ", ".join(f"{m.freq_hz:.3f}" for m in ms.mechanical) or "-"
        ints = ", ".join(f"{m.freq_hz:.3f}" for m in ms.integrated)
        print(f"{name:<18} {doc}")
        print(f"{'':<18} mechanical [Hz]: {freqs}; integrated [Hz]: {ints}")
    return 0


def cmd_modes(args: argparse.Namespace) -> int:
    if args.from_report:
        return _modes_from_report(args)
    from rigid.model import modes

    osc = _model(args)
    ms = modes(osc)
    if args.json:
        print(json.dumps(ms.to_json(), indent=2))
    else:
        print(f"model {osc.name} ({osc.dof}-DoF)")
        print(ms.summary())
    return 0


def _modes_from_report(args: argparse.Namespace) -> int:
    path = args.from_report
    try:
        report = json.loads(Path(path).read_text(encoding="utf-8"))
        modes_json = report["modes"]
    except OSError as e:
        raise UsageError(f"{path}: cannot read ({e.strerror or e})") from None
    except (ValueError, KeyError, TypeError, RecursionError):
        from rigid.exceptions import SweepFormatError

        raise SweepFormatError(path, "not a rigid report (no \"modes\")", "pass a report written by rigid analyze") from None
    if args.json:
        print(json.dumps({"modes": modes_json}, indent=2))
    else:
        from rigid.report._format import std_text

        for kind in ("mechanical", "integrated"):
            for m in modes_json.get(kind, []):
                f, s = m.get("freq_hz"), m.get("freq_std_hz")
                txt = (f"{f:9.4f} Hz" + (f" ± {std_text(s)}" if s is not None else "") if f is not None
                       else f"   (none)   {m.get('reason', '')}")
                print(f"{kind:>10} {m.get('dof', '?'):<5}: {txt}")
    return 0


def rig_for(osc: Oscillator1DoF | Oscillator2DoF) -> dict:
    """The rig file (docs/contract.md section 2) describing a model's test rig
    (:func:`rigid.model.testrig.rig_tables`)."""
    from rigid.model.testrig import rig_tables

    return rig_tables(osc)


def cmd_simulate(args: argparse.Namespace) -> int:
    from rigid.io import SweepLog, format_of, log_stem, rig_from_dict, save_sweep, write_rig
    from rigid.model import LinearChirp, LogChirp, SensorNoise, SteppedSine, modes, simulate
    from rigid.model.paramfile import write_params

    _not_stdout(args.output, "-o")
    out = Path(args.output)
    try:
        fmt = format_of(out)
    except RigidError:
        fmt = ""
    if fmt in ("", "xlsx"):  # an .xlsx workbook is read as a log, never written
        raise UsageError(f"-o {out}: {'unknown log format' if not fmt else '.xlsx is an input format only (read, never written)'}; "
                         "use .csv, .csv.gz, .parquet, .mcap, .mf4 or .tdms")
    stem = log_stem(out)
    rig_path = out.with_name(stem + ".rig.toml")
    truth_path = out.with_name(stem + ".truth.toml")
    _refuse_clobber({"-o": out, "the rig file written beside it": rig_path, "the truth file": truth_path},
                    {"the parameter file (--params)": args.params})
    start = _start_time(args.start_time, out) if args.start_time is not None else None
    rig_name = _rig_name(args.rig_name) if args.rig_name is not None else None
    osc = _model(args)
    f0, f1 = _range_hz(args.sweep)
    stroke = _length(args.stroke)
    duration = _positive(args.duration, "--duration")
    rate = _positive(args.rate, "--rate")
    exc: LinearChirp | LogChirp | SteppedSine
    if args.sweep_type == "linear":
        exc = LinearChirp(f0_hz=f0, f1_hz=f1, duration_s=duration, stroke_m=stroke)
    elif args.sweep_type == "log":
        exc = LogChirp(f0_hz=f0, f1_hz=f1, duration_s=duration, stroke_m=stroke)
    else:
        n = max(2, int(round(duration / _positive(args.dwell, "--dwell"))))
        freqs = tuple(f0 + (f1 - f0) * i / (n - 1) for i in range(n))
        exc = SteppedSine(freqs_hz=freqs, dwell_s=duration / n, stroke_m=stroke)
    if osc.dof == 1 and args.excitation == "pitch":
        raise UsageError("--excitation pitch needs a 2-DoF model")
    noise = SensorNoise() if args.noise else None
    res = simulate(osc, exc, mode=args.excitation, rate_hz=rate, order=args.order, noise=noise,
                   seed=args.seed, flows=not args.no_flows, force=args.force)
    tables = rig_for(osc)
    if rig_name is not None:
        tables["rig"]["name"] = rig_name
    rig = rig_from_dict(tables)
    save_sweep(SweepLog(data=res.table, rig=rig), out, format=fmt)
    if start is not None:
        from rigid._start_stamp import stamp_start_time

        stamp_start_time(out, fmt, start)
    if not rig_path.exists() or fmt not in ("csv", "csv.gz"):
        write_rig(rig, rig_path)
    ms = modes(osc)
    truth_modes = {kind: {f"{kind}_{i + 1}_hz": m.freq_hz for i, m in enumerate(getattr(ms, kind))}
                   for kind in ("mechanical", "integrated")}
    sim = {"excitation": exc.describe(), "mode": args.excitation, "rate_hz": rate, "order": args.order,
           "seed": args.seed if noise is not None else -1, "noise": bool(noise), "flows": not args.no_flows,
           "command": " ".join(["rigid simulate", *sys.argv[2:]]) if sys.argv[1:2] == ["simulate"] else ""}
    write_params(osc, truth_path, extra={"modes": truth_modes, "simulation": sim},
                 header=f"truth of {out.name}: the parameters and modes used (rigid simulate; SI units)")
    print(f"wrote {out} ({len(res.table)} samples, {exc.describe()}), {rig_path.name}, {truth_path.name}")
    if args.preset:
        from rigid.model.presets import preset_note

        note = preset_note(args.preset)
        if note:
            print(f"note: {args.preset} is {note}")
    return 0


def _start_time(text: str, out: Path) -> _dt.datetime:
    """``--start-time``: ISO 8601 (``2026-06-01T08:00:00+02:00``, ``...Z``; no offset: UTC)."""
    from rigid._atomic import special_target
    from rigid.io._start_time import parse_start_time

    iso = parse_start_time(text)
    if not iso:
        raise UsageError(f"--start-time {text!r}: not an ISO 8601 time; write e.g. 2026-06-01T08:00:00+02:00")
    if special_target(out):
        raise UsageError(f"--start-time: -o {out} is not a regular file; the time is written into the file")
    return _dt.datetime.fromisoformat(iso)


def _rig_name(text: str) -> str:
    """``--rig-name``: the ``[rig] name`` (what ``rigid batch`` and ``rigid trend`` group by)."""
    name = text.strip()
    if not name or any(not c.isprintable() for c in name):
        raise UsageError(f"--rig-name {text!r}: give a non-empty name of printable characters")
    return name


def _progress(enabled: bool):  # noqa: ANN202 - returns the ``say`` callback defined inside
    t0 = time.perf_counter()

    def say(msg: str) -> None:
        if enabled:
            print(f"  [{time.perf_counter() - t0:6.1f} s] {msg} ...", file=sys.stderr, flush=True)
    return say


def _default_outputs(first_log: Path, args: argparse.Namespace) -> tuple[Path | None, Path | None]:
    from rigid.io import log_stem

    if args.json or args.html:
        json_out = Path(args.json) if args.json and args.json != "-" else None
        return json_out, (Path(args.html) if args.html else None)
    stem = log_stem(first_log)
    return Path(f"{stem}.report.json"), Path(f"{stem}.report.html")


def _not_stdout(path: str | None, what: str) -> None:
    """UsageError for ``-`` where stdout is not an output (it would make a file named "-")."""
    if path == "-":
        raise UsageError(f"{what} -: only --json writes to stdout; give a file name")


def _inputs_of(logs: Sequence[Path], rig: str | None, **others: str | None) -> dict[str, str | None]:
    """Every file a command reads, by what it is (for the clobber check): the logs, the rig
    file (given, or ``<log stem>.rig.toml`` beside each log) and ``others``."""
    from rigid.io import sidecar_rig_path

    ins: dict[str, str | None] = {f"the input log {p}": str(p) for p in logs}
    if rig is not None:
        ins["the rig file (--rig)"] = rig
    else:
        for p in logs:
            side = sidecar_rig_path(p)
            if os.path.exists(side):
                ins[f"the rig file of {p.name}"] = side
    ins.update(others)
    return ins


def _refuse_clobber(outputs: dict[str, Path | str | None], inputs: dict[str, str | None]) -> None:
    """UsageError (exit 2) before any work when an output would overwrite an input or another
    output, or is a directory / socket / block device (see rigid/_atomic.py)."""
    from rigid._atomic import output_conflict

    problem = output_conflict(outputs, inputs)
    if problem:
        raise UsageError(problem)
    for label, o in outputs.items():
        if o is None:
            continue
        parent = Path(o).parent if str(Path(o).parent) else Path(".")
        if not parent.is_dir():
            raise UsageError(f"{label} {o}: the folder {parent} does not exist")


def _check_outputs(outputs: list[Path | None]) -> None:
    for o in outputs:
        if o is None:
            continue
        if o.suffix.lower() in (".csv", ".gz", ".parquet", ".mcap", ".mf4", ".tdms"):
            raise UsageError(f"{o}: a report is JSON or HTML, not a log; choose a .json / .html name")


@dataclass(frozen=True, slots=True, kw_only=True)
class Outputs:
    """Where ``rigid analyze`` writes (None: not written)."""

    json: Path | None = None
    html: Path | None = None
    json_stdout: bool = False
    csv_dir: Path | None = None
    xlsx: Path | None = None
    figures_dir: Path | None = None
    figure_format: str = "png"


def _check_table_outputs(out: "Outputs", inputs: list[Path]) -> None:
    ins = {p.resolve() for p in inputs}
    if out.xlsx is not None:
        if out.xlsx.suffix.lower() != ".xlsx":
            raise UsageError(f"--xlsx {out.xlsx}: the workbook's name must end in .xlsx")
        _check_outputs([out.xlsx])
        _refuse_clobber({"--xlsx": out.xlsx}, {f"the input {p}": str(p) for p in inputs})
    for d in (out.csv_dir, out.figures_dir):
        if d is not None and (d.resolve() in ins or (d.exists() and not d.is_dir())):
            raise UsageError(f"{d} is a file, not a folder; choose a folder name")


def _write_tables(res, out: "Outputs", say) -> list[str]:  # noqa: ANN001 - an Analysis and the progress callback; their modules are imported lazily
    from rigid.report.tables import write_csv_tables, write_figures, write_xlsx

    written: list[str] = []
    if out.csv_dir is not None:
        say(f"writing tables to {out.csv_dir}")
        written += [str(p) for p in write_csv_tables(res.report, out.csv_dir)]
    if out.xlsx is not None:
        written.append(str(write_xlsx(res.report, out.xlsx)))
    if out.figures_dir is not None and res.report.get("status") != "data_problem":
        from rigid.io import log_stem

        say(f"drawing figures into {out.figures_dir}")
        joint = len(res.logs) > 1  # one set per log, each file named after its log
        for i, lg in enumerate(res.logs):
            diag = res.diagnoses[i] if i < len(res.diagnoses) else None
            files, _skipped = write_figures(res.report, lg, diag, out.figures_dir, fmt=out.figure_format,
                                            prefix=f"{log_stem(lg.name)}-" if joint else "")
            written += [str(p) for p in files]
    return written


def _run_analysis(logs: list[Path], *, rig: str | None, json_out: Path | None, html_out: Path | None,
                  baseline: str | None, quiet: bool = False, verbose: bool = False,
                  outputs: "Outputs | None" = None, figures_log: str | None = None,
                  fail_on: str | None = None) -> int:
    from rigid._atomic import output_lock
    from rigid.report import dumps_report, summary_text, validate_report, write_json

    out = outputs or Outputs()
    _check_outputs([json_out, html_out])
    _refuse_clobber({"--json": json_out, "--html": html_out},
                    _inputs_of(logs, rig, **{"the baseline (--baseline)": baseline}))
    _check_table_outputs(out, logs)
    if out.xlsx is not None:
        from rigid.report.tables import require_openpyxl

        require_openpyxl()  # say so before the analysis, not after
    for p in logs:
        if not p.exists():
            from rigid.exceptions import SweepFormatError

            raise SweepFormatError(str(p), "no such file", "check the path")
    show = sys.stderr.isatty() and not quiet
    say = _progress(show)
    from rigid.pipeline import analyze  # every stage: imported once the arguments are known good

    res = analyze([str(p) for p in logs], rig=rig, baseline=baseline, progress=say)
    with output_lock([json_out, html_out]):  # the pair comes from one run, even with two at once
        if json_out is not None:
            say(f"writing {json_out}")
            write_json(res.report, json_out)
        if html_out is not None:
            from rigid.report import render_html  # matplotlib and the figures: only for an HTML report

            say(f"writing {html_out}")
            render_html(res.report, list(res.logs), list(res.diagnoses), path=html_out, states=list(res.states),
                        figures_log=figures_log, comparisons=list(res.comparisons), pieces=list(res.pieces),
                        frfs=list(res.frfs), model_frfs=list(res.model_frfs))
    written = [str(p) for p in (json_out, html_out) if p is not None] + _write_tables(res, out, say)
    text = sys.stderr if out.json_stdout else sys.stdout  # --json -: stdout carries the JSON only
    if out.json_stdout:
        validate_report(res.report)
        sys.stdout.write(dumps_report(res.report))
        sys.stdout.flush()
    print(summary_text(res.report, quiet=quiet, verbose=verbose), file=text)
    if verbose:
        times = ", ".join(f"{k} {v:.2f} s" for k, v in res.timings.items())
        print(f"stage times: {times}", file=text)
    if written and not quiet:
        from rigid.report.summary import terminal_width

        one = "wrote " + ", ".join(written)
        print(one if len(one) <= terminal_width() else "wrote:\n" + "\n".join(f"  {w}" for w in written), file=text)
    if res.report.get("status") == "data_problem":
        return EXIT_INPUT
    return EXIT_REACHED if fail_on is not None and reached(res.report, fail_on) else EXIT_OK


#: ``rigid analyze --fail-on`` levels, lowest first
FAIL_ON = ("warning", "danger", "drift")


def reached(report: dict, level: str) -> bool:
    """Whether the verdict of ``report`` reaches ``level`` (``rigid analyze --fail-on``):
    ``"warning"`` a "Look at" or "Action needed" verdict (a warning or danger flag, or a drift),
    ``"danger"`` "Action needed" (a danger flag), ``"drift"`` a drift since the baseline, or a
    baseline that was refused (no drift can be ruled out)."""
    from rigid.report._verdict import verdict

    v = verdict(report)
    if level == "warning":
        return v["status"] in ("warning", "danger")
    if level == "danger":
        return v["status"] == "danger"
    if level == "drift":
        return any(it["severity"] in ("drift", "baseline") for it in v["items"])
    raise ValueError(f"`level` must be one of {', '.join(FAIL_ON)}, not {level!r}")


def cmd_analyze(args: argparse.Namespace) -> int:
    logs = [Path(p) for p in args.logs]
    for opt in ("html", "csv", "xlsx", "figures"):
        _not_stdout(getattr(args, opt), f"--{opt}")
    if args.fail_on == "drift" and not args.baseline:
        raise UsageError("--fail-on drift needs --baseline OLD.json (the report to compare with)")
    json_out, html_out = _default_outputs(logs[0], args)
    if args.figures_log is not None and args.figures_log not in [p.name for p in logs]:
        raise UsageError(f"--figures-log {args.figures_log!r}: not one of the logs "
                         f"({', '.join(p.name for p in logs)}); give a log's file name")
    out = Outputs(json=json_out, html=html_out, json_stdout=args.json == "-",
                  csv_dir=Path(args.csv) if args.csv else None, xlsx=Path(args.xlsx) if args.xlsx else None,
                  figures_dir=Path(args.figures) if args.figures else None, figure_format=args.figure_format)
    return _run_analysis(logs, rig=args.rig, json_out=json_out, html_out=html_out, baseline=args.baseline,
                         quiet=args.quiet, verbose=args.verbose, outputs=out, figures_log=args.figures_log,
                         fail_on=args.fail_on)


def demo_sample() -> Path:
    """The bundled sample sweep (a synthetic plant heave sweep, see data_samples/README.md)."""
    from importlib.resources import files

    return Path(str(files("rigid") / "data" / "demo_heave_6mm.csv.gz"))


def cmd_demo(args: argparse.Namespace) -> int:
    out = Path(args.output)
    if out.exists() and not out.is_dir():
        raise UsageError(f"{out} exists and is not a folder; rigid demo writes report.json and report.html into a folder")
    out.mkdir(parents=True, exist_ok=True)
    sample = demo_sample()
    print(f"rigid demo: analysing the bundled sample {sample.name} (synthetic plant heave sweep, S = 6 mm, 1-7 Hz)")
    return _run_analysis([sample], rig=None, json_out=out / "report.json", html_out=out / "report.html",
                         baseline=None)


def cmd_calibrate(args: argparse.Namespace) -> int:
    from rigid.calibrate import calibrate

    _not_stdout(args.output, "-o")
    out = Path(args.output)
    logs = [Path(p) for p in args.logs]
    _refuse_clobber({"-o": out}, _inputs_of(logs, args.rig))
    for p in logs:
        if not p.exists():
            from rigid.exceptions import SweepFormatError

            raise SweepFormatError(str(p), "no such file", "check the path")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # calibrate prints its assumptions; details are in the file
        cal = calibrate([str(p) for p in logs], rig=args.rig)
    cal.write(out)
    print(f"calibrated model of {', '.join(p.name for p in logs)}")
    print(_calibrated_modes(cal))
    for a in cal.provenance["assumptions"]:
        print(f"  assumption: {a}")
    for w in cal.warnings:
        print(f"  warning: {w}")
    print(f"wrote {out}")
    return 0


def _calibrated_modes(cal) -> str:  # noqa: ANN001 - a Calibration; rigid.calibrate is imported inside (CLI start-up)
    """The model's modes beside the analysis's (value +- std), stand-in modes marked."""
    from rigid.calibrate import mode_provenance
    from rigid.model import modes

    ms = modes(cal.model)
    marks = mode_provenance(cal.model, cal.provenance.get("source", {}), cal.provenance.get("reason", {}))
    ident = cal.provenance.get("modes_identified", {})
    lines = []
    for kind in ("mechanical", "integrated"):
        for i, m in enumerate(getattr(ms, kind), 1):
            key = f"{kind}_{i}"
            idm = next((v for k, v in ident.items() if k.startswith(kind) and v.get("dof") == m.dof), None)
            txt = f"{kind:>10} {i}: {m.freq_hz:9.4f} Hz  zeta = {m.damping_ratio:.4f}  ({m.dof})"
            if idm is not None:
                txt += f"  analysis {idm['freq_hz']:.4f} +- {idm['std_hz']:.2g} Hz"
            if marks.get(key):
                txt += f"  [stand-in: rests on {marks[key]}]"
            lines.append(txt)
    return "\n".join(lines)


def _setting(text: str) -> tuple[str, str]:
    if "=" not in text:
        raise UsageError(f"{text!r}: expected NAME=VALUE, e.g. spring.left.stiffness_N_per_m=1.6e6")
    k, v = text.split("=", 1)
    return k.strip(), v.strip()


def _number(text: str, what: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise UsageError(f"{what}: {text!r} is not a number") from None
    if not math.isfinite(v):
        raise UsageError(f"{what}: {text!r} is not finite")
    return v


def cmd_whatif(args: argparse.Namespace) -> int:
    from rigid.calibrate import whatif
    from rigid.model.paramfile import read_params, read_provenance

    _not_stdout(args.html, "--html")
    if args.html:
        _refuse_clobber({"--html": args.html}, {"the model file": args.model})
    osc = read_params(args.model)
    source, reason = read_provenance(args.model)
    changes = {}
    for item in args.set or []:
        k, v = _setting(item)
        changes[k] = _number(v, f"--set {k}")
    sweep = _range_hz(args.sweep) if args.sweep else (1.0, 7.0)
    res = whatif(osc, changes, sweep_hz=sweep, source=source, reason=reason)
    print(res.summary())
    vary = _vary(args, res, sweep, source, reason) if args.vary else None
    if args.html:
        from rigid.report.whatif_html import render_whatif_html

        render_whatif_html(res, vary["rows"] if vary else [], vary["name"] if vary else None, path=Path(args.html),
                           current=vary["current"] if vary else None, source=source, reason=reason,
                           model_path=str(args.model))
        print(f"wrote {args.html}")
    return 0


def _vary(args: argparse.Namespace, res, sweep, source: dict, reason: dict) -> dict:  # noqa: ANN001 - an Analysis and a what-if sweep; their modules are imported lazily
    """The ``--vary`` table (printed); the row of the model's current value marked."""
    import numpy as np

    from rigid.calibrate import STAND_IN, whatif
    from rigid.model.paramfile import params_to_dict

    k, spec = _setting(args.vary)
    try:
        a, b, n = spec.split(":")
        values = np.linspace(_number(a, "--vary"), _number(b, "--vary"), int(n))
    except ValueError:
        raise UsageError(f"--vary {args.vary!r}: expected NAME=A:B:N") from None
    node = params_to_dict(res.model_after)
    parts = k.split(".")
    if res.model_after.dof == 2 and parts[0] in ("cylinder", "spring", "friction") and len(parts) == 2:
        parts = [parts[0], "left", parts[1]]
    for p_ in parts:
        node = node.get(p_, {}) if isinstance(node, dict) else {}
    current = float(node) if isinstance(node, (int, float)) and not isinstance(node, bool) else None
    if current is not None and not any(abs(v - current) <= 1e-9 * max(abs(current), 1e-300) for v in values):
        values = np.sort(np.append(values, current))
    rows = []
    print(f"  {k:>34}  " + "  ".join(f"{kind[:4]} {i}" for kind in ("mechanical", "integrated") for i in (1, 2))
          + "  window [Hz]")
    for v in values:
        r = whatif(res.model_after, {k: float(v)}, sweep_hz=sweep, source=source, reason=reason)
        fs = [m.freq_hz for m in r.after.mechanical] + [m.freq_hz for m in r.after.integrated]
        is_current = current is not None and abs(v - current) <= 1e-9 * max(abs(current), 1e-300)
        marks = [f"{kind}_{i}" for kind in ("mechanical", "integrated") for i in (1, 2)
                 if r.stand_in_after.get(f"{kind}_{i}")]
        rows.append((float(v), fs, r.window_after, is_current, marks))
        print(f"  {v:>34.6g}  " + "  ".join(f"{f:6.3f}" + ("*" if f"{kind}_{i}" in marks else " ")
                                           for f, (kind, i) in zip(fs, [(kd, j) for kd in ("mechanical", "integrated")
                                                                       for j in (1, 2)]))
              + f"  {r.detail_after.text() if r.detail_after is not None else r.window_after}"
              + ("  <- current value" if is_current else ""))
    if any(r[4] for r in rows):
        print("  * rests on a stand-in value (see the model's [provenance.reason]): not a measured number")
    if source.get(k) == STAND_IN or any(source.get(x) == STAND_IN for x in source if x.endswith("." + parts[-1])
                                        and x.startswith(parts[0] + ".")):
        print(f"  note: {k} itself is a stand-in in this model ({reason.get(k) or reason.get('.'.join(parts), '')})")
    return {"rows": rows, "name": k, "current": current}


# -- parser ---------------------------------------------------------------------------------
def _add_model_args(p: argparse.ArgumentParser, *, report: bool = False) -> None:
    from rigid.model import PRESETS

    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--preset", choices=sorted(PRESETS), help="a named model (see `rigid presets`)")
    g.add_argument("--params", metavar="FILE", help="a parameter file (TOML; a truth file from `rigid simulate` works)")
    if report:
        g.add_argument("--from-report", metavar="REPORT.json", help="the modes of an analysis report")


class _Parser(argparse.ArgumentParser):
    """argparse, with every usage error on one line and a "did you mean" for a mistyped command,
    option or choice (the closest by :func:`difflib.get_close_matches`)."""

    #: the sub-command parsers by name (aliases included); set by :func:`build_parser`
    commands: dict[str, argparse.ArgumentParser] = {}

    def parse_args(self, args: Sequence[str] | None = None,  # type: ignore[override]
                   namespace: argparse.Namespace | None = None) -> argparse.Namespace:
        ns, extras = self.parse_known_args(args, namespace)
        if extras:
            where = self.commands.get(getattr(ns, "command", None) or "", self)
            where.error(_unrecognized(extras, where))
        return ns

    def error(self, message: str) -> typing.NoReturn:
        self.exit(EXIT_USAGE, f"{self.prog}: {_with_suggestion(message)}\n")


#: sub-command aliases -> the command (a suggestion names the command)
_ALIASES = {"analyse": "analyze"}


def _closest(word: str, candidates: Sequence[str]) -> str | None:
    found = difflib.get_close_matches(word, list(candidates), n=1, cutoff=0.6)
    return found[0] if found else None


def _unrecognized(extras: Sequence[str], parser: argparse.ArgumentParser) -> str:
    """The message for arguments no option took: the first unknown option and its closest
    known option (``--basline`` -> ``did you mean --baseline?``)."""
    unknown = next((e.split("=", 1)[0] for e in extras if e.startswith("-") and e != "-"), None)
    if unknown is None:
        return f"unrecognized arguments: {' '.join(extras)}"
    options = [o for a in parser._actions for o in a.option_strings if o.startswith("--")]
    near = _closest(unknown, options)
    return f"unrecognized option {unknown}; " + (f"did you mean {near}?" if near else
                                                 f"{parser.prog} --help lists the options")


def _with_suggestion(message: str) -> str:
    """argparse's "invalid choice: 'analys' (choose from ...)" with "did you mean analyze?"."""
    m = re.search(r"invalid choice: (?P<v>'[^']*'|\"[^\"]*\") \(choose from (?P<c>.*)\)$", message)
    if not m:
        return message
    choices = re.findall(r"'([^']*)'", m.group("c"))
    near = _closest(m.group("v")[1:-1], choices)
    near = _ALIASES.get(near or "", near)
    return message + (f"; did you mean {near}?" if near else "")


class _VersionAction(argparse.Action):
    """``--version``: the installed distribution's version, looked up only when asked."""

    def __init__(self, option_strings: Sequence[str], dest: str, **kw: object) -> None:
        super().__init__(option_strings, dest, nargs=0, help=str(kw.get("help", "")))

    def __call__(self, parser: argparse.ArgumentParser, namespace: argparse.Namespace,
                 values: object, option_string: str | None = None) -> None:
        from rigid._distribution import installed_version

        print(f"rigid {installed_version()}")
        parser.exit()


def build_parser() -> argparse.ArgumentParser:
    ap = _Parser(prog="rigid", description="Hydraulic test-rig sweep logs to engineering answers.")
    ap.add_argument("--version", action=_VersionAction, help="show the installed version and exit")
    sub = ap.add_subparsers(dest="command", metavar="COMMAND")

    p = sub.add_parser("analyze", aliases=[a for a, c in _ALIASES.items() if c == "analyze"], help="the main job: load, estimate, identify, diagnose, report")
    p.add_argument("logs", nargs="+", metavar="LOG", help="sweep logs of one rig (identified jointly)")
    p.add_argument("--rig", metavar="RIG", help="rig file (default: <log stem>.rig.toml beside each log)")
    p.add_argument("--json", metavar="OUT.json", help="write the JSON report here ('-': to stdout, the summary "
                   "then goes to stderr)")
    p.add_argument("--html", metavar="OUT.html", help="write the HTML report here")
    p.add_argument("--baseline", metavar="OLD.json",
                   help="an earlier report of the same rig to compare against (health)")
    p.add_argument("--csv", metavar="DIR", help="also write parameters, modes, bands and health as CSV files into DIR")
    p.add_argument("--xlsx", metavar="FILE.xlsx", help="also write those tables as one workbook (needs openpyxl)")
    p.add_argument("--figures", metavar="DIR", help="also write the report's figures as files into DIR")
    p.add_argument("--figure-format", choices=("png", "svg"), default="png", help="format of --figures (default png)")
    v = p.add_mutually_exclusive_group()
    v.add_argument("-q", "--quiet", action="store_true", help="print only the verdict, its flags and drifts")
    v.add_argument("-v", "--verbose", action="store_true", help="print every parameter, note and stage time")
    p.add_argument("--figures-log", metavar="NAME", help="HTML: figures of this log only (default: every log)")
    p.add_argument("--fail-on", choices=FAIL_ON, metavar="{warning,danger,drift}",
                   help="exit 4 when the verdict reaches this level: warning (Look at or worse), danger "
                   "(Action needed), drift (a drift since --baseline); default: exit 0 whatever the verdict")
    p.set_defaults(func=cmd_analyze)

    p = sub.add_parser("demo", help="analyse the bundled sample sweep and write ./rigid-demo/")
    p.add_argument("-o", "--output", default="rigid-demo", help=argparse.SUPPRESS)
    p.set_defaults(func=cmd_demo)

    p = sub.add_parser("calibrate", help="write the calibrated model of one or several logs (parameter file)")
    p.add_argument("logs", nargs="+", metavar="LOG")
    p.add_argument("--rig", metavar="RIG", help="rig file (default: <log stem>.rig.toml beside each log)")
    p.add_argument("-o", "--output", required=True, metavar="MODEL.toml")
    p.set_defaults(func=cmd_calibrate)

    p = sub.add_parser("whatif", help="modes and operating window before and after a design change")
    p.add_argument("model", metavar="MODEL.toml", help="a parameter file (rigid calibrate, rigid simulate's truth)")
    p.add_argument("--set", action="append", metavar="NAME=VALUE",
                   help="change a parameter, e.g. spring.left.arm_m=1.5 or cylinder.chamber_volume_m3=1.4e-3")
    p.add_argument("--vary", metavar="NAME=A:B:N", help="tabulate the modes over N values of one parameter")
    p.add_argument("--sweep", metavar="F0:F1", help="the operating range to place the window in [Hz] (default 1:7)")
    p.add_argument("--html", metavar="OUT.html", help="write a page with the table and a figure")
    p.set_defaults(func=cmd_whatif)

    p = sub.add_parser("presets", help="list the named models")
    p.set_defaults(func=cmd_presets)

    p = sub.add_parser("modes", help="natural frequencies and mode shapes of a model")
    _add_model_args(p, report=True)
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=cmd_modes)

    p = sub.add_parser("simulate", help="write a synthetic sweep log, its rig file and a truth file")
    _add_model_args(p)
    p.add_argument("--excitation", choices=("heave", "pitch"), default="heave",
                   help="both cylinders alike (heave) or in anti-phase (pitch); default heave")
    p.add_argument("--sweep", default="1:7", metavar="F0:F1", help="sweep range [Hz], default 1:7")
    p.add_argument("--sweep-type", choices=("linear", "log", "stepped"), default="linear")
    p.add_argument("--dwell", default="5", help="stepped sweep: seconds per frequency (default 5)")
    p.add_argument("--stroke", default="2mm", help="stroke amplitude S (default 2mm; plain numbers are mm)")
    p.add_argument("--duration", default="60", help="sweep duration [s] (default 60)")
    p.add_argument("--rate", default="1000", help="sample rate [Hz] (default 1000)")
    p.add_argument("--order", type=int, choices=(1, 2, 3, 4), default=3, help="Taylor order (default 3, as the paper)")
    p.add_argument("--noise", action="store_true", help="add sensor noise and quantisation")
    p.add_argument("--seed", type=int, default=0, help="noise seed (default 0)")
    p.add_argument("--no-flows", action="store_true", help="leave out the entrance-flow channels")
    p.add_argument("--force", action="store_true", help="1-DoF: add the cylinder force channel")
    p.add_argument("--rig-name", metavar="NAME", help="the [rig] name of the rig file written (default: the "
                   "model's name); rigid batch and rigid trend tell rigs apart by it")
    p.add_argument("--start-time", metavar="ISO8601", help="the log's start time, stored in the file "
                   "(e.g. 2026-06-01T08:00:00+02:00; no offset: UTC); default: none (the file's time)")
    p.add_argument("-o", "--output", required=True, metavar="LOG", help="output log (.csv, .csv.gz, .parquet, .mcap, ...)")
    p.set_defaults(func=cmd_simulate)

    from rigid.history.cli import add_commands  # batch, trend, fleet (rigid/history)

    add_commands(sub, UsageError)
    from rigid._export_cli import add_command  # export (rigid/model/linear.py)

    add_command(sub, UsageError)
    ap.commands = dict(sub.choices)
    return ap


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``rigid`` console script.

    Everything it prints goes through :class:`rigid._terminal.EscapingStream`: control
    characters in file and channel names are shown escaped (``\\x1b``), never sent raw to the
    terminal.
    """
    import signal
    import threading

    from rigid._terminal import EscapingStream

    def terminate(signum: int, frame: object) -> None:  # SIGTERM unwinds: temporary files are removed
        raise SystemExit(128 + signum)

    main_thread = threading.current_thread() is threading.main_thread()
    old_term = signal.signal(signal.SIGTERM, terminate) if main_thread else None
    out, err = sys.stdout, sys.stderr
    sys.stdout, sys.stderr = EscapingStream(out), EscapingStream(err)  # type: ignore[assignment]
    try:
        return _main(argv)
    finally:
        sys.stdout, sys.stderr = out, err
        if main_thread:
            signal.signal(signal.SIGTERM, old_term)
        if argv is None:  # the process's own command line (console script, python -m rigid.cli)
            _no_collection_at_exit()


def _no_collection_at_exit() -> None:
    """At interpreter exit, skip the garbage collector's passes over every object the libraries
    left (numba's typing tables, pandas, matplotlib, the analysis): on ``rigid analyze`` they
    were most of the process's exit time (figures in benchmarks/README.md, "Loaders and start-up").

    ``gc.freeze`` runs as the first exit handler: every output is written and closed by then,
    the other exit handlers still run, the interpreter still flushes stdout and stderr, and
    objects are still freed by reference counting; only unreachable cycles are left to the end
    of the process.  Not called when ``main`` is given ``argv`` (tests, callers that go on).
    """
    import atexit
    import gc

    atexit.register(gc.freeze)


def _main(argv: Sequence[str] | None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as e:  # argparse: usage errors exit 2, --help exits 0
        return int(e.code or 0)
    if not getattr(args, "command", None):
        parser.print_help()
        return 2
    from rigid._jit_notice import notice_for

    try:
        with notice_for(args.command):  # one stderr line when a compute command compiles (cold cache)
            rc = int(args.func(args))
        sys.stdout.flush()  # a closed pipe shows here, not in the interpreter's final flush
        return rc
    except BrokenPipeError:  # `rigid analyze ... | head -1`: the reader has gone; say nothing more
        _silence_stdout()
        return EXIT_OK
    except UsageError as e:
        print(f"rigid {args.command}: {e}", file=sys.stderr)
        return 2
    except RigidError as e:
        print(f"rigid {args.command}: {e}", file=sys.stderr)
        return 1
    except OSError as e:
        where = f"{e.filename}: " if e.filename else ""
        print(f"rigid {args.command}: {where}{e.strerror or e}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"rigid {args.command}: interrupted", file=sys.stderr)
        return 1
    except Exception as e:
        if os.environ.get("RIGID_DEBUG"):
            raise
        print(f"rigid {args.command}: internal error ({type(e).__name__}: {e}); "
              "please report it (RIGID_DEBUG=1 shows the traceback)", file=sys.stderr)
        return EXIT_INTERNAL


def _silence_stdout() -> None:
    """Point stdout at /dev/null so that the interpreter's final flush does not fail again."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):
        pass


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
