"""The model linearised about its operating point, with named states, inputs and outputs.

:func:`linear_model` turns an oscillator (a preset, or a parameter file read by
:func:`rigid.model.paramfile.read_params`) into a :class:`LinearModel`: the matrices A, B, C, D
of the linearisation of docs/design.md section 2 about mid-stroke at rest, each state, input and
output named (the log's channel names where there is one) and in SI units, and the operating
point the deviations are taken from.  :func:`write_linear_model` writes it as a NumPy ``.npz``,
a MATLAB ``.mat`` or a folder of CSV files (``rigid export``).

The linearisation (``kind="integrated"``, the default)::

    x = (q, q', P_A, P_B per cylinder)   u = (Q_A, Q_B per cylinder)   y = (piston displacements, P_A, P_B)
    M q'' + C q' + K q = B_q A (P_B - P_A)                          (force balance, paper eq. 2)
    V0/beta P_A' = Q_A + A v - C_int (P_A - P_B) - C_ext P_A        (continuity, paper eq. 1)
    V0/beta P_B' = Q_B - A v - C_int (P_B - P_A) - C_ext P_B

with v = B_q^T q' the piston velocity, every quantity a deviation from the operating point.
What it leaves out: the chamber volumes' change with the stroke (V0 -/+ A z; a relative error of
A z / V0), Coulomb and Stribeck friction (no linear equivalent; viscous friction and spring
damping are in C) and the servo (the inputs are the flows delivered into the chambers, the
logged ``q_*`` channels, after the valve gain and the position and mean-pressure trims).
``kind="mechanical"``: states (q, q'), inputs the cylinder forces, outputs the piston
displacements (the oil columns removed).

The eigenvalues of A are the damped modes :func:`rigid.model.modes` reports (the same
function, :func:`rigid.model.modes.linearize`, builds the matrices), plus the real poles of
leakage (and, without springs, the rigid-body pole at zero of a free heave/pitch).
"""

from __future__ import annotations

import io
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
import numpy.typing as npt

from rigid.exceptions import ParameterError
from rigid.model.modes import linearize
from rigid.model.params import Oscillator1DoF, Oscillator2DoF

__all__ = ["LinearModel", "linear_model", "write_linear_model", "read_linear_model", "EXPORT_FORMATS",
           "CSV_FILES", "export_path"]

Oscillator = Oscillator1DoF | Oscillator2DoF
Kind = Literal["integrated", "mechanical"]
#: ``rigid export --format`` choices
EXPORT_FORMATS = ("statespace-npz", "mat", "csv")
#: the files of the csv format, in its folder
CSV_FILES = ("A.csv", "B.csv", "C.csv", "D.csv", "operating_point.csv")
_MATRICES = ("A", "B", "C", "D")


