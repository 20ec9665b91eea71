"""Replay of the plant on logged inputs against the model's own simulation."""

from __future__ import annotations

import numpy as np
import pytest

from rigid.exceptions import MissingChannelError, ParameterError
from rigid.model import LinearChirp, get_preset, simulate
from rigid.model.replay import ReplayParams, replay_inputs, replay_outputs, replay_segments, replay_states

#: relative RMS of (replayed - simulated) against the RMS of the simulated channel's variation
RTOL = 1e-3
SEG = 1000  # 1 s at 1 kHz


@pytest.fixture(scope="module")
def plant_sim():
    osc = get_preset("plant")
    res = simulate(osc, LinearChirp(f0_hz=1, f1_hz=7, duration_s=10, stroke_m=0.006), rate_hz=1000)
    return osc, res.truth_table


@pytest.fixture(scope="module")
def spring_sim():
    osc = get_preset("paper-1dof-spring")
    # up to 12 Hz (the 10 Hz mechanical mode): at 30 Hz the linear interpolation of 1 kHz
    # inputs alone costs ~1.5e-3 (its error grows as (omega dt)^2 / 12)
    res = simulate(osc, LinearChirp(f0_hz=1, f1_hz=12, duration_s=4, stroke_m=0.01), rate_hz=1000)
    return osc, res.truth_table


def _rel_rms(out: np.ndarray, tt, names, starts) -> dict[str, float]:
    """RMS error over the RMS variation of the channel; pressures: of that side's P_B - P_A
    (a chamber may hold a constant pressure, as P_A does in the paper's scheme)."""
    n = out.shape[1]
    err = {}
    for i, ch in enumerate(names):
        ref = np.stack([tt[ch].to_numpy()[s:s + n] for s in starts])
        scale = tt[ch].to_numpy()
        if ch.startswith("p"):
            side = ch[:-2]
            scale = tt[side + "_b"].to_numpy() - tt[side + "_a"].to_numpy()
        scale = np.stack([scale[s:s + n] for s in starts])
        err[ch] = float(np.sqrt(np.mean((out[:, :, i] - ref) ** 2)) / np.std(scale))
    return err


def _x0(tt, dof: int, drive: str, starts) -> np.ndarray:
    names = list(replay_states(dof, drive))
    if dof == 1:
        names = ["z", "v"] + names[2:]
    return tt[names].to_numpy()[starts]


@pytest.mark.parametrize("drive", ["flows", "forces"])
def test_plant_replay_matches_simulation(plant_sim, drive):
    osc, tt = plant_sim
    p = ReplayParams.from_oscillator(osc)
    starts = np.arange(500, 8600, 900)
    src = replay_inputs(2, "flows") if drive == "flows" else ("p_left_a", "p_left_b", "p_right_a", "p_right_b")
    inputs = {k: tt[k].to_numpy() for k in src}
    out = replay_segments(p, tt["t"].to_numpy(), inputs, _x0(tt, 2, drive, starts), starts, SEG, drive=drive)
    assert out.shape == (starts.size, SEG, len(replay_outputs(2, drive)))
    err = _rel_rms(out, tt, replay_outputs(2, drive), starts)
    for ch, e in err.items():
        assert e < RTOL, (ch, e)



@pytest.mark.parametrize("threads", [2, 3])
def test_segments_shared_out_between_threads_give_the_one_thread_numbers(plant_sim, monkeypatch, threads):
    """The segments are shared out between threads, not run in a numba ``prange`` loop (whose
    parallel lowering cost more on a cold cache than the whole serial kernel): no replay kernel
    is compiled parallel, and every split gives the one-thread numbers bit for bit, a blown-up
    segment's NaN tail included."""
    import numba

    from rigid.model import _replay_kernels as RK

    kernels = [v for v in vars(RK).values() if isinstance(v, numba.core.registry.CPUDispatcher)]
    assert kernels and not [k for k in kernels if k.targetoptions.get("parallel")]
    osc, tt = plant_sim
    p = ReplayParams.from_oscillator(osc)
    starts = np.arange(500, 8600, 1200)
    inputs = {k: tt[k].to_numpy() for k in replay_inputs(2, "flows")}
    x0 = _x0(tt, 2, "flows", starts)
    x0[2, 4] = np.inf  # a segment whose integration is not finite: NaN from its first step on
    monkeypatch.setattr(numba, "get_num_threads", lambda: 1)
    one = replay_segments(p, tt["t"].to_numpy(), inputs, x0, starts, 400, drive="flows")
    monkeypatch.setattr(numba, "get_num_threads", lambda: threads)
    shared = replay_segments(p, tt["t"].to_numpy(), inputs, x0, starts, 400, drive="flows")
    assert np.isnan(one[2]).any() and not np.isnan(one[[0, 1, 3]]).any()
    np.testing.assert_array_equal(shared, one)


