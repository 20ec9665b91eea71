"""The ``rigid export`` command: a parameter file's model, linearised, as a state space to take
away (NumPy ``.npz``, MATLAB ``.mat`` or CSV files; :mod:`rigid.model.linear`).

Added to the parser by :func:`add_command`; exit status 0, 1 a parameter file that cannot be
read, 2 bad usage (an unknown format, an output that is the parameter file, a missing folder).
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Any

__all__ = ["add_command", "cmd_export"]

#: the exception class the ``rigid`` entry point turns into exit status 2 (set by add_command)
_USAGE_ERROR: type[Exception] = ValueError
#: rigid.model.linear.EXPORT_FORMATS, written out: building the parser imports no numpy
EXPORT_FORMATS = ("statespace-npz", "mat", "csv")


def add_command(sub: Any, usage_error: type[Exception]) -> None:
    """Register ``rigid export`` on the sub-command parsers ``sub``."""
    global _USAGE_ERROR
    _USAGE_ERROR = usage_error
    p = sub.add_parser("export", help="the model of a parameter file, linearised, as a state space (npz, mat, csv)")
    p.add_argument("model", metavar="MODEL.toml", help="a parameter file (rigid calibrate, rigid simulate's truth)")
    p.add_argument("--format", required=True, choices=EXPORT_FORMATS, metavar="{" + ",".join(EXPORT_FORMATS) + "}",
                   help="statespace-npz (numpy.load), mat (MATLAB/Octave load, scipy.io.loadmat) or csv "
                   "(a folder of A.csv, B.csv, C.csv, D.csv, operating_point.csv)")
    p.add_argument("--kind", choices=("integrated", "mechanical"), default="integrated",
                   help="integrated: mechanics and oil columns, inputs the entrance flows (default); "
                   "mechanical: mechanics alone, inputs the cylinder forces")
    p.add_argument("-o", "--output", metavar="OUT", help="the file (a folder for csv); default beside MODEL.toml: "
                   "<stem>.statespace.npz, <stem>.statespace.mat or <stem>.statespace/")
    p.set_defaults(func=cmd_export)


def _poles_text(lm: Any) -> list[str]:
    """One line per oscillatory pole pair: damped natural frequency [Hz] and damping ratio."""
    lines = []
    for lam in lm.eigenvalues():
        if lam.imag > 1e-9 * max(abs(lam), 1.0):
            lines.append(f"  pole {abs(lam) / (2 * math.pi):9.4f} Hz  zeta = {-lam.real / abs(lam):.4f}")
    return lines


def cmd_export(args: argparse.Namespace) -> int:
    from rigid._atomic import output_conflict
    from rigid.model.linear import CSV_FILES, export_path, linear_model, write_linear_model
    from rigid.model.paramfile import read_params

    if args.output == "-":
        raise _USAGE_ERROR("-o -: rigid export writes a file (a folder for csv); give a name")
    out = Path(args.output) if args.output else export_path(args.model, args.format)
    files = [out / name for name in CSV_FILES] if args.format == "csv" else [out]
    if args.format == "csv" and out.exists() and not out.is_dir():
        raise _USAGE_ERROR(f"-o {out} is a file; csv writes a folder of files, give a folder name")
    for f in files:
        problem = output_conflict({"-o": f}, {"the parameter file": args.model})
        if problem:
            raise _USAGE_ERROR(problem)
    parent = out.parent if str(out.parent) else Path(".")
    if not parent.is_dir():
        raise _USAGE_ERROR(f"-o {out}: the folder {parent} does not exist")
    if args.format != "csv" and out.is_dir():
        raise _USAGE_ERROR(f"-o {out} is a folder; give a file name")
    osc = read_params(args.model)
    lm = linear_model(osc, kind=args.kind)
    written = write_linear_model(lm, out, args.format)
    print(f"model {osc.name} ({osc.dof}-DoF), {lm.kind} linearisation about mid-stroke at rest (SI units)")
    print(f"  states  ({len(lm.states)}): {', '.join(lm.states)}")
    print(f"  inputs  ({len(lm.inputs)}): {', '.join(lm.inputs)}")
    print(f"  outputs ({len(lm.outputs)}): {', '.join(lm.outputs)}")
    print("\n".join(_poles_text(lm)))
    print(f"wrote {out}" + (f" ({', '.join(p.name for p in written)})" if args.format == "csv" else ""))
    return 0
