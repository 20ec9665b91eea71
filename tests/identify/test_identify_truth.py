"""identify() on synthetic truth: plant heave/pitch sweeps, 1-DoF rigs, rates, no flows, calibration.

Every check asserts the truth within the acceptance tolerance (docs/identify.md) and within K_STD
reported standard errors.  Logs are 30-40 s so the file runs in about a minute; the 20-seed
study over all conditions is benchmarks/validate_identify.py (numbers in docs/identify.md).
"""

from __future__ import annotations

import warnings
from dataclasses import replace

import numpy as np
import pytest

from _identify_truth import compare, make_log, plant_1dof, truth_modes, truth_parameters
from rigid.identify import identify
from rigid.model import LinearChirp, SensorNoise, get_preset

K_STD = 3.0
#: acceptance tolerances (relative)
RTOL = {"mechanical_heave_hz": 0.01, "mechanical_pitch_hz": 0.01, "integrated_heave_hz": 0.02,
        "integrated_pitch_hz": 0.02, "mass_kg": 0.02, "inertia_kgm2": 0.02,
        "friction_coulomb_left_N": 0.10, "friction_coulomb_right_N": 0.10, "friction_coulomb_N": 0.10,
        "bulk_modulus_Pa": 0.05, "leakage_internal_left_m5_per_Ns": 0.20,
        "leakage_internal_right_m5_per_Ns": 0.20, "leakage_internal_m5_per_Ns": 0.20}
EXC = LinearChirp(f0_hz=1.0, f1_hz=7.0, duration_s=36.0, stroke_m=0.006)


def _leaky_plant():
    """The plant with internal leakage >= 2 % of the peak piston flow (C_int 3e-11, 2e-11)."""
    osc = get_preset("plant")
    return replace(osc, cylinder_left=replace(osc.cylinder_left, leakage_internal_m5_per_Ns=3e-11),
                   cylinder_right=replace(osc.cylinder_right, leakage_internal_m5_per_Ns=2e-11))


def _identify(logs):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return identify(logs)


def _check(idn, osc, names, *, k_std: float = K_STD, known_bias: dict | None = None):
    """Tolerance and k_std for every name; ``known_bias`` {name: k} widens k for a documented,
    not yet fixed systematic error (docs/identify.md, "Calibration")."""
    rows = {r["name"]: r for r in compare(idn, osc)}
    for n in names:
        assert n in rows, f"{n} not reported: {sorted(rows)}"
        r = rows[n]
        assert abs(r["rel"]) <= RTOL[n], f"{n}: {100 * r['rel']:+.3f} % beyond {100 * RTOL[n]} %"
        assert abs(r["z"]) <= (known_bias or {}).get(n, k_std), f"{n}: truth {r['truth']:.6g}, {r['value']:.6g} +- {r['std']:.3g} (z {r['z']:+.1f})"
    return rows


@pytest.fixture(scope="module")
def plant_logs():
    osc = _leaky_plant()
    heave = make_log(osc, EXC, mode="heave", noise=SensorNoise(), seed=11, name="heave.csv")
    pitch = make_log(osc, EXC, mode="pitch", noise=SensorNoise(), seed=12, name="pitch.csv")
    return osc, heave, pitch


@pytest.fixture(scope="module")
def joint(plant_logs):
    osc, heave, pitch = plant_logs
    return _identify([heave, pitch])


def test_joint_gives_all_four_modes_mass_inertia_friction_hydraulics(plant_logs, joint) -> None:
    osc = plant_logs[0]
    _check(joint, osc, ["mechanical_heave_hz", "mechanical_pitch_hz", "integrated_heave_hz", "integrated_pitch_hz",
                        "mass_kg", "inertia_kgm2", "friction_coulomb_left_N", "friction_coulomb_right_N",
                        "bulk_modulus_Pa", "leakage_internal_left_m5_per_Ns", "leakage_internal_right_m5_per_Ns"])
    assert [m.dof for m in joint.modes["mechanical"]] == ["heave", "pitch"]
    assert [m.dof for m in joint.modes["integrated"]] == ["heave", "pitch"]
    ex = {m.dof: m.excited_by for m in joint.modes["mechanical"]}
    assert "heave.csv" in ex["heave"] and "pitch.csv" in ex["pitch"]
    for s in ("left", "right"):
        assert joint.hydraulics[s].leak_fraction >= 0.01  # RMS leakage over RMS piston flow (>= 2 % of the peak)


