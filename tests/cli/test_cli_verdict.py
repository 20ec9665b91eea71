"""`rigid analyze` gives a verdict an engineer can act on (driven through the command line).

Data problems are the verdict (exit 1, no result shown), internal errors exit 3, health compares
modes by degree of freedom and only against the same rig, and the terminal summary is complete.
"""

import csv
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from rigid.cli import main
from rigid.io import load_sweep

RIG = """[rig]
name = "plant"
dof = 2
[cylinder.left]
piston_area_m2 = 0.015943582716968198
chamber_volume_m3 = 0.0012
[cylinder.right]
piston_area_m2 = 0.015943582716968198
chamber_volume_m3 = 0.00115
[geometry]
l_h_left_m = 1.25
l_h_right_m = 1.15
l_s_left_m = 1.45
l_s_right_m = 1.35
"""


def _run(*argv, env=None, cwd=None):
    e = dict(os.environ, **(env or {}))
    return subprocess.run([sys.executable, "-m", "rigid.cli", *map(str, argv)], capture_output=True, text=True,
                          timeout=900, env=e, cwd=cwd)


@pytest.fixture(scope="module")
def logs() -> Iterator[dict[str, Path]]:
    """Short simulated sweeps (plant preset: m = 12000 kg, heave 2.50 Hz, pitch 5.44 Hz) and reports.

    In a short folder of their own: the summary prints the paths it wrote, which cannot be wrapped,
    and the wrapping tests count characters (pytest-xdist's temporary paths are long)."""
    d = Path(tempfile.mkdtemp(prefix="rv"))
    try:
        yield _simulated(d)
    finally:
        shutil.rmtree(d, ignore_errors=True)


def _simulated(d: Path) -> dict[str, Path]:
    out = {"dir": d}
    for name, extra in (("heave", []), ("pitch", ["--excitation", "pitch", "--stroke", "4mm", "--seed", "6"])):
        p = d / f"{name}.csv.gz"
        assert main(["simulate", "--preset", "plant", "--stroke", "6mm", "--duration", "12", "--rate", "500",
                     "--noise", "--seed", "5", *extra, "-o", str(p)]) == 0
        out[name] = p
    return out


@pytest.fixture(scope="module")
def heave_report(logs) -> dict:
    """One full analysis of the heave sweep with every table output (COLUMNS=72 for the wrapping)."""
    d = logs["dir"]
    r = _run("analyze", logs["heave"], "--json", d / "heave.json", "--csv", d / "tables", "--xlsx",
             d / "tables.xlsx", "--figures", d / "figs", env={"COLUMNS": "72"})
    assert r.returncode == 0, r.stderr
    return {"run": r, "json": d / "heave.json", "report": json.loads((d / "heave.json").read_text())}


def _mm_bar_frame(log) -> pd.DataFrame:
    df = log.data.copy()
    for c in df.columns:
        df[c] = df[c] * {"z": 1e3, "p": 1e-5, "q": 6e4}.get(c[0], 1.0)
    return df


# -- 1. data problems are the verdict ------------------------------------------------------------
def test_parquet_in_mm_and_bar_without_units_is_a_data_problem(logs, tmp_path):
    df = _mm_bar_frame(load_sweep(logs["heave"]))
    p = tmp_path / "mmbar.parquet"
    df.to_parquet(p)  # pandas, no unit metadata
    (tmp_path / "mmbar.rig.toml").write_text(RIG)
    r = _run("analyze", p, "--json", tmp_path / "r.json", "--html", tmp_path / "r.html")
    assert r.returncode == 1, r.stdout + r.stderr
    first = " ".join(r.stdout.split()).split("rigid report:")[0]  # the headline, unwrapped
    assert first.startswith("Data problem:") and "z_left" in first and "mm" in first
    assert "bar" in r.stdout and "[units]" in r.stdout
    assert "mass" not in r.stdout and "modes [Hz]" not in r.stdout  # nothing that looks like a result
    rep = json.loads((tmp_path / "r.json").read_text())
    assert rep["status"] == "data_problem"
    kinds = {(x["kind"], x["channel"]) for x in rep["data_problems"]}
    assert ("units", "z_left") in kinds and ("units", "p_left_a") in kinds
    assert all(p["value"] is None for p in rep["parameters"].values())
    html = (tmp_path / "r.html").read_text()
    assert 'id="data-problems"' in html and 'id="parameters"' not in html and 'id="modes"' not in html


