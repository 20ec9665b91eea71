"""Property tests: unit conversions and format round trips."""

import numpy as np
import pandas as pd
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from rigid.io import check_sweep, load_sweep, save_sweep
from rigid.units import UNITS, from_si, to_si

# values whose conversion to any unit stays a normal float (x 1e-6 of the smallest normal would not)
finite = st.floats(min_value=-1e12, max_value=1e12, allow_nan=False, allow_infinity=False,
                   allow_subnormal=False).filter(lambda v: v == 0.0 or abs(v) > 1e-290)


@settings(max_examples=200, deadline=None)
@given(x=finite, unit=st.sampled_from(sorted(UNITS)))
def test_unit_round_trip(x, unit):
    q = UNITS[unit][0]
    np.testing.assert_allclose(to_si(from_si(x, unit, quantity=q), unit, quantity=q), x, rtol=4e-16, atol=0)


@settings(max_examples=100, deadline=None)
@given(x=finite, u1=st.sampled_from(["bar", "MPa", "psi", "kPa", "Pa"]), u2=st.sampled_from(["bar", "MPa", "psi", "kPa", "Pa"]))
def test_conversion_is_consistent_between_units(x, u1, u2):
    y = from_si(to_si(x, u1), u2)  # u1 -> SI -> u2
    np.testing.assert_allclose(to_si(y, u2), to_si(x, u1), rtol=1e-15, atol=0)


values = arrays(np.float64, 120, elements=st.floats(min_value=-1e9, max_value=1e9, allow_nan=False,
                                                     allow_subnormal=False, width=64))


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(z=values, p=values, ext=st.sampled_from(["csv", "csv.gz", "parquet", "mcap"]))
def test_format_round_trip_bit_exact(tmp_path_factory, z, p, ext):
    t = np.arange(120) * 1e-3
    df = pd.DataFrame({"t": t, "z": z * 1e-9, "p_a": p, "p_b": -p})
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # random data trips the plausibility hints
        log = check_sweep(df)
        path = tmp_path_factory.mktemp("rt") / f"r.{ext}"
        save_sweep(log, path)
        back = load_sweep(path)
    for c in ("t", "z", "p_a", "p_b"):
        np.testing.assert_array_equal(back.channel(c), log.channel(c))
