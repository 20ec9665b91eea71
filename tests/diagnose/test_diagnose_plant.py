"""diagnose() on the simulator's plant preset (paper section 4.4), when rigid.model is available."""

from __future__ import annotations

import numpy as np
import pytest

from rigid.diagnose import diagnose
from rigid.io.sweeplog import SweepLog

model = pytest.importorskip("rigid.model")


def test_plant_heave_chirp_bands():
    res = model.simulate(model.get_preset("plant"),
                         model.LinearChirp(f0_hz=1.0, f1_hz=7.0, duration_s=60.0, stroke_m=0.006),
                         mode="heave", rate_hz=1000.0, noise=model.SensorNoise(), seed=0)
    d = diagnose(SweepLog(data=res.table),
                 modes={"mechanical": [{"freq_hz": 2.499, "dof": "heave"}, {"freq_hz": 5.446, "dof": "pitch"}]})
    kinds = {f.kind: f for f in d.flags}
    # paper 4.4: lowest pressure near the 1st mechanical mode (2.5 Hz) ...
    pm = kinds["pressure_minimum"]
    assert pm.f_lo_hz <= 2.499 <= pm.f_hi_hz
    np.testing.assert_allclose(pm.details["f_min_hz"], 2.5, atol=0.2)
    # ... and the left cylinder always strokes less than the right
    imb = kinds["imbalance"]
    assert imb.side == "left" and imb.severity == "warning"
    assert imb.f_hi_hz - imb.f_lo_hz > 5.0
    assert (d.table["short_side"] == "left").all()
    lo, hi = d.operating_window_hz
    assert lo <= 2.499 <= hi < 5.446
