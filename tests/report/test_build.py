"""build_report: the CONTRACT section 4 document, strict JSON, deterministic."""

from __future__ import annotations

import json

import numpy as np
import pytest

from rigid.report import SCHEMA_ID, ReportError, build_report, dumps_report, validate_report
from tests.report.conftest import contract_modes


def test_report_validates_and_is_strict_json(inputs):
    rep = build_report(**inputs)
    validate_report(rep)
    text = json.dumps(rep, allow_nan=False)
    assert rep["schema"] == SCHEMA_ID
    assert set(json.loads(text)) >= {"schema", "source", "modes", "parameters", "fit", "bands",
                                     "operating_window_hz", "health", "warnings", "generated"}
    src = rep["source"]
    assert src["samples"] == 24001 and src["path"] == "sweep_heave.csv" and "logs" not in src
    np.testing.assert_allclose(src["rate_hz"], 1000.0, rtol=1e-9)
    assert src["channels"][0] == "t"
    # the diagnosis' flags and window pass through unchanged
    assert rep["bands"] == inputs["diagnosis"].bands_json()
    assert rep["operating_window_hz"] == inputs["diagnosis"].to_json()["operating_window_hz"]
    assert rep["operating_window_reason"]
    assert rep["band_summary"]["stroke_gap_pct"]["short_side"] == "left"


def test_modes_ascending_with_contract_fields(inputs):
    m = contract_modes()
    m["mechanical"] = m["mechanical"][::-1]  # given out of order
    m["mechanical"].append({"freq_hz": float("nan"), "dof": "pitch", "shape": {"z": 0.0, "theta": 1.0}})
    rep = build_report(**(inputs | {"modes": m}), generated=None)
    mech = rep["modes"]["mechanical"]
    freqs = [x["freq_hz"] for x in mech]
    assert freqs[:2] == sorted(freqs[:2]) and freqs[2] is None
    assert mech[2]["reason"] and mech[2]["excited_by"] == []
    for x in mech[:2] + rep["modes"]["integrated"]:
        assert set(x) >= {"freq_hz", "freq_std_hz", "damping_ratio", "dof", "shape", "excited_by"}
        assert x["excited_by"] == ["sweep_heave.csv"]


def test_nan_parameter_becomes_null_with_reason(inputs):
    inputs["parameters"]["bulk_modulus_Pa"] = {"value": np.float64("nan"), "std": np.float32(1.0), "unit": "Pa"}
    inputs["parameters"]["mass_kg"] = {"value": np.float64(12000.0), "std": np.float64("inf")}
    inputs["fit"]["p_right_b"] = {"nrmse": float("nan")}
    rep = build_report(**inputs)
    bm = rep["parameters"]["bulk_modulus_Pa"]
    assert bm["value"] is None and bm["std"] is None and "not finite" in bm["reason"]
    mass = rep["parameters"]["mass_kg"]
    assert type(mass["value"]) is float and mass["std"] is None and mass["unit"] == "kg" and mass["reason"]
    assert rep["fit"]["p_right_b"]["nrmse"] is None and rep["fit"]["p_right_b"]["reason"]
    json.dumps(rep, allow_nan=False)
    validate_report(rep)


def test_parameters_in_contract_order(inputs):
    shuffled = dict(reversed(list(inputs["parameters"].items())))
    shuffled["zz_custom_N"] = 1.0
    rep = build_report(**(inputs | {"parameters": shuffled}))
    names = list(rep["parameters"])
    assert names[0] == "mass_kg" and names[-1] == "zz_custom_N"
    assert rep["parameters"]["zz_custom_N"]["unit"] == "N"


def test_deterministic_without_timestamp(inputs):
    a = dumps_report(build_report(**inputs, generated=None))
    b = dumps_report(build_report(**(inputs | {"parameters": dict(reversed(list(inputs["parameters"].items())))}),
                                  generated=None))
    assert a == b
    assert json.loads(a)["generated"] is None
    stamped = build_report(**inputs)
    assert stamped["generated"].endswith("Z") and "T" in stamped["generated"]


def test_several_logs_add_source_logs(inputs, plant_log):
    rep = build_report(**(inputs | {"logs": [plant_log, plant_log]}))
    assert len(rep["source"]["logs"]) == 2 and rep["source"]["path"] == "sweep_heave.csv"
    validate_report(rep)


def test_without_diagnosis_and_extra_fields(inputs):
    rep = build_report(**(inputs | {"diagnosis": None}), extra={"calibration": {"k": np.int64(3)}},
                       warnings=["w1"])
    assert rep["bands"] == [] and rep["operating_window_hz"] is None and rep["operating_window_reason"]
    assert rep["calibration"] == {"k": 3} and type(rep["calibration"]["k"]) is int
    assert rep["warnings"][0] == "w1"
    validate_report(rep)
    with pytest.raises(ReportError, match="bands"):
        build_report(**inputs, extra={"bands": []})


def test_one_dof_log(log_1dof):
    from rigid.diagnose import diagnose

    m = contract_modes("paper-1dof-spring")
    rep = build_report(log_1dof, modes=m, parameters={"mass_kg": {"value": 10.0, "std": 0.1},
                                                      "friction_coulomb_N": {"value": 5.0, "std": 1.0}},
                       fit={"z": 0.01}, diagnosis=diagnose(log_1dof, modes=m))
    validate_report(rep)
    assert rep["band_summary"] is None or "stroke_gap_pct" not in rep["band_summary"]
    assert list(rep["parameters"]) == ["mass_kg", "friction_coulomb_N"]
