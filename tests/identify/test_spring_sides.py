"""Per-side spring-pack stiffness: closed form, covariance propagation, and a pack that lost 8 %
of its stiffness read back as that (simulated heave + pitch sweeps, through the command line)."""

from __future__ import annotations

import json
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest

from rigid.identify.params import spring_side_table


class _Fit:
    def __init__(self, names, values, cov):
        self.names, self.values, self.cov = tuple(names), np.asarray(values, float), np.asarray(cov, float)

    def get(self, c):
        i = self.names.index(c)
        return float(self.values[i]), float(np.sqrt(self.cov[i, i]))


class _Mech:
    dof = 2

    def __init__(self, fit, known=None, undetermined=None):
        self.fit, self.known, self.undetermined = fit, dict(known or {}), dict(undetermined or {})

    def value(self, c):
        if c in self.known:
            return float(self.known[c]), 0.0
        if c in self.undetermined:
            return None, None
        return self.fit.get(c)


def test_closed_form_and_covariance():
    l1, l2, k1, k2 = 1.45, 1.35, 1.4e6, 1.6e6
    kzz, kzt = k1 + k2, -k1 * l1 + k2 * l2
    cov = np.array([[4e6, 1e6], [1e6, 9e6]])
    P = spring_side_table(_Mech(_Fit(["kzz", "kzt"], [kzz, kzt], cov)), (l1, l2))
    left, right = P["stiffness_spring_left_N_per_m"], P["stiffness_spring_right_N_per_m"]
    assert left.value == pytest.approx(k1, rel=1e-12) and right.value == pytest.approx(k2, rel=1e-12)
    # Monte Carlo of the same linear map
    x = np.random.default_rng(0).multivariate_normal([kzz, kzt], cov, 200_000)
    s1 = np.std((l2 * x[:, 0] - x[:, 1]) / (l1 + l2))
    s2 = np.std((l1 * x[:, 0] + x[:, 1]) / (l1 + l2))
    assert left.std == pytest.approx(s1, rel=0.01) and right.std == pytest.approx(s2, rel=0.01)


def test_null_with_reason_without_arms_or_heave():
    fit = _Fit(["kzz", "kzt"], [3e6, 1e4], np.eye(2))
    P = spring_side_table(_Mech(fit), (None, 1.35))
    assert all(p.value is None and "l_s_left_m" in p.reason for p in P.values())
    P = spring_side_table(_Mech(fit, undetermined={"kzz": "not excited: run a heave sweep"}), (1.45, 1.35))
    assert all(p.value is None and "heave sweep" in p.reason for p in P.values())


@pytest.fixture(scope="module")
def soft_report(tmp_path_factory):
    from rigid.model import get_preset
    from rigid.model.paramfile import write_params

    d = tmp_path_factory.mktemp("soft")
    plant = get_preset("plant")
    soft = replace(plant, spring_left=replace(plant.spring_left,
                                              stiffness_N_per_m=0.92 * plant.spring_left.stiffness_N_per_m))
    write_params(soft, d / "soft.toml")
    run = [sys.executable, "-m", "rigid.cli"]
    for mode, seed in (("heave", 3), ("pitch", 4)):
        r = subprocess.run(run + ["simulate", "--params", str(d / "soft.toml"), "--excitation", mode,
                                  "--stroke", "4mm", "--duration", "20", "--rate", "500", "--noise", "--no-flows",
                                  "--seed", str(seed), "-o", str(d / f"{mode}.csv.gz")],
                           capture_output=True, text=True, timeout=900)
        assert r.returncode == 0, r.stderr
    r = subprocess.run(run + ["analyze", str(d / "heave.csv.gz"), str(d / "pitch.csv.gz"), "--json", str(d / "a.json"),
                              "--html", str(d / "a.html")], capture_output=True, text=True, timeout=1800)
    assert r.returncode == 0, r.stderr
    return json.loads((d / "a.json").read_text()), plant


def test_a_spring_pack_8_percent_softer_reads_as_that(soft_report):
    report, plant = soft_report
    left = report["parameters"]["stiffness_spring_left_N_per_m"]
    right = report["parameters"]["stiffness_spring_right_N_per_m"]
    k_left, k_right = plant.spring_left.stiffness_N_per_m, plant.spring_right.stiffness_N_per_m
    assert left["value"] / k_left == pytest.approx(0.92, abs=3 * left["std"] / k_left)
    assert abs(left["value"] - 0.92 * k_left) <= 3 * left["std"]
    assert abs(right["value"] - k_right) <= 3 * right["std"]
    assert left["std"] < 0.01 * k_left          # resolves an 8 % loss by far
