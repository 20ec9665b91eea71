"""``python -m rigid.bench`` runs from the installed package and prints one verdict per goal.

No timing is asserted: the run is on a tiny log (10 s at 500 Hz), and the test checks that the
output parses, that every goal has its verdict, and that each verdict agrees with the figures of
the table above it (a speed-up's status follows from the ratio and the goal, a memory verdict's
multiple is the stage's growth over the channel data).
"""

from __future__ import annotations

import os
import re
import subprocess
import sys

import pytest

from rigid.bench import FIXED_MIB, GOAL_ESTIMATE, GOAL_MEMORY, GOAL_SIMULATE, Row, verdicts

STAGES = ("simulate", "load csv", "load parquet", "load mcap", "estimate", "estimate, first call", "identify",
          "output-error", "diagnose", "report (JSON + HTML)")
ROW = re.compile(r"^(?P<stage>.+?)\s+(?P<rigid>\d+\.\d+)\s+(?P<base>\d+\.\d+|-)\s+(?P<ratio>\d+\.\d+x|-)\s+"
                 r"(?P<peak>\d+)\s+(?P<mult>\d+\.\d+|-)(?:\s+(?P<note>.*))?$")
VERDICT = re.compile(r"^verdict (?P<status>MET|NOT MET|SHORT LOG)\s+(?P<goal>.+?): (?P<measured>.+)$")


@pytest.fixture(scope="module")
def output() -> str:
    env = {**os.environ, "NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}
    r = subprocess.run([sys.executable, "-m", "rigid.bench", "--duration", "10", "--rate", "500", "--repeat", "1"],
                       capture_output=True, text=True, env=env, timeout=600)
    assert r.returncode == 0, r.stdout + r.stderr
    return r.stdout


def _table(out: str) -> dict[str, re.Match]:
    rows = {}
    for line in out.splitlines():
        m = ROW.match(line)
        if m and m["stage"].strip() in STAGES:
            rows[m["stage"].strip()] = m
    return rows


def test_every_stage_has_a_row(output):
    assert output.startswith("machine: ")
    assert "10 s at 500 Hz" in output
    assert set(_table(output)) == set(STAGES)


def test_the_load_rows_are_figures_without_a_speed_verdict(output):
    """The loads are timed beside their plain readers (MCAP: none) for information: a ratio and
    MB/s in the table, a peak-memory verdict, no speed verdict."""
    rows = _table(output)
    for fmt in ("csv", "parquet"):
        r = rows[f"load {fmt}"]
        assert r["base"] != "-" and r["ratio"] != "-" and "MB/s of channel data" in r["note"]
    assert rows["load mcap"]["base"] == "-" and "MB/s of channel data" in rows["load mcap"]["note"]
    speed = [line for line in output.splitlines() if line.startswith("verdict") and "peak memory" not in line]
    assert not any("load" in line for line in speed)


def test_every_goal_has_one_verdict_agreeing_with_the_table(output):
    rows = _table(output)
    data_mib = float(re.search(r"^channel data (\d+\.\d+) MiB", output, re.M)[1])
    lines = [line for line in output.splitlines() if line.startswith("verdict ")]
    assert lines[-1].startswith("verdict summary: ")
    found = [VERDICT.match(line) for line in lines[:-1]]
    assert all(found), lines
    speed = {v["goal"].split(" >= ")[0]: v for v in found if "peak memory" not in v["goal"]}
    memory = {v["goal"].split(" peak memory")[0]: v for v in found if "peak memory" in v["goal"]}
    assert len(speed) + len(memory) == len(found)  # one verdict per goal
    assert set(speed) == {"simulate", "estimate"}
    assert set(memory) == set(STAGES) - {"estimate, first call"}
    goals = {"simulate": GOAL_SIMULATE, "estimate": GOAL_ESTIMATE}
    for stage, goal in goals.items():
        v, r = speed[stage], rows[stage]
        ratio = float(v["measured"].split("x")[0])
        assert ratio == pytest.approx(float(r["ratio"][:-1]), abs=0.006)  # the table's figure
        assert v["status"] == ("MET" if ratio >= goal else "NOT MET")
    assert "solve_ivp rtol" in speed["simulate"]["measured"] and "rigid error" in speed["simulate"]["measured"]
    for stage, v in memory.items():
        m = re.match(r"\+(\d+) MiB = (\d+\.\d+)x of", v["measured"])
        peak, mult = float(m[1]), float(m[2])
        assert peak == float(rows[stage]["peak"])
        if v["status"] == "MET":
            assert mult <= GOAL_MEMORY + 0.005
        else:
            assert mult > GOAL_MEMORY - 0.005
            assert (v["status"] == "SHORT LOG") == (peak < FIXED_MIB)
            assert v["status"] != "SHORT LOG" or "fixed overhead" in v["measured"]
    summary = re.match(r"verdict summary: (\d+) of (\d+) goals met", lines[-1])
    assert summary and int(summary[2]) == len(found)
    assert int(summary[1]) == sum(v["status"] == "MET" for v in found)
    assert data_mib > 0


def test_verdicts_never_pass_a_missed_goal():
    """The rules alone: a ratio under its goal is NOT MET, one at it MET, a row without a goal
    has no speed verdict, a large growth over 3x is NOT MET however short the log, a small one
    is SHORT LOG (never MET)."""
    rows = [Row("simulate", 1.0, 4.99, 10.0, goal=GOAL_SIMULATE), Row("estimate", 1.0, 100.0, 1.0, goal=GOAL_ESTIMATE),
            Row("load parquet", 1.0, 0.7, 500.0), Row("identify", 1.0, None, 10.0), Row("report", 1.0, None, 0.5)]
    got = {v.goal: v for v in verdicts(rows, data_mib=2.0)}
    assert got["simulate >= 5x faster than its baseline"].status == "NOT MET"
    assert got["estimate >= 100x faster than its baseline"].status == "MET"
    assert not any(g.startswith("load parquet >=") for g in got)
    assert got["load parquet peak memory <= 3x the channel data"].status == "NOT MET"
    assert got["identify peak memory <= 3x the channel data"].status == "SHORT LOG"
    assert got["report peak memory <= 3x the channel data"].status == "MET"
