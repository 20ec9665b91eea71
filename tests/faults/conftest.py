"""One clean 20-s plant log per session (1 kHz, sensor noise), its rig file and its truth; the
probes of :mod:`_inject` are written beside it and analysed by ``rigid analyze`` once each."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pandas as pd
import pytest

from rigid.cli import rig_for
from rigid.io import rig_from_dict, write_rig
from rigid.model import LinearChirp, SensorNoise, get_preset, modes, simulate

DURATION_S = 20.0
RATE_HZ = 1000.0


@dataclass(frozen=True)
class Truth:
    mass_kg: float
    coulomb_left_N: float
    coulomb_right_N: float
    bulk_modulus_Pa: float
    leak_int_left: float
    leak_int_right: float
    mech_1_hz: float
    int_1_hz: float


@dataclass(frozen=True)
class Result:
    rc: int
    stdout: str
    stderr: str
    report: dict | None


@pytest.fixture(scope="session")
def plant_truth() -> Truth:
    osc = get_preset("plant")
    ms = modes(osc)
    return Truth(mass_kg=osc.mass_kg, coulomb_left_N=osc.friction_left.coulomb_N,
                 coulomb_right_N=osc.friction_right.coulomb_N, bulk_modulus_Pa=osc.cylinder_left.bulk_modulus_Pa,
                 leak_int_left=osc.cylinder_left.leakage_internal_m5_per_Ns,
                 leak_int_right=osc.cylinder_right.leakage_internal_m5_per_Ns,
                 mech_1_hz=ms.mechanical[0].freq_hz, int_1_hz=ms.integrated[0].freq_hz)


@pytest.fixture(scope="session")
def clean_table(tmp_path_factory: pytest.TempPathFactory) -> tuple[pd.DataFrame, Path]:
    """The clean log's table (SI) and the folder with its rig file ``rig.toml``."""
    osc = get_preset("plant")
    res = simulate(osc, LinearChirp(f0_hz=1.0, f1_hz=7.0, duration_s=DURATION_S, stroke_m=0.002),
                   rate_hz=RATE_HZ, noise=SensorNoise(), seed=1)
    folder = tmp_path_factory.mktemp("faults")
    write_rig(rig_from_dict(rig_for(osc)), folder / "rig.toml")
    return res.table, folder


def run_analyze(log: Path, rig: Path, out: Path) -> Result:
    env = dict(os.environ, NUMBA_NUM_THREADS="1", OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1")
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(Path(__file__).resolve().parents[2]),
                                                    env.get("PYTHONPATH", "")) if p)
    proc = subprocess.run([sys.executable, "-m", "rigid.cli", "analyze", str(log), "--rig", str(rig),
                           "--json", str(out)], capture_output=True, text=True, env=env, timeout=1800)
    report = json.loads(out.read_text(encoding="utf-8")) if out.exists() else None
    return Result(rc=proc.returncode, stdout=proc.stdout, stderr=proc.stderr, report=report)


@pytest.fixture(scope="session")
def analysed(clean_table):
    """``analysed(name)``: the :class:`Result` of ``rigid analyze`` on probe ``name`` (cached)."""
    from _inject import PROBES, REFUSED

    table, folder = clean_table
    cache: dict[str, Result] = {}

    def get(name: str) -> Result:
        if name not in cache:
            inject, _probe = {**PROBES, **REFUSED}[name]
            log = folder / f"{name}.csv"
            inject(table).to_csv(log, index=False)
            cache[name] = run_analyze(log, folder / "rig.toml", folder / f"{name}.json")
        return cache[name]
    return get
