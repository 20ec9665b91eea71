"""Sensor faults injected into a clean simulated plant log, analysed by ``rigid analyze``.

Each probe must give: no internal error, exit status 0 or 1 with a report, the named finding
(kind, channel, span) under ``data_faults``, no DANGER band caused by the fault, and the numbers
it corrupts back within their tolerance of the simulator's truth, or ``null`` with a reason.
Tolerances are those of the identification accuracy table (mass 2 %, Coulomb friction 10 %,
bulk modulus 5 %, internal leakage 20 %, 1st mechanical mode 1 %, 1st integrated mode 2 %).
"""

from __future__ import annotations

import warnings

import pytest
from _inject import PROBES, REFUSED, Probe

SPAN_TOL_S = 0.1  #: tolerance on a finding's span [s]

#: (report name, Truth attribute, relative tolerance)
MECHANICS = [("mass_kg", "mass_kg", 0.02), ("friction_coulomb_left_N", "coulomb_left_N", 0.10),
             ("friction_coulomb_right_N", "coulomb_right_N", 0.10)]
HYDRAULICS = [("bulk_modulus_Pa", "bulk_modulus_Pa", 0.05),
              ("leakage_internal_left_m5_per_Ns", "leak_int_left", 0.20),
              ("leakage_internal_right_m5_per_Ns", "leak_int_right", 0.20)]

#: probe -> (numbers that must be right, numbers that must be right or null with a reason)
EXPECT = {
    "stuck_3s": (MECHANICS, HYDRAULICS),
    "swap_z": (MECHANICS, HYDRAULICS),
    "flip_z": (MECHANICS, HYDRAULICS),
    "swap_p": (MECHANICS, HYDRAULICS),
    "spike": (MECHANICS, HYDRAULICS),
    "stuck_05s": (MECHANICS, HYDRAULICS),
    "step_p": (MECHANICS, HYDRAULICS),
    "flip_q": (MECHANICS + HYDRAULICS, []),
    "rate_100hz": (MECHANICS, []),
}


def _finding(report: dict, probe: Probe) -> dict:
    hits = [f for f in report.get("data_faults", [])
            if f["kind"] == probe.kind and set(f.get("channels") or [f["channel"]]) & set(probe.channels)]
    assert hits, f"{probe.name}: no {probe.kind} finding on {probe.channels}: {report.get('data_faults')}"
    return hits[0]


def _check_span(f: dict, probe: Probe, t_end: float) -> None:
    if probe.span is None:  # the whole log
        assert f["t_start_s"] in (None, pytest.approx(0.0, abs=SPAN_TOL_S))
        assert f["t_end_s"] in (None, pytest.approx(t_end, abs=SPAN_TOL_S))
        return
    a, b = probe.span
    if probe.kind == "offset_step":  # the span runs from the step to the end of the log
        assert f["t_start_s"] == pytest.approx(a, abs=SPAN_TOL_S)
        assert f["t_end_s"] == pytest.approx(t_end, abs=SPAN_TOL_S)
        return
    assert f["t_start_s"] == pytest.approx(a, abs=SPAN_TOL_S)
    assert f["t_end_s"] == pytest.approx(b, abs=SPAN_TOL_S)


def _value(report: dict, name: str) -> dict:
    return report["parameters"][name]


def _close(p: dict, truth: float, tol: float) -> bool:
    """Right within its tolerance, or within 3 of its own standard errors."""
    if p["value"] is None:
        return False
    return abs(p["value"] - truth) <= max(tol * abs(truth), 3.0 * (p["std"] or 0.0))


@pytest.mark.parametrize("name", list(PROBES))
def test_probe(name: str, analysed, plant_truth) -> None:
    probe = PROBES[name][1]
    res = analysed(name)
    assert "internal error" not in res.stderr, res.stderr
    assert "Traceback" not in res.stderr, res.stderr
    assert res.rc in (0, 1), res.stderr
    assert res.report is not None, f"no report (rc {res.rc}): {res.stderr}"
    rep = res.report
    f = _finding(rep, probe)
    assert f["detail"] and f["action"]
    _check_span(f, probe, rep["source"]["duration_s"])
    # a sensor fault never blames the machine
    danger = [b for b in rep["bands"] if b["severity"] == "danger"]
    assert not danger, danger
    assert not [w for w in rep["warnings"] if "RuntimeWarning" in w or "invalid value" in w]
    assert rep["fit"], "the output-error fit is empty without a word"
    must, may = EXPECT[name]
    for pname, attr, tol in must:
        p = _value(rep, pname)
        assert _close(p, getattr(plant_truth, attr), tol), (pname, p, getattr(plant_truth, attr))
    for pname, attr, tol in may:
        p = _value(rep, pname)
        assert _close(p, getattr(plant_truth, attr), tol) or (p["value"] is None and p.get("reason")), (pname, p)
    # the 1st mechanical mode is back within its tolerance
    mech = [m for m in rep["modes"]["mechanical"] if m["freq_hz"] is not None]
    assert mech and mech[0]["freq_hz"] == pytest.approx(plant_truth.mech_1_hz, rel=0.01)
    ints = [m for m in rep["modes"]["integrated"] if m["freq_hz"] is not None]
    if name == "rate_100hz":  # too few samples per period: null with the reason, not a number
        assert not ints
        for pname, _attr, _tol in HYDRAULICS:
            p = _value(rep, pname)
            assert p["value"] is None and "sample rate" in p["reason"], (pname, p)
    else:
        for m in ints[:1]:
            assert m["freq_hz"] == pytest.approx(plant_truth.int_1_hz, rel=0.02)
    for k, p in rep["parameters"].items():
        if k.startswith("leakage") and p["value"] is not None:
            assert p["value"] > -2 * (p["std"] or 0.0), (k, p)


def test_clean_log_has_no_findings(clean_table) -> None:
    """No false alarm: the clean log (the probes' source) has no sensor fault."""
    from rigid.io import check_sweep, read_rig
    from rigid.pipeline import _sensor_faults

    table, folder = clean_table
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        log = check_sweep(table, rig=read_rig(folder / "rig.toml"))
        found, _fixed, pieces = _sensor_faults(log)
    assert found == []
    assert len(pieces) == 1 and pieces[0].n_samples == log.n_samples


@pytest.mark.parametrize("name", [n for n in PROBES if n != "rate_100hz"])
def test_each_probe_found_without_analysis(name: str, clean_table) -> None:
    """The detection alone names the fault (fast; the analyses above check the consequences)."""
    from rigid.io import check_sweep, read_rig
    from rigid.pipeline import _sensor_faults

    table, folder = clean_table
    inject, probe = PROBES[name]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        log = check_sweep(inject(table), rig=read_rig(folder / "rig.toml"))
        found, _fixed, _pieces = _sensor_faults(log)
    kinds = {(f.kind, c) for f in found for c in f.channels}
    assert any((probe.kind, c) in kinds for c in probe.channels), found
    assert len(found) == 1, found  # and nothing else


@pytest.mark.parametrize("name", list(REFUSED))
def test_refused_probe_gets_one_clear_line(name: str, analysed) -> None:
    """Without flows a swap of one cylinder's pressures cannot be put right: refused (exit 1),
    one line naming the pressures and what to do, no report, never an internal error."""
    res = analysed(name)
    assert res.rc == 1 and res.report is None, (res.rc, res.stderr)
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "internal error" not in lines[0], res.stderr
    assert "swapped" in lines[0] and "p_left_a" in lines[0] and "channel map" in lines[0]
