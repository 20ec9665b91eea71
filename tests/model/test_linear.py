"""The linearised model (rigid.model.linear): eigenvalues against the modes and the paper's
closed form, its response against rigid's simulator at small amplitude, the file round trips."""

import math
from dataclasses import replace

import numpy as np
import pytest
import scipy.io
from scipy.signal import lsim

from rigid.exceptions import ParameterError
from rigid.model import FixedSine, get_preset, modes, simulate
from rigid.model.linear import linear_model, read_linear_model, write_linear_model
from tests.reference import paper

TWO_PI = 2 * math.pi


def _oscillatory(lm):
    lam = lm.eigenvalues()
    lam = lam[lam.imag > 1e-6 * np.abs(lam)]
    return lam[np.argsort(np.abs(lam))]


def test_paper_1dof_eigenvalue_is_the_closed_form_hydraulic_frequency():
    """Paper section 4.1: omega_h = sqrt(2 beta A^2 / (V0 m)) = 22.9504 Hz, undamped."""
    osc = get_preset("paper-1dof")
    cyl = osc.cylinder
    w_closed = math.sqrt(2 * cyl.bulk_modulus_Pa * cyl.piston_area_m2**2 / (cyl.chamber_volume_m3 * osc.mass_kg))
    (lam,) = _oscillatory(linear_model(osc))
    assert abs(lam.real) < 1e-9 * abs(lam)
    np.testing.assert_allclose(lam.imag, w_closed, rtol=1e-12)
    assert abs(lam.imag / TWO_PI - paper.OMEGA_H_THEORY_HZ) < paper.OMEGA_H_THEORY_TOL_HZ


def test_paper_1dof_spring_eigenvalue_is_the_damped_closed_form():
    """m z'' + c z' + (k + k_h) z: lambda = -zeta w + i w sqrt(1 - zeta^2), w = sqrt((k + k_h)/m),
    zeta = c / (2 m w); w/2pi = the paper's 25.03 Hz."""
    osc = get_preset("paper-1dof-spring")
    k_tot = osc.spring.stiffness_N_per_m + osc.cylinder.hydraulic_stiffness_N_per_m
    w = math.sqrt(k_tot / osc.mass_kg)
    zeta = osc.spring.damping_Ns_per_m / (2 * osc.mass_kg * w)
    (lam,) = _oscillatory(linear_model(osc))
    np.testing.assert_allclose([lam.real, lam.imag], [-zeta * w, w * math.sqrt(1 - zeta**2)], rtol=1e-10)
    assert abs(w / TWO_PI - paper.SPRING_INTEGRATED_HZ) < paper.SPRING_INTEGRATED_TOL_HZ
    mech = _oscillatory(linear_model(osc, kind="mechanical"))
    np.testing.assert_allclose(abs(mech[0]) / TWO_PI, paper.SPRING_MECHANICAL_HZ, atol=1e-9)


@pytest.mark.parametrize("name", ["paper-1dof", "paper-1dof-spring", "paper-2dof", "plant"])
def test_eigenvalues_are_the_modes_rigid_reports(name):
    """|lambda| / 2 pi and -Re(lambda) / |lambda| of the oscillatory poles are the integrated
    (mechanical) modes of rigid.model.modes: frequency and damping ratio."""
    osc = get_preset(name)
    ms = modes(osc)
    for kind, reported in (("integrated", ms.integrated), ("mechanical", ms.mechanical)):
        lam = _oscillatory(linear_model(osc, kind=kind))
        assert lam.size == len(reported)
        np.testing.assert_allclose(np.abs(lam) / TWO_PI, [m.freq_hz for m in reported], rtol=1e-4)
        np.testing.assert_allclose(-lam.real / np.abs(lam), [m.damping_ratio for m in reported], rtol=1e-6, atol=1e-12)


def _no_coulomb(osc):
    return replace(osc, friction_left=replace(osc.friction_left, coulomb_N=0.0),
                   friction_right=replace(osc.friction_right, coulomb_N=0.0))


