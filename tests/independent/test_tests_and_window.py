"""The diagnose side alone: tests in a log, bands only from sweeps, the window says what it knows."""

from __future__ import annotations

from pathlib import Path

import pytest

from independent.sim import simulate_log
from rigid.diagnose import diagnose, segment_sweep
from rigid.diagnose.diagnosis import named_modes
from rigid.io import load_sweep

DEMO = Path(__file__).resolve().parents[2] / "rigid" / "data" / "demo_heave_6mm.csv.gz"
SWEEP = {"f0_hz": 1.0, "f1_hz": 7.0, "stroke_m": 0.006}
#: the demo's truth (rigid's plant preset): mechanical 2.499 / 5.446 Hz, integrated 44.9 / 83.5 Hz
HEAVE_ONLY = {"mechanical": [{"freq_hz": 2.499, "dof": "heave"}, {"freq_hz": None, "dof": "pitch"}],
              "integrated": [{"freq_hz": 44.89, "dof": "heave"}, {"freq_hz": None, "dof": "pitch"}]}
BOTH = {"mechanical": [{"freq_hz": 2.499, "dof": "heave"}, {"freq_hz": 5.446, "dof": "pitch"}],
        "integrated": [{"freq_hz": 44.89, "dof": "heave"}, {"freq_hz": 83.53, "dof": "pitch"}]}


@pytest.fixture(scope="module")
def demo():
    return load_sweep(DEMO)


def test_demo_heave_sweep_window_stops_before_the_unmeasured_pitch_mode(demo) -> None:
    """The bundled demo used to claim 1.5-7.0 Hz with its 2nd mechanical mode at 5.45 Hz."""
    d = diagnose(demo, modes=HEAVE_ONLY)
    lo, hi = d.operating_window_hz
    assert lo <= 2.499 <= hi <= 2.499 * 1.1 + 1e-9
    assert d.operating_window_caveat == ("upper edge not established: 2nd mechanical (pitch) mode not excited; "
                                         "run a pitch sweep")
    assert d.to_json()["operating_window_caveat"] == d.operating_window_caveat


def test_both_modes_known_window_stops_below_the_2nd_mechanical_mode(demo) -> None:
    d = diagnose(demo, modes=BOTH)
    lo, hi = d.operating_window_hz
    assert lo <= 2.499 and 4.0 < hi <= 0.9 * 5.446 + 1e-9
    assert d.operating_window_caveat == ""
    assert d.to_json()["operating_window_caveat"] is None
    assert "stops below the 2nd mechanical mode" in d.operating_window_reason


def test_mode_names_follow_the_rigs_order() -> None:
    pitch_only = {"mechanical": [{"freq_hz": None, "dof": "heave"}, {"freq_hz": 5.45, "dof": "pitch"}]}
    known, unknown = named_modes(pitch_only)
    assert known == [("2nd mechanical", 5.45)] and unknown == [("1st mechanical", "heave")]
    known, unknown = named_modes(BOTH)
    assert [n for n, _ in known] == ["1st mechanical", "2nd mechanical", "1st integrated", "2nd integrated"]
    assert unknown == []


def test_two_sweeps_in_one_log_are_two_tests_with_their_own_bands() -> None:
    log, _ = simulate_log("plant", [("linear_chirp", 15.0, SWEEP), ("linear_chirp", 15.0, SWEEP)], fs_hz=500.0,
                          flows=False)
    seg = segment_sweep(log)
    assert [t.kind for t in seg.tests] == ["linear_chirp", "linear_chirp"]
    assert seg.tests[0].t_stop_s == pytest.approx(15.0, abs=1.5)
    per = seg.bands.groupby("test").size()
    assert per[0] >= 6 and per[1] >= 6
    d = diagnose(log, modes=BOTH).to_json()
    assert len(d["tests"]) == 2 and all(t["operating_window_hz"] is not None for t in d["tests"])


@pytest.mark.parametrize("kind", ["multisine", "random", "prbs", "pulses", "steps"])
def test_no_sweep_no_bands_and_the_reason(kind: str) -> None:
    log, _ = simulate_log("plant", kind, fs_hz=500.0, duration_s=16.0, flows=False, excitation_params=SWEEP)
    d = diagnose(log)
    assert d.flags == () and d.operating_window_hz is None
    assert "not a sweep" in d.bands_reason
    assert d.segmentation.kind in ("broadband", "pulses")


def test_a_forced_kind_still_treats_the_log_as_one_sweep(demo) -> None:
    seg = segment_sweep(demo, kind="chirp")
    assert len(seg.tests) == 1 and seg.tests[0].is_sweep and len(seg.bands) == len(segment_sweep(demo).bands)
