"""Source generator of the specialised simulator kernels, :mod:`rigid.model._fast_kernels`.

The generic kernels of :mod:`rigid.model._kernels` carry every Taylor series ("jet") in rows
of work arrays and loop over orders and rows at run time.  For one model structure (1-DoF or
2-DoF) and one Taylor order the same recursion is a fixed, finite sequence of scalar
operations.  This module writes that sequence out as Python source, one local variable per
jet coefficient, so the compiled loop holds the whole step in registers: no arrays inside
the step, no calls, no loops over orders, the record only at output samples.  The equations
and their order are those of ``predictor_jets``, ``_side_k``, ``jets1`` and ``jets2``
(tests/model/test_fast_kernel.py holds the two to rounding level).

The output is committed (numba caches a function only when its source is a file) and a test
checks it is up to date; regenerate it with::

    python -m rigid.model._fastgen
"""

from __future__ import annotations

import sys
from pathlib import Path

from rigid.model import _kernels as K

__all__ = ["generate", "TARGET"]

TARGET = Path(__file__).with_name("_fast_kernels.py")

#: (name, index) of the side vector entries loaded into locals before the loop
_SIDE = [("A", K.S_A), ("V0", K.S_V0), ("beta", K.S_BETA), ("ci0", K.S_CI), ("ce", K.S_CE),
         ("g", K.S_GAIN), ("Fc", K.S_FC), ("Fs", K.S_FS), ("vst", K.S_VST), ("vs", K.S_VS), ("cv", K.S_CV),
         ("pm", K.P_M), ("pc", K.P_C), ("pk", K.P_K), ("pf0", K.P_F0), ("pFc", K.P_FC), ("pFs", K.P_FS),
         ("pvst", K.P_VST), ("pvs", K.P_VS), ("pcv", K.P_CV), ("pci", K.P_CI), ("pce", K.P_CE),
         ("pafix", K.P_PAFIX), ("past", K.P_PAST), ("split", K.P_SPLIT), ("kq", K.P_KQ), ("S", K.P_S),
         ("ciaft", K.S_CI_AFTER), ("tstep", K.S_T_STEP), ("kp", K.P_KP)]


class _Src:
    """Lines of Python source with an indentation level."""

    def __init__(self) -> None:
        self.lines: list[str] = []
        self.ind = 0

    def __call__(self, line: str) -> None:
        self.lines.append("    " * self.ind + line)

    def block(self, head: str) -> _Src:
        self(head)
        self.ind += 1
        return self

    def end(self) -> None:
        self.ind -= 1


def _sum(terms: list[str]) -> str:
    return " + ".join(terms) if terms else "0.0"


_PHASE_ARGS = "kind, ep, t, e0, e1, e2, rate, lb, nst"
_NP = 6  # phase coefficients returned by _phase (order 4 needs n + 2 = 6)


def _phase_helper() -> list[str]:
    """``_phase``: phase coefficients p0..p6 of the command at t (as ``_phase_jet``)."""
    o = _Src()
    o.block(f"def _phase({_PHASE_ARGS}):")
    o("twopi = 2.0 * math.pi")
    for k in range(_NP + 1):
        o(f"p{k} = 0.0")
    o.block("if kind == 0:")
    o("p0 = twopi * e0 * t + e1")
    o("p1 = twopi * e0")
    o.end()
    o.block("elif kind == 1:")
    o.block("if t <= e2:")
    o("p0 = twopi * (e0 * t + 0.5 * rate * t * t)")
    o("p1 = twopi * (e0 + rate * t)")
    o("p2 = 0.5 * twopi * rate")
    o.end()
    o.block("else:")
    o("p0 = twopi * (e0 * e2 + 0.5 * rate * e2 * e2 + e1 * (t - e2))")
    o("p1 = twopi * e1")
    o.end()
    o.end()
    o.block("elif kind == 2:")
    o.block("if t <= e2:")
    o("ex = math.exp(lb * t)")
    o("p0 = twopi * e0 / lb * (ex - 1.0)")
    o("bk = twopi * e0 / lb * ex")
    fact = 1.0
    for k in range(1, _NP + 1):
        fact *= k
        o("bk *= lb")
        o(f"p{k} = bk / {fact!r}")
    o.end()
    o.block("else:")
    o("p0 = twopi * e0 / lb * (math.exp(lb * e2) - 1.0) + twopi * e1 * (t - e2)")
    o("p1 = twopi * e1")
    o.end()
    o.end()
    o.block("else:")
    o("i = int(t // e0)")
    o.block("if i > nst - 1:")
    o("i = nst - 1")
    o.end()
    o.block("if i < 0:")
    o("i = 0")
    o.end()
    o("p0 = ep[2 + nst + i] + twopi * ep[2 + i] * (t - i * e0)")
    o("p1 = twopi * ep[2 + i]")
    o.end()
    o(f"return {', '.join(f'p{k}' for k in range(_NP + 1))}")
    o.end()
    return o.lines


