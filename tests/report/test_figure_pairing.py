"""Each smoother-residual figure shows the state of its own log and piece, labelled with it.

``Analysis.states`` has one entry per clean piece: a log cut by a sensor fault has several,
so pairing ``states[i]`` with ``logs[i]`` would draw one log's residuals under another log.
"""

from __future__ import annotations

import dataclasses
import re

import pytest

from tests.report.conftest import contract_modes
from rigid.exceptions import ParameterError
from rigid.identify.response import Piece
from rigid.io.sweeplog import Source
from rigid.report import _figures, build_report
from rigid.report._plot import new_figure
from rigid.report.html import html_document, states_by_log


@pytest.fixture
def two_logs_one_cut(plant_log):
    a = plant_log
    b = dataclasses.replace(plant_log, source=Source(path="sweep_b.csv", sha256="ef" * 32, format="csv"))
    cut = lambda lg, i0, i1: dataclasses.replace(lg, data=lg.data.iloc[i0:i1].reset_index(drop=True))  # noqa: E731 - a one-line test helper
    n = a.n_samples
    pieces = [Piece(sweep=cut(a, 12000, n), log_index=0, log_name=a.name, whole=False),   # as analyze: longest
              Piece(sweep=cut(a, 0, 9000), log_index=0, log_name=a.name, whole=False),     # piece of a first
              Piece(sweep=b, log_index=1, log_name=b.name, whole=True)]
    states = [object(), object(), object()]
    names = {id(states[0]): "state-a-late", id(states[1]): "state-a-early", id(states[2]): "state-b"}
    return a, b, pieces, states, names


@pytest.fixture
def recorded(monkeypatch, two_logs_one_cut):
    *_, names = two_logs_one_cut
    monkeypatch.setattr(_figures, "fig_residual_acf",
                        lambda st: (new_figure(1, 3.0)[0], f"drawn from {names[id(st)]}"))
    monkeypatch.setattr(_figures, "FIGURES", ())                # the residual figures only


def _sections(page: str) -> dict[str, str]:
    return dict(re.findall(r'<details class="fig" id="(fig-residual-acf[^"]*)-section">(.*?)</details>', page, flags=re.S))


def test_each_residual_figure_shows_its_own_pieces_state(two_logs_one_cut, recorded):
    a, b, pieces, states, _ = two_logs_one_cut
    rep = build_report([a, b], modes=contract_modes(), parameters={}, fit={}, diagnosis=None, warnings=[],
                       generated=None)
    page = html_document(rep, [a, b], [None, None], states=states, pieces=pieces)
    sec = _sections(page)
    assert set(sec) == {"fig-residual-acf", "fig-residual-acf-piece2", "fig-residual-acf-2"}
    # log a: both of its pieces, each labelled with its span; log b: its own state (the old
    # index pairing drew state-a-early here)
    assert "drawn from state-a-late" in sec["fig-residual-acf"]
    assert "piece 12.0–24.0 s" in sec["fig-residual-acf"]
    assert "drawn from state-a-early" in sec["fig-residual-acf-piece2"]
    assert "piece 0.0–9.0 s" in sec["fig-residual-acf-piece2"]
    assert "drawn from state-b" in sec["fig-residual-acf-2"] and "sweep_b.csv" in sec["fig-residual-acf-2"]
    assert "piece" not in sec["fig-residual-acf-2"]           # the whole log


def test_states_of_pieces_without_the_pieces_are_refused(two_logs_one_cut):
    a, b, pieces, states, _ = two_logs_one_cut
    with pytest.raises(ParameterError, match="pieces="):
        states_by_log([a, b], states, None)
    with pytest.raises(ParameterError, match="pieces cut from the given logs"):
        states_by_log([b, a], states, pieces)                 # not the logs they were cut from
    with pytest.raises(ParameterError, match="pieces cut from the given logs"):
        states_by_log([a, b], states, [p.sweep for p in pieces])  # bare SweepLogs: no log named
    assert states_by_log([a, b], states[1:], None) == [[(states[1], "")], [(states[2], "")]]  # one per log
