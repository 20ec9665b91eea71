"""The quick version of the detection-quality benchmark (``benchmarks/validate_detection.py``,
table in docs/detection.md): its goals asserted on a subset.

- no false finding (sensor fault, data problem, band flag) on the clean logs of both simulators;
- the injected faults found and named at the realistic size where docs/detection.md says the
  goal is met, and at ten times it for the rest;
- a 30 %/week growth flagged within 4 logs of the first, whatever the baseline setting.
"""

from __future__ import annotations

import sys
import zlib
from pathlib import Path
from typing import Any

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))

import validate_detection as V

#: faults whose realistic size is found >= 95 % (docs/detection.md); the others at 10x
MET = ("pressure spike", "displacement spike", "dropouts (reads 0)", "pressure zero step", "stuck displacement",
       "displacement drift",
       "displacement sign", "pressure sign", "swapped chambers", "swapped displacements", "dead command",
       "dead pressure", "displacement in mm", "pressure in bar", "time in ms")
#: the share found at ten times the realistic size: the goal
AT_TEN_TIMES = {"pressure spike": V.GOAL_DETECTION, "displacement spike": V.GOAL_DETECTION,
                "pressure zero step": V.GOAL_DETECTION, "stuck displacement": V.GOAL_DETECTION,
                "clipped pressure": V.GOAL_DETECTION, "displacement gain": V.GOAL_DETECTION}
#: the share found at the realistic size where the goal is not met (docs/detection.md): a
#: pressure clipped over the top 2 % of its range changes only 1 to 3 samples on some logs (the
#: few highest peaks), too few to tell from a peak that repeats its value (5 of the 7 quick plant
#: logs, was 3); a displacement read 5 % short is told only by the flows (the 5 of the 7 that have
#: them, was none): without them it is a real 5 % stroke gap
BELOW_GOAL = {"clipped pressure": 0.6, "displacement gain": 0.6}


@pytest.fixture(scope="module")
def clean() -> list[tuple[V.Case, V.Table, dict[str, Any]]]:
    out = []
    for case in V.corpus(quick=True):
        built = case.build()
        out.append((case, built, V.run_clean(case, built)))
    return out


@pytest.fixture(scope="module")
def bases(clean: list) -> list[tuple[str, V.Table]]:
    return [(f"{c.simulator} {c.name}", built) for c, built, _r in clean if c.plant]


def test_the_clean_corpus_covers_both_simulators(clean: list) -> None:
    assert {c.simulator for c, _b, _r in clean} == {"independent", "rigid"}
    assert {"multisine 6 mm flows 1 kHz", "production flows 1 kHz"} <= {c.name for c, _b, _r in clean}


def test_no_false_finding_on_clean_logs(clean: list) -> None:
    """Multisines (6 mm: the flows' kinks at a servo valve's reversals), production, random,
    chirps and stepped sines of both simulators: no sensor fault, data problem or band flag."""
    false = {f"{c.simulator} {c.name}": r["found"] for c, _b, r in clean if any(r["found"].values())}
    assert not false, false


@pytest.mark.parametrize("name", MET)
def test_fault_found_at_its_realistic_size(name: str, bases: list) -> None:
    """Three injections per clean log, at fixed places (the seed had been ``hash(name)``, which
    Python draws anew in every process: one miss in seven, 4 % of places for a 10-bar spike,
    failed the run at random)."""
    f = V._fault(name)
    runs = [V.run_fault(f, f.sizes[0], bases, seed=zlib.crc32(f"{name} {k}".encode()) % 1000) for k in range(3)]
    r = {key: sum(x[key] for x in runs) for key in ("n", "detected", "misnamed")}
    missed = [m for x in runs for m in x["missed"]]
    assert r["n"] >= 12, r
    assert r["detected"] >= V.GOAL_DETECTION * r["n"], (r, missed)
    assert r["misnamed"] == 0, (r, missed)


@pytest.mark.parametrize("name", list(AT_TEN_TIMES))
def test_fault_found_at_ten_times_its_realistic_size(name: str, bases: list) -> None:
    f = V._fault(name)
    r = V.run_fault(f, f.sizes[-1], bases, seed=17)
    assert r["detected"] >= AT_TEN_TIMES[name] * r["n"], r
    assert r["misnamed"] == 0, r


@pytest.mark.parametrize("name", list(BELOW_GOAL))
def test_fault_below_the_goal_found_as_often_as_docs_say(name: str, bases: list) -> None:
    f = V._fault(name)
    r = V.run_fault(f, f.sizes[0], bases, seed=23)
    assert r["detected"] >= BELOW_GOAL[name] * r["n"], r
    assert r["misnamed"] == 0, r


def test_a_small_displacement_gain_error_swaps_no_pressures(bases: list) -> None:
    """A 5 % gain error on z_left (below the gain test's tolerance) used to turn the
    compressibility flows' sign and "repair" good data by swapping p_left_a and p_left_b."""
    for name, (table, rig) in bases:
        hits, refusal = V._scan(V._gain(table, 0.05, None), rig)  # type: ignore[arg-type]
        assert not [h for h in hits if h[0] == "swapped"], (name, hits)
        assert not refusal, (name, refusal)


def test_a_spike_is_not_called_an_offset_step(bases: list) -> None:
    """A one-sample displacement spike on a moving signal used to pass the step test (the
    medians before and after differ by the ramp's rise)."""
    import numpy as np

    f = V._fault("displacement spike")
    rng = np.random.default_rng(5)
    for name, (table, rig) in bases:
        hits, _ = V._scan(f.inject(table, f.sizes[0], rng), rig)
        assert ("offset_step", "z_left") not in hits, (name, hits)


def test_a_pressure_spike_on_a_fast_fall_is_not_an_offset_step(bases: list) -> None:
    """A 10-bar spike on the sample before a stepped sine's fast pressure fall (rigid's 500-Hz
    stepped log, row 6747: 66 -> 59 bar over five samples) made the spike's return the larger
    edge; the step test took it for an offset step and the log was cut there."""
    table, rig = dict(bases)["rigid stepped no-q 500 Hz"]
    bad = table.copy()
    bad.loc[6747, "p_left_a"] += 10e5
    hits, refusal = V._scan(bad, rig)
    assert ("offset_step", "p_left_a") not in hits, hits
    assert not refusal, refusal


@pytest.fixture(scope="module")
def trend() -> dict[str, Any]:
    return V.run_trend(quick=True)


def test_growth_flagged_within_four_logs_whatever_the_baseline(trend: dict[str, Any]) -> None:
    rows = [d for d in trend["detect"] if d["scenario"].startswith("growth 30 %/week")]
    assert {d["baseline"] for d in rows} >= {"default (8 logs)", "--baseline-logs 4", "--baseline-until week 6"}
    for d in rows:
        assert all(k is not None and k <= V.GOAL_GROWTH_LOGS for k in d["logs"]), d


def test_steps_flagged_at_the_log_that_steps(trend: dict[str, Any]) -> None:
    for d in trend["detect"]:
        if d["scenario"].startswith("step"):
            assert all(k == d["start"] for k in d["logs"]), d


def test_healthy_rigs_raise_no_trend_alarm(trend: dict[str, Any]) -> None:
    for h in trend["healthy"]:
        assert h["alarms"] == 0, h