def _sincos_body(o: _Src, N: int, jmax: int) -> None:
    o("s0 = math.sin(p0)")
    o("c0 = math.cos(p0)")
    for k in range(1, N + 1):
        top = min(k, jmax)
        ts = [f"{j}.0 * p{j} * c{k - j}" for j in range(1, top + 1)]
        tc = [f"{j}.0 * p{j} * s{k - j}" for j in range(1, top + 1)]
        o(f"s{k} = ({_sum(ts)}) / {k}.0")
        if k < N:
            o(f"c{k} = -({_sum(tc)}) / {k}.0")


def _sincos_helper(N: int) -> list[str]:
    """``_sin{N}``: sine coefficients s0..sN of the phase jet (as ``_sincos_jet``; the phase
    coefficients above 2 are zero except for the log chirp, and cost a few multiply-adds)."""
    o = _Src()
    o.block(f"def _sin{N}({', '.join(f'p{k}' for k in range(N + 1))}):")
    _sincos_body(o, N, N)
    o(f"return {', '.join(f's{k}' for k in range(N + 1))}")
    o.end()
    return o.lines


_FRIC_PAR = "Fc, Fs, vst, vs, cv, strib"


def _fric_args(k: int, v: str, r: str) -> str:
    a = [f"{v}{j}" for j in range(k + 1)]
    for q in ("y", "w", "u", "g"):
        a += [f"{r}{q}{j}" for j in range(k)]
    return ", ".join(a)


def _fric_helper(k: int) -> list[str]:
    """``_fric{k}``: coefficient k of F(v) = (Fc + Fs exp(-(v/vst)^2)) tanh(v/vs) + cv v from
    the lower ones (as ``_fric_k``): returns y_k (tanh), w_k (1 - tanh^2), u_k, g_k (the
    Stribeck exponent and exponential, zero without Stribeck friction) and F_k."""
    o = _Src()
    o.block(f"def _fric{k}({_fric_args(k, 'v', '')}, {_FRIC_PAR}):")
    if k == 0:
        o("y0 = math.tanh(v0 / vs)")
        o("w0 = 1.0 - y0 * y0")
    else:
        o(f"y{k} = ({_sum([f'{j}.0 * v{j} * w{k - j}' for j in range(1, k + 1)])}) / ({k}.0 * vs)")
        o(f"w{k} = -({_sum([f'y{j} * y{k - j}' for j in range(k + 1)])})")
    o.block("if strib:")
    o(f"u{k} = -({_sum([f'v{j} * v{k - j}' for j in range(k + 1)])}) / (vst * vst)")
    if k == 0:
        o("g0 = math.exp(u0)")
    else:
        o(f"g{k} = ({_sum([f'{j}.0 * u{j} * g{k - j}' for j in range(1, k + 1)])}) / {k}.0")
    o(f"gy = {_sum([f'g{j} * y{k - j}' for j in range(k + 1)])}")
    o(f"F = Fc * y{k} + Fs * gy + cv * v{k}")
    o.end()
    o.block("else:")
    o(f"u{k} = 0.0")
    o(f"g{k} = 0.0")
    o(f"F = Fc * y{k} + cv * v{k}")
    o.end()
    o(f"return y{k}, w{k}, u{k}, g{k}, F")
    o.end()
    return o.lines


def _fric(o: _Src, k: int, v: str, r: str, p: str) -> None:
    """Call ``_fric{k}`` on velocity jet {v}0..{v}k into {r}y{k} .. {r}F{k} (parameters {p}Fc ...)."""
    par = ", ".join(f"{p}{q}" for q in _FRIC_PAR.split(", "))
    o(f"{r}y{k}, {r}w{k}, {r}u{k}, {r}g{k}, {r}F{k} = _fric{k}({_fric_args(k, v, r)}, {par})")