def test_heave_sweep_never_gives_a_confident_pitch_mode(plant_logs) -> None:
    osc, heave, _ = plant_logs
    idn = _identify([heave])
    _check(idn, osc, ["mechanical_heave_hz", "integrated_heave_hz", "mass_kg", "friction_coulomb_left_N",
                      "friction_coulomb_right_N", "bulk_modulus_Pa"])
    tm = truth_modes(osc)
    for kind in ("mechanical", "integrated"):
        for m in idn.modes[kind]:
            if m.dof == "pitch":
                assert m.freq_hz is None or abs(m.freq_hz - tm[kind]["pitch"]) <= 3 * m.freq_std_hz
                if m.freq_hz is None:
                    assert "pitch sweep" in m.reason
    assert idn.parameters["inertia_kgm2"].value is None
    assert "pitch sweep" in idn.parameters_json()["inertia_kgm2"]["reason"]


def test_pitch_sweep_gives_the_pitch_modes(plant_logs) -> None:
    osc, _, pitch = plant_logs
    idn = _identify([pitch])
    # known: J and k_tt biased up together by ~0.15 %, integrated pitch low (docs/identify.md)
    _check(idn, osc, ["mechanical_pitch_hz", "integrated_pitch_hz", "inertia_kgm2"],
           known_bias={"integrated_pitch_hz": 8.0, "inertia_kgm2": 6.0})
    # its weakly excited heave mode, when reported, carries an error that covers the truth
    tm = truth_modes(osc)
    for m in idn.modes["mechanical"]:
        if m.dof == "heave" and m.freq_hz is not None:
            assert abs(m.freq_hz - tm["mechanical"]["heave"]) <= 3 * m.freq_std_hz


def test_without_flows_beta_from_the_peak_and_leakage_null() -> None:
    osc = get_preset("plant")
    log = make_log(osc, EXC, noise=SensorNoise(), seed=21, flows=False)
    idn = _identify([log])
    _check(idn, osc, ["mechanical_heave_hz", "integrated_heave_hz", "mass_kg", "bulk_modulus_Pa"])
    pj = idn.parameters_json()
    assert pj["bulk_modulus_Pa"]["value"] is not None
    assert "peak" in idn.parameters["bulk_modulus_Pa"].method
    assert pj["hydraulic_stiffness_left_N_per_m"]["value"] is not None
    for n in ("leakage_internal_left_m5_per_Ns", "leakage_external_right_m5_per_Ns"):
        assert pj[n]["value"] is None and "flow" in pj[n]["reason"]


@pytest.mark.parametrize("rate_hz", [500.0, 2000.0])
def test_sample_rate_does_not_change_the_answers(rate_hz: float, plant_logs, joint) -> None:
    osc = plant_logs[0]
    exc = replace(EXC, duration_s=30.0)
    idn = _identify([make_log(osc, exc, mode="heave", noise=SensorNoise(), seed=31, rate_hz=rate_hz),
                     make_log(osc, exc, mode="pitch", noise=SensorNoise(), seed=32, rate_hz=rate_hz)])
    rows = _check(idn, osc, ["mechanical_heave_hz", "mechanical_pitch_hz", "integrated_heave_hz", "mass_kg",
                             "inertia_kgm2", "friction_coulomb_left_N", "bulk_modulus_Pa"])
    ref = {r["name"]: r for r in compare(joint, osc)}
    for n in ("mechanical_heave_hz", "mechanical_pitch_hz", "mass_kg"):
        assert abs(rows[n]["value"] - ref[n]["value"]) <= RTOL[n] * ref[n]["truth"]


