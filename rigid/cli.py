"""The ``rigid`` command line (CONTRACT.md section 3).  Thin: it parses arguments, calls the
stages and turns every :class:`~rigid.exceptions.RigidError` into one line on stderr.

Exit status: 0 success, 1 an input that cannot be analysed, 2 bad usage.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import sys
import time
import warnings
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from rigid.exceptions import RigidError

__all__ = ["main", "build_parser"]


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


def _model(args: argparse.Namespace):  # noqa: ANN202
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
    except (ValueError, KeyError, TypeError):
        from rigid.exceptions import SweepFormatError

        raise SweepFormatError(path, "not a rigid report (no \"modes\")", "pass a report written by rigid analyze") from None
    if args.json:
        print(json.dumps({"modes": modes_json}, indent=2))
    else:
        for kind in ("mechanical", "integrated"):
            for i, m in enumerate(modes_json.get(kind, []), 1):
                f = m.get("freq_hz")
                txt = f"{f:9.4f} Hz" if f is not None else f"   (none)   {m.get('reason', '')}"
                print(f"{kind:>10} {i}: {txt}  ({m.get('dof', '?')})")
    return 0


def rig_for(osc) -> dict:  # noqa: ANN001
    """The rig file (CONTRACT.md section 2) describing a model's test rig."""
    if osc.dof == 1:
        c = osc.cylinder
        return {"rig": {"name": osc.name, "dof": 1},
                "cylinder": {"piston_area_m2": c.area_m2, "chamber_volume_m3": c.chamber_volume_m3}}
    return {
        "rig": {"name": osc.name, "dof": 2},
        "cylinder": {
            "left": {"piston_area_m2": osc.cylinder_left.area_m2,
                     "chamber_volume_m3": osc.cylinder_left.chamber_volume_m3},
            "right": {"piston_area_m2": osc.cylinder_right.area_m2,
                      "chamber_volume_m3": osc.cylinder_right.chamber_volume_m3},
        },
        "geometry": {"l_h_left_m": osc.arm_left_m, "l_h_right_m": osc.arm_right_m,
                     **({"l_s_left_m": osc.spring_left.arm_m} if osc.spring_left.arm_m > 0 else {}),
                     **({"l_s_right_m": osc.spring_right.arm_m} if osc.spring_right.arm_m > 0 else {})},
    }


def cmd_simulate(args: argparse.Namespace) -> int:
    from rigid.io import SweepLog, format_of, log_stem, rig_from_dict, save_sweep, write_rig
    from rigid.model import LinearChirp, LogChirp, SensorNoise, SteppedSine, modes, simulate
    from rigid.model.paramfile import write_params

    out = Path(args.output)
    try:
        fmt = format_of(out)
    except RigidError:
        raise UsageError(f"-o {out}: unknown log format; use .csv, .csv.gz, .parquet, .mcap, .mf4 or .tdms") from None
    osc = _model(args)
    f0, f1 = _range_hz(args.sweep)
    stroke = _length(args.stroke)
    duration = _positive(args.duration, "--duration")
    rate = _positive(args.rate, "--rate")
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
    rig = rig_from_dict(rig_for(osc))
    stem = log_stem(out)
    rig_path = out.with_name(stem + ".rig.toml")
    truth_path = out.with_name(stem + ".truth.toml")
    save_sweep(SweepLog(data=res.table, rig=rig), out, format=fmt)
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
    return 0


def _progress(enabled: bool):  # noqa: ANN202
    t0 = time.perf_counter()

    def say(msg: str) -> None:
        if enabled:
            print(f"  [{time.perf_counter() - t0:6.1f} s] {msg} ...", file=sys.stderr, flush=True)
    return say


def _default_outputs(first_log: Path, args: argparse.Namespace) -> tuple[Path | None, Path | None]:
    from rigid.io import log_stem

    if args.json or args.html:
        return (Path(args.json) if args.json else None), (Path(args.html) if args.html else None)
    stem = log_stem(first_log)
    return Path(f"{stem}.report.json"), Path(f"{stem}.report.html")


