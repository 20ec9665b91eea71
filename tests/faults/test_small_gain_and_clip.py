"""A displacement read 5 % short and a pressure transducer saturating over the top 2 % of its
range: the two rows of the detection table (docs/detection.md) that the command-tracking gain
test (10 % tolerance) and the flat-top test (6 samples in 3 runs) missed.

- The gain is told by the flows: a sensor that reads short leaves the flows as they were, a
  valve that delivers short (a real stroke gap) moves its flows too.
- The flat top of a chamber pressure is told from 4 samples at its extreme (an oil column's
  pressure has no plateau at its peak).
"""

from __future__ import annotations

import warnings
from dataclasses import replace

import numpy as np
import pandas as pd

from rigid.cli import rig_for
from rigid.io import check_sweep, rig_from_dict
from rigid.model import LinearChirp, SensorNoise, get_preset, simulate
from rigid.pipeline import _sensor_faults

from tests.faults.conftest import run_analyze


def _gain(df: pd.DataFrame, gain: float, name: str = "z_left") -> pd.DataFrame:
    out = df.copy()
    x = out[name].to_numpy(dtype=float)
    out[name] = x.mean() + gain * (x - x.mean())
    return out


def _clip(df: pd.DataFrame, frac: float, name: str = "p_left_a") -> pd.DataFrame:
    out = df.copy()
    x = out[name].to_numpy(dtype=float)
    out[name] = np.minimum(x, x.max() - frac * (x.max() - x.min()))
    return out


def _kinds(table: pd.DataFrame, rig: dict) -> list[tuple[str, str]]:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        found, _fixed, _pieces = _sensor_faults(check_sweep(table, rig=rig_from_dict(rig)))
    return [(f.kind, c) for f in found for c in f.channels]


def test_the_flows_tell_a_sensor_read_short_from_a_valve_that_delivers_short() -> None:
    """rigid's plant with its left valve delivering 5 % short strokes 5 % short (the command
    tracking's left/right ratio 0.952, as a sensor read 5 % short gives): no finding, it is the
    machine.  The plant as it is, z_left read 5 % short (and 5 % long, and z_right): a gain on
    the channel that reads wrong."""
    exc = LinearChirp(f0_hz=1.0, f1_hz=7.0, duration_s=20.0, stroke_m=0.002)
    osc = get_preset("plant")
    short = replace(osc, cylinder_left=replace(osc.cylinder_left, valve_gain=0.95))
    real = simulate(short, exc, rate_hz=1000.0, noise=SensorNoise(), seed=3).table
    assert not [k for k in _kinds(real, rig_for(short)) if k[0] == "gain"]
    table = simulate(osc, exc, rate_hz=1000.0, noise=SensorNoise(), seed=3).table
    for name, gain in (("z_left", 0.95), ("z_left", 1.05), ("z_right", 0.95)):
        found = _kinds(_gain(table, gain, name), rig_for(osc))
        assert [k for k in found if k[0] == "gain"] == [("gain", name)], (name, gain, found)
        assert not [k for k in found if k[0] in ("swapped", "sign_flip")], (name, gain, found)


def test_cli_a_displacement_read_5_percent_short_is_a_gain_and_a_data_problem(clean_table, tmp_path) -> None:
    table, folder = clean_table
    log = tmp_path / "gain_5.csv"
    _gain(table, 0.95).to_csv(log, index=False)
    res = run_analyze(log, folder / "rig.toml", tmp_path / "gain_5.json")
    assert "internal error" not in res.stderr and res.report is not None, res.stderr
    gains = [f for f in res.report["data_faults"] if f["kind"] == "gain"]
    assert [f["channel"] for f in gains] == ["z_left"], res.report["data_faults"]
    assert "flows" in gains[0]["detail"]
    assert res.report["status"] == "data_problem" and res.rc == 1
    assert "Healthy" not in res.stdout and "DATA PROBLEM" in res.stdout and "z_left" in res.stdout


def test_cli_a_pressure_clipped_over_its_top_2_percent_is_reported(clean_table, tmp_path) -> None:
    """The cut holds only a few samples of the highest peaks (fewer than the 6 in 3 runs the
    flat-top test of other channels needs): the loader's warning names the channel."""
    table, folder = clean_table
    bad = _clip(table, 0.02)
    x = bad["p_left_a"].to_numpy()
    assert 4 <= int(np.count_nonzero(x == x.max())) < 6
    log = tmp_path / "clip_2.csv"
    bad.to_csv(log, index=False)
    res = run_analyze(log, folder / "rig.toml", tmp_path / "clip_2.json")
    assert "internal error" not in res.stderr and res.report is not None, res.stderr
    hits = [w for w in res.report["warnings"] if "channel p_left_a" in w and "flat top" in w and "clipped" in w]
    assert len(hits) == 1, res.report["warnings"]
    assert not [w for w in res.report["warnings"] if "clipped" in w and "p_left_a" not in w]