def test_one_dof_with_spring_pressures_and_flows() -> None:
    osc = plant_1dof()
    idn = _identify(make_log(osc, EXC, noise=SensorNoise(), seed=41))
    # known: with 1-DoF flows the beta std is ~0.04 %, below a +0.15 % bias (docs/identify.md)
    _check(idn, osc, ["mechanical_heave_hz", "integrated_heave_hz", "mass_kg", "friction_coulomb_N",
                      "bulk_modulus_Pa", "leakage_internal_m5_per_Ns"], known_bias={"bulk_modulus_Pa": 5.0})
    assert "friction_coulomb_N" in idn.parameters and "mass_kg" in idn.parameters_json()


def test_one_dof_without_spring_reports_no_mechanical_mode() -> None:
    osc = plant_1dof(spring=False)
    idn = _identify(make_log(osc, EXC, noise=SensorNoise(), seed=42))
    _check(idn, osc, ["integrated_heave_hz", "mass_kg", "friction_coulomb_N", "bulk_modulus_Pa"])
    (m,) = idn.modes["mechanical"]
    assert m.freq_hz is None and "spring" in m.reason
    assert idn.modes_json()["mechanical"][0]["freq_hz"] is None


def test_one_dof_force_channel_without_pressures() -> None:
    """A log with ``force`` and no chamber pressures (in memory: the loader requires p_a/p_b)."""
    osc = plant_1dof()
    log = make_log(osc, EXC, noise=SensorNoise(), seed=43, force=True, flows=False, drop=("p_a", "p_b"))
    assert not log.has("p_a")
    idn = _identify(log)
    # known: with a 50 N force channel the frequency std is 0.006 %, below a -0.02 % bias
    _check(idn, osc, ["mechanical_heave_hz", "mass_kg", "friction_coulomb_N"], known_bias={"mechanical_heave_hz": 5.0})
    assert idn.parameters["leakage_internal_m5_per_Ns"].value is None


def test_one_dof_force_channel_flows_without_piston_area_refused() -> None:
    """A load cell makes the piston area unneeded for the equation of motion, not for the
    continuity fit: with flows and chamber volumes but no area, a one-line refusal."""
    from rigid.exceptions import IdentificationError
    from rigid.io import Source, SweepLog, rig_from_dict
    from rigid.model import simulate

    from _identify_truth import rig_dict

    osc = plant_1dof()
    res = simulate(osc, EXC, mode="heave", rate_hz=1000.0, seed=43, flows=True, force=True)
    rig = rig_dict(osc)
    rig["cylinder"] = {"chamber_volume_m3": rig["cylinder"]["chamber_volume_m3"]}
    log = SweepLog(data=res.table, rig=rig_from_dict(rig), source=Source(path="no_area.csv"))
    with pytest.raises(IdentificationError, match=r"no_area\.csv: the rig file gives no piston area"):
        identify(log)


def test_known_mass_is_held() -> None:
    osc = plant_1dof()
    log = make_log(osc, EXC, noise=SensorNoise(), seed=44, known={"mass_kg": osc.mass_kg})
    idn = _identify(log)
    p = idn.parameters["mass_kg"]
    assert p.value == osc.mass_kg and p.std == 0.0 and p.method.startswith("given")
    _check(idn, osc, ["mechanical_heave_hz", "friction_coulomb_N"])


def test_calibration_over_seeds() -> None:
    """6 seeded joint identifications: truth within 3 std for >= 90 % of the reported values."""
    osc = _leaky_plant()
    exc = replace(EXC, duration_s=30.0)
    z = []
    for seed in range(6):
        idn = _identify([make_log(osc, exc, mode="heave", noise=SensorNoise(), seed=100 + seed),
                         make_log(osc, exc, mode="pitch", noise=SensorNoise(), seed=200 + seed)])
        z += [r["z"] for r in compare(idn, osc)]
    z = np.abs(np.array(z))
    assert np.mean(z <= 3.0) >= 0.90, f"coverage {100 * np.mean(z <= 3):.1f} % of {z.size}"


def test_truth_helpers_are_consistent() -> None:
    osc = get_preset("plant")
    t = truth_parameters(osc)
    assert t["mass_kg"] == 12000.0
    np.testing.assert_allclose(truth_modes(osc)["mechanical"]["heave"], 2.499, atol=2e-3)