_PRED_PAR = ("S, A, V0, beta, pm, pc, pk, dPc, pFc, pFs, pvst, pvs, pcv, pstrib, pfric, pci, pce, "
             "pafix, past, split")


def _pred_helper(n: int) -> list[str]:
    """``_pred{n}``: pre-defined displacement, pressures and flows of one side from the sine
    jet (as ``predictor_jets``): returns zp, PA, PB, QA, QB, each at orders 0..n-1."""
    N = n + 2
    o = _Src()
    o.block(f"def _pred{n}({', '.join(f's{k}' for k in range(N + 1))}, {_PRED_PAR}):")
    for k in range(N + 1):
        o(f"zp{k} = S * s{k}")
    for k in range(N):
        o(f"zd{k} = {k + 1}.0 * zp{k + 1}")
    for k in range(N - 1):
        o(f"zdd{k} = {(k + 1) * (k + 2)}.0 * zp{k + 2}")
    o.block("if pfric:")
    for k in range(n + 1):
        _fric(o, k, "zd", "", "p")
    o.end()
    o.block("else:")
    for k in range(n + 1):
        o(f"F{k} = 0.0")
    o.end()
    for k in range(n + 1):
        c = " + dPc" if k == 0 else ""
        o(f"dP{k} = (pm * zdd{k} + pc * zd{k} + pk * zp{k} + F{k}) / A{c}")
    for k in range(n + 1):
        o(f"PA{k} = past * s{k} - split * dP{k}")
        o(f"PB{k} = PA{k} + dP{k}")
    o("PA0 += pafix + split * dPc")
    o("PB0 += pafix + split * dPc")
    for k in range(n):
        v0 = " + V0" if k == 0 else ""
        o(f"VA{k} = -A * zp{k}{v0}")
        o(f"VB{k} = A * zp{k}{v0}")
        o(f"PAd{k} = {k + 1}.0 * PA{k + 1}")
        o(f"PBd{k} = {k + 1}.0 * PB{k + 1}")
    for k in range(n):
        ma = _sum([f"VA{j} * PAd{k - j}" for j in range(k + 1)])
        mb = _sum([f"VB{j} * PBd{k - j}" for j in range(k + 1)])
        o(f"QA{k} = (-A * zd{k} + ({ma}) / beta + pci * (PA{k} - PB{k}) + pce * PA{k})")
        o(f"QB{k} = (A * zd{k} + ({mb}) / beta + pci * (PB{k} - PA{k}) + pce * PB{k})")
    o(f"return {', '.join(f'{q}{k}' for q in ('zp', 'PA', 'PB', 'QA', 'QB') for k in range(n))}")
    o.end()
    return o.lines


def _predictor(o: _Src, s: str, n: int, share: str | None) -> None:
    """Pre-defined displacement, pressures and flows of side ``s`` (orders 0..n-1)."""
    N = n + 2
    sv = ", ".join(f"{s}s{k}" for k in range(N + 1))
    if share is not None:
        o.block("if same:")
        o(f"{sv} = {', '.join(f'{share}s{k}' for k in range(N + 1))}")
        o.end()
        o.block("else:")
    pa = ", ".join(f"{s}{q}" for q in _PHASE_ARGS.split(", ")[3:])
    o(f"{', '.join(f'{s}p{k}' for k in range(_NP + 1))} = _phase({s}kind, ep{s[0]}, t, {pa})")
    o(f"{sv} = _sin{N}({', '.join(f'{s}p{k}' for k in range(N + 1))})")
    if share is not None:
        o.end()
    outs = ", ".join(f"{s}{q}{k}" for q in ("zp", "PA", "PB", "QA", "QB") for k in range(n))
    o(f"{outs} = _pred{n}({sv}, {', '.join(s + q for q in _PRED_PAR.split(', '))})")