def _check_outputs(outputs: list[Path | None], inputs: list[Path]) -> None:
    ins = {p.resolve() for p in inputs}
    for o in outputs:
        if o is None:
            continue
        if o.resolve() in ins:
            raise UsageError(f"{o} is an input log; choose another output file")
        if o.suffix.lower() in (".csv", ".gz", ".parquet", ".mcap", ".mf4", ".tdms"):
            raise UsageError(f"{o}: a report is JSON or HTML, not a log; choose a .json / .html name")
        parent = o.parent if str(o.parent) else Path(".")
        if not parent.is_dir():
            raise UsageError(f"{o}: the folder {parent} does not exist")


def _run_analysis(logs: list[Path], *, rig: str | None, json_out: Path | None, html_out: Path | None,
                  baseline: str | None, quiet: bool = False) -> int:
    from rigid.pipeline import analyze
    from rigid.report import render_html, summary_text, write_json

    _check_outputs([json_out, html_out], logs)
    for p in logs:
        if not p.exists():
            from rigid.exceptions import SweepFormatError

            raise SweepFormatError(str(p), "no such file", "check the path")
    show = sys.stderr.isatty() and not quiet
    say = _progress(show)
    res = analyze([str(p) for p in logs], rig=rig, baseline=baseline, progress=say)
    if json_out is not None:
        say(f"writing {json_out}")
        write_json(res.report, json_out)
    if html_out is not None:
        say(f"writing {html_out}")
        render_html(res.report, list(res.logs), res.diagnoses[0], path=html_out)
    print(summary_text(res.report))
    times = ", ".join(f"{k} {v:.2f} s" for k, v in res.timings.items())
    print(f"stage times: {times}")
    written = [str(p) for p in (json_out, html_out) if p is not None]
    if written:
        print("wrote " + ", ".join(written))
    return 0


def cmd_analyze(args: argparse.Namespace) -> int:
    logs = [Path(p) for p in args.logs]
    json_out, html_out = _default_outputs(logs[0], args)
    return _run_analysis(logs, rig=args.rig, json_out=json_out, html_out=html_out, baseline=args.baseline)


def demo_sample() -> Path:
    """The bundled sample sweep (a synthetic plant heave sweep, see data_samples/README.md)."""
    from importlib.resources import files

    return Path(str(files("rigid") / "data" / "demo_heave_6mm.csv.gz"))


def cmd_demo(args: argparse.Namespace) -> int:
    out = Path(args.output)
    out.mkdir(parents=True, exist_ok=True)
    sample = demo_sample()
    print(f"rigid demo: analysing the bundled sample {sample.name} (synthetic plant heave sweep, S = 6 mm, 1-7 Hz)")
    return _run_analysis([sample], rig=None, json_out=out / "report.json", html_out=out / "report.html",
                         baseline=None)


