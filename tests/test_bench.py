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

from rigid.bench import FIXED_MIB, GOAL_ESTIMATE, GOAL_LOADER, GOAL_MCAP_MBS, GOAL_MEMORY, GOAL_SIMULATE, Row, verdicts

STAGES = ("simulate", "load csv", "load parquet", "load parquet + sha256", "load mcap", "estimate", "estimate, first call", "identify",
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


def test_the_parquet_digest_row_times_the_load_until_the_hash_is_known(output):
    """The Parquet log is returned before its SHA-256 is finished; the row beside it times the
    load until the digest is known too: never shorter, the same baseline, and no verdict."""
    rows = _table(output)
    hashed, load = rows["load parquet + sha256"], rows["load parquet"]
    assert float(hashed["rigid"]) >= float(load["rigid"])
    assert hashed["base"] == load["base"]
    assert hashed["mult"] == "-"
    assert not any(line.startswith("verdict") and "sha256" in line for line in output.splitlines())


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
    assert set(speed) == {"simulate", "load csv", "load parquet", "load mcap", "estimate"}
    assert set(memory) == set(STAGES) - {"estimate, first call", "load parquet + sha256"}
    goals = {"simulate": GOAL_SIMULATE, "estimate": GOAL_ESTIMATE, "load csv": GOAL_LOADER,
             "load parquet": GOAL_LOADER}
    for stage, goal in goals.items():
        v, r = speed[stage], rows[stage]
        ratio = float(v["measured"].split("x")[0])
        assert ratio == pytest.approx(float(r["ratio"][:-1]), abs=0.006)  # the table's figure
        assert v["status"] == ("MET" if ratio >= goal else "NOT MET")
    assert "solve_ivp rtol" in speed["simulate"]["measured"] and "rigid error" in speed["simulate"]["measured"]
    mbs = float(speed["load mcap"]["measured"].split(" MB/s")[0])
    assert speed["load mcap"]["status"] == ("MET" if mbs >= GOAL_MCAP_MBS else "NOT MET")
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
    """The rules alone: a ratio under its goal is NOT MET, a large growth over 3x is NOT MET
    however short the log, a small one is SHORT LOG (never MET)."""
    rows = [Row("simulate", 1.0, 4.99, 10.0, goal=GOAL_SIMULATE), Row("load parquet", 1.0, 0.7, 500.0, goal=0.67),
            Row("identify", 1.0, None, 10.0), Row("report", 1.0, None, 0.5)]
    got = {v.goal: v for v in verdicts(rows, data_mib=2.0)}
    assert got["simulate >= 5x faster than its baseline"].status == "NOT MET"
    assert got["load parquet >= 0.67x of its baseline's speed"].status == "MET"
    assert got["load parquet peak memory <= 3x the channel data"].status == "NOT MET"
    assert got["identify peak memory <= 3x the channel data"].status == "SHORT LOG"
    assert got["report peak memory <= 3x the channel data"].status == "MET"