def _side(o: _Src, s: str, k: int, ra: int, rb: int) -> None:
    """Order-k friction, flows, pressure rates and force of one cylinder (as ``_side_k``)."""
    _fric(o, k, f"{s}v", f"{s}f", s)
    v0 = f" + {s}V0" if k == 0 else ""
    o(f"{s}va{k} = -{s}A * {s}z{k}{v0}")
    o(f"{s}vb{k} = {s}A * {s}z{k}{v0}")
    o(f"{s}e = {s}zp{k} - {s}z{k}")
    o(f"{s}trim = 0.5 * {s}kp * ({s}PA{k} + {s}PB{k} - X{ra}_{k} - X{rb}_{k})")
    o(f"{s}qa{k} = {s}g * ({s}QA{k} - {s}kq * {s}e) + {s}trim")
    o(f"{s}qb{k} = {s}g * ({s}QB{k} + {s}kq * {s}e) + {s}trim")
    o(f"{s}na = {s}beta * ({s}qa{k} + {s}A * {s}v{k} - {s}ci * (X{ra}_{k} - X{rb}_{k}) - {s}ce * X{ra}_{k})")
    o(f"{s}nb = {s}beta * ({s}qb{k} - {s}A * {s}v{k} - {s}ci * (X{rb}_{k} - X{ra}_{k}) - {s}ce * X{rb}_{k})")
    da = "".join(f" - {s}va{j} * {s}dpa{k - j}" for j in range(1, k + 1))
    db = "".join(f" - {s}vb{j} * {s}dpb{k - j}" for j in range(1, k + 1))
    o(f"{s}dpa{k} = ({s}na{da}) / {s}va0")
    o(f"{s}dpb{k} = ({s}nb{db}) / {s}vb0")
    o(f"{s}fs{k} = {s}A * (X{rb}_{k} - X{ra}_{k}) - {s}fF{k}")


def _jets(o: _Src, dof: int, n: int, predict: bool = True) -> None:
    """State jets X{i}_1..X{i}_n at t from X{i}_0 (as ``jets1``/``jets2``); without
    ``predict`` the predictor's values of the previous call are reused (same t)."""
    if predict:
        _predictor(o, "L_", n, None)
        o("L_ci = L_ci0 if t < L_tstep else L_ciaft")
        if dof == 2:
            _predictor(o, "R_", n, "L_")
            o("R_ci = R_ci0 if t < R_tstep else R_ciaft")
    for k in range(n):
        kk = f"{k + 1}.0"
        if dof == 2:
            o(f"L_z{k} = X0_{k} - l1 * X1_{k}")
            o(f"R_z{k} = X0_{k} + l2 * X1_{k}")
            o(f"L_v{k} = X2_{k} - l1 * X3_{k}")
            o(f"R_v{k} = X2_{k} + l2 * X3_{k}")
            _side(o, "L_", k, 4, 5)
            _side(o, "R_", k, 6, 7)
            c0 = (" + F0Z", " + M0") if k == 0 else ("", "")
            o(f"fz = L_fs{k} + R_fs{k} - (K00 * X0_{k} + K01 * X1_{k}) - (C00 * X2_{k} + C01 * X3_{k}){c0[0]}")
            o(f"mt = -l1 * L_fs{k} + l2 * R_fs{k} - (K01 * X0_{k} + K11 * X1_{k}) - (C01 * X2_{k} + C11 * X3_{k}){c0[1]}")
            o(f"X0_{k + 1} = X2_{k} / {kk}")
            o(f"X1_{k + 1} = X3_{k} / {kk}")
            o(f"X2_{k + 1} = fz / (m * {kk})")
            o(f"X3_{k + 1} = mt / (Jm * {kk})")
            for i, (side, r) in enumerate((("L_", "dpa"), ("L_", "dpb"), ("R_", "dpa"), ("R_", "dpb"))):
                o(f"X{4 + i}_{k + 1} = {side}{r}{k} / {kk}")
        else:
            o(f"L_z{k} = X0_{k}")
            o(f"L_v{k} = X1_{k}")
            _side(o, "L_", k, 2, 3)
            f0 = " + F0" if k == 0 else ""
            o(f"fz = L_fs{k} - K1 * X0_{k} - C1 * X1_{k}{f0}")
            o(f"X0_{k + 1} = X1_{k} / {kk}")
            o(f"X1_{k + 1} = fz / (m * {kk})")
            o(f"X2_{k + 1} = L_dpa{k} / {kk}")
            o(f"X3_{k + 1} = L_dpb{k} / {kk}")


