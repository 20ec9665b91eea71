"""A reused figure renders exactly as a new one (``rigid.report._plot`` keeps rendered figures
and hands them out again, emptied, for the next figure of the same shape)."""

from __future__ import annotations

from tests.report.conftest import contract_modes
from rigid.diagnose.flags import mode_list
from rigid.report import _figures, _plot


def test_reused_figures_render_the_same_pixels(plant_log, plant_diagnosis):
    modes = mode_list(contract_modes())
    draw = {fid: fn for fid, _, _, fn in _figures.FIGURES}
    order = ["fig-frf", "fig-pressure", "fig-stroke", "fig-time", "fig-spectrogram"]
    fresh = {}
    for fid in order:
        _plot._POOL.figs = {}                                   # nothing to reuse
        fresh[fid] = draw[fid](plant_log, plant_diagnosis, modes)[0]
    _plot._POOL.figs = {}
    # stroke and pressure share a shape (2 rows, 5.4 in): each is drawn on the other's emptied
    # figure; the FRF's log axes and limits must not leak into the next one of its shape
    for fid in order + order[::-1]:
        assert draw[fid](plant_log, plant_diagnosis, modes)[0] == fresh[fid], fid
    assert any(_plot._POOL.figs.values())                       # figures were reused
