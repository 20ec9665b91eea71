"""Shared fixtures of the hostile-input tests: one short simulated plant log (CSV + rig file)."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest


def run_cli(*argv: str, env: dict | None = None, cwd: str | Path | None = None,
            timeout: float = 600) -> subprocess.CompletedProcess:
    """``python -m rigid.cli ARGV`` in a subprocess (text output)."""
    return subprocess.run([sys.executable, "-m", "rigid.cli", *argv], capture_output=True, text=True,
                          env=env, cwd=cwd, timeout=timeout)


@pytest.fixture(scope="session")
def plant_log_master(tmp_path_factory) -> Path:
    """A clean 12-s heave sweep of the plant preset at 500 Hz (``sweep.csv`` + ``sweep.rig.toml``)."""
    from rigid.cli import main

    d = tmp_path_factory.mktemp("hostile-master")
    out = d / "sweep.csv"
    assert main(["simulate", "--preset", "plant", "--stroke", "6mm", "--duration", "12", "--rate", "500",
                 "-o", str(out)]) == 0
    return out


@pytest.fixture
def plant_log(plant_log_master, tmp_path) -> Path:
    """A private copy of the log, its rig file and truth file in ``tmp_path``."""
    for suffix in (".csv", ".rig.toml", ".truth.toml"):
        shutil.copy2(plant_log_master.with_name("sweep" + suffix), tmp_path / ("sweep" + suffix))
    return tmp_path / "sweep.csv"


@pytest.fixture(scope="session")
def plant_report_master(plant_log_master) -> Path:
    """A real report of the master log (a baseline that an unguarded run would overwrite)."""
    from rigid.cli import main

    out = plant_log_master.with_name("baseline.json")
    assert main(["analyze", str(plant_log_master), "--json", str(out)]) == 0
    return out


@pytest.fixture
def plant_baseline(plant_report_master, plant_log) -> Path:
    """A private copy of the real baseline report beside ``plant_log``."""
    out = plant_log.with_name("old.json")
    shutil.copy2(plant_report_master, out)
    return out
