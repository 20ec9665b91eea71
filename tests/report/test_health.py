"""compare_health: z, relevance, flags in words; baseline files that are not reports."""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest

from rigid.report import ReportError, build_report, compare_health, load_report, validate_report, write_json


@pytest.fixture
def baseline(inputs):
    return build_report(**inputs, generated=None)


def test_leakage_growth_is_significant(inputs, baseline):
    inputs["parameters"]["leakage_internal_left_m5_per_Ns"] = {"value": 5e-12, "std": 2e-13, "unit": "m^5/(N s)"}
    rep = build_report(**inputs, baseline=baseline, baseline_path="old.json", generated=None)
    validate_report(rep)
    h = rep["health"]
    assert h["baseline"] == "old.json"
    c = h["changes"]["leakage_internal_left_m5_per_Ns"]
    np.testing.assert_allclose(c["ratio"], 2.5, rtol=1e-12)
    np.testing.assert_allclose(c["z"], 3e-12 / np.hypot(1e-13, 2e-13), rtol=1e-12)
    assert c["significant"] is True and c["threshold"] == 0.25
    assert h["changes"]["leakage_internal_right_m5_per_Ns"]["significant"] is False
    assert any(f.startswith("internal leakage left grew 2.5x (") and "z = 13.4" in f for f in h["flags"]), h["flags"]


def test_identical_reports_no_significant_change(baseline):
    h = compare_health(baseline, copy.deepcopy(baseline), baseline_path="same.json")
    assert h["changes"], "modes and parameters should be compared"
    assert not any(c["significant"] for c in h["changes"].values())
    assert all(c["ratio"] == 1.0 and c["z"] == 0.0 for c in h["changes"].values())
    assert h["flags"] == []
    assert "inertia_kgm2" in h["not_compared"]  # null in both


def test_statistically_significant_but_small_is_not_flagged(baseline):
    now = copy.deepcopy(baseline)
    now["parameters"]["mass_kg"].update(value=12000.0 * 1.02, std=1.0)  # z huge, 2 % < 5 %
    baseline["parameters"]["mass_kg"]["std"] = 1.0
    c = compare_health(now, baseline, baseline_path="b.json")["changes"]["mass_kg"]
    assert c["z"] > 100 and c["significant"] is False


def test_mode_shift_and_new_imbalance(baseline):
    base = copy.deepcopy(baseline)
    base["bands"] = [b for b in base["bands"] if b["kind"] != "imbalance"]
    base["band_summary"]["stroke_gap_pct"].update(max=0.4, short_side="left")
    now = copy.deepcopy(baseline)
    f0 = now["modes"]["mechanical"][0]["freq_hz"]
    now["modes"]["mechanical"][0]["freq_hz"] = f0 * 0.969
    h = compare_health(now, base, baseline_path="b.json")
    c = h["changes"]["mechanical_heave_hz"]  # matched by degree of freedom
    assert c["significant"] and c["threshold"] == 0.02
    assert any(f.startswith("mechanical heave mode moved -3.1 %") for f in h["flags"]), h["flags"]
    assert any(f.startswith("new imbalance") and "left strokes 2.0 % short (was 0.4 %)" in f for f in h["flags"]), h["flags"]
    back = compare_health(base, now, baseline_path="b.json")
    assert any(f.startswith("imbalance cleared") for f in back["flags"])


@pytest.mark.parametrize("content, match", [
    ("{not json", "not valid JSON"),
    ('{"schema": "something/else"}', "not a rigid report"),
    ("[1, 2]", "not a rigid report"),
    ('{"schema": "rigid.report/1", "modes": {}}', "not a valid rigid.report/1"),
])
def test_bad_baseline_file_names_the_file(tmp_path, content, match):
    p = tmp_path / "garbage.json"
    p.write_text(content)
    with pytest.raises(ReportError, match=match) as ei:
        load_report(p)
    assert str(p) in str(ei.value)


def test_bad_baseline_dict_names_the_path(baseline):
    with pytest.raises(ReportError, match="^old.json: not a rigid report"):
        compare_health(baseline, {"schema": "x"}, baseline_path="old.json")


def test_load_report_round_trip(tmp_path, baseline):
    p = write_json(baseline, tmp_path / "r.json")
    assert load_report(p) == json.loads(p.read_text())
    assert load_report(p) == baseline


def test_health_and_build_do_not_import_each_other():
    """build.py calls compare_health; health.py must not import build.py back (an import cycle)."""
    import ast
    from pathlib import Path

    import rigid.report.health as health

    tree = ast.parse(Path(health.__file__).read_text(encoding="utf-8"))
    imported = {n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and n.module}
    imported |= {a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
    assert "rigid.report.build" not in imported and "rigid.report" not in imported
