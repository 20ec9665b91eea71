"""Two runs writing the same --json/--html pair at once: the pair always comes from one run.

Run A is paused between its JSON and its HTML (the widest window); run B, started then, must
wait for A's lock instead of writing its pair in between.  Without the lock B's JSON and A's HTML
would end up side by side.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).parent


def _waiting_for_a_lock(pid: int) -> bool:
    try:
        text = Path("/proc/locks").read_text()
    except OSError:
        return False
    return any("->" in ln and f" {pid} " in ln for ln in text.splitlines())


def _wait_for(cond, timeout: float) -> bool:
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        if cond():
            return True
        time.sleep(0.1)
    return False


def test_two_runs_on_the_same_pair_do_not_interleave(plant_log, tmp_path):
    a, b = plant_log, plant_log.with_name("other.csv")
    shutil.copy2(a, b)
    shutil.copy2(a.with_name("sweep.rig.toml"), b.with_name("other.rig.toml"))
    js, html = tmp_path / "r.json", tmp_path / "r.html"
    mid, go = tmp_path / "mid", tmp_path / "go"
    pair = ["--json", str(js), "--html", str(html)]
    run_a = subprocess.Popen([sys.executable, str(HERE / "_slow_pair_writer.py"), str(mid), str(go),
                              "analyze", str(a), *pair], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert _wait_for(lambda: mid.exists() or run_a.poll() is not None, 600), "run A did not reach its JSON"
        assert mid.exists(), run_a.communicate()[1]
        run_b = subprocess.Popen([sys.executable, "-m", "rigid.cli", "analyze", str(b), *pair],
                                 stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        # B either finishes (no lock: its pair lands between A's JSON and A's HTML) or waits for A's lock
        _wait_for(lambda: run_b.poll() is not None or _waiting_for_a_lock(run_b.pid), 600)
    finally:
        go.touch()
    out_a, out_b = run_a.communicate(timeout=600), run_b.communicate(timeout=600)
    assert run_a.returncode == 0, out_a[1]
    assert run_b.returncode == 0, out_b[1]
    json_from = Path(json.loads(js.read_text())["source"]["path"]).name
    page = html.read_text()
    html_from = "other.csv" if "other.csv" in page else "sweep.csv"
    assert json_from == html_from, f"JSON from {json_from}, HTML from {html_from}"
    assert json_from == "other.csv"  # B waited and wrote last
