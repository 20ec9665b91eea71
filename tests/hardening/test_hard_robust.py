"""Numerical robustness of ``rigid.pipeline.analyze`` on degenerate logs.

Every case either raises a clear :class:`~rigid.exceptions.RigidError` or returns a report that is
strict JSON and valid against the schema, with ``null`` + ``reason`` where a value cannot be
determined; no numpy ``RuntimeWarning`` escapes; flags stay sensible.
"""

from __future__ import annotations

import dataclasses
import json
import warnings

import pytest

from rigid.cli import rig_for
from rigid.exceptions import RigidError
from rigid.io import SweepLog, check_sweep, rig_from_dict
from rigid.model import Friction, LinearChirp, SensorNoise, get_preset, simulate
from rigid.pipeline import analyze
from rigid.report import validate_report

DURATION_S = 20.0


def _log(osc=None, *, f0=1.0, f1=7.0, duration=DURATION_S, stroke=0.006, edit=None, seed=3) -> SweepLog:
    osc = osc or get_preset("plant")
    res = simulate(osc, LinearChirp(f0_hz=f0, f1_hz=f1, duration_s=duration, stroke_m=stroke),
                   rate_hz=1000.0, noise=SensorNoise(), seed=seed)
    table = res.table.copy()
    if edit is not None:
        edit(table)
    return check_sweep(table, rig=rig_from_dict(rig_for(osc)))


def _analyze_strict(log: SweepLog):
    """analyze with RuntimeWarnings as errors; returns the report or the RigidError raised."""
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        try:
            return analyze(log, generated=None).report
        except RigidError as e:
            assert str(e).strip() and "\n" not in str(e).strip(), repr(e)
            return e


def _check_report(rep: dict) -> None:
    json.dumps(rep, allow_nan=False)
    validate_report(rep)
    for name, p in rep["parameters"].items():
        if p.get("value") is None:
            assert p.get("reason"), f"parameter {name} is null without a reason"
    for kind in ("mechanical", "integrated"):
        for m in rep["modes"][kind]:
            if m.get("freq_hz") is None:
                assert m.get("reason"), f"{kind} mode null without a reason: {m}"
    for ch, f in rep["fit"].items():
        if f.get("nrmse") is None:
            assert f.get("reason"), f"fit {ch} null without a reason"


def _constant_pressures(tab) -> None:
    for c in ("p_left_a", "p_left_b", "p_right_a", "p_right_b"):
        tab[c] = 6e6


def _stuck_right(tab) -> None:
    tab["z_right"] = float(tab["z_right"].iloc[0])


def _plant_with(**changes):
    return dataclasses.replace(get_preset("plant"), **changes)


def _zero_leakage():
    """No leakage at all.  The servo's position trim is switched off (the paper's open-loop
    predictor): with it, nothing would damp the oil-column mode and the simulation diverges
    (tests/model/test_simulate.py::test_position_trim_without_leakage_is_unstable)."""
    osc = get_preset("plant")
    return dataclasses.replace(
        osc, cylinder_left=dataclasses.replace(osc.cylinder_left, leakage_internal_m5_per_Ns=0.0,
                                               leakage_external_m5_per_Ns=0.0),
        cylinder_right=dataclasses.replace(osc.cylinder_right, leakage_internal_m5_per_Ns=0.0,
                                           leakage_external_m5_per_Ns=0.0),
        servo=dataclasses.replace(osc.servo, feedback_gain_m2_s=0.0))


CASES = {
    "constant_pressures": lambda: _log(edit=_constant_pressures),
    "stuck_z_right": lambda: _log(edit=_stuck_right),
    "coulomb_30kN": lambda: _log(_plant_with(friction_left=Friction(coulomb_N=30e3),
                                             friction_right=Friction(coulomb_N=30e3))),
    "zero_leakage": lambda: _log(_zero_leakage()),
    "no_mode_crossed_0.5_1.5Hz": lambda: _log(f0=0.5, f1=1.5),
    "short_2s": lambda: _log(duration=2.0),
}


@pytest.mark.parametrize("case", list(CASES))
def test_degenerate_log_gives_a_valid_report_or_a_clear_error(case):
    out = _analyze_strict(CASES[case]())
    if isinstance(out, RigidError):
        return
    _check_report(out)
    if case == "no_mode_crossed_0.5_1.5Hz":
        # the 2.5 Hz mode is outside the sweep: it may be reported only with an honest error
        for m in out["modes"]["mechanical"]:
            if m.get("freq_hz") is not None and m.get("freq_std_hz") is not None:
                assert abs(m["freq_hz"] - 2.499) < max(0.1, 4 * m["freq_std_hz"]) or m["freq_hz"] < 1.6


def test_symmetric_healthy_plant_has_no_imbalance():
    osc = get_preset("plant")
    right = dataclasses.replace(osc.cylinder_right, valve_gain=1.0)
    sym = dataclasses.replace(osc, cylinder_left=right, cylinder_right=right, arm_left_m=osc.arm_right_m,
                              friction_left=osc.friction_right, spring_left=osc.spring_right)
    rep = _analyze_strict(_log(sym))
    assert not isinstance(rep, RigidError), rep
    _check_report(rep)
    kinds = [(b["kind"], b["severity"]) for b in rep["bands"]]
    assert not any(k == "imbalance" for k, _ in kinds), kinds