def _prologue(o: _Src, dof: int, ns: int) -> None:
    o("twopi = 2.0 * math.pi")
    sides = ("L_", "R_") if dof == 2 else ("L_",)
    for s in sides:
        sp, ep = f"sp{s[0]}", f"ep{s[0]}"
        for name, idx in _SIDE:
            o(f"{s}{name} = {sp}[{idx}]")
        o(f"{s}kind = kind{s[0]}")
        o(f"{s}e0 = {ep}[0]")
        o(f"{s}e1 = {ep}[1]")
        o(f"{s}e2 = {ep}[2] if {ep}.shape[0] > 2 else 1.0")
        o(f"{s}rate = ({s}e1 - {s}e0) / {s}e2")
        o(f"{s}lb = math.log({s}e1 / {s}e0) / {s}e2 if {s}kind == 2 else 1.0")
        o(f"{s}nst = int({s}e1) if {s}kind == 3 else 1")
        o(f"{s}dPc = {s}pf0 / {s}A")
        o(f"{s}pfric = {s}pFc != 0.0 or {s}pFs != 0.0 or {s}pcv != 0.0")
        o(f"{s}pstrib = {s}pFs != 0.0")
        o(f"{s}strib = {s}Fs != 0.0")
    if dof == 2:
        o("same = kindL == kindR and epL.shape[0] == epR.shape[0]")
        o.block("if same:")
        o.block("for q in range(epL.shape[0]):")
        o.block("if epL[q] != epR[q]:")
        o("same = False")
        o.end()
        o.end()
        o.end()
        for name, idx in (("m", K.G_M), ("Jm", K.G_J), ("l1", K.G_L1), ("l2", K.G_L2), ("K00", K.G_K00),
                          ("K01", K.G_K01), ("K11", K.G_K11), ("C00", K.G_C00), ("C01", K.G_C01),
                          ("C11", K.G_C11), ("F0Z", K.G_F0Z), ("M0", K.G_M0)):
            o(f"{name} = gp[{idx}]")
    else:
        for name, idx in (("m", K.G1_M), ("K1", K.G1_K), ("C1", K.G1_C), ("F0", K.G1_F0)):
            o(f"{name} = gp[{idx}]")
    for i in range(ns):
        o(f"X{i}_0 = x0[{i}]")
    o("rows = 0")
    o("nrows = out.shape[0]")
    o("rec = 1")


def _record(o: _Src, dof: int, ns: int) -> None:
    """One output row from the jets just computed at (t, x), then stop when out is full."""
    o("rec -= 1")
    o.block("if rec == 0:")
    o("rec = sub")
    for i in range(ns):
        o(f"out[rows, {i}] = X{i}_0")
        o(f"out[rows, {ns + i}] = X{i}_1")
    c = 2 * ns
    o(f"out[rows, {c}] = L_zp0")
    o(f"out[rows, {c + 1}] = L_qa0")
    o(f"out[rows, {c + 2}] = L_qb0")
    if dof == 2:
        o(f"out[rows, {c + 3}] = R_zp0")
        o(f"out[rows, {c + 4}] = R_qa0")
        o(f"out[rows, {c + 5}] = R_qb0")
    o("rows += 1")
    o.block("if rows >= nrows:")
    o("break")
    o.end()
    o.end()


def _check(o: _Src, dof: int, ns: int, x: str) -> None:
    """Stop once the state is not finite or a piston has left its chamber (as ``_inside``).

    ``x`` formats the name of state i (``"X{}_0"`` or ``"x{}"``)."""
    fin = " and ".join(f"math.isfinite({x.format(i)})" for i in range(ns))
    x0, x1 = x.format(0), x.format(1)
    if dof == 2:
        o(f"zl = {x0} - l1 * {x1}")
        o(f"zr = {x0} + l2 * {x1}")
        o.block(f"if not ({fin} and abs(zl) * L_A < L_V0 and abs(zr) * R_A < R_V0):")
    else:
        o.block(f"if not ({fin} and abs({x0}) * L_A < L_V0):")
    o("break")
    o.end()


