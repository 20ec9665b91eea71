"""Natural frequencies and mode shapes against the paper (tests/reference/paper.py)."""

import math
from dataclasses import replace

import numpy as np
import pytest

from rigid.model import Friction, SpringPack, get_preset, linearize, modes, natural_frequencies_1dof
from tests.reference import paper as ref


def test_paper_1dof_hydraulic_frequency():
    f = natural_frequencies_1dof(get_preset("paper-1dof"))
    assert abs(f["hydraulic_hz"] - ref.OMEGA_H_THEORY_HZ) <= ref.OMEGA_H_THEORY_TOL_HZ
    ms = modes(get_preset("paper-1dof"))
    assert ms.mechanical == ()  # no spring: no mechanical mode
    assert abs(ms.integrated[0].freq_hz - ref.OMEGA_H_THEORY_HZ) <= ref.OMEGA_H_THEORY_TOL_HZ


def test_paper_1dof_spring_frequencies():
    ms = modes(get_preset("paper-1dof-spring"))
    np.testing.assert_allclose(ms.mechanical[0].freq_hz, ref.SPRING_MECHANICAL_HZ, atol=0.005)
    assert abs(ms.integrated[0].freq_hz - ref.SPRING_INTEGRATED_HZ) <= ref.SPRING_INTEGRATED_TOL_HZ


def test_paper_2dof_integrated_frequencies():
    ms = modes(get_preset("paper-2dof"))
    assert ms.mechanical == ()
    for mode, f, tol in zip(ms.integrated, ref.TWO_DOF_INTEGRATED_HZ, ref.TWO_DOF_INTEGRATED_TOL_HZ):
        assert abs(mode.freq_hz - f) <= tol
    assert [m.dof for m in ms.integrated] == ["heave", "pitch"]


def test_plant_modes():
    ms = modes(get_preset("plant"))
    for mode, f, tol in zip(ms.mechanical, ref.PLANT_MECHANICAL_HZ, ref.PLANT_MECHANICAL_TOL_HZ):
        assert abs(mode.freq_hz - f) <= tol
    lo, hi = ref.PLANT_INTEGRATED_RANGE_HZ
    assert lo <= ms.integrated[0].freq_hz <= hi
    assert [m.dof for m in ms.mechanical] == ["heave", "pitch"]
    assert [m.dof for m in ms.integrated] == ["heave", "pitch"]
    for m in ms.mechanical + ms.integrated:
        assert 0.0 < m.damping_ratio < 0.2
        dominant = m.shape["z"] if m.dof == "heave" else m.shape["theta"]
        assert dominant == 1.0


def test_symmetric_2dof_modes_are_pure():
    """Equal arms, springs and cylinders: heave and pitch decouple exactly."""
    osc = get_preset("plant")
    cyl = osc.cylinder_right
    spring = replace(osc.spring_right, arm_m=1.2)
    sym = replace(osc, arm_left_m=1.2, arm_right_m=1.2, cylinder_left=cyl, spring_left=spring, spring_right=spring)
    ms = modes(sym)
    k = spring.stiffness_N_per_m
    np.testing.assert_allclose(ms.mechanical[0].freq_hz, math.sqrt(2 * k / sym.mass_kg) / (2 * math.pi), rtol=1e-10)
    np.testing.assert_allclose(ms.mechanical[1].freq_hz,
                               math.sqrt(2 * k * 1.2**2 / sym.inertia_kgm2) / (2 * math.pi), rtol=1e-10)
    assert abs(ms.mechanical[0].shape["theta"]) < 1e-12


def _undamped(osc):
    if osc.dof == 1:
        return replace(osc, spring=replace(osc.spring, damping_Ns_per_m=0.0), friction=Friction(),
                       cylinder=replace(osc.cylinder, leakage_internal_m5_per_Ns=0.0, leakage_external_m5_per_Ns=0.0))
    return replace(
        osc, spring_left=replace(osc.spring_left, damping_Ns_per_m=0.0),
        spring_right=replace(osc.spring_right, damping_Ns_per_m=0.0), friction_left=Friction(), friction_right=Friction(),
        cylinder_left=replace(osc.cylinder_left, leakage_internal_m5_per_Ns=0.0, leakage_external_m5_per_Ns=0.0),
        cylinder_right=replace(osc.cylinder_right, leakage_internal_m5_per_Ns=0.0, leakage_external_m5_per_Ns=0.0))


@pytest.mark.parametrize("name", ["paper-1dof", "paper-1dof-spring", "paper-2dof", "plant"])
def test_state_space_poles_agree_with_eigen_solution(name):
    """python-control state space: undamped poles = +-i omega of the eigen-solution."""
    osc = _undamped(get_preset(name))
    ms = modes(osc)
    sys_int = linearize(osc, kind="integrated")
    poles = np.asarray(sys_int.poles())
    osc_freqs = np.sort(np.abs(poles[poles.imag > 1e-6].imag)) / (2 * np.pi)
    np.testing.assert_allclose(osc_freqs, [m.freq_hz for m in ms.integrated], rtol=1e-8)
    assert np.max(np.abs(poles.real)) < 1e-6 * np.max(np.abs(poles))
    if ms.mechanical:
        p = np.asarray(linearize(osc, kind="mechanical").poles())
        np.testing.assert_allclose(np.sort(p[p.imag > 0].imag) / (2 * np.pi), [m.freq_hz for m in ms.mechanical],
                                   rtol=1e-8)


def test_damped_poles_give_the_reported_damping_ratio():
    osc = get_preset("plant")
    ms = modes(osc)
    p = np.asarray(linearize(osc, kind="mechanical").poles())
    p = p[p.imag > 0]
    zeta = np.sort(-p.real / np.abs(p))
    np.testing.assert_allclose(sorted(m.damping_ratio for m in ms.mechanical), zeta, rtol=1e-8)
    # leakage damps the integrated modes: more leakage, more damping
    leaky = replace(osc, cylinder_left=replace(osc.cylinder_left, leakage_internal_m5_per_Ns=3e-11))
    assert modes(leaky).integrated[0].damping_ratio > ms.integrated[0].damping_ratio


def test_modes_json_form():
    js = modes(get_preset("plant")).to_json()
    mech = js["modes"]["mechanical"]
    assert [set(m) for m in mech] == [{"freq_hz", "damping_ratio", "dof", "shape"}] * 2
    assert mech[0]["freq_hz"] < mech[1]["freq_hz"]
    no_spring = modes(replace(get_preset("plant"), spring_left=SpringPack(), spring_right=SpringPack())).to_json()
    assert no_spring["modes"]["mechanical"] == []
