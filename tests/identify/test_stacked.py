"""The mechanics fit from signal Gram matrices against the fit on the explicit regressor matrix.

:func:`rigid.identify.mechanics._solve_stacked` must give the solution, covariance, v_s profile
and at-speed decision of :func:`rigid.identify.mechanics._solve_rows` (only the rounding may
differ), on one log and on a joint heave + pitch analysis (per-log offsets), for 2-DoF and
1-DoF rigs and for the at-speed refit on a subset of the instants.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from rigid.identify import _forced
from rigid.identify._prep import geometry_of, prepare
from rigid.identify._regress import BartlettStream, _bartlett
from rigid.identify._stacked import Fallback, Stacked
from rigid.identify.mechanics import _lag, _solve_rows, _solve_stacked, _System

from _identify_truth import make_log, plant_1dof


def _data(logs: list) -> tuple[list, object]:
    from rigid.estimate import estimate_states
    from rigid.identify.identify import state_channels

    geo = geometry_of(logs[0])
    out = []
    for lg in logs:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            st = estimate_states(lg, channels=state_channels(lg, flows=False))
        out.append(prepare(lg, st, geo, cutoff_hz=None, v_s=None, include_flows=False))
    return out, geo


def _system(data: list, geo, known: dict | None = None) -> _System:
    dof = geo.dof
    cols = ["m", "J", "kzz", "kzt", "ktt", "czz", "czt", "ctt", "FcL", "FcR"] if dof == 2 else ["m", "k", "c", "Fc"]
    n = len(data)
    offs = [f"F0_{i}" for i in range(n)] + ([f"M0_{i}" for i in range(n)] if dof == 2 else [])
    known = known or {}
    return _System(data=data, geo=geo, names=[c for c in cols if c not in known] + offs, known_cols=known)


@pytest.fixture(scope="module")
def plant_logs() -> tuple[list, object]:
    from rigid.model import LinearChirp, SensorNoise, get_preset

    osc = get_preset("plant")
    exc = LinearChirp(f0_hz=1.0, f1_hz=7.0, duration_s=20.0, stroke_m=0.012)
    heave = make_log(osc, exc, rate_hz=500.0, noise=SensorNoise(), seed=3, flows=False, name="heave.csv")
    pitch = make_log(osc, exc, mode="pitch", rate_hz=500.0, noise=SensorNoise(), seed=4, flows=False,
                     name="pitch.csv")
    return _data([heave, pitch])


@pytest.fixture(scope="module")
def one_dof_log() -> tuple[list, object]:
    from rigid.model import LinearChirp, SensorNoise

    exc = LinearChirp(f0_hz=1.0, f1_hz=7.0, duration_s=20.0, stroke_m=0.012)
    return _data([make_log(plant_1dof(), exc, rate_hz=500.0, noise=SensorNoise(), seed=5, flows=False)])


def _same(data: list, geo, at_speed: bool | None, known: dict | None = None) -> str | None:
    system = _system(data, geo, known)
    grid = data[0].v_grid
    k0 = int(np.argmin(np.abs(np.log(np.asarray(grid) / 1e-3))))
    lag = _lag(data)
    f1, p1, k1, (a1, why1), w1 = _solve_stacked(system, grid, k0, lag, at_speed)
    f0, p0, k0_, (a0, why0), w0 = _solve_rows(system, grid, k0, lag, at_speed)
    assert k1 == k0_
    np.testing.assert_allclose(w1, w0, rtol=1e-9)  # the equations' weights (the rests' friction uses them)
    np.testing.assert_allclose([r for _, r in p1], [r for _, r in p0], rtol=1e-9)
    assert (why1 is None) == (why0 is None) and why1 == why0
    for new, old in ((f1, f0), (a1, a0)):
        assert new.names == old.names and new.n_rows == old.n_rows
        sd = old.std
        assert np.all(np.abs(new.values - old.values) <= 1e-7 * sd)
        # the covariance passes the jackknife's eigen-decomposition of a badly scaled matrix, whose
        # own rounding is ~1e-6 of the smaller variances in either computation
        np.testing.assert_allclose(new.std, sd, rtol=1e-4)
        np.testing.assert_allclose(new.cov / np.outer(sd, sd), old.cov / np.outer(sd, sd), atol=1e-4)
        assert new.cond == pytest.approx(old.cond, rel=1e-6)
        assert new.rms_residual == pytest.approx(old.rms_residual, rel=1e-9)
    return why1


def test_joint_heave_and_pitch_match_the_explicit_fit(plant_logs) -> None:
    data, geo = plant_logs
    _same(data, geo, None)


def test_known_columns_match_the_explicit_fit(plant_logs) -> None:
    data, geo = plant_logs
    _same(data, geo, None, known={"m": 12000.0, "ctt": 5.0e4})


def test_at_speed_subset_matches_the_explicit_fit(plant_logs) -> None:
    data, geo = plant_logs
    assert _same(data[:1], geo, True) is not None  # the refit on the instants at speed ran


def test_one_dof_matches_the_explicit_fit(one_dof_log) -> None:
    data, geo = one_dof_log
    assert _same(data, geo, True) is not None


def test_blocks_in_small_pieces_give_the_same_fit(plant_logs, monkeypatch) -> None:
    from rigid.identify import _stacked

    data, geo = plant_logs
    monkeypatch.setattr(_stacked, "PIECE_ROWS", 37)  # several pieces per jackknife block
    assert _same(data[:1], geo, True) is not None


def test_ill_conditioned_normal_equations_fall_back() -> None:
    rng = np.random.default_rng(0)
    X = rng.standard_normal((500, 3))
    X[:, 2] = X[:, 0] + 1e-6 * rng.standard_normal(500)  # scaled condition number ~1e6
    Z = np.column_stack([X, rng.standard_normal(500)])
    with pytest.raises(Fallback):
        Stacked.solve(Z.T @ Z)
    Z[:, 2] = rng.standard_normal(500)
    sol = Stacked.solve(Z.T @ Z)
    np.testing.assert_allclose(sol.values, np.linalg.lstsq(Z[:, :3], Z[:, 3], rcond=None)[0], rtol=1e-10)


@pytest.mark.parametrize("n,lag,step", [(1000, 30, 97), (1000, 0, 100), (50, 80, 7), (3000, 200, 1000), (3, 2, 1)])
def test_streamed_bartlett_is_the_one_pass_sum(n: int, lag: int, step: int) -> None:
    g = np.random.default_rng(n + lag).standard_normal((n, 4))
    nw = BartlettStream(4, lag, n)
    for a in range(0, n, step):
        nw.feed(g[a:a + step])
    ref = _bartlett(g, lag)
    np.testing.assert_allclose(nw.result(), ref, rtol=0, atol=1e-13 * np.abs(ref).max())


@pytest.mark.parametrize("n,block", [(10007, 100), (10000, 100), (50, 100), (1234, 7)])
def test_step_runs_take_the_block_medians(n: int, block: int) -> None:
    f = 3.0 + 0.02 * np.random.default_rng(n).standard_normal(n)
    f[n // 2:] += 1.0  # two plateaus
    starts = list(range(0, n, block))
    med = [float(np.median(f[a:min(a + block, n)])) for a in starts]
    runs, a0, f0 = [], starts[0], med[0]
    for a, m in zip(starts[1:], med[1:]):
        if not (f0 > 0 and abs(m - f0) <= _forced.STEP_RTOL * f0):
            runs.append((a0, a, f0))
            a0, f0 = a, m
    runs.append((a0, n, f0))
    assert _forced._runs(f, block) == runs


def test_a_refit_preparation_reuses_the_excitation_analysis(one_dof_log) -> None:
    from rigid.estimate import estimate_states
    from rigid.identify.identify import state_channels
    from rigid.model import LinearChirp, SensorNoise

    exc = LinearChirp(f0_hz=1.0, f1_hz=7.0, duration_s=20.0, stroke_m=0.012)
    lg = make_log(plant_1dof(), exc, rate_hz=500.0, noise=SensorNoise(), seed=5, flows=False)
    geo = geometry_of(lg)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        st = estimate_states(lg, channels=state_channels(lg, flows=False))
    d = prepare(lg, st, geo, cutoff_hz=None, v_s=None, include_flows=False)
    fresh = prepare(lg, st, geo, cutoff_hz=2 * d.cutoff_hz, v_s=None, include_flows=False)
    reused = prepare(lg, st, geo, cutoff_hz=2 * d.cutoff_hz, v_s=None, include_flows=False, like=d)
    assert (fresh.f_exc_hz, fresh.steps_hz, fresh.cutoff_hz) == (reused.f_exc_hz, reused.steps_hz, reused.cutoff_hz)
    assert fresh.cols.keys() == reused.cols.keys()
    assert all(np.array_equal(fresh.cols[k], reused.cols[k]) for k in fresh.cols)
