"""Acquisition as plants have it: channel groups logged late against the displacements (a second
acquisition card), first-order transducers, coarse converters.  Logs of the independent
simulator (its ``delays_s``, ``transducer_hz``, ``adc_bits``), analysed by ``rigid analyze``
(the acceptance row, a subprocess) and :func:`rigid.analyze`; every identified value with a truth
within 3 std of it, each offset reported within its error, none found where there is none.
"""

from __future__ import annotations

import math
from typing import Any

import pytest

from independent.sim import simulate_log, write_log
from independent.test_acceptance import SWEEP, _run_cli

#: a 150 Hz first-order transducer lags by 1 / (2 pi 150) s at low frequency
LAG_150 = 1.0 / (2 * math.pi * 150.0)


def beyond_3_std(rep: dict[str, Any], truth: dict[str, Any]) -> list[str]:
    """Every reported value (parameters and modes) with a truth that is more than 3 std from it."""
    bad = []
    for name, p in rep["parameters"].items():
        t = truth["parameters"].get(name)
        if p.get("value") is None or t is None or name.startswith("leakage_external"):
            continue  # external leakage: 1e-13, far below what a 30-s log resolves (its std covers it)
        if abs(p["value"] - t) > 3 * (p.get("std") or 0.0):
            bad.append(f"{name}: {p['value']:.5g} ± {p.get('std') or 0:.2g} against {t:.5g}")
    for fam in ("mechanical", "integrated"):
        for m in rep["modes"][fam]:
            t = truth["modes"][fam].get(m.get("dof"))
            if m.get("freq_hz") is not None and t is not None and abs(m["freq_hz"] - t) > 3 * (m["freq_std_hz"] or 0):
                bad.append(f"{fam} {m['dof']}: {m['freq_hz']:.4f} ± {m['freq_std_hz']:.2g} against {t:.4f}")
    return bad


def offset(rep: dict[str, Any], group: str) -> dict[str, Any]:
    rows = [o for o in rep["acquisition"]["offsets"] if o["group"] == group]
    assert len(rows) == 1, rep["acquisition"]
    return rows[0]


def assert_offset(row: dict[str, Any], truth_s: float) -> None:
    """Applied, within 3 std of ``truth_s`` (and its std a small fraction of a millisecond)."""
    assert row["applied"], row
    assert abs(row["offset_s"] - truth_s) <= 3 * row["std_s"], (row["offset_s"], row["std_s"], truth_s)
    assert row["std_s"] < 0.2e-3


def analyse(**spec: Any) -> tuple[dict[str, Any], dict[str, Any]]:
    from rigid.pipeline import analyze

    log, truth = simulate_log(spec.pop("rig", "plant"), spec.pop("excitation", "linear_chirp"), **spec)
    return analyze(log, output_error=False).report, truth


ROW = dict(delays_s={"pressure": 2e-3}, transducer_hz={"pressure": 150.0}, adc_bits={"pressure": 16})


@pytest.fixture(scope="module")
def row_cli(tmp_path_factory: pytest.TempPathFactory) -> tuple[Any, dict[str, Any] | None, dict[str, Any]]:
    tmp = tmp_path_factory.mktemp("acquisition")
    path = tmp / "second_card.csv"
    truth = write_log(path, "plant", "linear_chirp", fs_hz=500.0, duration_s=30.0, flows=True,
                      excitation_params=SWEEP, **ROW)
    r, rep = _run_cli(tmp, path)
    return r, rep, truth


def test_pressures_from_a_second_card_are_aligned_and_every_value_within_3_std(row_cli) -> None:
    """The acceptance row: pressures 2 ms late through 150 Hz transducers, 16 bits (CLI)."""
    r, rep, truth = row_cli
    assert r.returncode == 0, r.stderr[-2000:]
    assert not beyond_3_std(rep, truth), beyond_3_std(rep, truth)
    for side in ("left", "right"):  # the values the skew had pushed off (damping sign, Coulomb negative)
        for name in (f"hydraulic_stiffness_{side}_N_per_m", f"friction_coulomb_{side}_N"):
            assert rep["parameters"][name]["value"] is not None, name
    # the lag of the transducers is, in the band, a delay: the offset is the two together
    assert_offset(offset(rep, "pressure"), 2e-3 + LAG_150)
    flow = offset(rep, "flow")
    assert not flow["applied"] and abs(flow["offset_s"]) <= 3 * flow["std_s"]
    assert "acquisition: pressure channels 3.06" in r.stdout and "behind the displacements" in r.stdout