@dataclass(frozen=True, slots=True, kw_only=True)
class LinearModel:
    """A linearised model: x' = A x + B u, y = C x + D u, in deviations from the operating point.

    The absolute values are ``x_op + x``, ``u_op + u``, ``y_op + y`` (SI units).

    Attributes
    ----------
    name, dof, kind : the model's name, 1 or 2, ``"integrated"`` or ``"mechanical"``.
    A, B, C, D : numpy.ndarray
        The state-space matrices (SI).
    states, inputs, outputs : tuple of str
        Names, in the order of the rows/columns (the log's channel names where there is one:
        ``z``, ``p_a``, ``q_left_b``, ...; ``v_*`` velocities, ``theta`` and ``omega_pitch`` the
        pitch angle and its rate).
    state_units, input_units, output_units : tuple of str
        SI unit of each.
    x_op, u_op, y_op : numpy.ndarray
        The operating point: mid-stroke at rest, chamber A at the servo's ``p_a_fix_Pa``,
        chamber B above it by the static load over the piston area, and the flows that make up
        the leakage there (mechanical: the static cylinder forces).
    """

    name: str
    dof: int
    kind: str
    A: npt.NDArray[np.float64]
    B: npt.NDArray[np.float64]
    C: npt.NDArray[np.float64]
    D: npt.NDArray[np.float64]
    states: tuple[str, ...]
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    state_units: tuple[str, ...]
    input_units: tuple[str, ...]
    output_units: tuple[str, ...]
    x_op: npt.NDArray[np.float64]
    u_op: npt.NDArray[np.float64]
    y_op: npt.NDArray[np.float64]
    notes: tuple[str, ...] = field(default=())

    def eigenvalues(self) -> npt.NDArray[np.complex128]:
        """Eigenvalues of A [1/s], sorted by magnitude."""
        lam = np.linalg.eigvals(self.A).astype(complex)
        return lam[np.argsort(np.abs(lam), kind="stable")]

    def frequency_response(self, freq_hz: npt.ArrayLike) -> npt.NDArray[np.complex128]:
        """G(j 2 pi f) = C (j w I - A)^-1 B + D, shape (outputs, inputs, frequencies)."""
        f = np.atleast_1d(np.asarray(freq_hz, dtype=float))
        n = self.A.shape[0]
        out = np.empty((self.C.shape[0], self.B.shape[1], f.size), dtype=complex)
        for i, fi in enumerate(f):
            out[:, :, i] = self.C @ np.linalg.solve(2j * math.pi * fi * np.eye(n) - self.A, self.B) + self.D
        return out

    def to_control(self):  # noqa: ANN201 - a control.StateSpace; python-control is imported inside
        """The model as a named :class:`control.StateSpace` (``sys.input_labels`` ...)."""
        import control

        return control.ss(self.A, self.B, self.C, self.D, states=list(self.states), inputs=list(self.inputs),
                          outputs=list(self.outputs), name=self.name)

    def arrays(self) -> dict[str, Any]:
        """Every field as an array (the ``.npz`` / ``.mat`` variables; strings as str arrays)."""
        out: dict[str, Any] = {k: getattr(self, k) for k in _MATRICES}
        for k in ("states", "inputs", "outputs", "state_units", "input_units", "output_units", "notes"):
            out[k] = np.array(getattr(self, k), dtype=str)
        out.update(x_op=self.x_op, u_op=self.u_op, y_op=self.y_op)
        out.update(name=np.array(self.name), dof=np.array(self.dof), kind=np.array(self.kind))
        return out


def _names(osc: Oscillator, kind: str) -> tuple[tuple[str, ...], ...]:
    q: tuple[str, ...]
    v: tuple[str, ...]
    sides: tuple[str, ...]
    qu: tuple[str, ...]
    vu: tuple[str, ...]
    zs: tuple[str, ...]
    if osc.dof == 1:
        q, v, sides = ("z",), ("v",), ("",)
        qu, vu = ("m",), ("m/s",)
        zs = ("z",)
    else:
        q, v, sides = ("z_heave", "theta"), ("v_heave", "omega_pitch"), ("left_", "right_")
        qu, vu = ("m", "rad"), ("m/s", "rad/s")
        zs = ("z_left", "z_right")
    if kind == "mechanical":
        forces = ("force",) if osc.dof == 1 else ("force_left", "force_right")
        return (q + v, qu + vu, forces, ("N",) * len(forces), zs, ("m",) * len(zs))
    p = tuple(f"p_{s}{c}" for s in sides for c in ("a", "b"))
    qq = tuple(f"q_{s}{c}" for s in sides for c in ("a", "b"))
    return (q + v + p, qu + vu + ("Pa",) * len(p), qq, ("m^3/s",) * len(qq), zs + p,
            ("m",) * len(zs) + ("Pa",) * len(p))


def _static_forces(osc: Oscillator) -> tuple[float, ...]:
    """Cylinder forces [N] holding the mold at rest at mid-stroke (left, right)."""
    return (osc.static_load_N,) if isinstance(osc, Oscillator1DoF) else osc.static_forces_N


