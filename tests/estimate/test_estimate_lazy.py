"""Lazy state estimates (long logs): the same numbers bit for bit, and nothing full-rate held.

A long log's :class:`~rigid.estimate.ChannelEstimate` rebuilds its states, innovations and
their variances on demand instead of holding them; these tests run both ways on a short
simulated plant log and compare every accessor exactly.
"""

from __future__ import annotations

import gc
import warnings

import numpy as np
import pytest
from _estimate_helpers import plant_rig

from rigid.estimate import ChannelEstimate, DerivedEstimate, estimate_states
from rigid.io import SweepLog

CHANNELS = ["z_left", "z_right", "p_left_a", "p_left_b", "p_right_a", "p_right_b"]


@pytest.fixture(scope="module")
def both(plant_sim):
    log = SweepLog(data=plant_sim.table, rig=plant_rig(plant_sim.oscillator))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        eager = estimate_states(log, channels=CHANNELS, lazy=False)
        lazy = estimate_states(log, channels=CHANNELS, lazy=True)
    return log, eager, lazy


def test_lazy_gives_the_same_numbers_bit_for_bit(both):
    _, eager, lazy = both
    assert list(eager) == list(lazy) == [*CHANNELS, "heave", "pitch"]
    for name in eager:
        a, b = eager[name], lazy[name]
        assert np.array_equal(a.states, b.states), name
        for order in range(a.n_states):
            assert np.array_equal(a.derivative(order), b.derivative(order)), (name, order)
            assert np.array_equal(a.std(order), b.std(order)), (name, order)
        if isinstance(a, ChannelEstimate):
            assert np.array_equal(a.innovations, b.innovations), name
            assert np.array_equal(a.innovation_std, b.innovation_std), name
            assert np.array_equal(a.standardized_innovations, b.standardized_innovations), name
            assert np.array_equal(a.filtered_std(1), b.filtered_std(1)), name
            assert np.array_equal(a.whiteness.acf, b.whiteness.acf), name
            assert (a.noise.r, a.noise.q) == (b.noise.r, b.noise.q), name
            assert a.summary() == b.summary()
    assert eager.to_frame(std=True).equals(lazy.to_frame(std=True))


def test_lazy_holds_nothing_full_rate(both):
    log, eager, lazy = both
    n = log.n_samples
    for name in CHANNELS:
        e = lazy[name]
        assert e.lazy and not eager[name].lazy
        assert e._x is None and e._innov is None and e._S is None
        held = [getattr(e, f) for f in ("_scale", "_Ps", "_Pf")]
        sizes = [a.size if isinstance(a, np.ndarray) else a.head.size + a.tail.size for a in held]
        assert max(sizes) < n  # covariances are kept compact (transients only), never (n, m)
    for name in ("heave", "pitch"):
        assert isinstance(lazy[name], DerivedEstimate) and lazy[name]._x is None


def test_rebuilt_arrays_are_shared_while_held_and_freed_after(both):
    _, eager, lazy = both
    e = lazy["z_left"]
    x = e.states
    v, a = e.d1, e.d2
    assert np.shares_memory(x, v) and np.shares_memory(x, a)  # one rebuild serves all orders
    ref = e._lazy._refs[0]
    del x, v, a
    gc.collect()
    assert ref() is None  # nothing keeps the rebuilt states once the caller lets go
    assert np.array_equal(e.d1, eager["z_left"].d1)  # a new access rebuilds, the same values


def test_long_logs_are_lazy_by_default(both, monkeypatch):
    import rigid.estimate.states as states_mod

    log, eager, _ = both
    monkeypatch.setattr(states_mod, "LAZY_MIN_SAMPLES", log.n_samples)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        auto = estimate_states(log, channels=["z_left"])
    assert auto["z_left"].lazy
    assert np.array_equal(auto["z_left"].d2, eager["z_left"].d2)
    monkeypatch.setattr(states_mod, "LAZY_MIN_SAMPLES", log.n_samples + 1)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert not estimate_states(log, channels=["z_left"])["z_left"].lazy


def test_an_eager_estimate_holds_its_states_only(both):
    """A short log's estimate keeps each channel's states; the innovations (read by no later
    stage) and heave/pitch are made on access, and the rebuilt innovations are those whose
    whiteness the first pass measured."""
    from rigid.estimate.whiteness import check_whiteness

    log, eager, _ = both
    for name in CHANNELS:
        e = eager[name]
        assert e._x is not None and e._x.shape == (log.n_samples, e.n_states)
        assert e._innov is None and e._S is None
        again = check_whiteness(e.standardized_innovations[e.n_states:], tol=e.whiteness.tol)
        assert np.array_equal(again.acf, e.whiteness.acf), name
    for name in ("heave", "pitch"):
        assert eager[name]._x is None
