"""The specialised Taylor kernel (the default) against the generic jet code it is built from.

Both integrate the same ODE with the same Taylor series; the specialised kernel only
rearranges the arithmetic (one local variable per jet coefficient, unrolled products, the
record reusing the step's jets), so on the same inputs the two agree to rounding level.  Every channel of the
truth table (state, derivatives, flows, commands) is compared, relative to its own range.
"""

from dataclasses import replace

import numpy as np
import pytest

from rigid.exceptions import ParameterError
from rigid.model import _fastgen
from rigid.model import FixedSine, Friction, LeakageStep, LinearChirp, LogChirp, SteppedSine, get_preset, simulate
from tests.model._signal import amplitude

# rounding-level agreement: the two kernels differ only in the order of floating-point
# operations (fast-math reassociation), amplified a little by the dynamics over the run
RTOL = 1e-8


def _agree(osc, exc, **kw):
    fast = simulate(osc, exc, kernel="fast", **kw).truth_table
    gen = simulate(osc, exc, kernel="generic", **kw).truth_table
    assert list(fast.columns) == list(gen.columns)
    for ch in gen.columns:
        a, b = fast[ch].to_numpy(), gen[ch].to_numpy()
        scale = max(float(np.ptp(b)), float(np.max(np.abs(b))), 1e-300)
        err = float(np.max(np.abs(a - b))) / scale
        assert err <= RTOL, (ch, err)
    return fast


def _plant_with_stribeck():
    osc = get_preset("plant")
    fl = Friction(coulomb_N=1600.0, viscous_Ns_per_m=3000.0, smoothing_m_s=1e-3, stribeck_N=800.0,
                  stribeck_velocity_m_s=0.01)
    return replace(osc, friction_left=fl, servo=replace(osc.servo, knows_friction=True, knows_leakage=True))


@pytest.mark.parametrize("order", [1, 2, 3, 4])
def test_2dof_plant_chirp_with_friction_and_leakage_step(order):
    """The plant (Coulomb + viscous friction, leakage) with a seal failing mid-run."""
    exc = LinearChirp(f0_hz=1.0, f1_hz=7.0, duration_s=0.6, stroke_m=0.006)
    dt = 2.5e-5 if order == 1 else 1e-4
    res = _agree(get_preset("plant"), exc, order=order, dt_s=dt, rate_hz=1000,
                 leakage_step=LeakageStep(t_s=0.3, side="right", internal_m5_per_Ns=3e-11))
    assert np.ptp(res["z_left"]) > 1e-3  # the mold moved: the comparison is not of two flat lines


@pytest.mark.parametrize("order", [1, 2, 3, 4])
def test_2dof_pitch_stepped_sine_stribeck_and_predictor_friction(order):
    """Anti-phase command (strokes differ in sign), stepped sine, Stribeck friction that the
    servo knows (the predictor's friction jets), started at rest."""
    exc = SteppedSine(freqs_hz=(3.0, 6.0), dwell_s=0.3, stroke_m=0.004)
    dt = 2.5e-5 if order == 1 else 1e-4
    _agree(_plant_with_stribeck(), exc, mode="pitch", order=order, dt_s=dt, rate_hz=1000, start="rest")


@pytest.mark.parametrize("order", [2, 3])
def test_2dof_own_command_per_side(order):
    """A different command on each side: no shared phase jets."""
    exc = (LogChirp(f0_hz=1.0, f1_hz=8.0, duration_s=0.5, stroke_m=0.005),
           FixedSine(freq_hz=4.0, stroke_m=0.004, duration_s=0.5))
    _agree(get_preset("plant"), exc, order=order, dt_s=1e-4, rate_hz=1000)


@pytest.mark.parametrize("order", [1, 2, 3, 4])
def test_1dof_with_spring_friction_and_leakage(order):
    """paper-1dof-spring with Stribeck friction and leakage the servo knows, log chirp."""
    osc = get_preset("paper-1dof-spring")
    cyl = replace(osc.cylinder, leakage_internal_m5_per_Ns=2e-12, leakage_external_m5_per_Ns=1e-13)
    osc = replace(osc, cylinder=cyl, friction=Friction(coulomb_N=20.0, viscous_Ns_per_m=50.0, smoothing_m_s=1e-3,
                                                        stribeck_N=10.0, stribeck_velocity_m_s=0.02))
    exc = LogChirp(f0_hz=2.0, f1_hz=20.0, duration_s=0.8, stroke_m=0.05)
    dt = 2.5e-5 if order == 1 else 2e-4
    _agree(osc, exc, order=order, dt_s=dt, rate_hz=1000,
           leakage_step=LeakageStep(t_s=0.4, internal_m5_per_Ns=1e-11))


