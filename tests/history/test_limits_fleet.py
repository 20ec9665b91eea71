"""One rig's bad ``[limits]`` entry does not stop ``rigid fleet``: that rig reads
``look at: <rig file>: <entry>: <what to do>`` and the other rigs are assessed as usual (exit 4,
as for any rig that is not healthy); ``rigid trend`` of that rig is one line, exit 1."""

from __future__ import annotations

import re
import subprocess
import sys

import pytest

from rigid.cli import main

RUN = [sys.executable, "-m", "rigid.cli"]

#: rig -> its [limits] table (rig B's is good)
LIMITS = {
    "rig A": 'leakage_internal_left = "a lot"\n',                      # not a limit
    "rig B": 'leakage_internal_left = "3x baseline"\n',
    "rig C": 'leakage_internl_left = "3x baseline"\n',                 # names no parameter
}


def _cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([*RUN, *map(str, args)], capture_output=True, text=True, timeout=900)


@pytest.fixture(scope="module")
def db(tmp_path_factory) -> dict:
    root = tmp_path_factory.mktemp("limits")
    rig_files = {}
    for k, (rig, table) in enumerate(LIMITS.items()):
        folder = root / rig.replace(" ", "_")
        folder.mkdir()
        log = folder / "week00.csv.gz"
        assert main(["simulate", "--preset", "plant", "--duration", "10", "--rate", "500", "--stroke", "4mm",
                     "--noise", "--seed", str(k + 1), "-o", str(log)]) == 0
        side = folder / "week00.rig.toml"
        text = re.sub(r'(?m)^name = ".*"$', f'name = "{rig}"', side.read_text(), count=1)
        side.write_text(text + "\n[limits]\n" + table)
        (folder / "week00.truth.toml").unlink()
        rig_files[rig] = side
    path = root / "fleet.db"
    r = _cli("batch", root, "--db", path, "--workers", "0", "-q")
    # every log recorded; the two rigs whose limits cannot be read are new and need a look (exit 4)
    assert r.returncode == 4 and "3 analysed, 0 failed" in r.stdout, r.stdout + r.stderr
    assert "worse: rig A (new -> look at), rig C (new -> look at)" in r.stdout
    return {"db": path, "rig_files": rig_files, "root": root}


def test_fleet_goes_on_past_a_rig_with_bad_limits(db, tmp_path):
    page = tmp_path / "fleet.html"
    before = {p: p.read_bytes() for p in db["rig_files"].values()}
    r = _cli("fleet", "--db", db["db"], "--html", page)
    assert r.returncode == 4, r.stdout + r.stderr          # rigs A and C need a look
    assert "Traceback" not in r.stderr and r.stderr.strip() == "", r.stderr
    lines = {ln.split(":", 1)[0]: ln for ln in r.stdout.splitlines() if ln.startswith("rig ")}
    a, c = lines["rig A"], lines["rig C"]
    assert a == (f"rig A: look at: {db['rig_files']['rig A']}: [limits] leakage_internal_left = 'a lot': "
                 "not a limit; write e.g. \"3x baseline\", \"+50 %\" or a number in the parameter's SI unit")
    assert c.startswith(f"rig C: look at: {db['rig_files']['rig C']}: [limits] leakage_internl_left: "
                        "not a parameter of this rig; use a report parameter name")
    # assessed as usual: one log is no baseline yet, so "not assessed", never healthy
    assert lines["rig B"].startswith("rig B: not assessed - its baseline is not complete yet (1 of 8 logs)")
    html = page.read_text()
    assert "rig A" in html and "rig B" in html and "rig C" in html and "not a limit" in html
    assert before == {p: p.read_bytes() for p in db["rig_files"].values()}   # the rig files: untouched


def test_trend_of_the_bad_rig_is_one_line_exit_1(db):
    r = _cli("trend", "rig A", "--db", db["db"])
    assert r.returncode == 1, r.stdout + r.stderr
    err = r.stderr.strip().splitlines()
    assert len(err) == 1 and str(db["rig_files"]["rig A"]) in err[0] and "[limits] leakage_internal_left" in err[0]
    assert "Traceback" not in r.stderr
    r = _cli("trend", "rig B", "--db", db["db"])
    assert r.returncode == 4 and r.stdout.startswith("rig B: NOT ASSESSED"), r.stdout + r.stderr
