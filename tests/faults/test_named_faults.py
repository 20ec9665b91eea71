"""Sensor-fault findings an engineer agrees with, measured both ways.

Clean logs that a new user tries first (``_clean``: both simulators) give no finding and no
changed sample, through the scan and through ``rigid analyze``; the faults of ``_inject.NAMED``
(drift, gain, a pressure's sign, a dead command, spikes), each at a realistic size and at ten
times that, are found and named for what they are, on both simulators' logs.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import pandas as pd
import pytest
from _clean import CLEAN, INDEPENDENT
from _inject import NAMED, Probe
from conftest import run_analyze

from rigid.io import check_sweep, rig_from_dict, write_rig
from rigid.pipeline import _sensor_faults

_BUILT: dict[str, tuple[pd.DataFrame, dict | None]] = {}


def _built(name: str) -> tuple[pd.DataFrame, dict | None]:
    if name not in _BUILT:
        _BUILT[name] = CLEAN[name]()
    return _BUILT[name]


def _scan(table: pd.DataFrame, rig: dict | None):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        log = check_sweep(table, rig=rig_from_dict(rig) if rig else None)
        found, fixed, pieces = _sensor_faults(log)
    return log, found, fixed, pieces


@pytest.mark.parametrize("name", list(CLEAN))
def test_clean_log_has_no_finding_and_no_changed_sample(name: str) -> None:
    """Step changes of a stepped sine, the ringing of a 140 Hz oil column, a worn rig, warming
    oil, a standstill, a load cell's force at every velocity reversal: none is a sensor fault."""
    table, rig = _built(name)
    log, found, fixed, pieces = _scan(table, rig)
    assert found == [], [(f.kind, f.channel, f.detail) for f in found]
    assert len(pieces) == 1 and pieces[0].n_samples == log.n_samples
    for c in log.channels:  # no sample changed
        assert (fixed.channel(c) == log.channel(c)).all(), c
    assert not [w for w in log.warnings if "clipped" in w], log.warnings


@pytest.mark.parametrize("name", list(INDEPENDENT))
def test_clean_log_through_the_cli_says_no_sensor_fault(name: str, tmp_path: Path) -> None:
    """As a new user runs it: no ``SENSOR FAULT`` line, no ``data_faults``, no clipping."""
    table, rig = _built(f"independent/{name}")
    log = tmp_path / f"{name}.csv"
    table.to_csv(log, index=False)
    write_rig(rig_from_dict(rig), tmp_path / "rig.toml")
    res = run_analyze(log, tmp_path / "rig.toml", tmp_path / f"{name}.json")
    assert "internal error" not in res.stderr and "Traceback" not in res.stderr, res.stderr
    assert res.rc == 0 and res.report is not None, res.stderr
    assert "SENSOR FAULT" not in res.stdout, res.stdout
    assert res.report["data_faults"] == []
    assert not [w for w in res.report["warnings"] if "clipped" in w or "saturated" in w], res.report["warnings"]


# ---- injected faults -------------------------------------------------------------------------
#: the kinds a probe must not be reported as (what the scan used to call them)
WRONG = {"drift": {"low_rate", "swapped", "gain"}, "gain": {"swapped", "sign_flip", "drift"},
         "sign_flip": {"swapped"}, "dead": set(), "outlier": {"offset_step", "stuck"}}


def _named(found: list, probe: Probe) -> None:
    hits = [f for f in found if f.kind == probe.kind and set(f.channels) & set(probe.channels)]
    assert hits, (probe.name, [(f.kind, f.channel, f.detail) for f in found])
    wrong = [f for f in found if f.kind in WRONG[probe.kind]]
    assert not wrong, (probe.name, [(f.kind, f.channel) for f in wrong])
    assert all(f.detail and f.action for f in hits)
    if probe.span is not None:
        assert hits[0].t_start_s == pytest.approx(probe.span[0], abs=0.01)


def _independent_plant() -> tuple[pd.DataFrame, dict | None]:
    return _built("independent/worn_leakage_5x")


@pytest.mark.parametrize("name", list(NAMED))
def test_fault_on_rigid_log_is_found_and_named(name: str, clean_table) -> None:
    table, folder = clean_table
    inject, probe = NAMED[name]
    from rigid.io import read_rig

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        log = check_sweep(inject(table), rig=read_rig(folder / "rig.toml"))
        found, _fixed, _pieces = _sensor_faults(log)
    _named(found, probe)