@pytest.mark.parametrize(("name", "freq_hz", "stroke_m", "start"), [
    ("plant", 3.0, 1e-4, "predicted"), ("plant", 3.0, 1e-4, "rest"),
    ("paper-1dof-spring", 5.0, 1e-3, "rest"), ("paper-2dof", 5.0, 1e-3, "rest")])
def test_response_matches_the_simulator_at_small_amplitude(name, freq_hz, stroke_m, start):
    """Driven by the simulator's delivered flows, the linear model gives its displacements and
    pressures (deviations from the operating point) within 1e-3 of their range.  start="rest"
    rings the integrated modes (a step in velocity): their frequency and damping are checked
    in the time domain too."""
    osc = get_preset(name)
    if osc.dof == 2:
        osc = _no_coulomb(osc)  # Coulomb friction has no linear equivalent
    truth = simulate(osc, FixedSine(freq_hz=freq_hz, stroke_m=stroke_m, duration_s=1.0), rate_hz=5000.0,
                     start=start).truth_table
    lm = linear_model(osc)
    t = truth["t"].to_numpy()
    u = np.column_stack([truth[n].to_numpy() for n in lm.inputs]) - lm.u_op
    x = np.column_stack([truth[n].to_numpy() for n in lm.states]) - lm.x_op
    y_sim = np.column_stack([truth[n].to_numpy() for n in lm.outputs]) - lm.y_op
    _, y_lin, _ = lsim((lm.A, lm.B, lm.C, lm.D), u, t, X0=x[0])
    is_z = np.array([u_ == "m" for u_ in lm.output_units])
    for sel in (is_z, ~is_z):  # displacements against their range, pressures against theirs
        scale = np.max(np.abs(y_sim[:, sel]))
        assert np.max(np.abs(y_lin[:, sel] - y_sim[:, sel])) < 1e-3 * scale


def test_coulomb_friction_is_what_the_linear_model_leaves_out():
    """The plant with its Coulomb friction at 0.1 mm: the linear model is off by far more than
    without it (the limit of the linearisation, said in its notes)."""
    osc = get_preset("plant")
    truth = simulate(osc, FixedSine(freq_hz=3.0, stroke_m=1e-4, duration_s=1.0), rate_hz=5000.0).truth_table
    lm = linear_model(osc)
    u = np.column_stack([truth[n].to_numpy() for n in lm.inputs]) - lm.u_op
    x0 = np.array([truth[n].iloc[0] for n in lm.states]) - lm.x_op
    _, y_lin, _ = lsim((lm.A, lm.B, lm.C, lm.D), u, truth["t"].to_numpy(), X0=x0)
    z_sim = truth["z_left"].to_numpy()
    assert np.max(np.abs(y_lin[:, 0] - z_sim)) > 0.01 * np.max(np.abs(z_sim))
    assert any("Coulomb" in n for n in lm.notes)


def test_names_units_and_operating_point():
    osc = get_preset("plant")
    lm = linear_model(osc)
    assert lm.states == ("z_heave", "theta", "v_heave", "omega_pitch", "p_left_a", "p_left_b", "p_right_a", "p_right_b")
    assert lm.inputs == ("q_left_a", "q_left_b", "q_right_a", "q_right_b")
    assert lm.outputs == ("z_left", "z_right", "p_left_a", "p_left_b", "p_right_a", "p_right_b")
    assert lm.state_units == ("m", "rad", "m/s", "rad/s", "Pa", "Pa", "Pa", "Pa")
    assert lm.input_units == ("m^3/s",) * 4
    # chamber B holds the static cylinder force over the piston area, chamber A the servo's pressure
    fl, fr = osc.static_forces_N
    a = osc.cylinder_left.piston_area_m2
    np.testing.assert_allclose(lm.x_op[4:], [7e6, 7e6 + fl / a, 7e6, 7e6 + fr / a], rtol=1e-12)
    # at the operating point the flows make up the leakage
    ci, ce = osc.cylinder_left.leakage_internal_m5_per_Ns, osc.cylinder_left.leakage_external_m5_per_Ns
    np.testing.assert_allclose(lm.u_op[:2], [ci * (7e6 - lm.x_op[5]) + ce * 7e6,
                                             ci * (lm.x_op[5] - 7e6) + ce * lm.x_op[5]], rtol=1e-12)
    # the piston displacement outputs: z_left = z - l_h1 theta, z_right = z + l_h2 theta
    np.testing.assert_allclose(lm.C[:2, :2], [[1.0, -1.25], [1.0, 1.15]])
    mech = linear_model(osc, kind="mechanical")
    assert mech.inputs == ("force_left", "force_right") and mech.input_units == ("N", "N")
    np.testing.assert_allclose(mech.u_op, osc.static_forces_N)
    sys = lm.to_control()
    assert list(sys.input_labels) == list(lm.inputs) and list(sys.state_labels) == list(lm.states)
    with pytest.raises(ParameterError, match="kind"):
        linear_model(osc, kind="hydraulic")