def test_units_table_and_a_datetime_index_give_the_right_answer(logs, tmp_path):
    log = load_sweep(logs["heave"])
    df = _mm_bar_frame(log)
    df.index = pd.Timestamp("2026-03-01T08:00:00+01:00") + pd.to_timedelta(df.pop("t"), unit="s")
    p = tmp_path / "dated.parquet"
    df.to_parquet(p)  # the time is the DatetimeIndex; values in mm, bar, l/min, no metadata
    units = "\n".join(f'{c} = "{ {"z": "mm", "p": "bar", "q": "l/min"}[c[0]] }"' for c in df.columns)
    (tmp_path / "dated.rig.toml").write_text(RIG + "[units]\n" + units + "\n")
    got = load_sweep(p)
    assert got.source.start_time == "2026-03-01T08:00:00+01:00" and got.source.start_time_from == "column"
    np.testing.assert_allclose(got.t, log.t, atol=1e-9)
    r = _run("analyze", p, "--json", tmp_path / "r.json")
    assert r.returncode == 0, r.stdout + r.stderr
    rep = json.loads((tmp_path / "r.json").read_text())
    assert rep["status"] == "ok" and rep["data_problems"] == []
    np.testing.assert_allclose(rep["parameters"]["mass_kg"]["value"], 12000.0, rtol=0.02)
    np.testing.assert_allclose(rep["parameters"]["bulk_modulus_Pa"]["value"], 1.1e9, rtol=0.05)


def test_units_table_entry_that_is_not_a_unit_is_one_line_exit_1(logs, tmp_path):
    p = tmp_path / "u.csv.gz"
    p.write_bytes(logs["heave"].read_bytes())
    (tmp_path / "u.rig.toml").write_text(RIG + '[units]\nz_left = "furlong"\n')
    r = _run("analyze", p, "--json", tmp_path / "r.json")
    assert r.returncode == 1 and "[units] z_left" in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "r.json").exists()


def test_chambers_swapped_is_a_data_problem_negative_mass_and_leakage(logs, tmp_path):
    swap = RIG + '[channels]\np_left_a = "p_left_b"\np_left_b = "p_left_a"\np_right_a = "p_right_b"\np_right_b = "p_right_a"\n'
    (tmp_path / "swap.rig.toml").write_text(swap)
    r = _run("analyze", logs["heave"], "--rig", tmp_path / "swap.rig.toml", "--json", tmp_path / "r.json")
    assert r.returncode == 1
    flat = " ".join(r.stdout.split())  # unwrapped
    assert flat.startswith("Data problem:") and "not positive definite" in flat.split("rigid report:")[0]
    # a second sign error is named beside the mass: the spring stiffness (the internal leakage, whose
    # continuity-fit error now allows for sensor zero offsets, is no longer beyond its error here)
    assert "negative beyond its standard error" in flat
    assert "spring stiffness (heave)" in flat or "internal leakage left" in flat
    rep = json.loads((tmp_path / "r.json").read_text())
    assert rep["status"] == "data_problem" and rep["operating_window_hz"] is None
    assert all(m["freq_hz"] is None for fam in rep["modes"].values() for m in fam)


def test_sample_rate_far_too_low_is_a_data_problem(tmp_path):
    # 12 Hz cannot resolve a 1-7 Hz sweep (fewer than 2.5 samples per cycle of its top): refused
    p = tmp_path / "slow.csv.gz"
    assert main(["simulate", "--preset", "plant", "--duration", "12", "--rate", "12", "-o", str(p)]) == 0
    r = _run("analyze", p, "--json", tmp_path / "r.json")
    assert r.returncode == 1 and r.stdout.startswith("Data problem:") and "sample rate" in " ".join(r.stdout.split())
    assert json.loads((tmp_path / "r.json").read_text())["data_problems"][0]["kind"] == "sampling"
    # 20 Hz resolves the sweep: analysed, and what it cannot determine is said, never "Healthy"
    p = tmp_path / "low.csv.gz"
    assert main(["simulate", "--preset", "plant", "--duration", "12", "--rate", "20", "-o", str(p)]) == 0
    r = _run("analyze", p, "--json", tmp_path / "r2.json")
    rep = json.loads((tmp_path / "r2.json").read_text())
    assert r.returncode == 0 and rep["status"] == "ok" and not r.stdout.startswith("Healthy")
    assert "not conclusive" in " ".join(r.stdout.split())


