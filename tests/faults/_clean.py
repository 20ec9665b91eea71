"""Clean logs a new user tries first, made by both simulators: rigid's own
(:mod:`rigid.model`) and the independent one (``tests/independent/sim.py``: servo valves, a
digital position loop, sensor offsets, an anti-alias chain).  Nothing in them is a sensor fault:
the scan must find nothing and change no sample.

Each builder returns ``(table, rig_dict)``: the canonical channels (SI) and the rig file as a
dict (``None``: the log needs none).
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # the independent simulator

from independent.sim import simulate_log

from rigid.cli import rig_for
from rigid.model import LinearChirp, SensorNoise, SteppedSine, get_preset, simulate

__all__ = ["CLEAN", "Builder", "crossfade"]

Builder = Callable[[], tuple[pd.DataFrame, dict[str, Any] | None]]


def crossfade(a: pd.DataFrame, b: pd.DataFrame) -> pd.DataFrame:
    """``a`` turning smoothly into ``b`` over the log (a raised cosine): the same command, a
    property of the plant (the oil's bulk modulus as it warms) changing slowly."""
    t = a["t"].to_numpy()
    w = 0.5 - 0.5 * np.cos(np.pi * (t - t[0]) / (t[-1] - t[0]))
    out = a.copy()
    for c in a.columns:
        if c != "t" and not c.startswith("z_ref"):
            out[c] = (1 - w) * a[c].to_numpy() + w * b[c].to_numpy()
    return out


# ---- the independent simulator ---------------------------------------------------------------
def _ind(*args: Any, **kw: Any) -> tuple[pd.DataFrame, dict[str, Any] | None]:
    log, truth = simulate_log(*args, **kw)
    return log.data, truth["rig"]


def _ind_warming() -> tuple[pd.DataFrame, dict[str, Any] | None]:
    kw: dict[str, Any] = {"duration_s": 20.0, "seed": 3}
    (a, rig), (b, _r) = _ind("plant", bulk_modulus_Pa=1.4e9, **kw), _ind("plant", bulk_modulus_Pa=1.0e9, **kw)
    return crossfade(a, b), rig


_STANDSTILL = [("idle", 3.0, {}), ("steps", 6.0, {"stroke_m": 0.005, "hold_s": 1.0}), ("idle", 3.0, {})]

INDEPENDENT: dict[str, Builder] = {
    # a servo-valve rig, stepped sine heave sweep, 500 Hz, no flow meters
    "stepped_500hz": lambda: _ind("plant", "stepped", fs_hz=500.0, duration_s=30.0, flows=False,
                                  excitation_params={"f0_hz": 1.0, "f1_hz": 10.0, "step_hz": 1.0}),
    # a light, stiff rig: the oil column (integrated heave mode) near 140 Hz, 1 kHz
    "stiff_140hz": lambda: _ind("plant", duration_s=20.0, mass_kg=2000.0, inertia_kgm2=833.0,
                                bulk_modulus_Pa=1.8e9, excitation_params={"f1_hz": 20.0}),
    "worn_leakage_5x": lambda: _ind("plant", duration_s=20.0, leakage_internal_left_m5_per_Ns=15e-12),
    "warming_oil": _ind_warming,
    # a positioning drive standing still before and after its moves (a 5 um encoder)
    "standstill": lambda: _ind("1dof", _STANDSTILL, z_quantum_m=5e-6, z_noise_m=0.5e-6),
    "standstill_plant": lambda: _ind("plant", [("idle", 3.0, {}), ("linear_chirp", 14.0, {"stroke_m": 0.003}),
                                               ("idle", 3.0, {})], flows=False, z_quantum_m=5e-6, z_noise_m=0.5e-6),
    # a load cell on a drive whose friction flips at every velocity reversal
    "force_1dof": lambda: _ind("1dof", duration_s=20.0,
                               excitation_params={"f0_hz": 0.5, "f1_hz": 5.0, "stroke_m": 0.004}),
}


# ---- rigid's simulator -----------------------------------------------------------------------
_NOISE = SensorNoise()


def _rig(osc: Any, table: pd.DataFrame) -> tuple[pd.DataFrame, dict[str, Any] | None]:
    return table, rig_for(osc)


def _light_stiff() -> Any:
    osc = get_preset("plant")
    cyl = {s: replace(getattr(osc, f"cylinder_{s}"), bulk_modulus_Pa=1.35e9) for s in ("left", "right")}
    springs = {s: replace(getattr(osc, f"spring_{s}"), preload_N=getattr(osc, f"spring_{s}").preload_N / 8)
               for s in ("left", "right")}
    return replace(osc, mass_kg=1500.0, inertia_kgm2=625.0, cylinder_left=cyl["left"], cylinder_right=cyl["right"],
                   spring_left=springs["left"], spring_right=springs["right"])


def _worn() -> Any:
    osc = get_preset("plant")
    left = osc.cylinder_left
    return replace(osc, cylinder_left=replace(left, leakage_internal_m5_per_Ns=5 * left.leakage_internal_m5_per_Ns))


def _with_beta(beta: float) -> Any:
    osc = get_preset("plant")
    return replace(osc, cylinder_left=replace(osc.cylinder_left, bulk_modulus_Pa=beta),
                   cylinder_right=replace(osc.cylinder_right, bulk_modulus_Pa=beta))


def _chirp(osc: Any, f1: float = 7.0, rate: float = 1000.0, **kw: Any) -> pd.DataFrame:
    return simulate(osc, LinearChirp(f0_hz=1.0, f1_hz=f1, duration_s=20.0, stroke_m=0.002), rate_hz=rate,
                    noise=_NOISE, seed=2, **kw).table


def _rigid_warming() -> tuple[pd.DataFrame, dict[str, Any] | None]:
    return crossfade(_chirp(_with_beta(1.3e9)), _chirp(_with_beta(0.95e9))), rig_for(get_preset("plant"))


def _rigid_standstill() -> tuple[pd.DataFrame, dict[str, Any] | None]:
    """Rest (3 s), a chirp, rest (3 s): at rest every channel holds its value at the move's
    end, with sensor noise on the pressures and a displacement encoder (5 um) quieter than its
    step, the commands constant."""
    osc = get_preset("plant")
    noise = replace(_NOISE, displacement_std_m=0.5e-6, displacement_quantum_m=5e-6)
    ex = LinearChirp(f0_hz=1.0, f1_hz=5.0, duration_s=14.0, stroke_m=0.002)
    move = simulate(osc, ex, rate_hz=1000.0, noise=noise, seed=4, start="rest").table
    rng = np.random.default_rng(5)
    n = 3000
    parts = []
    for row in (0, len(move) - 1):
        rest = pd.DataFrame({c: np.full(n, move[c].iloc[row]) for c in move.columns})
        for c in rest.columns:
            if c.startswith("p_"):
                rest[c] = np.round((rest[c] + 2e4 * rng.standard_normal(n)) / 1e3) * 1e3
            elif c.startswith("q_"):
                rest[c] = np.round(2e-6 * rng.standard_normal(n) / 1e-7) * 1e-7
            elif c.startswith("z_") and not c.startswith("z_ref"):
                rest[c] = np.round(rest[c] / 5e-6) * 5e-6
            elif c.startswith("z_ref"):
                rest[c] = 0.0 if row == 0 else float(move[c].iloc[-1])
        parts.append(rest)
    table = pd.concat([parts[0], move, parts[1]], ignore_index=True)
    table["t"] = np.arange(len(table)) / 1000.0
    return table, rig_for(osc)


def _rigid_force_1dof() -> tuple[pd.DataFrame, dict[str, Any] | None]:
    """A press driving a damper through a load cell: ``paper-1dof-spring`` with Coulomb
    friction (its force flips at every velocity reversal), the force logged, no pressures."""
    from rigid.model.params import Friction

    osc = replace(get_preset("paper-1dof-spring"), friction=Friction(coulomb_N=30.0, viscous_Ns_per_m=5.0,
                                                                      smoothing_m_s=1e-4))
    ex = LinearChirp(f0_hz=0.5, f1_hz=5.0, duration_s=20.0, stroke_m=0.004)
    table = simulate(osc, ex, rate_hz=1000.0, noise=_NOISE, seed=6, force=True, flows=False).table
    return table.drop(columns=[c for c in ("p_a", "p_b") if c in table.columns]), rig_for(osc)


RIGID: dict[str, Builder] = {
    "stepped_500hz": lambda: _rig(get_preset("plant"), simulate(
        get_preset("plant"), SteppedSine(freqs_hz=tuple(float(f) for f in range(1, 11)), dwell_s=2.0, stroke_m=0.002),
        rate_hz=500.0, noise=_NOISE, seed=1, flows=False).table),
    "stiff_140hz": lambda: _rig(_light_stiff(), _chirp(_light_stiff(), f1=20.0)),
    "worn_leakage_5x": lambda: _rig(_worn(), _chirp(_worn())),
    "warming_oil": _rigid_warming,
    "standstill_plant": _rigid_standstill,
    "force_1dof": _rigid_force_1dof,
}

#: "<simulator>/<case>" -> builder
CLEAN: dict[str, Builder] = {**{f"independent/{k}": v for k, v in INDEPENDENT.items()},
                             **{f"rigid/{k}": v for k, v in RIGID.items()}}

