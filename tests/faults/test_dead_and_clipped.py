"""A dead chamber-pressure sensor and a pressure sensor saturating on a fast signal, on logs of
both simulators: found and named, the data left as they are; clean logs raise neither
(``test_named_faults`` checks the clean logs of ``_clean`` for findings and clipping warnings)."""

from __future__ import annotations

import importlib.util
import sys
import warnings
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from _clean import CLEAN
from _inject import NAMED

from rigid.io import check_sweep, rig_from_dict, read_rig
from rigid.io.check import CLIP_RUN
from rigid.pipeline import _sensor_faults

# this folder's conftest by its path: a bare ``from conftest import`` finds whichever conftest
# module pytest imported last (another folder's)
_spec = importlib.util.spec_from_file_location("faults_conftest", Path(__file__).with_name("conftest.py"))
assert _spec is not None and _spec.loader is not None
_conftest = importlib.util.module_from_spec(_spec)
sys.modules[_spec.name] = _conftest  # its dataclass looks its module up
_spec.loader.exec_module(_conftest)
run_analyze = _conftest.run_analyze


def _clip(df: pd.DataFrame, frac: float, name: str = "p_left_a") -> pd.DataFrame:
    """``name`` saturates: the top ``frac`` of its range is cut."""
    out = df.copy()
    x = out[name].to_numpy(dtype=float)
    out[name] = np.minimum(x, x.max() - frac * (x.max() - x.min()))
    return out


def _longest_run_at_max(x: np.ndarray) -> int:
    m = np.r_[0, (x == x.max()).astype(np.int8), 0]
    d = np.diff(m)
    return int((np.flatnonzero(d == -1) - np.flatnonzero(d == 1)).max())


def _tables(clean_table) -> list[tuple[str, pd.DataFrame, object]]:
    table, folder = clean_table
    ind, rig = CLEAN["independent/worn_leakage_5x"]()
    return [("rigid", table, read_rig(folder / "rig.toml")), ("independent", ind, rig_from_dict(rig))]


@pytest.mark.parametrize("frac", [0.05, 0.1])
def test_a_flat_top_over_many_short_runs_is_clipping(frac: float, clean_table) -> None:
    """Every run at the cut is shorter than the 20 equal samples the run test needs; the many
    short runs at one value (a flat top) tell the saturation."""
    for sim, table, rig in _tables(clean_table):
        bad = _clip(table, frac)
        assert _longest_run_at_max(bad["p_left_a"].to_numpy()) < CLIP_RUN, sim  # only the flat-top test sees it
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            log = check_sweep(bad, rig=rig)
        hits = [w for w in log.warnings if "channel p_left_a" in w and "flat top" in w and "clipped" in w]
        assert len(hits) == 1, (sim, log.warnings)
        assert not [w for w in log.warnings if "clipped" in w and "p_left_a" not in w], (sim, log.warnings)


def test_a_dead_pressure_is_found_on_both_simulators_and_left_in_the_data(clean_table) -> None:
    inject, _probe = NAMED["dead_p"]
    for sim, table, rig in _tables(clean_table):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            log = check_sweep(inject(table), rig=rig)
            found, fixed, _pieces = _sensor_faults(log)
        dead = [f for f in found if f.kind == "dead"]
        assert [(f.channel, f.cut, f.fix, f.samples_changed) for f in dead] == [("p_right_b", False, "", 0)], \
            (sim, [(f.kind, f.channel) for f in found])
        assert "p_right_a swings" in dead[0].detail and "z_right moves" in dead[0].detail
        assert (fixed.channel("p_right_b") == log.channel("p_right_b")).all()  # reported, not repaired
        # no other finding is made on the dead channel (it is not "repaired" by a swap or an interpolation)
        assert not [f for f in found if "p_right_b" in f.channels and f.kind != "dead"], sim


def test_a_pressure_at_rest_with_its_cylinder_is_not_dead(clean_table) -> None:
    """Both chambers of a cylinder at their noise (nothing moves them) are not a dead sensor:
    the test needs the other chamber to swing."""
    table, folder = clean_table
    out = table.copy()
    rng = np.random.default_rng(4)
    for c in ("p_right_a", "p_right_b"):
        out[c] = 30e5 + np.round(2e4 * rng.standard_normal(len(out)) / 1e3) * 1e3
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        found, _fixed, _pieces = _sensor_faults(check_sweep(out, rig=read_rig(folder / "rig.toml")))
    assert not [f for f in found if f.kind == "dead"], [(f.kind, f.channel) for f in found]


def test_cli_dead_pressure_is_a_data_problem_not_healthy(clean_table, tmp_path) -> None:
    table, folder = clean_table
    inject, _probe = NAMED["dead_p"]
    log = tmp_path / "dead_p.csv"
    inject(table).to_csv(log, index=False)
    res = run_analyze(log, folder / "rig.toml", tmp_path / "dead_p.json")
    assert "internal error" not in res.stderr and res.report is not None, res.stderr
    assert ("dead", "p_right_b") in [(f["kind"], f["channel"]) for f in res.report["data_faults"]]
    assert res.report["status"] == "data_problem" and res.rc == 1
    assert "Healthy" not in res.stdout and "DATA PROBLEM" in res.stdout and "p_right_b" in res.stdout


@pytest.mark.parametrize("sim", ["independent", "rigid"])
def test_a_short_hold_mid_motion_on_a_log_with_standstills_is_stuck(sim: str) -> None:
    """A displacement stuck for 0.1 s while it moves fast, on a log whose standstills hold one
    value for seconds: the standstills say nothing of how long a moving signal holds one (it
    was called an offset step when the stuck reading jumped back)."""
    table, rig = CLEAN[f"{sim}/standstill_plant"]()
    t = table["t"].to_numpy()
    z = table["z_left"].to_numpy(dtype=float)
    mid = np.flatnonzero((t > 0.3 * t[-1]) & (t < 0.6 * t[-1]))
    i = int(mid[np.argmax(np.abs(np.gradient(z[mid])))])  # where it moves fastest
    bad = table.copy()
    held = z.copy()
    held[(t >= t[i]) & (t < t[i] + 0.1)] = z[i]
    bad["z_left"] = held
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        found, _fixed, _pieces = _sensor_faults(check_sweep(bad, rig=rig_from_dict(rig) if rig else None))
    kinds = [(f.kind, f.channel) for f in found]
    stuck = [f for f in found if f.kind == "stuck" and f.channel == "z_left"]
    assert len(stuck) == 1 and stuck[0].t_start_s == pytest.approx(t[i], abs=2e-3), kinds
    assert ("offset_step", "z_left") not in kinds, kinds
