"""A 5-bar zero step of one chamber's pressure transducer, found through the force balance of its
cylinder and named on the right channel, on logs of both simulators; the same logs without it
give nothing (``docs/detection.md``: the single-jump test alone found 1 of 18).  And swapped
displacements on a worn rig (5x leakage), whose leakage flows hid the swap from the flows.
"""

from __future__ import annotations

import warnings

import numpy as np
import pandas as pd
import pytest
from _clean import CLEAN

from rigid.io import check_sweep, rig_from_dict
from rigid.io.faults import BALANCE_SURE, find_signal_faults, split
from rigid.pipeline import _sensor_faults

STEP_PA = 5e5  #: 5 bar: 8 kN on the force balance of the plant's cylinders, five times the friction

_BUILT: dict[str, tuple[pd.DataFrame, dict | None]] = {}


def _built(name: str) -> tuple[pd.DataFrame, dict | None]:
    if name not in _BUILT:
        _BUILT[name] = CLEAN[name]()
    return _BUILT[name]


def _load(table: pd.DataFrame, rig: dict | None):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return check_sweep(table, rig=rig_from_dict(rig) if rig else None)


def _stepped(table: pd.DataFrame, channel: str, at: float, size: float) -> pd.DataFrame:
    """``channel``'s zero jumps by ``size`` [Pa] from the row at fraction ``at`` of the log on."""
    out = table.copy()
    x = out[channel].to_numpy(dtype=float).copy()
    x[int(at * len(x)):] += size
    out[channel] = x
    return out


def _plant(name: str, clean_table) -> tuple[pd.DataFrame, dict | None]:
    if name == "rigid/chirp":  # the session's clean plant log (conftest)
        from rigid.cli import rig_for
        from rigid.model import get_preset

        return clean_table[0], rig_for(get_preset("plant"))
    return _built(name)


CASES = [("rigid/chirp", "p_left_a", 0.45, +STEP_PA), ("rigid/chirp", "p_right_b", 0.62, -STEP_PA),
         ("independent/worn_leakage_5x", "p_left_b", 0.38, +STEP_PA),
         ("independent/warming_oil", "p_right_a", 0.55, -STEP_PA),
         ("rigid/stiff_140hz", "p_left_a", 0.33, -STEP_PA)]


@pytest.mark.parametrize(("name", "channel", "at", "size"), CASES)
def test_a_5_bar_zero_step_is_an_offset_step_on_its_channel(name: str, channel: str, at: float, size: float,
                                                            clean_table) -> None:
    table, rig = _plant(name, clean_table)
    assert find_signal_faults(_load(table, rig)) == []  # the log without the step: nothing
    bad = _load(_stepped(table, channel, at, size), rig)
    found = find_signal_faults(bad)
    assert [(f.kind, f.channel) for f in found] == [("offset_step", channel)], [(f.kind, f.channel, f.detail)
                                                                                for f in found]
    f = found[0]
    t_step = float(bad.t[int(at * bad.n_samples)])
    assert abs(f.extra["t_step_s"] - t_step) <= 1.5 / bad.rate_hz
    assert "force balance" in f.detail
    # certain: the shorter side is cut; otherwise reported and the data left as they are
    assert f.cut == (f.extra["balance_ratio"] >= BALANCE_SURE)
    pieces = split(bad, found)
    if f.cut:
        assert len(pieces) == 1 and pieces[0].n_samples < bad.n_samples
    else:
        assert len(pieces) == 1 and pieces[0].n_samples == bad.n_samples


def test_a_step_that_both_chambers_make_is_not_a_sensor_fault(clean_table) -> None:
    """A load change moves both chambers at once: p_left_a up by 5 bar and p_left_b down by 5
    bar at the same row steps the force balance by 10 bar, but the other chamber jumps too, so
    neither is called a sensor's zero step; the step of p_left_a alone is."""
    table, rig = _plant("rigid/chirp", clean_table)
    one = _stepped(table, "p_left_a", 0.5, STEP_PA)
    assert [(f.kind, f.channel) for f in find_signal_faults(_load(one, rig))] == [("offset_step", "p_left_a")]
    both = _stepped(one, "p_left_b", 0.5, -STEP_PA)
    assert [f for f in find_signal_faults(_load(both, rig)) if f.kind == "offset_step"] == []


def test_swapped_displacements_of_a_worn_rig_are_a_swap() -> None:
    """The left cylinder's internal leakage 5x: its leakage flow is most of the left-right
    difference of the velocities from the flows (correlation -0.45 swapped); with the leakage
    flows that the chamber pressures explain taken out, the swap is plain (-1.00)."""
    table, rig = _built("independent/worn_leakage_5x")
    bad = table.copy()
    bad["z_left"], bad["z_right"] = table["z_right"].to_numpy(), table["z_left"].to_numpy()
    found, fixed, _pieces = _sensor_faults(_load(bad, rig))
    assert [(f.kind, f.channels) for f in found] == [("swapped", ("z_left", "z_right"))], \
        [(f.kind, f.channel, f.detail) for f in found]
    assert np.array_equal(fixed.channel("z_left"), table["z_left"].to_numpy())
    found_clean, _f, _p = _sensor_faults(_load(table, rig))
    assert found_clean == []


def test_a_log_too_slow_to_show_its_oil_columns_is_low_rate() -> None:
    """No flows and a rate so low that no integrated mode is identified: the rig's oil columns at
    the softest plausible bulk modulus (0.1 GPa) on the identified mass put the heave mode at
    13.5 Hz or above, so a 50-Hz log (3.7 samples per period) is too slow, a 100-Hz one is not
    known to be; without the rig nothing can be told."""
    from rigid.cli import rig_for
    from rigid.diagnose.faults import check_results, column_floor_hz
    from rigid.model import get_preset

    rig = rig_from_dict(rig_for(get_preset("plant")))
    modes = {"integrated": [{"freq_hz": None, "reason": "no flow channels and no clear integrated-mode peak"}]}
    params = {"mass_kg": {"value": 1.2e4, "std": 10.0}, "bulk_modulus_Pa": {"value": None, "reason": "no peak"}}
    floor = column_floor_hz(rig, params, 2)
    assert floor is not None and 13.0 < floor < 14.0
    _m, p, found = check_results(modes, params, rate_hz=50.0, dof=2, span=(0.0, 20.0), rig=rig)
    assert [(f.kind, f.channel) for f in found] == [("low_rate", "t")]
    assert "softest plausible bulk modulus" in found[0].detail and "3.7 samples per period" in found[0].detail
    assert p["mass_kg"]["value"] == 1.2e4  # the mechanics stay
    assert check_results(modes, params, rate_hz=100.0, dof=2, span=(0.0, 20.0), rig=rig)[2] == []
    assert check_results(modes, params, rate_hz=50.0, dof=2, span=(0.0, 20.0))[2] == []