def test_paper_1dof_with_noise_is_analysed_without_internal_error(tmp_path):
    p = tmp_path / "p1.csv.gz"
    assert main(["simulate", "--preset", "paper-1dof", "--noise", "--duration", "10", "-o", str(p)]) == 0
    r = _run("analyze", p, "--json", tmp_path / "p1.json")
    assert "internal error" not in r.stderr
    # 10 kg on a 3 m^2 piston: the inertial force is far below what the pressures resolve, so the mass
    # is not determined (null + reason), which is not a data problem (no sign error beyond its error)
    assert r.returncode == 0, r.stdout + r.stderr
    rep = json.loads((tmp_path / "p1.json").read_text())
    assert rep["source"]["rig"]["dof"] == 1 and not rep.get("data_problems")
    assert rep["parameters"]["mass_kg"]["value"] is None
    assert "cannot be told from zero" in rep["parameters"]["mass_kg"]["reason"]
    # no mechanical mode came out of this heave sweep: the window says so, without asking for
    # the heave sweep it just analysed, and a "Healthy" headline carries the same caveat
    caveat = rep["operating_window_caveat"]
    assert caveat == "lower edge not established: 1st mechanical (heave) mode not determined by this heave sweep"
    out = " ".join(r.stdout.split())
    if rep["operating_window_hz"] is not None:
        assert f"Recommended operating window: {rep['operating_window_hz'][0]:.1f}" in out
        assert f"Hz ({caveat})" in out
    head = out.split("verdict: ", 1)[1].split(" mechanical modes")[0]
    assert not head.startswith("Healthy") or caveat in head, head


def test_heave_only_window_carries_its_caveat_in_the_summary(heave_report):
    rep, out = heave_report["report"], " ".join(heave_report["run"].stdout.split())
    caveat = rep["operating_window_caveat"]
    assert caveat == "upper edge not established: 2nd mechanical (pitch) mode not excited; run a pitch sweep"
    w = rep["operating_window_hz"]
    if w is None:  # this short log's bands are all flagged
        assert f"No recommended operating window ({caveat})" in out
    else:
        assert w[1] < 5.44 * 0.9  # the plant's pitch mode, not measured here
        assert f"Recommended operating window: {w[0]:.1f}–{w[1]:.1f} Hz ({caveat})" in out


def test_an_internal_error_exits_3(monkeypatch, logs, capsys, tmp_path):
    import rigid.pipeline

    def boom(*a, **k):
        raise ZeroDivisionError("a bug")

    monkeypatch.setattr(rigid.pipeline, "analyze", boom)
    assert main(["analyze", str(logs["heave"]), "--json", str(tmp_path / "r.json")]) == 3
    err = capsys.readouterr().err
    assert "internal error" in err and "Traceback" not in err


# -- 2. health by mode, for the same rig --------------------------------------------------------
def test_pitch_only_log_against_a_joint_baseline_matches_modes_by_dof(logs, tmp_path):
    joint = tmp_path / "joint.json"
    r = _run("analyze", logs["heave"], logs["pitch"], "--json", joint)
    assert r.returncode == 0, r.stderr
    r = _run("analyze", logs["pitch"], "--json", tmp_path / "pitch.json", "--baseline", joint,
             "--figures", tmp_path / "svg", "--figure-format", "svg")
    assert r.returncode == 0, r.stderr
    svgs = list((tmp_path / "svg").iterdir())
    assert svgs and all(b"<svg" in f.read_bytes()[:2000] for f in svgs)
    h = json.loads((tmp_path / "pitch.json").read_text())["health"]
    c = h["changes"]["mechanical_pitch_hz"]
    np.testing.assert_allclose(c["ratio"], 1.0, atol=0.01)  # the same pitch mode, not pitch vs heave
    assert not c["significant"]
    assert not any("mode moved" in f for f in h["flags"]), h["flags"]
    assert "mechanical_heave_hz" in h["not_compared"]
    # the pitch mode is never called the 1st mechanical one; the window's caveat names the heave
    # mode, which this pitch sweep did not excite, as what it is
    out = " ".join(r.stdout.split())
    assert "1st mechanical (heave) mode not excited; run a heave sweep" in out
    assert "1st mechanical" not in out.replace("1st mechanical (heave) mode", "")
    assert "mechanical modes [Hz]: pitch" in r.stdout


def test_a_baseline_of_another_rig_is_refused_with_the_reason(logs, heave_report, tmp_path):
    other = dict(heave_report["report"])
    other["source"] = dict(other["source"], rig=dict(other["source"]["rig"], name="caster 3"))
    other["parameters"] = {k: dict(v) for k, v in other["parameters"].items()}
    other["parameters"]["mass_kg"]["value"] *= 0.5  # would read "mass changed +100 %"
    b = tmp_path / "other.json"
    b.write_text(json.dumps(other))
    r = _run("analyze", logs["heave"], "--json", tmp_path / "r.json", "--baseline", b)
    assert r.returncode == 0, r.stderr
    h = json.loads((tmp_path / "r.json").read_text())["health"]
    assert "caster 3" in h["refused"] and h["changes"] == {} and h["flags"] == []
    assert "Not compared with the baseline" in r.stdout and "mass changed" not in r.stdout


