"""1-DoF force logs the 1-DoF model does not describe (the independent simulator's damper and
two-mass structure), and degenerate excitations through ``identify``: no mass without the
evidence for one, the model's misfit said in words, no message about channels a log lacks, no
exception other than rigid's documented errors."""

from __future__ import annotations

import warnings

import numpy as np
import pandas as pd
import pytest

from independent.sim import simulate_log
from rigid.exceptions import RigidError
from rigid.identify import Identification, identify
from rigid.io import Source, SweepLog, rig_from_dict

CHIRP = {"f0_hz": 0.5, "f1_hz": 8.0, "stroke_m": 0.005}


def _identify(log: SweepLog) -> Identification:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return identify(log)


def test_damper_force_log_reports_no_mass_and_its_damping() -> None:
    """A damper between load cell and rod: nothing determines a mass (null with the reason);
    damping and the yield (Coulomb) force within 3 std and 2 %."""
    log, truth = simulate_log("1dof-damper", "linear_chirp", fs_hz=1000.0, duration_s=30.0, excitation_params=CHIRP)
    idn = _identify(log)
    m = idn.parameters["mass_kg"]
    assert m.value is None and m.reason and "not determined" in m.reason
    assert "pressures" not in m.reason
    for name in ("damping_heave_Ns_per_m", "friction_coulomb_N"):
        p, t = idn.parameters[name], truth["parameters"][name]
        assert p.value is not None and abs(p.value - t) <= max(3 * p.std, 0.02 * t), name
    assert all(md.freq_hz is None for md in idn.modes.mechanical)


def test_damper_moved_below_its_yield_velocity_reports_no_damping_nor_yield_force() -> None:
    """0.5-mm steps move the damper at 8 mm/s at most, below its 10 mm/s yield velocity: its
    yield force never saturates, viscous damping and it act as one slope.  Both null with the
    reason (was damping 6.2e4 +- 1.9e4 against 1500 N s/m, yield force 80 +- 136 against 800 N)."""
    steps = {"stroke_m": 0.0005, "hold_s": 1.25, "move_s": 0.39, "speed_m_s": 0.044, "accel_m_s2": 0.9}
    log, _ = simulate_log("1dof-damper", "steps", fs_hz=1000.0, duration_s=8.0, seed=1, excitation_params=steps)
    idn = _identify(log)
    for name in ("damping_heave_Ns_per_m", "friction_coulomb_N"):
        p = idn.parameters[name]
        assert p.value is None and "not told apart" in (p.reason or "") and "mm/s at most" in p.reason, (name, p)


@pytest.mark.parametrize("excitation, params", [("linear_chirp", {"f0_hz": 2.0, "f1_hz": 40.0}),
                                                ("multisine", {"f0_hz": 2.0, "f1_hz": 40.0, "period_s": 5.0})])
def test_two_mass_structure_is_not_fitted_by_the_one_dof_model(excitation: str, params: dict) -> None:
    """Two modes in the band: no mass, stiffness or mode, the reason says the model does not fit."""
    log, truth = simulate_log("1dof-2mass", excitation, fs_hz=1000.0, duration_s=30.0, excitation_params=params)
    assert truth["n_modes"] == 2
    idn = _identify(log)
    want = "the 1-DoF model does not fit this log (2 modes in the band)"
    for name in ("mass_kg", "stiffness_heave_N_per_m"):
        p = idn.parameters[name]
        assert p.value is None and want in (p.reason or ""), (name, p)
    (mode,) = idn.modes.mechanical
    assert mode.freq_hz is None and want in (mode.reason or "") and "without springs" not in mode.reason