def linear_model(osc: Oscillator, *, kind: Kind = "integrated") -> LinearModel:
    """The model linearised about mid-stroke at rest, named and with its operating point.

    Parameters
    ----------
    osc : Oscillator1DoF or Oscillator2DoF
        A preset (:func:`rigid.model.get_preset`) or a parameter file's model
        (:func:`rigid.model.paramfile.read_params`).
    kind : {"integrated", "mechanical"}
        Mechanics and oil columns, driven by the entrance flows (default), or the mechanics
        alone, driven by the cylinder forces.

    Examples
    --------
    >>> from rigid.model import get_preset
    >>> lm = linear_model(get_preset("paper-1dof"))
    >>> lm.states, lm.inputs, lm.outputs
    (('z', 'v', 'p_a', 'p_b'), ('q_a', 'q_b'), ('z', 'p_a', 'p_b'))
    >>> round(float(abs(lm.eigenvalues()[-1].imag)) / (2 * math.pi), 3)   # omega_h of paper eq. 7 [Hz]
    22.95
    """
    if kind not in ("integrated", "mechanical"):
        raise ParameterError("kind", kind, "'integrated' or 'mechanical'", "linear_model")
    A, B, C, D = (np.asarray(m, dtype=float) for m in linearize(osc, kind=kind, as_arrays=True))
    states, su, inputs, iu, outputs, ou = _names(osc, kind)
    n = osc.dof
    forces = _static_forces(osc)
    notes = ["deviations from the operating point x_op, u_op, y_op (SI units)",
             "Coulomb and Stribeck friction left out (no linear equivalent)"]
    if kind == "mechanical":
        x_op = np.zeros(2 * n)
        u_op = np.array(forces, dtype=float)
        y_op = np.zeros(n)
    else:
        x_op = np.zeros(2 * n + 2 * len(forces))
        u_op = np.zeros(2 * len(forces))
        pa0 = osc.servo.p_a_fix_Pa
        for j, (cyl, f0) in enumerate(zip(osc.cylinders, forces)):
            ab = cyl.chamber_b[0]
            # A_B P_B - A_A P_A = f0 (a symmetric cylinder: P_B = P_A + f0 / A)
            pb0 = pa0 + f0 / ab if not cyl.single_rod else (cyl.piston_area_m2 * pa0 + f0) / ab
            x_op[2 * n + 2 * j:2 * n + 2 * j + 2] = (pa0, pb0)
            ci, ce = cyl.leakage_internal_m5_per_Ns, cyl.leakage_external_m5_per_Ns
            u_op[2 * j:2 * j + 2] = (ci * (pa0 - pb0) + ce * pa0, ci * (pb0 - pa0) + ce * pb0)
        y_op = C @ x_op
        notes += ["inputs: the entrance flows delivered into the chambers (the logged q_* channels)",
                  "chamber volumes taken at mid-stroke (V0), valid for strokes with A z << V0"]
    return LinearModel(name=osc.name, dof=osc.dof, kind=kind, A=A, B=B, C=C, D=D, states=states, inputs=inputs,
                       outputs=outputs, state_units=su, input_units=iu, output_units=ou, x_op=x_op, u_op=u_op,
                       y_op=y_op, notes=tuple(notes))


def export_path(model_path: str | Path, fmt: str) -> Path:
    """The default output of ``rigid export`` beside the parameter file: ``<stem>.statespace.npz``,
    ``<stem>.statespace.mat`` or the folder ``<stem>.statespace/`` (csv)."""
    p = Path(model_path)
    stem = p.name[: -len(p.suffix)] if p.suffix else p.name
    suffix = {"statespace-npz": ".statespace.npz", "mat": ".statespace.mat", "csv": ".statespace"}[fmt]
    return p.with_name(stem + suffix)


def _csv_table(rows: tuple[str, ...], cols: tuple[str, ...], m: npt.NDArray[np.float64], corner: str) -> str:
    lines = [",".join([corner, *cols])]
    lines += [",".join([r, *(repr(float(v)) for v in row)]) for r, row in zip(rows, m)]
    return "\n".join(lines) + "\n"


def _csv_files(lm: LinearModel) -> dict[str, str]:
    x, u, y = lm.states, lm.inputs, lm.outputs
    files = {"A.csv": _csv_table(x, x, lm.A, "d/dt of \\ state"),
             "B.csv": _csv_table(x, u, lm.B, "d/dt of \\ input"),
             "C.csv": _csv_table(y, x, lm.C, "output \\ state"),
             "D.csv": _csv_table(y, u, lm.D, "output \\ input")}
    op = ["role,name,unit,operating_point"]
    for role, names, units, vals in (("state", x, lm.state_units, lm.x_op), ("input", u, lm.input_units, lm.u_op),
                                     ("output", y, lm.output_units, lm.y_op)):
        op += [f"{role},{n},{un},{float(v)!r}" for n, un, v in zip(names, units, vals)]
    files["operating_point.csv"] = "\n".join(op) + "\n"
    return files