# -- 3. the terminal summary is complete ---------------------------------------------------------
def test_every_drift_is_in_the_summary_with_its_action_and_counted(logs, heave_report):
    tmp_path = logs["dir"]  # short paths: the summary's "wrote <path>" line cannot be wrapped
    base = json.loads(heave_report["json"].read_text())
    p = base["parameters"]
    for n, f in (("leakage_internal_left_m5_per_Ns", 0.4), ("leakage_internal_right_m5_per_Ns", 0.5),
                 ("friction_coulomb_left_N", 1 / 1.38), ("friction_coulomb_right_N", 1 / 1.3)):
        p[n]["value"] *= f  # the log today: leakage x2.5 and x2, friction +38 % and +30 %
    b = tmp_path / "base.json"
    b.write_text(json.dumps(base))
    r = _run("analyze", logs["heave"], "--json", tmp_path / "r.json", "--baseline", b, env={"COLUMNS": "80"})
    assert r.returncode == 0, r.stderr
    out = " ".join(r.stdout.split())  # unwrapped
    assert "4 drift(s) since the baseline" in out.split("mechanical modes")[0]  # in the headline
    assert out.count("SINCE THE BASELINE:") == 4
    assert "internal leakage left grew 2.5x" in out and "internal leakage right grew 2.0x" in out
    assert "check the piston seal of the left cylinder" in out
    assert "Coulomb friction left grew +38 %" in out and "check the guides, seals and lubrication of the left" in out
    rank = [out.index(s) for s in ("internal leakage left grew", "internal leakage right grew",
                                   "Coulomb friction left grew", "Coulomb friction right grew")]
    assert rank == sorted(rank)  # ranked by how far past the threshold
    assert all(len(line) <= 80 for line in r.stdout.splitlines())
    assert "…" not in r.stdout


def test_summary_lines_are_wrapped_never_cut_and_stds_have_two_digits(heave_report):
    out = heave_report["run"].stdout
    assert all(len(line) <= 72 for line in out.splitlines()), out
    assert "…" not in out and "± 0.000" not in out
    stds = re.findall(r"± ([0-9.]+(?:e[+-]\d+)?)", out)
    assert stds
    for s in stds:
        digits = re.sub(r"e.*", "", s).replace(".", "").lstrip("0")
        assert len(digits) == 2 or s == "0", s
    m = re.search(r"mechanical modes \[Hz\]: heave (\d\.\d+) ± (0\.\d+)", out)
    assert m and abs(float(m.group(1)) - 2.499) <= 3 * float(m.group(2)), out   # the plant's 2.499 Hz, named


def test_json_to_stdout_and_thresholds_from_the_rig_file(logs, tmp_path):
    p = tmp_path / "t.csv.gz"
    p.write_bytes(logs["heave"].read_bytes())
    (tmp_path / "t.rig.toml").write_text(RIG + "[thresholds]\ngap_warning = 0.04\ngap_danger = 0.08\n")
    r = _run("analyze", p, "--json", "-", "-q", "--html", tmp_path / "t.html")
    assert r.returncode == 0, r.stderr
    html = (tmp_path / "t.html").read_text()
    assert 'id="thresholds"' in html and "gap_warning" in html
    rep = json.loads(r.stdout)  # stdout is the JSON and nothing else
    assert rep["thresholds"]["values"]["gap_warning"] == 0.04
    assert rep["thresholds"]["from_rig_file"] == ["gap_danger", "gap_warning"]
    assert not any(b["kind"] == "imbalance" and b["severity"] != "info" for b in rep["bands"])  # 2 % < 4 %
    assert "verdict: Healthy" in r.stderr and "mechanical modes" not in r.stderr  # -q: the verdict only


@pytest.mark.parametrize("table, message", [
    ("gap_warnin = 0.02", "unknown name 'gap_warnin'; valid names: gap_warning, gap_danger"),
    ("gap_warning = 0.2\ngap_danger = 0.1", "out of range"),
    ('beating_danger = "high"', "must be a finite number"),
])
def test_bad_thresholds_are_one_line_exit_1(logs, tmp_path, table, message):
    p = tmp_path / "t.csv.gz"
    p.write_bytes(logs["heave"].read_bytes())
    (tmp_path / "t.rig.toml").write_text(RIG + "[thresholds]\n" + table + "\n")
    r = _run("analyze", p, "--json", tmp_path / "r.json")
    assert r.returncode == 1 and message in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "r.json").exists()