def test_two_mass_structure_driven_below_its_modes_gets_no_extrapolated_mode() -> None:
    """Driven at 0.5-3.5 Hz, far below both modes (11.3 and 22.5 Hz): the 1-DoF fit is a
    quasi-static one and its sqrt(k/m) (12.7 Hz, +-0.05) matches neither mode; the mode is null
    with the reason, not a confident number."""
    log, truth = simulate_log("1dof-2mass", "linear_chirp", fs_hz=1000.0, duration_s=20.0,
                              excitation_params={"f0_hz": 0.5, "f1_hz": 3.5})
    assert min(truth["mode_names"].values()) > 3 * 3.5
    idn = _identify(log)
    (mode,) = idn.modes.mechanical
    assert mode.freq_hz is None and "not determined by this log" in (mode.reason or "")
    assert "excite up to the mode" in mode.reason
    assert any("lies beyond" in n for n in idn.notes)


def test_drive_excited_through_its_mode_keeps_it() -> None:
    """The positioning drive on a spring (mode 12.3 Hz) swept 2-30 Hz: the mode lies in the band
    the force excites and is read from the log, within 3 std and 2 % of the truth."""
    log, truth = simulate_log("1dof", "linear_chirp", fs_hz=1000.0, duration_s=20.0,
                              excitation_params={"f0_hz": 2.0, "f1_hz": 30.0, "stroke_m": 0.002})
    idn = _identify(log)
    (mode,) = idn.modes.mechanical
    t = truth["modes"]["mechanical"]["heave"]
    assert mode.freq_hz is not None and abs(mode.freq_hz - t) <= 3 * (mode.freq_std_hz or 0.0) + 0.02 * t


def test_force_log_sign_problem_names_the_load_cell_not_chamber_pressures() -> None:
    from rigid.report.problems import SIGN_CHECK_FORCE, _param_problems

    params = {"mass_kg": {"value": -20.0, "std": 1.0, "unit": "kg"}}
    (p,) = _param_problems(params, "log", load_cell=True)
    assert "chamber" not in str(p) and "pressures" not in str(p) and SIGN_CHECK_FORCE in str(p)


def _force_log(z: np.ndarray, force: np.ndarray, rate: float) -> SweepLog:
    t = np.arange(z.size) / rate
    return SweepLog(data=pd.DataFrame({"t": t, "z": z, "force": force}),
                    rig=rig_from_dict({"rig": {"name": "fuzz", "dof": 1}}), source=Source(path="fuzz.csv"))


def _signals(kind: str, n: int, rate: float, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    t = np.arange(n) / rate
    if kind == "constant":
        z = np.full(n, 1e-3)
    elif kind == "sine":
        z = 2e-3 * np.sin(2 * np.pi * 3.0 * t)
    elif kind == "step":
        z = np.where(t > t[-1] / 2, 2e-3, 0.0)
    elif kind == "noise":
        z = 1e-6 * rng.standard_normal(n)
    else:  # clipped chirp
        z = np.clip(5e-3 * np.sin(2 * np.pi * (1.0 + 2.0 * t / t[-1]) * t), -2e-3, 2e-3)
    v = np.gradient(z, 1 / rate)
    a = np.gradient(v, 1 / rate)
    force = 25.0 * a + 50.0 * v + 1.5e5 * z + 0.2 * rng.standard_normal(n)
    return z + 1e-6 * rng.standard_normal(n), force


@pytest.mark.parametrize("kind", ["constant", "sine", "step", "noise", "clipped"])
@pytest.mark.parametrize("seconds, rate", [(1.5, 200.0), (8.0, 1000.0)])
def test_degenerate_force_logs_raise_only_rigid_errors(kind: str, seconds: float, rate: float) -> None:
    rng = np.random.default_rng(abs(hash((kind, seconds))) % 2**32)
    z, f = _signals(kind, int(seconds * rate), rate, rng)
    try:
        idn = _identify(_force_log(z, f, rate))
    except RigidError:
        return
    for md in idn.modes.mechanical:
        assert md.freq_hz is None or np.isfinite(md.freq_hz)
    m = idn.parameters["mass_kg"]
    if m.value is not None and kind == "clipped":
        assert abs(m.value - 25.0) <= 3 * m.std + 0.05 * 25.0