def write_linear_model(lm: LinearModel, path: str | Path, fmt: str) -> list[Path]:
    """Write ``lm`` atomically; returns the files written.

    ``statespace-npz``: :func:`numpy.savez` of :meth:`LinearModel.arrays` (read it with
    ``numpy.load(path)``, no pickle needed).  ``mat``: :func:`scipy.io.savemat` of the same
    variables, names as cell arrays of strings (MATLAB:
    ``load(path); sys = ss(A, B, C, D, 'StateName', cellstr(states), 'InputName', cellstr(inputs),
    'OutputName', cellstr(outputs))``).  ``csv``: a folder with ``A.csv``, ``B.csv``, ``C.csv``,
    ``D.csv`` (first row the column names, first column the row names, floats exact) and
    ``operating_point.csv`` (role, name, unit, value of every state, input and output).
    """
    from rigid._atomic import write_bytes_atomic, write_text_atomic

    p = Path(path)
    if fmt == "statespace-npz":
        buf = io.BytesIO()
        np.savez(buf, **lm.arrays())
        write_bytes_atomic(p, buf.getvalue())
        return [p]
    if fmt == "mat":
        import scipy.io

        buf = io.BytesIO()
        mat = lm.arrays()
        for k in ("states", "inputs", "outputs", "state_units", "input_units", "output_units", "notes"):
            mat[k] = np.array(list(mat[k]), dtype=object)  # a cell array of strings
        for k in ("name", "kind"):
            mat[k] = str(mat[k])
        scipy.io.savemat(buf, mat, oned_as="column")
        write_bytes_atomic(p, buf.getvalue())
        return [p]
    if fmt == "csv":
        p.mkdir(exist_ok=True)
        written = []
        for name, text in _csv_files(lm).items():
            write_text_atomic(p / name, text)
            written.append(p / name)
        return written
    raise ParameterError("fmt", fmt, f"one of {', '.join(EXPORT_FORMATS)}", "write_linear_model")


def read_linear_model(path: str | Path) -> LinearModel:
    """Read back a ``statespace-npz`` or ``mat`` file written by :func:`write_linear_model`."""
    p = Path(path)
    if p.suffix.lower() == ".mat":
        import scipy.io

        m = scipy.io.loadmat(p, simplify_cells=True)

        def text(k: str) -> tuple[str, ...]:
            v = m[k]
            return (str(v),) if isinstance(v, str) else tuple(str(s) for s in np.atleast_1d(v))

        def vec(k: str) -> npt.NDArray[np.float64]:
            return np.atleast_1d(np.asarray(m[k], dtype=float))

        def mat2(k: str, rows: int, cols: int) -> npt.NDArray[np.float64]:
            return np.asarray(m[k], dtype=float).reshape(rows, cols)

        states, inputs, outputs = text("states"), text("inputs"), text("outputs")
        ns, nu, ny = len(states), len(inputs), len(outputs)
        return LinearModel(name=str(m["name"]), dof=int(m["dof"]), kind=str(m["kind"]), A=mat2("A", ns, ns),
                           B=mat2("B", ns, nu), C=mat2("C", ny, ns), D=mat2("D", ny, nu), states=states,
                           inputs=inputs, outputs=outputs, state_units=text("state_units"),
                           input_units=text("input_units"), output_units=text("output_units"), x_op=vec("x_op"),
                           u_op=vec("u_op"), y_op=vec("y_op"), notes=text("notes"))
    with np.load(p, allow_pickle=False) as z:
        def names(k: str) -> tuple[str, ...]:
            return tuple(str(s) for s in z[k])

        return LinearModel(name=str(z["name"]), dof=int(z["dof"]), kind=str(z["kind"]),
                           **{k: np.asarray(z[k], dtype=float) for k in _MATRICES},
                           states=names("states"), inputs=names("inputs"), outputs=names("outputs"),
                           state_units=names("state_units"), input_units=names("input_units"),
                           output_units=names("output_units"), x_op=z["x_op"], u_op=z["u_op"], y_op=z["y_op"],
                           notes=names("notes"))
