"""render_html: self-contained, figures inline (SVG), verdict first, atomic; summary_text."""

from __future__ import annotations

import os
import re

import pytest

from rigid.report import build_report, render_html, summary_text
from rigid.report import _figures
from tests.report.conftest import contract_modes

SVG = re.compile(r'<svg id="([^"]+)" class="figure" role="img" aria-label="([^"]+)"[^>]*>\s*<title>([^<]+)</title>'
                 r'(.*?)</svg>\s*<figcaption>', flags=re.S)


@pytest.fixture(scope="module")
def rendered(tmp_path_factory, plant_log, plant_diagnosis):
    from tests.report.conftest import FIT, PARAMETERS

    base = build_report(plant_log, modes=contract_modes(), parameters=PARAMETERS, fit=FIT, diagnosis=plant_diagnosis)
    params = dict(PARAMETERS, leakage_internal_left_m5_per_Ns={"value": 5e-12, "std": 2e-13, "unit": "m^5/(N s)"})
    rep = build_report(plant_log, modes=contract_modes(), parameters=params, fit=FIT, diagnosis=plant_diagnosis,
                       baseline=base, baseline_path="baseline.json")
    path = tmp_path_factory.mktemp("html") / "report.html"
    render_html(rep, plant_log, plant_diagnosis, path=path)
    return rep, path.read_text(encoding="utf-8")


def test_self_contained(rendered):
    _, text = rendered
    for attr in re.findall(r'(?:src|href)\s*=\s*"([^"]*)"', text):
        assert not attr.startswith(("http://", "https://", "//")), attr
    assert "<link" not in text and "<script" not in text and "@import" not in text
    assert all(u.startswith("#") for u in re.findall(r"url\(([^)]*)\)", text))  # clip paths of the page itself


def test_figures_inline_svg_with_their_accessible_names(rendered):
    _, text = rendered
    figs = SVG.findall(text)
    assert [f[0] for f in figs] == [f[0] for f in _figures.FIGURES]
    assert text.count('class="figure"') == len(_figures.FIGURES) == 5 and "<img" not in text
    for (fid, label, title, body), (_, _, alt, _) in zip(figs, _figures.FIGURES):
        assert label == title == alt, fid                    # aria-label and <title>: the alt text
        assert len(re.findall(r'<path d="M', body)) >= 4, fid  # data, grid and ticks drawn
        assert body.count("<text") >= 6, fid                  # tick labels, axis labels, title


def test_verdict_and_window_before_first_figure(rendered):
    rep, text = rendered
    first_img = text.index('<svg id="fig-')
    assert text.index('id="verdict"') < first_img
    w = rep["operating_window_hz"]
    assert text.index(f"Recommended operating window: {w[0]:.1f}–{w[1]:.1f} Hz") < first_img
    i = text.index("left cylinder strokes 2.0 % short across the sweep: check the left servo valve")
    assert i < first_img
    assert text.index("SINCE THE BASELINE: internal leakage left grew 2.5x") < first_img
    # parameters table shows the change against the baseline
    assert "+150.0 %" in text and 'id="parameters"' in text and 'id="bands"' in text


def test_failed_figure_leaves_old_file(tmp_path, monkeypatch, plant_log, plant_diagnosis):
    rep = build_report(plant_log, modes=contract_modes(), parameters={}, fit={}, diagnosis=plant_diagnosis)
    p = tmp_path / "r.html"
    p.write_text("old")

    def boom(*a, **k):
        raise RuntimeError("renderer crashed")

    figs = list(_figures.FIGURES)
    figs[3] = (*figs[3][:3], boom)
    monkeypatch.setattr(_figures, "FIGURES", tuple(figs))
    with pytest.raises(RuntimeError, match="renderer crashed"):
        render_html(rep, plant_log, plant_diagnosis, path=p)
    with pytest.raises(RuntimeError):
        render_html(rep, plant_log, plant_diagnosis, path=tmp_path / "new.html")
    assert p.read_text() == "old"
    assert sorted(os.listdir(tmp_path)) == ["r.html"]


def test_one_dof_and_no_diagnosis(tmp_path, log_1dof):
    from rigid.diagnose import diagnose

    m = contract_modes("paper-1dof-spring")
    d = diagnose(log_1dof, modes=m)
    rep = build_report(log_1dof, modes=m, parameters={"mass_kg": 10.0}, fit={}, diagnosis=d)
    text = render_html(rep, log_1dof, d, path=tmp_path / "one.html").read_text()
    assert text.count('class="figure"') == 5
    assert "stroke gap" not in text  # no left/right panel on a single cylinder
    nodiag = build_report(log_1dof, modes=m, parameters={}, fit={}, diagnosis=None)
    text = render_html(nodiag, log_1dof, None, path=tmp_path / "nodiag.html").read_text()
    assert text.count('class="figure"') == 3 and text.count("Not shown: no diagnosed band") == 2


def test_summary_text(rendered):
    rep, _ = rendered
    s = summary_text(rep)
    lines = s.splitlines()
    assert 10 <= len(lines) <= 25, s  # complete: every flag and drift with its action
    assert "check the piston seal of the left cylinder" in " ".join(s.split())
    assert lines[0].startswith("rigid report: sweep_heave.csv")
    assert "heave 2.4990 ± 0.0050" in s  # named by dof; the std with 2 significant digits
    assert "flags: 0 danger, 1 warning" in s
    assert "Recommended operating window" in s and "worst NRMSE 0.040 (p_left_a)" in s
    assert "health vs baseline.json: 1 significant change(s)" in s