def cmd_calibrate(args: argparse.Namespace) -> int:
    from rigid.calibrate import calibrate
    from rigid.model import modes

    out = Path(args.output)
    logs = [Path(p) for p in args.logs]
    if out.resolve() in {p.resolve() for p in logs}:
        raise UsageError(f"{out} is an input log; choose another output file")
    for p in logs:
        if not p.exists():
            from rigid.exceptions import SweepFormatError

            raise SweepFormatError(str(p), "no such file", "check the path")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # calibrate prints its assumptions; details are in the file
        cal = calibrate([str(p) for p in logs], rig=args.rig)
    cal.write(out)
    print(f"calibrated model of {', '.join(p.name for p in logs)}")
    print(modes(cal.model).summary())
    for a in cal.provenance["assumptions"]:
        print(f"  assumption: {a}")
    print(f"wrote {out}")
    return 0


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
    from rigid.model.paramfile import read_params

    osc = read_params(args.model)
    changes = {}
    for item in args.set or []:
        k, v = _setting(item)
        changes[k] = _number(v, f"--set {k}")
    sweep = _range_hz(args.sweep) if args.sweep else (1.0, 7.0)
    res = whatif(osc, changes, sweep_hz=sweep)
    print(res.summary())
    rows = []
    if args.vary:
        k, spec = _setting(args.vary)
        try:
            a, b, n = spec.split(":")
            values = np.linspace(_number(a, "--vary"), _number(b, "--vary"), int(n))
        except ValueError:
            raise UsageError(f"--vary {args.vary!r}: expected NAME=A:B:N") from None
        print(f"  {k:>34}  " + "  ".join(f"{kind[:4]} {i}" for kind in ("mechanical", "integrated") for i in (1, 2))
              + "  window [Hz]")
        for v in values:
            r = whatif(res.model_after, {k: float(v)}, sweep_hz=sweep)
            fs = [m.freq_hz for m in r.after.mechanical] + [m.freq_hz for m in r.after.integrated]
            rows.append((float(v), fs, r.window_after))
            print(f"  {v:>34.6g}  " + "  ".join(f"{f:6.3f}" for f in fs) + f"  {r.window_after}")
    if args.html:
        from rigid.report.whatif_html import render_whatif_html

        render_whatif_html(res, rows, args.vary.split("=")[0] if args.vary else None, path=Path(args.html))
        print(f"wrote {args.html}")
    return 0


# -- parser ---------------------------------------------------------------------------------
def _add_model_args(p: argparse.ArgumentParser, *, report: bool = False) -> None:
    from rigid.model import PRESETS

    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--preset", choices=sorted(PRESETS), help="a named model (see `rigid presets`)")
    g.add_argument("--params", metavar="FILE", help="a parameter file (TOML; a truth file from `rigid simulate` works)")
    if report:
        g.add_argument("--from-report", metavar="REPORT.json", help="the modes of an analysis report")


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="rigid", description="Hydraulic test-rig sweep logs to engineering answers.")
    ap.add_argument("--version", action="version", version=f"rigid {__import__('rigid').__version__}")
    sub = ap.add_subparsers(dest="command", metavar="COMMAND")

    p = sub.add_parser("analyze", help="the main job: load, estimate, identify, diagnose, report")
    p.add_argument("logs", nargs="+", metavar="LOG", help="sweep logs of one rig (identified jointly)")
    p.add_argument("--rig", metavar="RIG", help="rig file (default: <log stem>.rig.toml beside each log)")
    p.add_argument("--json", metavar="OUT.json", help="write the JSON report here")
    p.add_argument("--html", metavar="OUT.html", help="write the HTML report here")
    p.add_argument("--baseline", metavar="OLD.json", help="an earlier report to compare against (health)")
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
    p.add_argument("-o", "--output", required=True, metavar="LOG", help="output log (.csv, .csv.gz, .parquet, .mcap, ...)")
    p.set_defaults(func=cmd_simulate)

    from rigid.history.cli import add_commands  # batch, trend, fleet (rigid/history)

    add_commands(sub, UsageError)
    return ap


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``rigid`` console script."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as e:  # argparse: usage errors exit 2, --help exits 0
        return int(e.code or 0)
    if not getattr(args, "command", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args))
    except UsageError as e:
        print(f"rigid {args.command}: {e}", file=sys.stderr)
        return 2
    except RigidError as e:
        print(f"rigid {args.command}: {e}", file=sys.stderr)
        return 1
    except OSError as e:
        print(f"rigid {args.command}: {e.filename or ''}: {e.strerror or e}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"rigid {args.command}: interrupted", file=sys.stderr)
        return 1
    except Exception as e:  # noqa: BLE001 - never a traceback for the user
        if os.environ.get("RIGID_DEBUG"):
            raise
        print(f"rigid {args.command}: internal error ({type(e).__name__}: {e}); "
              "please report it (RIGID_DEBUG=1 shows the traceback)", file=sys.stderr)
        return 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
