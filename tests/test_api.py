"""The top-level API: the stage verbs under names that do not collide with their packages, and
the one rule for the channels the analysis smooths."""

import numpy as np
import pandas as pd
import pytest

from rigid.estimate import analysis_channels
from rigid.identify.identify import state_channels
from rigid.io import check_sweep
from rigid.pipeline import ESTIMATE_CHANNELS


def test_stage_verbs_at_the_top_level():
    import rigid.calibrate
    import rigid.diagnose
    import rigid.identify

    assert rigid.identify_log is rigid.identify.identify
    assert rigid.diagnose_log is rigid.diagnose.diagnose
    assert rigid.calibrate_model is rigid.calibrate.calibrate
    assert {"identify_log", "diagnose_log", "calibrate_model"} <= set(rigid.__all__)


def _log(dof, flows):
    t = np.arange(300) / 500.0
    s = 1e-3 * np.sin(2 * np.pi * 3 * t)
    if dof == 2:
        cols = {"t": t, "z_ref": s, "z_left": s, "z_right": s,
                **{c: 5e6 + 1e5 * s for c in ("p_left_a", "p_left_b", "p_right_a", "p_right_b")}}
        if flows:
            cols |= {c: 1e-4 * s for c in ("q_left_a", "q_left_b", "q_right_a", "q_right_b")}
    else:
        cols = {"t": t, "z_ref": s, "z": s, "p_a": 5e6 + 1e5 * s, "p_b": 5e6 - 1e5 * s}
        if flows:
            cols |= {"q_a": 1e-4 * s, "q_b": -1e-4 * s}
    return check_sweep(pd.DataFrame(cols))


@pytest.mark.parametrize("dof, flows, expected", [
    (2, True, ["z_left", "z_right", "p_left_a", "p_left_b", "p_right_a", "p_right_b"]),
    (2, False, ["z_left", "z_right"]),
    (1, True, ["z", "p_a", "p_b"]),
    (1, False, ["z"]),
])
def test_one_rule_for_the_analysis_channels(dof, flows, expected):
    log = _log(dof, flows)
    assert analysis_channels(log) == expected
    assert ESTIMATE_CHANNELS(log) == expected  # what analyze smooths
    assert state_channels(log, flows=log.has_flows) == expected  # what identify smooths
    # without chamber volumes identify does not run the continuity fit: no pressure rates needed
    assert analysis_channels(log, flows=False) == expected[:2 if dof == 2 else 1]
