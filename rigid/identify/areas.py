"""Do the rig file's piston areas agree with the logged pressures? (the dynamic force balance)

Each cylinder's force is ``p_b A_b - p_a A_a`` (docs/design.md section 2).  A common error of
both areas scales every force alike, so the equation of motion cannot see it (it scales the
identified mass, stiffness and friction; only a [known] value would tell).  A wrong *ratio*
``A_b / A_a`` it can see: written with the rig file's areas ``A'``,

    p_b A_b - p_a A_a  ~  (p_b A'_b - p_a A'_a) + gamma (p_b A'_b + p_a A'_a) / 2

up to a common scale, with ``A_b / A_a = (A'_b / A'_a) (1 + gamma / 2) / (1 - gamma / 2)``.  The
equations of motion of the identification are solved once more with the chambers' sum force
``G = (p_b A'_b + p_a A'_a) / 2`` of each cylinder as an extra regressor; its coefficient is
``-gamma``.  With the right areas gamma is zero within its (Newey-West) error; the one area of a
symmetric cylinder given for a single-rod one (bore 200 mm, rod 140 mm: A_b / A_a = 1.96) gives
gamma = 0.65 at hundreds of standard errors, and a mass 37 % low.

Only strong evidence counts (:data:`GAMMA_MIN` and :data:`Z_MIN` both): the sum force is the
chambers' common pressure, which a servo valve moves with the load and the velocity's sign, so
unmodelled friction leaks a little into gamma; a contradiction is a data problem naming the
cylinder (:func:`area_problems`), never a number.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from rigid.identify._regress import fit_wls

if TYPE_CHECKING:  # pragma: no cover
    from rigid.identify._prep import Geometry, LogData
    from rigid.identify.mechanics import MechanicsFit

__all__ = ["AreaCheck", "check_areas", "area_problems", "GAMMA_MIN", "Z_MIN", "SUM_FORCE_COLUMNS"]

#: the smallest area-ratio error counted: |gamma| of 0.1, a ratio 10 % off the rig file's
GAMMA_MIN = 0.1
#: ... and it must be this many standard errors from zero
Z_MIN = 6.0
#: the chambers' sum-force columns of the prepared logs, by cylinder
SUM_FORCE_COLUMNS = {"left": "GL", "right": "GR"}


@dataclass(frozen=True, slots=True, kw_only=True)
class AreaCheck:
    """The force balance's verdict on one cylinder's piston areas (or on both, ``side="both"``).

    Attributes
    ----------
    side : str
        "left", "right" (1-DoF: "left"), or "both" (the two cylinders alike, when the logs do
        not tell them apart).
    gamma, gamma_std : float
        The relative error of the area ratio the force balance sees, and its standard error.
    ratio_file, ratio_data : float
        A_b / A_a of the rig file and the ratio the pressures imply.
    contradicts : bool
        Strong evidence that the rig file's areas are wrong (|gamma| >= GAMMA_MIN and
        |gamma| >= Z_MIN standard errors).
    """

    side: str
    gamma: float
    gamma_std: float
    ratio_file: float
    ratio_data: float
    contradicts: bool

    @property
    def message(self) -> str:
        """The data problem's text (names the cylinder)."""
        who = "both cylinders" if self.side == "both" else f"the {self.side} cylinder"
        return (f"the piston areas of {who} contradict the logged pressures: the dynamic force balance "
                f"needs A_b / A_a = {self.ratio_data:.3g} (gamma {self.gamma:+.3f} ± {self.gamma_std:.2g}), "
                f"the rig file gives {self.ratio_file:.3g}; every force, mass and friction would be wrong")


def _ratio(gamma: float, ratio_file: float) -> float:
    return ratio_file * (1.0 + 0.5 * gamma) / (1.0 - 0.5 * gamma) if abs(gamma) < 2.0 else math.inf


def check_areas(data: list[LogData], geo: Geometry, mech: MechanicsFit) -> tuple[AreaCheck, ...]:
    """The area checks of every cylinder (empty when the logs carry no chamber pressures)."""
    from rigid.identify.mechanics import _equation_weights, _lag, _System

    sides = ("left", "right") if geo.dof == 2 else ("left",)
    cols = [SUM_FORCE_COLUMNS[s] for s in sides]
    if not data or not all(c in d.cols for d in data for c in cols):
        return ()
    names = list(mech.fit.names)
    grid = data[0].v_grid
    k = int(np.argmin(np.abs(np.asarray(grid) - mech.smoothing_m_s))) if len(grid) > 1 else 0
    system = _System(data=data, geo=geo, names=names, known_cols=dict(mech.known))
    X, y, g, _, t = system.build(k)
    extra = []
    for i, d in enumerate(data):
        if geo.dof == 1:
            extra.append(d.cols["GL"][:, None])
            continue
        l1, l2 = geo.arm_left_m, geo.arm_right_m
        gl, gr = d.cols["GL"], d.cols["GR"]
        extra += [np.column_stack([gl, gr]), np.column_stack([-l1 * gl, l2 * gr])]
    E = np.vstack(extra)
    ratios = {s: _file_ratio(geo, s) for s in sides}
    lag = _lag(data)
    w = _equation_weights(X, y, g, names)
    out: list[AreaCheck] = []
    fit = fit_wls(np.hstack([X, E]), y, names + [f"G_{s}" for s in sides], weights=w, lag=lag, groups=g,
                  time_index=t)
    for s in sides:
        gam, sd = fit.get(f"G_{s}")
        out.append(_verdict(s, -gam, sd, ratios[s]))
    if geo.dof == 2 and not any(c.contradicts for c in out):
        # the two cylinders alike (a heave sweep barely tells them apart)
        both = fit_wls(np.hstack([X, E.sum(axis=1, keepdims=True)]), y, names + ["G"], weights=w, lag=lag,
                       groups=g, time_index=t)
        gam, sd = both.get("G")
        same = ratios["left"] if math.isclose(ratios["left"], ratios["right"], rel_tol=1e-9) else math.nan
        out.append(_verdict("both", -gam, sd, same))
    return tuple(out)


def _verdict(side: str, gamma: float, std: float, ratio_file: float) -> AreaCheck:
    strong = bool(np.isfinite(gamma) and np.isfinite(std) and abs(gamma) >= GAMMA_MIN and abs(gamma) >= Z_MIN * std)
    return AreaCheck(side=side, gamma=float(gamma), gamma_std=float(std), ratio_file=ratio_file,
                     ratio_data=_ratio(gamma, ratio_file), contradicts=strong)


def _file_ratio(geo: Geometry, side: str) -> float:
    areas = geo.chambers(side).areas
    return areas[1] / areas[0] if areas is not None else math.nan


def area_problems(checks: tuple[AreaCheck, ...]) -> tuple[str, ...]:
    """The messages of the checks that found a contradiction."""
    return tuple(c.message for c in checks if c.contradicts)
