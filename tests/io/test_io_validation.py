"""Repairs and warnings of check_sweep: each documented case, with its message."""

import numpy as np
import pytest

from conftest import synthetic_frame, synthetic_rig
from rigid.exceptions import DataQualityError, DataQualityWarning, MissingChannelError, SweepFormatError
from rigid.io import check_sweep, load_sweep


def test_short_gap_interpolated_with_warning(rng):
    f = synthetic_frame(rng, n=500, dof=1)
    truth = f["z"].to_numpy().copy()
    f.loc[100:104, "z"] = np.nan
    with pytest.warns(DataQualityWarning, match=r"channel z: 5 missing samples .*first at row 101"):
        log = check_sweep(f, path="g.csv")
    z = log.channel("z")
    assert not np.isnan(z).any()
    expected = np.interp(f["t"][100:105], f["t"][[99, 105]], truth[[99, 105]])
    np.testing.assert_allclose(z[100:105], expected, rtol=1e-12)
    assert any("interpolated" in w for w in log.warnings)


def test_edge_gap_nearest(rng):
    f = synthetic_frame(rng, n=500, dof=1)
    f.loc[0:2, "p_a"] = np.nan
    with pytest.warns(DataQualityWarning):
        log = check_sweep(f)
    np.testing.assert_array_equal(log.channel("p_a")[:3], np.full(3, f["p_a"][3]))


def test_small_jitter_resampled(rng):
    f = synthetic_frame(rng, n=1000, dof=1)
    t = f["t"].to_numpy() + rng.uniform(-2e-5, 2e-5, 1000)  # 2% of dt
    f["t"] = t
    with pytest.warns(DataQualityWarning, match="resampled onto a uniform grid"):
        log = check_sweep(f)
    dt = np.diff(log.t)
    np.testing.assert_allclose(dt, np.median(np.diff(t)), rtol=1e-9)
    np.testing.assert_allclose(log.channel("z"), np.interp(log.t, t, f["z"]), rtol=1e-12)


def test_float_rounding_in_t_counts_as_uniform(rng):
    f = synthetic_frame(rng, n=1000, dof=1)
    f["t"] = f["t"] + 3600.0  # large offset: dt only good to ~1e-13
    log = check_sweep(f)
    assert log.warnings == ()
    np.testing.assert_array_equal(log.t, f["t"].to_numpy())  # t kept as given


def test_clipping_warns(rng):
    f = synthetic_frame(rng, n=1000, dof=1)
    p = f["p_a"].to_numpy().copy()
    top = np.quantile(p, 0.9)
    p[p > top] = top
    f["p_a"] = p
    with pytest.warns(DataQualityWarning, match=r"channel p_a: \d+ equal samples at its maximum .* saturated"):
        check_sweep(f)


def test_isolated_peak_is_not_clipping(rng):
    f = synthetic_frame(rng, n=1000, dof=1)
    log = check_sweep(f)
    assert not any("saturated" in w for w in log.warnings)


@pytest.mark.parametrize("col, header, scale, hint", [
    ("p_a", "p_a", 1e-5, r"looks like bar or MPa; write the unit as p_a \[bar\]"),
    ("z", "z", 1e3, r"looks like mm; write the unit as z \[mm\]"),
    ("q_a", "q_a", 6e4, r"looks like l/min"),
])
def test_wrong_unit_hint(tmp_path, rng, col, header, scale, hint):
    f = synthetic_frame(rng, n=500, dof=1)
    f[col] = f[col] * scale  # numbers in engineering units, no unit in the header
    p = tmp_path / "hint.csv"
    f.to_csv(p, index=False)
    with pytest.warns(DataQualityWarning, match=hint):
        log = load_sweep(p)
    assert any(f"channel {col}" in w and "hint.csv" in w for w in log.warnings)


def test_empty_optional_channel_dropped(rng):
    f = synthetic_frame(rng, n=500, dof=1)
    f["q_b"] = np.nan
    with pytest.warns(DataQualityWarning, match="q_b is entirely empty; dropped"):
        log = check_sweep(f)
    assert not log.has("q_b")


def test_dof_from_rig(rng):
    f = synthetic_frame(rng, n=500, dof=1)
    with pytest.raises(MissingChannelError, match="z_left, z_right, p_left_a"):
        check_sweep(f, rig=synthetic_rig(dof=2))


def test_non_numeric_in_frame():
    import pandas as pd

    f = synthetic_frame(np.random.default_rng(0), n=200, dof=1).astype(object)
    f.loc[9, "z"] = "x"
    with pytest.raises(SweepFormatError, match=r"channel z, row 10: non-numeric value 'x'"):
        check_sweep(pd.DataFrame(f))


def test_warnings_are_kept_through_save_and_check(tmp_path, rng):
    f = synthetic_frame(rng, n=500, dof=1)
    f.loc[10, "z"] = np.nan
    with pytest.warns(DataQualityWarning):
        log = check_sweep(f)
    log2 = check_sweep(log)  # no new warnings, old ones kept
    assert log2.warnings == log.warnings


def test_gap_limit_is_five(rng):
    f = synthetic_frame(rng, n=500, dof=1)
    f.loc[200:205, "p_b"] = np.nan
    with pytest.raises(DataQualityError, match=r"channel p_b: gap of 6 missing samples \(rows 201-206\)"):
        check_sweep(f, path="six.csv")


def test_one_dof_force_only_log_loads(tmp_path):
    """A 1-DoF rig with a load cell: `force` replaces p_a/p_b; without either it is refused."""
    import numpy as np
    import pandas as pd
    import pytest

    from rigid.exceptions import MissingChannelError
    from rigid.io import load_sweep

    t = np.arange(500) / 500.0
    df = pd.DataFrame({"t": t, "z_ref": 1e-3 * np.sin(2 * np.pi * 3 * t), "z": 1e-3 * np.sin(2 * np.pi * 3 * t),
                       "force": 100 * np.sin(2 * np.pi * 3 * t)})
    p = tmp_path / "force.csv"
    df.to_csv(p, index=False)
    log = load_sweep(p)
    assert log.dof == 1 and log.has("force") and not log.has("p_a")
    df.drop(columns="force").to_csv(p, index=False)
    with pytest.raises(MissingChannelError, match="p_a"):
        load_sweep(p)