def test_frequency_response_is_the_python_control_one():
    lm = linear_model(get_preset("plant"))
    f = np.array([1.0, 5.0, 44.9, 100.0])
    g = lm.frequency_response(f)
    ref = lm.to_control().frequency_response(TWO_PI * f)
    np.testing.assert_allclose(g, ref.complex, rtol=1e-9)


@pytest.mark.parametrize("fmt,suffix", [("statespace-npz", ".npz"), ("mat", ".mat")])
@pytest.mark.parametrize("name", ["paper-1dof", "plant"])
@pytest.mark.parametrize("kind", ["integrated", "mechanical"])
def test_file_round_trip(tmp_path, fmt, suffix, name, kind):
    """Also the 1-DoF mechanical model: one input, one output (1 x 1 D, one-name cell arrays)."""
    lm = linear_model(get_preset(name), kind=kind)
    path = tmp_path / f"m{suffix}"
    assert write_linear_model(lm, path, fmt) == [path]
    back = read_linear_model(path)
    for k in ("A", "B", "C", "D", "x_op", "u_op", "y_op"):
        np.testing.assert_array_equal(getattr(back, k), getattr(lm, k))
    for k in ("name", "dof", "kind", "states", "inputs", "outputs", "state_units", "input_units", "output_units",
              "notes"):
        assert getattr(back, k) == getattr(lm, k), k


def test_mat_file_reads_as_matlab_variables(tmp_path):
    """What MATLAB's load sees: double matrices A..D and cell arrays of names."""
    lm = linear_model(get_preset("plant"))
    write_linear_model(lm, tmp_path / "m.mat", "mat")
    m = scipy.io.loadmat(tmp_path / "m.mat")
    assert m["A"].shape == (8, 8) and m["B"].shape == (8, 4) and m["C"].shape == (6, 8) and m["D"].shape == (6, 4)
    assert m["states"].dtype == object and [str(s[0]) for s in m["states"].ravel()] == list(lm.states)


def test_npz_needs_no_pickle(tmp_path):
    lm = linear_model(get_preset("plant"))
    write_linear_model(lm, tmp_path / "m.npz", "statespace-npz")
    with np.load(tmp_path / "m.npz", allow_pickle=False) as z:
        np.testing.assert_array_equal(z["A"], lm.A)
        assert list(z["outputs"]) == list(lm.outputs)


def test_csv_layout(tmp_path):
    import pandas as pd

    lm = linear_model(get_preset("plant"))
    files = write_linear_model(lm, tmp_path / "ss", "csv")
    assert sorted(p.name for p in files) == ["A.csv", "B.csv", "C.csv", "D.csv", "operating_point.csv"]
    b = pd.read_csv(tmp_path / "ss" / "B.csv", index_col=0)
    assert list(b.index) == list(lm.states) and list(b.columns) == list(lm.inputs)
    np.testing.assert_array_equal(b.to_numpy(), lm.B)
    op = pd.read_csv(tmp_path / "ss" / "operating_point.csv")
    assert list(op["role"]) == ["state"] * 8 + ["input"] * 4 + ["output"] * 6
    np.testing.assert_array_equal(op["operating_point"].to_numpy(), np.concatenate([lm.x_op, lm.u_op, lm.y_op]))
