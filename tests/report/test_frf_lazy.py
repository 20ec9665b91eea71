"""The swept FRF is computed only when something needs it (the HTML report's figure): a JSON-only
analysis never computes it; on first use it is kept on that analysis (no cache shared between
analyses or across the process)."""

from __future__ import annotations

import pytest

import rigid.pipeline as pipeline
from rigid.identify.response import swept_frf


@pytest.fixture(scope="module")
def log_1dof():
    """A short plant sweep with its rig description (what ``rigid simulate`` writes beside a log)."""
    from rigid.cli import rig_for
    from rigid.io import SweepLog, rig_from_dict
    from rigid.io.sweeplog import Source
    from rigid.model import LinearChirp, SensorNoise, get_preset, simulate

    osc = get_preset("plant")
    res = simulate(osc, LinearChirp(f0_hz=1.0, f1_hz=7.0, duration_s=10.0, stroke_m=0.004), mode="heave",
                   rate_hz=500.0, noise=SensorNoise(), seed=2, flows=True)
    return SweepLog(data=res.table, rig=rig_from_dict(rig_for(osc)),
                    source=Source(path="plant.csv", sha256="ef" * 32, format="csv"))


def test_the_frf_is_computed_on_first_use_only(monkeypatch, log_1dof):
    calls: list[str] = []

    def counted(log):
        calls.append(log.name)
        return swept_frf(log)

    monkeypatch.setattr(pipeline, "swept_frf", counted)
    a = pipeline.analyze(log_1dof, output_error=False, generated=None)
    assert calls == [] and "frf" not in a.timings             # the report (JSON) needs no FRF
    first = a.frfs
    assert calls == [log_1dof.name] and "frf" in a.timings
    assert a.frfs is first and len(calls) == 1                 # kept on this analysis
    assert first[0].frf is not None and first[0].log == log_1dof.name
    b = pipeline.analyze(log_1dof, output_error=False, generated=None)
    assert b.frfs is not first and len(calls) == 2             # another analysis: its own
