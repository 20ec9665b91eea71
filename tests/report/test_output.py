"""write_json: atomic, strict; a failure leaves no partial file and keeps the old one."""

from __future__ import annotations

import json
import os
import pathlib

import pytest

from rigid.report import ReportError, build_report, write_json


def test_write_json_strict_and_indented(tmp_path, inputs):
    rep = build_report(**inputs, generated=None)
    p = write_json(rep, tmp_path / "r.json")
    text = p.read_text()
    assert text.startswith('{\n  "schema": "rigid.report/1"')
    assert json.loads(text) == rep
    assert "NaN" not in text and "Infinity" not in text


def test_invalid_report_not_written_and_old_file_kept(tmp_path, inputs):
    p = tmp_path / "r.json"
    p.write_text("old")
    rep = build_report(**inputs)
    rep["parameters"]["mass_kg"]["value"] = float("nan")
    with pytest.raises(ReportError, match="mass_kg"):
        write_json(rep, p)
    with pytest.raises(ReportError, match="strict JSON"):
        write_json(rep, p, validate=False)
    assert p.read_text() == "old"
    assert os.listdir(tmp_path) == ["r.json"]


def test_failure_while_writing_leaves_old_file(tmp_path, inputs, monkeypatch):
    rep = build_report(**inputs)
    p = tmp_path / "r.json"
    p.write_text("old")
    real = pathlib.Path.write_text

    def half_then_fail(self, text, *a, **k):  # a crash in the middle of the write
        real(self, text[: len(text) // 2], *a, **k)
        raise OSError("disk full")

    monkeypatch.setattr(pathlib.Path, "write_text", half_then_fail)
    with pytest.raises(OSError, match="disk full"):
        write_json(rep, p)
    monkeypatch.undo()
    assert p.read_text() == "old"
    assert os.listdir(tmp_path) == ["r.json"]
