"""The trend as a plant starts a fleet, through the command line: a short history is "not
assessed yet", never healthy; a growth is flagged within a few logs whatever the baseline
setting; a baseline that drifts is a finding and a relative limit refers to the as-new level;
``rigid fleet`` takes the same baseline options; a rig whose every log failed is not healthy."""

from __future__ import annotations

import dataclasses
import datetime as dt
import json
from pathlib import Path

import pytest

import _fleet
from _fleet import START, WEEK, rigid_cli

pytestmark = pytest.mark.xdist_group("trend_assessment")


def _write(folder: Path, rig: str, week: int, growth: float, seed: int, limits: dict | None = None) -> Path:
    from rigid.io import SweepLog, save_sweep
    from rigid.model import LinearChirp, SensorNoise, get_preset, simulate

    osc = get_preset("plant")
    cyl = dataclasses.replace(osc.cylinder_left,
                              leakage_internal_m5_per_Ns=osc.cylinder_left.leakage_internal_m5_per_Ns * growth**week)
    osc = dataclasses.replace(osc, cylinder_left=cyl)
    exc = LinearChirp(f0_hz=1.0, f1_hz=7.0, duration_s=_fleet.DURATION_S, stroke_m=0.004)
    res = simulate(osc, exc, mode="heave", rate_hz=_fleet.RATE_HZ, noise=SensorNoise(), seed=seed, flows=True)
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"week{week:02d}.parquet"
    save_sweep(SweepLog(data=res.table, rig=_fleet._rig(osc, rig, limits)), path)
    _fleet._stamp_parquet(path, START + week * WEEK)
    return path


@pytest.fixture(scope="module")
def plant(tmp_path_factory) -> dict:
    """2 rigs x 8 weekly logs (rig D's left internal leakage grows 30 %/week: 6x in 7 weeks) and a
    rig E of 10 weekly logs growing 25 %/week with the limit "3x baseline", in one database."""
    root = tmp_path_factory.mktemp("plant")
    for w in range(8):
        _write(root / "h", "rig H", w, 1.0, seed=300 + w)
        _write(root / "d", "rig D", w, 1.30, seed=400 + w)
    for w in range(10):
        _write(root / "e", "rig E", w, 1.25, seed=500 + w, limits={"leakage_internal_left": "3x baseline"})
    db = root / "fleet.db"
    r = rigid_cli("batch", str(root), "--db", str(db), "--workers", "2", "-q")
    assert r.returncode in (0, 4), r.stderr
    return {"root": root, "db": db}


def _trend(plant: dict, rig: str, *extra: str) -> dict:
    out = plant["root"] / f"{rig.replace(' ', '_')}{'_'.join(extra)}.json"
    r = rigid_cli("trend", rig, "--db", str(plant["db"]), "--json", str(out), *extra)
    assert r.returncode in (0, 4), r.stderr
    return {"run": r, "json": json.loads(out.read_text())}


def _leak(t: dict) -> dict:
    return next(s for s in t["json"]["series"] if s["name"] == "leakage_internal_left_m5_per_Ns")


def test_a_degrading_rig_with_8_logs_is_flagged_and_its_baseline_said_to_drift(plant):
    t = _trend(plant, "rig D")
    leak = _leak(t)
    assert t["run"].returncode == 4 and t["json"]["status"] in ("look at", "act")
    assert leak["status"] in ("look at", "act") and "growing" in leak["message"]
    assert "the baseline is not stable" in leak["message"] and "over its 8 logs" in leak["message"]
    assert "healthy" not in t["run"].stdout.splitlines()[0].lower()


def test_the_growth_is_flagged_whatever_the_baseline_setting(plant):
    for extra in (("--baseline-logs", "20"), ("--baseline-logs", "4"), ("--baseline-until", "2026-03-20")):
        t = _trend(plant, "rig D", *extra)
        assert _leak(t)["status"] in ("look at", "act"), (extra, _leak(t)["message"])


def test_a_healthy_rig_is_healthy_on_a_complete_baseline_and_not_assessed_before(plant):
    t = _trend(plant, "rig H")
    assert t["json"]["status"] == "healthy" and t["run"].returncode == 0, t["run"].stdout
    t = _trend(plant, "rig H", "--baseline-logs", "10")
    assert t["json"]["status"] == "not assessed" and t["run"].returncode == 4
    assert "not complete yet (8 of 10 logs)" in t["json"]["reason"]
    assert "NOT ASSESSED" in t["run"].stdout and "HEALTHY" not in t["run"].stdout


def test_fleet_takes_the_baseline_options_and_never_calls_an_unassessed_rig_healthy(plant):
    page = plant["root"] / "fleet.html"
    r = rigid_cli("fleet", "--db", str(plant["db"]), "--html", str(page), "--baseline-logs", "10")
    assert r.returncode == 4, r.stderr
    lines = {ln.split(":")[0]: ln for ln in r.stdout.splitlines() if ln.startswith("rig ")}
    assert lines["rig H"].startswith("rig H: not assessed - its baseline is not complete yet (8 of 10 logs)")
    assert lines["rig D"].split(": ")[1].startswith(("look at", "act"))
    html = page.read_text()
    assert "not assessed: its baseline is not complete yet" in html


def test_a_relative_limit_fires_at_3x_the_as_new_level(plant):
    t = _trend(plant, "rig E")
    leak = _leak(t)
    assert leak["status"] == "act" and "crossed the 3x baseline limit" in leak["message"], leak["message"]
    # the as-new level x 3, not the drifting baseline mean x 3 (which is 7.4x the as-new value)
    as_new = leak["points"][0]["value"]
    assert leak["limit"]["value"] == pytest.approx(3 * as_new, rel=0.15)
    crossed = dt.date.fromisoformat(leak["forecast"]["date"])
    truth = (START + 4.92 * WEEK).date()  # 1.25 ** 4.92 = 3
    assert abs((crossed - truth).days) <= 7


def test_a_rig_whose_every_log_failed_is_not_assessed(tmp_path):
    folder = tmp_path / "bad"
    folder.mkdir()
    for i in range(3):
        (folder / f"broken{i}.parquet").write_bytes(b"PAR1 not a parquet file %d" % i * 10)
        (folder / f"broken{i}.rig.toml").write_text('[rig]\nname = "rig F"\ndof = 2\n', encoding="utf-8")
    db = tmp_path / "f.db"
    rigid_cli("batch", str(folder), "--db", str(db), "--workers", "0", "-q")
    r = rigid_cli("trend", "rig F", "--db", str(db))
    assert r.returncode == 4 and "NOT ASSESSED" in r.stdout and "none of its 3 logs could be analysed" in r.stdout
