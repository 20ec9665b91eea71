"""validate_report and schema.json: accept generated reports, reject broken ones with the path."""

from __future__ import annotations

import copy

import pytest

from rigid.exceptions import RigidError
from rigid.report import ReportError, build_report, report_schema, validate_report


@pytest.fixture
def report(inputs):
    return build_report(**inputs, generated=None)


def test_schema_is_draft_2020_12(report):
    import jsonschema

    s = report_schema()
    assert s["$schema"].endswith("2020-12/schema")
    jsonschema.Draft202012Validator.check_schema(s)
    validate_report(report)


@pytest.mark.parametrize("mutate, at", [
    (lambda r: r.pop("schema"), "/"),
    (lambda r: r.__setitem__("schema", "rigid.report/2"), "/schema"),
    (lambda r: r["parameters"]["mass_kg"].__setitem__("value", float("nan")), "/parameters/mass_kg/value"),
    (lambda r: r["fit"]["z_left"].__setitem__("nrmse", float("inf")), "/fit/z_left/nrmse"),
    (lambda r: r["bands"][0].__setitem__("kind", "wobble"), "/bands/0/kind"),
    (lambda r: r["bands"][0].__setitem__("severity", "fatal"), "/bands/0/severity"),
    (lambda r: r["bands"][0].__setitem__("side", "middle"), "/bands/0/side"),
    (lambda r: r["parameters"]["mass_kg"].pop("unit"), "/parameters/mass_kg"),
    (lambda r: r["parameters"]["mass_kg"].update(value=None, std=None), "/parameters/mass_kg"),
    (lambda r: r["modes"]["mechanical"][0].update(freq_hz=None), "/modes/mechanical/0"),
    (lambda r: r.__setitem__("operating_window_hz", [1.0]), "/operating_window_hz"),
    (lambda r: r["source"].pop("sha256"), "/source"),
])
def test_rejects_broken_reports(report, mutate, at):
    bad = copy.deepcopy(report)
    mutate(bad)
    with pytest.raises(ReportError) as ei:
        validate_report(bad, path="old.json")
    assert isinstance(ei.value, RigidError) and isinstance(ei.value, ValueError)
    assert ei.value.at == at, str(ei.value)
    assert str(ei.value).startswith("old.json, at ")


def test_extensions_are_allowed(report):
    r = copy.deepcopy(report)
    r["something_new"] = {"x": 1}
    r["parameters"]["mass_kg"]["conf_int"] = [11900.0, 12100.0]
    validate_report(r)