@pytest.mark.parametrize("name", list(NAMED))
def test_fault_on_independent_log_is_found_and_named(name: str) -> None:
    table, rig = _independent_plant()
    inject, probe = NAMED[name]
    _log, found, _fixed, _pieces = _scan(inject(table), rig)
    _named(found, probe)


def test_a_spike_without_a_coupled_channel_is_reported_and_left() -> None:
    """With no other measured channel to confirm it, a spike is not certain: reported, no sample
    changed."""
    import numpy as np

    from rigid.io import SweepLog
    from rigid.io.faults import find_signal_faults, repair

    rng = np.random.default_rng(0)
    t = np.arange(4000) / 1000.0
    df = pd.DataFrame({"t": t, "z_ref": 1e-3 * np.sin(2 * np.pi * 3 * t),
                       "z": 1e-3 * np.sin(2 * np.pi * 3 * t) + 2e-6 * rng.standard_normal(t.size)})
    df.loc[2000, "z"] += 2e-4
    log = SweepLog(data=df)
    found = find_signal_faults(log)
    assert [(f.kind, f.fix, f.samples_changed) for f in found] == [("outlier", "", 0)]
    assert "left in the data" in found[0].action
    assert (repair(log, found).channel("z") == log.channel("z")).all()


def test_a_certain_spike_is_repaired_and_counted(clean_table) -> None:
    """A spike that no coupled channel shows is repaired and counted (1 sample); the report's
    entry carries the count."""
    table, folder = clean_table
    from rigid.io import read_rig

    inject, _probe = NAMED["spike_small"]
    log = check_sweep(inject(table), rig=read_rig(folder / "rig.toml"))
    found, fixed, _pieces = _sensor_faults(log)
    assert [(f.kind, f.samples_changed, f.to_json()["samples_changed"]) for f in found] == [("outlier", 1, 1)]
    changed = (fixed.channel("z_left") != log.channel("z_left")).sum()
    assert changed == 1


# ---- the faults through the CLI ------------------------------------------------------
@pytest.fixture(scope="module")
def analysed_named(clean_table):
    table, folder = clean_table
    cache: dict = {}

    def get(name: str):
        if name not in cache:
            inject, _p = NAMED[name]
            log = folder / f"named_{name}.csv"
            inject(table).to_csv(log, index=False)
            cache[name] = run_analyze(log, folder / "rig.toml", folder / f"named_{name}.json")
        return cache[name]
    return get


def _kinds(res) -> list[tuple[str, str]]:
    return [(f["kind"], f["channel"]) for f in res.report["data_faults"]]


def test_cli_drift_is_a_drift_not_low_rate(analysed_named) -> None:
    res = analysed_named("drift")
    assert res.rc == 0 and res.report is not None, res.stderr
    assert ("drift", "z_left") in _kinds(res) and not [k for k, _c in _kinds(res) if k == "low_rate"], _kinds(res)
    assert "SENSOR FAULT: drift in z_left" in res.stdout


def test_cli_gain_is_a_gain_never_a_pressure_swap(analysed_named) -> None:
    for name in ("gain_half", "gain"):
        res = analysed_named(name)
        assert "internal error" not in res.stderr and res.report is not None, res.stderr
        assert ("gain", "z_left") in _kinds(res), _kinds(res)
        assert not [k for k, _c in _kinds(res) if k == "swapped"], _kinds(res)
        assert not [w for w in res.report["warnings"] if "swapped back" in w]
        # a data problem: nothing is computed from a displacement with the wrong gain, no band blames the machine
        assert res.report["status"] == "data_problem" and res.rc == 1
        assert res.report["data_problems"][0]["channel"] == "z_left"


def test_cli_sign_flipped_pressure_is_a_sign_flip(analysed_named) -> None:
    res = analysed_named("flip_p")
    assert "internal error" not in res.stderr and "schema" not in res.stderr, res.stderr
    assert res.rc == 0 and res.report is not None
    assert _kinds(res) == [("sign_flip", "p_left_a")]
    assert res.report["data_faults"][0]["samples_changed"] == res.report["source"]["samples"]


def test_cli_dead_command_is_a_finding_and_not_healthy(analysed_named) -> None:
    res = analysed_named("dead_ref")
    assert "internal error" not in res.stderr and res.report is not None, res.stderr
    assert ("dead", "z_ref") in _kinds(res)
    assert res.report["status"] == "data_problem" and res.rc == 1
    assert "Healthy" not in res.stdout and "DATA PROBLEM" in res.stdout and "z_ref" in res.stdout
