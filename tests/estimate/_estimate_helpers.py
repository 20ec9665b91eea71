"""Helpers for rigid.estimate tests: analytic chirps, noise, rig of the plant preset."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

RATE_HZ = 1000.0
Z_NOISE_M = 2e-6
Z_QUANTUM_M = 0.5e-6
P_NOISE_PA = 2e4
P_QUANTUM_PA = 1e3


@dataclass(frozen=True)
class Chirp:
    """Analytic linear chirp z = S sin(phi) with exact derivatives."""

    t: np.ndarray
    z: np.ndarray
    v: np.ndarray
    a: np.ndarray
    p: np.ndarray
    dp: np.ndarray


def make_chirp(n: int, *, stroke_m: float = 3e-3, f0: float = 1.0, f1: float = 7.0,
               duration_s: float = 60.0, rate_hz: float = RATE_HZ) -> Chirp:
    t = np.arange(n) / rate_hz
    k = (f1 - f0) / duration_s
    phi = 2 * np.pi * (f0 * t + 0.5 * k * t**2)
    w = 2 * np.pi * (f0 + k * t)
    wd = 2 * np.pi * k
    z = stroke_m * np.sin(phi)
    v = stroke_m * w * np.cos(phi)
    a = stroke_m * (wd * np.cos(phi) - w**2 * np.sin(phi))
    p = 8e6 + 3e5 * np.sin(phi + 0.4)
    dp = 3e5 * w * np.cos(phi + 0.4)
    return Chirp(t=t, z=z, v=v, a=a, p=p, dp=dp)


def noisy(x: np.ndarray, std: float, quantum: float, rng: np.random.Generator) -> np.ndarray:
    return np.round((x + std * rng.standard_normal(x.size)) / quantum) * quantum


def chirp_log(chirp: Chirp, rng: np.random.Generator):
    from rigid.io import SweepLog

    df = pd.DataFrame({"t": chirp.t, "z": noisy(chirp.z, Z_NOISE_M, Z_QUANTUM_M, rng),
                       "p_a": noisy(chirp.p, P_NOISE_PA, P_QUANTUM_PA, rng),
                       "p_b": noisy(chirp.p[::-1].copy(), P_NOISE_PA, P_QUANTUM_PA, rng)})
    return SweepLog(data=df)


def plant_rig(osc):
    from rigid.io.rig import CylinderSpec, RigDescription

    cl, cr = osc.cylinder_left, osc.cylinder_right
    return RigDescription(
        name="plant", dof=2,
        cylinder_left=CylinderSpec(piston_area_m2=cl.piston_area_m2, chamber_volume_m3=cl.chamber_volume_m3),
        cylinder_right=CylinderSpec(piston_area_m2=cr.piston_area_m2, chamber_volume_m3=cr.chamber_volume_m3),
        l_h_left_m=osc.arm_left_m, l_h_right_m=osc.arm_right_m)
