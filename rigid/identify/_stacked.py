"""The stacked equations of motion solved from per-log signal Gram matrices.

Every regressor and target of the equations of motion is a fixed linear combination of a few
decimated signals of its log (z, v, a, th, om, al, the Coulomb regressors of every velocity
scale, the forces, a constant): for equation j of log i, ``X_ij = S_i T_ij`` and
``y_ij = S_i t_ij`` with ``S_i`` the (n_i, q) signal matrix.  So every weighted normal matrix
the mechanics fit needs (the unweighted first fit, each velocity scale of the profile, the
friction-law check, the jackknife's blocks) is ``sum_ij w_ij^2 M_ij^T (S_i^T S_i) M_ij`` with
``M_ij = [T_ij | t_ij]``: one q x q Gram matrix per log and time block, computed once, instead
of one tall regressor matrix (and its SVD) per solve.  Rows are visited again only for the
residuals and the Newey-West scores of a final fit, block by block (no (rows, p) matrix is
ever held).

The solution is the one :func:`rigid.identify._regress.fit_wls` computes (same column scaling,
same covariance: Newey-West on the scores summed per instant, widened by the delete-one-block
jackknife); only the rounding differs.  Normal equations square the condition number, so they
are used only while the column-scaled condition number stays below :data:`COND_MAX` (the
relative rounding error of the solution is then below ~1e-10); above it :class:`Fallback` is
raised and the caller solves on the explicit regressor matrix.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from rigid.identify._regress import BartlettStream, LSFit, collinear_pairs, widen_by_jackknife

__all__ = ["Fallback", "Stacked", "COND_MAX"]

FloatArray = npt.NDArray[np.float64]

#: largest column-scaled condition number solved through the normal equations (their rounding
#: error grows as its square: 1e4 -> ~1e-8 relative in the worst-determined direction)
COND_MAX = 1.0e4
#: rows of signals handled at once (a log's jackknife blocks are cut into pieces of this size)
PIECE_ROWS = 1 << 14


class Fallback(Exception):
    """The normal equations are too ill-conditioned: solve on the explicit regressors."""


@dataclass(frozen=True, slots=True)
class _Solved:
    values: FloatArray
    scale: FloatArray
    inv_s: FloatArray  # (Xs^T Xs)^-1 of the column-scaled weighted regressors
    cond: float


class Stacked:
    """The equations of all logs as linear maps of per-log signals (see the module docstring).

    Parameters
    ----------
    data : list of LogData
    equations : callable
        ``equations(i, k)`` -> tuple of (terms, target) per equation of log i at velocity-scale
        index k, each a dict column -> list of (signal, coefficient) (target: a list).
    names : list of str
        The free columns, in order.
    known : dict
        Known columns -> value (moved to the target).
    blocks : int
        Time blocks per log of the jackknife.
    """

    def __init__(self, data: list, equations, names: list[str], known: dict[str, float], blocks: int  # noqa: ANN001 - ``equations``: a callable, see the docstring
                 ) -> None:
        self.data = data
        self.equations = equations
        self.names = list(names)
        self.known = dict(known)
        self.blocks = blocks
        sig: list[str] = []
        for i in range(len(data)):
            for k in range(max(len(data[i].v_grid), 1)):
                for terms, target in equations(i, k):
                    for lst in [*terms.values(), target]:
                        sig += [s for s, _ in lst if s not in sig]
        self.signals = sig
        self.n_eq = len(equations(0, 0))
        self._grams: dict = {}

    # -- signals ---------------------------------------------------------------------------
    def _signal_block(self, i: int, t: npt.NDArray[np.intp] | slice) -> FloatArray:
        c = self.data[i].cols
        n = c["z"][t].size
        out = np.empty((n, len(self.signals)), order="F")  # column writes are contiguous
        for j, s in enumerate(self.signals):
            out[:, j] = 1.0 if s == "1" else c[s][t]
        return out

    def _times(self, i: int, keep: npt.NDArray[np.bool_] | None) -> Sequence[npt.NDArray[np.intp] | slice]:
        """The time indices of each jackknife block of log i (all instants, or those kept), as
        :func:`rigid.identify._regress._block_ids` cuts them."""
        n = self.data[i].cols["z"].size
        t = np.arange(n) if keep is None else np.flatnonzero(keep)
        if t.size == 0:
            return []
        kb = np.minimum((t * self.blocks) // (int(t[-1]) + 1), self.blocks - 1)
        cuts = np.flatnonzero(np.diff(kb)) + 1
        parts = np.split(t, cuts)
        if keep is None:
            return [slice(int(p[0]), int(p[-1]) + 1) for p in parts]
        return parts

    @staticmethod
    def _pieces(tb: npt.NDArray[np.intp] | slice) -> list[npt.NDArray[np.intp] | slice]:
        """A block's instants in pieces of at most :data:`PIECE_ROWS` (bounded temporaries)."""
        if isinstance(tb, slice):
            return [slice(a, min(a + PIECE_ROWS, tb.stop)) for a in range(tb.start, tb.stop, PIECE_ROWS)]
        return [tb[a:a + PIECE_ROWS] for a in range(0, tb.size, PIECE_ROWS)]

    def grams(self, keep: list | None = None) -> list[list[FloatArray]]:
        """Per log, per time block: S_b^T S_b (cached for ``keep`` None)."""
        key = None if keep is None else id(keep)
        if key in self._grams and self._grams[key][0] is keep:
            return self._grams[key][1]
        out = []
        for i in range(len(self.data)):
            gi = []
            for tb in self._times(i, None if keep is None else keep[i]):
                G = np.zeros((len(self.signals), len(self.signals)))
                for pc in self._pieces(tb):
                    S = self._signal_block(i, pc)
                    G += S.T @ S
                gi.append(G)
            out.append(gi)
        self._grams[key] = (keep, out)
        return out

    # -- linear maps -----------------------------------------------------------------------
    def maps(self, i: int, k: int, extra: dict[str, int] | None = None) -> list[FloatArray]:
        """Per equation of log i: M = [T | t] (q, p + 1 [+ extra]) so that [X | y] = S M.

        ``extra``: column name -> the velocity-scale index whose Coulomb regressor enters as an
        additional column in the place of that column's (appended after the free columns).
        """
        names = self.names
        ex = list(extra or {})
        out: list[FloatArray] = []
        for terms, target in self.equations(i, k):
            M = np.zeros((len(self.signals), len(names) + len(ex) + 1))
            for s, a in target:
                M[self.signals.index(s), -1] += a
            for col, lst in terms.items():
                if col in self.known:
                    for s, a in lst:
                        M[self.signals.index(s), -1] -= self.known[col] * a
                elif col in names:
                    for s, a in lst:
                        M[self.signals.index(s), names.index(col)] += a
            if extra:
                alt = self.equations(i, int(extra[ex[0]]))[len(out)][0]
                for j, col in enumerate(ex):
                    if col in alt and col in names:
                        for s, a in alt[col]:
                            M[self.signals.index(s), len(names) + j] += a
            out.append(M)
        return out

    def normal(self, k: int, w: FloatArray, grams: list[list[FloatArray]], extra: dict[str, int] | None = None,
               block: tuple[int, int] | None = None) -> FloatArray:
        """The weighted augmented normal matrix [Xw | yw]^T [Xw | yw] (or that of one block)."""
        out = None
        for i, gi in enumerate(grams):
            if (block is not None and block[0] != i) or not gi:
                continue
            if block is not None:
                G = gi[block[1]]
            else:
                G = gi[0].copy()
                for g in gi[1:]:
                    G += g
            for j, M in enumerate(self.maps(i, k, extra)):
                term = (w[i * self.n_eq + j] ** 2) * (M.T @ G @ M)
                out = term if out is None else out + term
        if out is None:  # no rows at all: the explicit path reports it
            raise Fallback
        return out

    # -- solves ----------------------------------------------------------------------------
    @staticmethod
    def solve(A: FloatArray) -> _Solved:
        """Column-scaled solution of the augmented normal matrix ``A`` (Fallback when too
        ill-conditioned)."""
        p = A.shape[0] - 1
        d = np.diag(A)[:p].copy()
        scale = np.sqrt(np.clip(d, 0.0, None))
        scale[scale == 0] = 1.0
        G = A[:p, :p] / np.outer(scale, scale)
        lam, V = np.linalg.eigh(0.5 * (G + G.T))
        if not lam[0] > 0 or not np.sqrt(lam[-1] / lam[0]) <= COND_MAX:
            raise Fallback
        inv_s = (V / lam) @ V.T
        bs = inv_s @ (A[:p, p] / scale)
        return _Solved(values=bs / scale, scale=scale, inv_s=inv_s, cond=float(np.sqrt(lam[-1] / lam[0])))

    @staticmethod
    def rss(A: FloatArray, b: FloatArray) -> float:
        """||yw - Xw b||^2 from the augmented normal matrix."""
        r = np.concatenate([-b, [1.0]])
        return float(r @ A @ r)

    def equation_rms(self, k: int, b: FloatArray) -> FloatArray:
        """Per log and equation (flat): the RMS of the raw residual y - X b, from the Gram
        matrices (its rounding is ~eps (|y| / |e|)^2 relative: negligible for a weight)."""
        grams = self.grams()
        r = np.concatenate([-b, [1.0]])
        out = []
        for i, gi in enumerate(grams):
            G = gi[0].copy()
            for x in gi[1:]:
                G += x
            n = self.data[i].cols["z"].size
            for M in self.maps(i, k):
                v = M @ r
                out.append(float(np.sqrt(max(float(v @ G @ v), 0.0) / n)))
        return np.array(out)

    def fit(self, k: int, w: FloatArray, lag: int, keep: list | None = None) -> LSFit:
        """The weighted fit with the Newey-West covariance widened by the block jackknife.

        ``keep``: per log, the instants to use (None: all).  The fit's residuals are kept for
        :meth:`xt_e` and :meth:`change`.
        """
        grams = self.grams(keep)
        sol = self.solve(self.normal(k, w, grams))
        b, scale = sol.values, sol.scale
        p = b.size
        S_nw = np.zeros((p, p))
        sse, nrow = 0.0, 0
        # per log, block and equation: S^T (w^2 e), for X^T W^2 e of any design (see :meth:`xt_e`)
        self._h = []
        for i in range(len(self.data)):
            S_i, sse_i, n_i, h_i = self._scores(i, k, b, scale, w, lag, None if keep is None else keep[i])
            S_nw += S_i
            sse += sse_i
            nrow += n_i
            self._h.append(h_i)
        cov = (sol.inv_s @ S_nw @ sol.inv_s) / np.outer(scale, scale)
        # one step of iterative refinement: the normal equations' rounding (~cond^2 eps) down to
        # that of an orthogonal solve, from the residuals' X^T W^2 e just accumulated
        delta = (sol.inv_s @ (self.xt_e(k)[:p] / scale)) / scale
        b = b + delta
        self._last = (k, b, delta)
        cov, infl = self._jackknife(cov, k, w, grams, delta)
        return LSFit(names=tuple(self.names), values=b, cov=cov, cond=sol.cond,
                     rms_residual=float(np.sqrt(sse / nrow)), n_rows=int(nrow), lag=int(lag),
                     collinear=collinear_pairs(self.names, cov), inflation=infl)

    def _scores(self, i: int, k: int, b: FloatArray, scale: FloatArray, w: FloatArray, lag: int,
                keep: npt.NDArray[np.bool_] | None) -> tuple[FloatArray, float, int, list[list[FloatArray]]]:
        """Log i's Newey-West sum of the scaled scores (the equations' scores at one instant
        summed, fed in time order, zero at the instants left out), its weighted residual sum of
        squares, its rows and, per block and equation, S^T (w^2 e)."""
        p = b.size
        Ms = self.maps(i, k)
        ne = len(Ms)
        wi = np.array([w[i * self.n_eq + j] for j in range(ne)])
        # residuals, then each equation's scaled regressors, from the signals in one product
        maps = np.column_stack([M[:, -1] - M[:, :-1] @ b for M in Ms] + [M[:, :-1] / scale for M in Ms])
        times = self._times(i, keep)
        h: list[list[FloatArray]] = []
        if not times:
            return np.zeros((p, p)), 0.0, 0, h
        last = times[-1]
        nw = BartlettStream(p, lag, last.stop if isinstance(last, slice) else int(last[-1]) + 1)
        sse, nrow, end = 0.0, 0, 0
        for tb in times:
            H = np.zeros((len(self.signals), ne))
            for pc in self._pieces(tb):
                a, z = (pc.start, pc.stop) if isinstance(pc, slice) else (int(pc[0]), int(pc[-1]) + 1)
                Sb = self._signal_block(i, pc)
                P = Sb @ maps
                E = P[:, :ne] * wi  # weighted residuals
                sse += float(np.sum(E * E))
                U = E * wi
                sc = U[:, 0:1] * P[:, ne:ne + p]
                for j in range(1, ne):
                    sc += U[:, j:j + 1] * P[:, ne + j * p: ne + (j + 1) * p]
                H += Sb.T @ U
                nrow += ne * Sb.shape[0]
                if a > end:
                    nw.feed(np.zeros((a - end, p)))
                if isinstance(pc, slice):
                    nw.feed(sc)
                else:
                    g = np.zeros((z - a, p))
                    g[pc - a] = sc
                    nw.feed(g)
                end = z
            h.append([H[:, j] for j in range(ne)])
        return nw.result(), sse, nrow, h

    def xt_e(self, k: int, extra: dict[str, int] | None = None, block: tuple[int, int] | None = None) -> FloatArray:
        """X^T W^2 e of the design (with ``extra`` columns) for the residuals e of the last
        :meth:`fit` (before its refinement step), over all rows or one (log, block)'s."""
        out = None
        for i, hi in enumerate(self._h):
            Ms = self.maps(i, k, extra)
            for jb, hb in enumerate(hi):
                if block is not None and block != (i, jb):
                    continue
                for M, hj in zip(Ms, hb):
                    term = M[:, :-1].T @ hj
                    out = term if out is None else out + term
        if out is None:  # no rows at all: the explicit path reports it
            raise Fallback
        return out

    def change(self, k: int, w: FloatArray, extra: dict[str, int] | None = None) -> FloatArray:
        """The change of the last :meth:`fit`'s (refined) solution when the design is that of
        velocity-scale index ``k`` with ``extra`` columns: (p + n_extra,), the new solution
        minus the old one padded with zeros.  Solved for the change itself, from the last
        fit's residuals, so that its rounding is relative to the change, not to the solution."""
        kb, b1, delta = self._last
        grams = self.grams()
        A = self.normal(k, w, grams, extra)
        q = A.shape[0] - 1
        p = len(self.names)
        g = np.zeros(q)
        for i, gi in enumerate(grams):
            G = gi[0].copy()
            for x in gi[1:]:
                G += x
            hs = [sum(hb[j] for hb in self._h[i]) for j in range(self.n_eq)]
            for j, (Mn, Mb, hj) in enumerate(zip(self.maps(i, k, extra), self.maps(i, kb), hs)):
                Tn, Tb = Mn[:, :-1], Mb[:, :-1]
                dT = Tb - Tn[:, :p]  # exact: the designs differ in a few signal coefficients
                # X_new^T W^2 (y - X_new b1) = X_new^T W^2 (e - X_old delta) + X_new^T W^2 (X_old - X_new) b1
                g += Tn.T @ hj + (w[i * self.n_eq + j] ** 2) * (Tn.T @ (G @ (dT @ b1 - Tb @ delta)))
        scale = np.sqrt(np.clip(np.diag(A)[:q], 0.0, None))
        scale[scale == 0] = 1.0
        Gs = A[:q, :q] / np.outer(scale, scale)
        lam, V = np.linalg.eigh(0.5 * (Gs + Gs.T))
        if not lam[0] > 0 or not np.sqrt(lam[-1] / lam[0]) <= COND_MAX:
            raise Fallback
        return ((V / lam) @ (V.T @ (g / scale))) / scale

    def _jackknife(self, cov: FloatArray, k: int, w: FloatArray, grams: list[list[FloatArray]], delta: FloatArray
                   ) -> tuple[FloatArray, FloatArray]:
        """As :func:`rigid.identify._regress._jackknife_widened`, from the blocks' normal matrices.

        The delete-one-block solutions are solved as changes from the (refined) full solution,
        ``(A - A_j)^-1 (g - g_j)`` with g = X^T W^2 e, so that the spread between them is not
        lost in the rounding of the solutions themselves."""
        ids = [(i, j) for i, gi in enumerate(grams) for j in range(len(gi))]
        blocks = [self.normal(k, w, grams, block=b) for b in ids]
        A = blocks[0].copy()
        for B in blocks[1:]:
            A += B
        p = A.shape[0] - 1
        scale = np.sqrt(np.clip(np.diag(A)[:p], 0.0, None))
        scale[scale == 0] = 1.0
        ss = np.outer(scale, scale)
        gb = [self.xt_e(k, block=b)[:p] - B[:p, :p] @ delta for b, B in zip(ids, blocks)]
        g = gb[0].copy()
        for x in gb[1:]:
            g += x
        est = np.empty((len(blocks), p))
        for j, B in enumerate(blocks):
            Aj = (A[:p, :p] - B[:p, :p]) / ss
            est[j] = np.linalg.lstsq(Aj, (g - gb[j]) / scale, rcond=None)[0] / scale
        return widen_by_jackknife(cov, est)
