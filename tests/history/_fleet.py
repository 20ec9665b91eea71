"""A simulated fleet for the history tests: 3 rigs x N weekly logs + 2 corrupt files.

- ``rig A``: healthy (the plant preset), CSV logs dated by their modification time.
- ``rig B``: left internal leakage grows 8 %/week (x 1.08 per log), Parquet logs with a
  ``start_time`` metadata entry; limit ``leakage_internal_left = "10x baseline"``.
- ``rig C``: left Coulomb friction steps up 1.5x from week ``STEP_WEEK`` on, Parquet.
- ``rig A/broken_*``: a truncated gzip CSV and a Parquet file of random bytes.

Short logs (10 s 1-7 Hz sweeps at 500 Hz, with flow channels so leakage is identified),
each with its own noise seed.
"""

from __future__ import annotations

import dataclasses
import datetime as dt
import gzip
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

START = dt.datetime(2026, 3, 2, 8, 0, tzinfo=dt.timezone.utc)  # a Monday
WEEK = dt.timedelta(days=7)
GROWTH = 1.08
STEP_WEEK = 14
STEP = 1.5
LIMIT_B = 10.0
DURATION_S = 10.0
RATE_HZ = 500.0
RUN = [sys.executable, "-m", "rigid.cli"]


def tmpfs(mnt: Path, size: str, what: str):
    """Mount a tmpfs of ``size`` at the new folder ``mnt`` (a disk that fills up or turns
    read-only) and yield it, unmounted afterwards; or skip, saying why there is none (``what``
    needs it)."""
    import pytest

    mnt.mkdir()
    if os.geteuid() != 0:
        pytest.skip(f"{what} needs a tmpfs mount (root); not root here")
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(mnt)], capture_output=True, text=True)
    if r.returncode != 0:
        pytest.skip(f"{what} needs a tmpfs mount: {r.stderr.strip() or 'mount failed'}")
    yield mnt
    subprocess.run(["umount", "-l", str(mnt)], capture_output=True)


def rigid_cli(*args: str, timeout: float = 900) -> subprocess.CompletedProcess:
    """``rigid ARGS`` in a subprocess (stdout, stderr as text)."""
    return subprocess.run([*RUN, *args], capture_output=True, text=True, timeout=timeout)


def truth(rig: str, week: int) -> dict[str, float]:
    """The true left internal leakage and Coulomb friction of ``rig`` in ``week``."""
    from rigid.model import get_preset

    osc = get_preset("plant")
    leak = osc.cylinder_left.leakage_internal_m5_per_Ns
    fc = osc.friction_left.coulomb_N
    if rig == "rig B":
        leak *= GROWTH**week
    if rig == "rig C" and week >= STEP_WEEK:
        fc *= STEP
    return {"leakage_internal_left_m5_per_Ns": leak, "friction_coulomb_left_N": fc}


def _model(rig: str, week: int):
    from rigid.model import get_preset

    osc = get_preset("plant")
    t = truth(rig, week)
    return dataclasses.replace(
        osc,
        cylinder_left=dataclasses.replace(osc.cylinder_left, leakage_internal_m5_per_Ns=t["leakage_internal_left_m5_per_Ns"]),
        friction_left=dataclasses.replace(osc.friction_left, coulomb_N=t["friction_coulomb_left_N"]))


def _rig(osc, name: str, limits: dict | None):
    from rigid.cli import rig_for
    from rigid.io import rig_from_dict

    d = rig_for(osc)
    d["rig"]["name"] = name
    if limits:
        d["limits"] = limits
    return rig_from_dict(d)


def _stamp_parquet(path: Path, when: dt.datetime) -> None:
    import pyarrow.parquet as pq

    table = pq.read_table(path)
    meta = dict(table.schema.metadata or {})
    meta[b"start_time"] = when.isoformat().encode()
    pq.write_table(table.replace_schema_metadata(meta), path)


def write_log(folder: Path, rig: str, week: int, *, seed: int) -> Path:
    """Simulate and write one weekly log of ``rig``; returns its path."""
    from rigid.io import SweepLog, save_sweep
    from rigid.model import LinearChirp, SensorNoise, simulate

    osc = _model(rig, week)
    exc = LinearChirp(f0_hz=1.0, f1_hz=7.0, duration_s=DURATION_S, stroke_m=0.004)
    res = simulate(osc, exc, mode="heave", rate_hz=RATE_HZ, noise=SensorNoise(), seed=seed, flows=True)
    limits = {"leakage_internal_left": f"{LIMIT_B:g}x baseline"} if rig == "rig B" else None
    log = SweepLog(data=res.table, rig=_rig(osc, rig, limits))
    when = START + week * WEEK
    folder.mkdir(parents=True, exist_ok=True)
    if rig == "rig A":
        path = folder / f"week{week:02d}.csv"
        save_sweep(log, path)
        os.utime(path, (when.timestamp(), when.timestamp()))
    else:
        path = folder / f"week{week:02d}.parquet"
        save_sweep(log, path)
        _stamp_parquet(path, when)
    return path


def write_corrupt(folder: Path) -> list[Path]:
    """Two damaged logs (with a rig file beside each, so they belong to rig A)."""
    folder.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(7)
    a = folder / "broken_truncated.csv.gz"
    a.write_bytes(gzip.compress(b"t [s],z_left [mm]\n0,1\n0.002,1.1\n" * 50)[:60])
    b = folder / "broken_random.parquet"
    b.write_bytes(rng.bytes(4000))
    rig_text = '[rig]\nname = "rig A"\ndof = 2\n'
    for p in (a, b):
        (folder / (p.name.split(".")[0] + ".rig.toml")).write_text(rig_text, encoding="utf-8")
    return [a, b]


def make_fleet(root: Path, weeks: int = 26) -> dict[str, list[Path]]:
    """Write the whole fleet under ``root`` (``rig_a/``, ``rig_b/``, ``rig_c/``)."""
    out: dict[str, list[Path]] = {}
    for k, rig in enumerate(("rig A", "rig B", "rig C")):
        folder = root / rig.replace(" ", "_").lower()
        out[rig] = [write_log(folder, rig, w, seed=1000 * k + w) for w in range(weeks)]
    out["corrupt"] = write_corrupt(root / "rig_a")
    return out


def write_job(job: tuple) -> Path:
    """``write_log`` of one ``(folder, rig, week, seed)`` job (for a process pool: it lives here,
    not in a conftest, whose module name another test folder's conftest may hold)."""
    folder, rig, week, seed = job
    return write_log(folder, rig, week, seed=seed)