def test_1dof_paper_fixed_sine_from_rest():
    _agree(get_preset("paper-1dof"), FixedSine(freq_hz=5.0, stroke_m=0.1, duration_s=0.5), order=3,
           dt_s=2e-4, rate_hz=2000, start="rest")


def test_divergence_is_reported_by_both_kernels():
    """Order 1 (explicit Euler) at a 2 ms step blows up: both kernels stop at the same sample."""
    osc = get_preset("paper-1dof")
    exc = FixedSine(freq_hz=22.95, stroke_m=0.1, duration_s=2.0)
    msgs = []
    for kernel in ("fast", "generic"):
        with pytest.raises(ArithmeticError) as info:
            simulate(osc, exc, order=1, dt_s=2e-3, rate_hz=500, kernel=kernel)
        msgs.append(str(info.value))
    assert msgs[0] == msgs[1]


def test_unknown_kernel_is_refused():
    with pytest.raises(ParameterError):
        simulate(get_preset("paper-1dof"), FixedSine(freq_hz=5.0, stroke_m=0.1, duration_s=0.1), kernel="jit")


@pytest.mark.parametrize("kernel", ["fast", "generic"])
def test_friction_reversal_harmonics_resolved_step(kernel):
    """Paper Fig. 6 with a step that resolves the friction's smoothing (1 mm/s is crossed in
    about 10 us at 3 kN on 10 kg): odd harmonics dominate and grow with friction, with either
    kernel.  At the default 0.1 ms step the even harmonics there are rounding-sensitive (a
    1e-14 change of the stroke moves them tenfold, with either kernel), so they are not
    asserted at that step."""
    base = get_preset("paper-1dof")
    exc = FixedSine(freq_hz=3.0, stroke_m=0.1, duration_s=3.0)
    third = {}
    for fc in (1000.0, 3000.0):
        osc = replace(base, friction=Friction(coulomb_N=fc), servo=replace(base.servo, knows_friction=False))
        tab = simulate(osc, exc, rate_hz=1000, dt_s=1e-5, kernel=kernel).table
        z, t = tab["z"].to_numpy(), tab["t"].to_numpy()
        h = [amplitude(z, t, 3.0 * k, 1.0, 3.0) for k in (1, 2, 3, 4, 5)]
        assert h[2] + h[4] > 50 * (h[1] + h[3]) and h[2] > 100 * h[1]
        third[fc] = h[2]
    assert third[3000.0] > 2.5 * third[1000.0]


def test_rk4_fast_equals_generic_2dof_and_1dof():
    """RK4 on the specialised right-hand side against the generic RK4, both DoF."""
    exc = LinearChirp(f0_hz=1.0, f1_hz=7.0, duration_s=0.5, stroke_m=0.006)
    _agree(_plant_with_stribeck(), exc, method="rk4", dt_s=1e-4, rate_hz=1000,
           leakage_step=LeakageStep(t_s=0.25, side="left", internal_m5_per_Ns=3e-11))
    _agree(get_preset("plant"), SteppedSine(freqs_hz=(2.0, 5.0), dwell_s=0.25, stroke_m=0.004), mode="pitch",
           method="rk4", dt_s=1e-4, rate_hz=1000)
    _agree(get_preset("paper-1dof-spring"), LogChirp(f0_hz=2.0, f1_hz=20.0, duration_s=0.5, stroke_m=0.05),
           method="rk4", dt_s=2e-4, rate_hz=1000, start="rest")


def test_generated_kernels_are_up_to_date():
    """The committed rigid/model/_fast_kernels.py is what the generator writes (regenerate with
    ``python -m rigid.model._fastgen`` after changing the generator)."""
    assert _fastgen.TARGET.read_text() == _fastgen.generate()


def test_default_kernel_is_the_specialised_one():
    res = simulate(get_preset("paper-1dof"), FixedSine(freq_hz=5.0, stroke_m=0.1, duration_s=0.05))
    assert res.settings["kernel"] == "fast"