@pytest.mark.parametrize("spec, group, truth_s", [
    (dict(fs_hz=500.0, duration_s=30.0, flows=False, seed=1, delays_s={"pressure": 5e-3}), "pressure", 5e-3),
    (dict(fs_hz=500.0, duration_s=30.0, flows=True, seed=2, delays_s={"flow": 3e-3},
          transducer_hz={"flow": 300.0}), "flow", 3e-3 + 1.0 / (2 * math.pi * 300.0)),
    (dict(rig="1dof", fs_hz=1000.0, duration_s=20.0, delays_s={"force": 3e-3}), "force", 3e-3),
    # longer than the windows of rigid.estimate.skew.N_WINDOWS x WINDOW_S: estimated on windows
    (dict(fs_hz=500.0, duration_s=130.0, flows=True, seed=4, delays_s={"pressure": 2e-3},
          transducer_hz={"pressure": 150.0}), "pressure", 2e-3 + 1.0 / (2 * math.pi * 150.0)),
], ids=["pressures-5ms-no-flows", "flows-3ms-300Hz", "1dof-force-3ms", "long-log-in-windows"])
def test_a_late_group_is_found_within_its_error_and_corrected(spec: dict[str, Any], group: str,
                                                                truth_s: float) -> None:
    rep, truth = analyse(excitation_params=SWEEP if spec.get("rig", "plant") == "plant" else None, **spec)
    row = offset(rep, group)
    assert row["applied"] and abs(row["offset_s"] - truth_s) <= 3 * row["std_s"], row
    assert not beyond_3_std(rep, truth), beyond_3_std(rep, truth)


@pytest.mark.parametrize("spec", [
    dict(fs_hz=500.0, duration_s=30.0, flows=True, excitation_params=SWEEP),
    dict(fs_hz=1000.0, duration_s=30.0, flows=True, seed=3, excitation_params=SWEEP, mode="pitch"),
    dict(rig="1dof", fs_hz=1000.0, duration_s=20.0),
    dict(fs_hz=500.0, duration_s=130.0, flows=True, seed=5, excitation_params=SWEEP),
], ids=["heave", "pitch-1kHz", "1dof-force", "long-log-in-windows"])
def test_no_offset_is_found_where_there_is_none(spec: dict[str, Any]) -> None:
    from rigid.estimate import estimate_states
    from rigid.estimate.skew import estimate_offsets

    log, _ = simulate_log(spec.pop("rig", "plant"), "linear_chirp", **spec)
    off = estimate_offsets(log, estimate_states(log, channels=["z_left", "z_right"] if log.dof == 2 else ["z"]))
    assert off.groups and not off.any_applied
    for g in off.groups:
        assert abs(g.offset_s) <= 3 * g.std_s, g


def test_the_simulators_acquisition_options_default_to_todays_logs_and_do_what_they_say() -> None:
    import numpy as np

    kw = dict(fs_hz=500.0, duration_s=3.0, flows=True, excitation_params=SWEEP)
    base, _ = simulate_log("plant", "linear_chirp", **kw)
    same, _ = simulate_log("plant", "linear_chirp", delays_s={}, transducer_hz=None, adc_bits={}, **kw)
    assert base.data.equals(same.data)
    clean, truth = simulate_log("plant", "linear_chirp", noise=False, sensor_errors=False, **kw)
    late, _ = simulate_log("plant", "linear_chirp", noise=False, sensor_errors=False, delays_s={"pressure": 4e-3}, **kw)
    p, q = clean.channel("p_left_a"), late.channel("p_left_a")
    assert np.allclose(q[2:], p[:-2], rtol=0, atol=1e-6 * np.ptp(p))  # 2 samples at 500 Hz
    assert np.array_equal(late.channel("z_left"), clean.channel("z_left"))
    coarse, _ = simulate_log("plant", "linear_chirp", adc_bits={"pressure": 10}, **kw)
    steps = np.unique(np.round(np.diff(np.unique(coarse.channel("p_left_b"))), 3))
    assert steps.min() == pytest.approx(40e6 / 2**10, rel=1e-9)
    with pytest.raises(ValueError, match="unknown channel group"):
        simulate_log("plant", "linear_chirp", delays_s={"pressures": 1e-3}, **kw)


def test_quantisation_floor_is_q_squared_over_12_of_the_converters_step() -> None:
    import numpy as np

    from rigid.estimate.noise import quantisation_variance, quantum_of

    log, _ = simulate_log("plant", "linear_chirp", fs_hz=500.0, duration_s=3.0, adc_bits={"pressure": 12},
                          excitation_params=SWEEP)
    q = 40e6 / 2**12
    assert quantum_of(log.channel("p_left_a")) == pytest.approx(q, rel=1e-9)
    assert quantisation_variance(log.channel("p_left_a")) == pytest.approx(q**2 / 12, rel=1e-9)
    assert quantum_of(np.random.default_rng(0).standard_normal(1000)) == 0.0  # not on a grid
