"""The area check (rigid/identify/areas.py) on rigid's own simulator: a round trip.

A symmetric cylinder's log with its own rig file is no contradiction; the same log described as
a single-rod cylinder (A_b / A_a = 1.96, as bore 200 mm with a 140 mm rod) is, for each cylinder,
and the ratio the pressures imply is the true one (1).
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import pytest

from rigid.cli import main
from rigid.identify import identify
from rigid.identify.areas import GAMMA_MIN, Z_MIN
from rigid.io import load_sweep, read_rig, rig_from_dict, rig_to_dict


@pytest.fixture(scope="module")
def heave(tmp_path_factory: pytest.TempPathFactory) -> Path:
    p = tmp_path_factory.mktemp("areas") / "heave.csv.gz"
    assert main(["simulate", "--preset", "plant", "--stroke", "6mm", "--duration", "12", "--rate", "500",
                 "--noise", "--seed", "5", "-o", str(p)]) == 0
    return p


def _identify(path: Path, rig=None):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return identify(load_sweep(path, rig=rig) if rig is not None else load_sweep(path))


def test_own_rig_file_is_no_contradiction(heave: Path) -> None:
    idn = _identify(heave)
    assert idn.area_checks and not idn.area_problems
    for c in idn.area_checks:
        assert c.ratio_file == 1.0 and abs(c.gamma) < GAMMA_MIN / 3


def test_per_chamber_rig_file_alike_is_the_one_area(heave: Path, tmp_path: Path) -> None:
    rig = read_rig(heave.parent / "heave.rig.toml")
    d = rig_to_dict(rig)
    for s in ("left", "right"):
        c = getattr(rig, f"cylinder_{s}")
        d["cylinder"][s] = {"piston_area_a_m2": c.piston_area_m2, "piston_area_b_m2": c.piston_area_m2,
                            "chamber_volume_a_m3": c.chamber_volume_m3, "chamber_volume_b_m3": c.chamber_volume_m3}
    assert rig_from_dict(d) == rig


def test_single_rod_rig_file_for_a_symmetric_cylinder_contradicts(heave: Path) -> None:
    rig = read_rig(heave.parent / "heave.rig.toml")
    d = rig_to_dict(rig)
    ratio = 1 / (1 - 0.14**2 / 0.2**2)
    for s in ("left", "right"):
        a = getattr(rig, f"cylinder_{s}").piston_area_m2
        d["cylinder"][s] = {"piston_area_a_m2": a, "piston_area_b_m2": ratio * a,
                            "chamber_volume_m3": getattr(rig, f"cylinder_{s}").chamber_volume_m3}
    idn = _identify(heave, rig_from_dict(d))
    bad = {c.side: c for c in idn.area_checks if c.contradicts}
    assert set(bad) in ({"left", "right"}, {"both"})
    for c in bad.values():
        assert c.ratio_file == pytest.approx(ratio)
        assert abs(c.gamma) >= Z_MIN * c.gamma_std
        assert math.isclose(c.ratio_data, 1.0, abs_tol=0.1), c
    assert any("contradict the logged pressures" in m for m in idn.area_problems)