def test_closed_pipe_exits_quietly(logs, tmp_path):
    df = _mm_bar_frame(load_sweep(logs["heave"]))
    p = tmp_path / "mmbar.parquet"
    df.to_parquet(p)
    (tmp_path / "mmbar.rig.toml").write_text(RIG)
    proc = subprocess.Popen([sys.executable, "-m", "rigid.cli", "analyze", str(p), "--json", "-"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    proc.stdout.close()  # `| head -0`: the reader is gone before rigid writes
    err = proc.stderr.read()
    proc.wait(timeout=600)
    assert "Traceback" not in err and "BrokenPipe" not in err, err


def test_tables_as_csv_and_xlsx_and_figures_as_files(heave_report, logs):
    d, rep = logs["dir"], heave_report["report"]
    with open(d / "tables" / "parameters.csv", newline="") as f:
        rows = {r["name"]: r for r in csv.DictReader(f)}
    assert float(rows["mass_kg"]["value"]) == rep["parameters"]["mass_kg"]["value"]  # exact round trip
    with open(d / "tables" / "modes.csv", newline="") as f:
        modes = {r["name"]: r for r in csv.DictReader(f)}
    assert float(modes["mechanical_heave_hz"]["freq_hz"]) == rep["modes"]["mechanical"][0]["freq_hz"]
    assert {p.name for p in (d / "tables").iterdir()} == {"parameters.csv", "modes.csv", "bands.csv", "health.csv"}
    from openpyxl import load_workbook

    wb = load_workbook(d / "tables.xlsx")
    assert wb.sheetnames == ["parameters", "modes", "bands", "health"]
    assert [c.value for c in wb["parameters"][1]][:4] == ["name", "label", "value", "std"]
    figs = sorted((d / "figs").iterdir())
    assert len(figs) >= 4 and all(f.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for f in figs)


def test_xlsx_without_openpyxl_is_one_line_before_any_work(logs, tmp_path):
    fake = tmp_path / "noxl"
    fake.mkdir()
    (fake / "openpyxl.py").write_text("raise ImportError('no openpyxl here')\n")
    env = {"PYTHONPATH": os.pathsep.join([str(fake), os.environ.get("PYTHONPATH", "")])}
    r = _run("analyze", logs["heave"], "--json", tmp_path / "r.json", "--xlsx", tmp_path / "t.xlsx", env=env)
    assert r.returncode == 1 and "pip install openpyxl" in r.stderr and "pip install '.[xlsx]'" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and not (tmp_path / "r.json").exists()


def test_headline_and_flags_line_count_the_same_merged_flags(logs, tmp_path):
    """Two heave logs of one rig both raise the imbalance warning: one flag (one verdict line
    naming both logs), counted once in the headline and once on the ``flags:`` line, while the
    report's band table keeps a row per log."""
    second = tmp_path / "h2.csv.gz"
    assert main(["simulate", "--preset", "plant", "--stroke", "6mm", "--duration", "12", "--rate", "500",
                 "--noise", "--seed", "7", "-o", str(second)]) == 0
    first = tmp_path / "h1.csv.gz"
    first.write_bytes(logs["heave"].read_bytes())
    for p in (first, second):   # an imbalance of 0.5 % is a warning, nothing is a danger
        (tmp_path / p.name.replace(".csv.gz", ".rig.toml")).write_text(
            RIG + "[thresholds]\ngap_warning = 0.005\ngap_danger = 0.9\n")
    r = _run("analyze", first, second, "--json", tmp_path / "r.json", env={"COLUMNS": "200"})
    assert r.returncode == 0, r.stderr
    rep = json.loads((tmp_path / "r.json").read_text())
    raw = [b for b in rep["bands"] if b["severity"] == "warning"]
    assert {b["log"] for b in raw} == {"h1.csv.gz", "h2.csv.gz"}
    head = re.search(r"verdict: Look at: (\d+) warning\(s\)", r.stdout)
    line = re.search(r"flags: (\d+) danger, (\d+) warning, (\d+) info", r.stdout)
    assert head and line, r.stdout
    tagged = [ln for ln in r.stdout.splitlines() if re.match(r"\s+\d+\. WARNING: ", ln)]
    assert int(head.group(1)) == int(line.group(2)) == len(tagged) < len(raw), r.stdout
    assert any("[h1.csv.gz, h2.csv.gz]" in ln for ln in tagged)     # merged: the line names both logs