_HEAD = '''# ruff: noqa
"""GENERATED by rigid/model/_fastgen.py (python -m rigid.model._fastgen): do not edit.

The specialised simulator loops, one per model structure and Taylor order (``run_taylor{n}_{dof}``)
and the classical RK4 on the same right-hand side (``run_rk4_{dof}``).  Same arguments (without
``dof``, ``order``, ``method``) and output as :func:`rigid.model._kernels.run`.
"""

import math

from numba import njit

# fast-math without the no-NaN/no-Inf assumptions (the loop checks for divergence), as _kernels
_FM = {"nsz", "arcp", "contract", "afn", "reassoc"}

__all__: list[str] = []
'''

_SIG = "(x0, t0, dt, n_steps, sub, spL, spR, gp, kindL, epL, kindR, epR, out):"


def _taylor(dof: int, n: int) -> str:
    ns = 4 * dof
    o = _Src()
    o("")
    o("")
    o("@njit(cache=True, fastmath=_FM)")
    o.block(f"def run_taylor{n}_{dof}{_SIG}")
    o(f'"""Taylor series of order {n}, {dof}-DoF model."""')
    _prologue(o, dof, ns)
    o.block("for i in range(n_steps + 1):")
    o("t = t0 + i * dt")
    _jets(o, dof, n)
    _record(o, dof, ns)
    for i in range(ns):
        acc = f"X{i}_{n}"
        for k in range(n - 1, -1, -1):
            acc = f"({acc}) * dt + X{i}_{k}" if k < n - 1 else f"{acc} * dt + X{i}_{k}"
        o(f"X{i}_0 = {acc}")
    _check(o, dof, ns, "X{}_0")
    o.end()
    o("return rows")
    o.end()
    return "\n".join(o.lines) + "\n"


def _rk4(dof: int) -> str:
    ns = 4 * dof
    o = _Src()
    o("")
    o("")
    o("@njit(cache=True, fastmath=_FM)")
    o.block(f"def run_rk4_{dof}{_SIG}")
    o(f'"""Classical RK4 on the order-1 jets, {dof}-DoF model (the record reuses the first stage)."""')
    _prologue(o, dof, ns)
    for i in range(ns):
        o(f"x{i} = X{i}_0")
    o("h = 0.5 * dt")
    o.block("for i in range(n_steps + 1):")
    o("t0s = t0 + i * dt")
    for st, (tt, mul, prev) in enumerate((("t0s", None, None), ("t0s + h", "h", "k1_"), ("t0s + h", "h", "k2_"),
                                          ("t0s + dt", "dt", "k3_"))):
        if st != 2:
            o(f"t = {tt}")
        if prev is not None:
            for i in range(ns):
                o(f"X{i}_0 = x{i} + {mul} * {prev}{i}")
        _jets(o, dof, 1, predict=st != 2)  # stages 2 and 3 share t + h: one predictor
        if st == 0:
            _record(o, dof, ns)
        for i in range(ns):
            o(f"k{st + 1}_{i} = X{i}_1")
    for i in range(ns):
        o(f"x{i} = x{i} + dt / 6.0 * (k1_{i} + 2.0 * k2_{i} + 2.0 * k3_{i} + k4_{i})")
        o(f"X{i}_0 = x{i}")
    _check(o, dof, ns, "x{}")
    o.end()
    o("return rows")
    o.end()
    return "\n".join(o.lines) + "\n"


def generate() -> str:
    """The source of :mod:`rigid.model._fast_kernels`."""
    parts = [_HEAD]
    helpers = [_phase_helper()] + [_sincos_helper(N) for N in (3, 4, 5, 6)]
    helpers += [_fric_helper(k) for k in range(5)] + [_pred_helper(n) for n in (1, 2, 3, 4)]
    for lines in helpers:
        # the predictor's helpers are too large for LLVM's inliner: a call with a 15-double
        # struct return and array reference counts costs more than its arithmetic, so numba
        # inlines them (each is called at most twice per loop); the friction ones LLVM inlines
        inline = ", inline=\"always\"" if lines[0].startswith(("def _phase", "def _sin", "def _pred")) else ""
        parts.append(f"\n\n@njit(cache=True, fastmath=_FM{inline})\n" + "\n".join(lines) + "\n")
    for dof in (1, 2):
        for n in (1, 2, 3, 4):
            parts.append(_taylor(dof, n))
        parts.append(_rk4(dof))
    return "".join(parts)


if __name__ == "__main__":
    TARGET.write_text(generate())
    print(f"wrote {TARGET}", file=sys.stderr)