def test_plant_forces_given_directly_equal_pressures(plant_sim):
    osc, tt = plant_sim
    p = ReplayParams.from_oscillator(osc)
    starts = np.array([1000, 4000])
    x0 = _x0(tt, 2, "forces", starts)
    f = {"force_left": p.piston_area_left_m2 * (tt["p_left_b"] - tt["p_left_a"]).to_numpy(),
         "force_right": p.piston_area_right_m2 * (tt["p_right_b"] - tt["p_right_a"]).to_numpy()}
    a = replay_segments(p, tt["t"].to_numpy(), f, x0, starts, 300, drive="forces")
    b = replay_segments(p, tt["t"].to_numpy(), {k: tt[k].to_numpy() for k in
                        ("p_left_a", "p_left_b", "p_right_a", "p_right_b")}, x0, starts, 300, drive="forces")
    np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("drive", ["flows", "forces"])
def test_1dof_replay_matches_simulation(spring_sim, drive):
    osc, tt = spring_sim
    p = ReplayParams.from_oscillator(osc)
    starts = np.arange(200, 2900, 600)
    src = ("q_a", "q_b") if drive == "flows" else ("p_a", "p_b")
    inputs = {k: tt[k].to_numpy() for k in src}
    out = replay_segments(p, tt["t"].to_numpy(), inputs, _x0(tt, 1, drive, starts), starts, SEG, drive=drive)
    err = _rel_rms(out, tt, replay_outputs(1, drive), starts)
    for ch, e in err.items():
        assert e < RTOL, (ch, e)


def test_from_oscillator_truth(plant_sim):
    osc, _ = plant_sim
    p = ReplayParams.from_oscillator(osc)
    np.testing.assert_allclose(p.K, (osc.K[0, 0], osc.K[0, 1], osc.K[1, 1]), rtol=1e-12)
    # C = spring damping + B diag(c_v) B^T: c_zz = 2 * 2000 + 2 * 3000
    np.testing.assert_allclose(p.C[0], 10000.0, rtol=1e-12)
    np.testing.assert_allclose(p.offset_force_N, 2 * 47000.0 - 12000.0 * 9.81, rtol=1e-12)
    np.testing.assert_allclose(p.offset_moment_Nm, (-1.45 + 1.35) * 47000.0, rtol=1e-12)


def test_vector_round_trip_and_aliases(plant_sim, spring_sim):
    p = ReplayParams.from_oscillator(plant_sim[0])
    names = ["mass_kg", "k_zt", "c_tt", "coulomb_left_N", "bulk_modulus_Pa"]
    v = p.to_vector(names) * 1.1
    q = p.with_vector(names, v)
    np.testing.assert_allclose(q.to_vector(names), v, rtol=1e-15)
    assert q.K[1] == pytest.approx(1.1 * p.K[1])
    p1 = ReplayParams.from_oscillator(spring_sim[0])
    q1 = p1.with_vector(["k", "coulomb_N"], [5.0, 7.0])
    assert q1.K == (5.0,) and q1.coulomb_N == 7.0
    with pytest.raises(ParameterError, match="mass_kg"):
        p.to_vector(["mas_kg"])
    with pytest.raises(ParameterError):
        p.with_vector(["mass_kg"], [-1.0])


def test_bad_arguments(plant_sim):
    osc, tt = plant_sim
    p = ReplayParams.from_oscillator(osc)
    t = tt["t"].to_numpy()
    x0 = _x0(tt, 2, "forces", [0])
    with pytest.raises(ParameterError, match="'flows' or 'forces'"):
        replay_segments(p, t, {}, x0, [0], 10, drive="pressures")  # type: ignore[arg-type]
    with pytest.raises(MissingChannelError, match="force_left"):
        replay_segments(p, t, {}, x0, [0], 10, drive="forces")
    inputs = {k: tt[k].to_numpy() for k in ("p_left_a", "p_left_b", "p_right_a", "p_right_b")}
    with pytest.raises(ParameterError, match="inside the log"):
        replay_segments(p, t, inputs, x0, [t.size - 5], 10, drive="forces")
    with pytest.raises(ParameterError, match="x0s"):
        replay_segments(p, t, inputs, np.zeros((1, 8)), [0], 10, drive="forces")
