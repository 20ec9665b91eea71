"""Export shapes plants write, through the command line: the same simulated sweep (independent
simulator) as rigid writes it and as a plant's logger exports it - a preamble without ``#``,
``;`` and decimal commas, ISO 8601 stamps with a decimal comma - or as an Excel workbook gives
the same report; dates whose day/month order cannot be told are one line, exit 1."""

from __future__ import annotations

import datetime as dt
import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from independent.sim import simulate_log

RUN = [sys.executable, "-m", "rigid.cli"]
pytestmark = pytest.mark.xdist_group("cli_plant_exports")
T0 = dt.datetime(2026, 3, 14, 8, 15, 2, 124000)


def _analyze(path: Path) -> tuple[subprocess.CompletedProcess, dict | None]:
    out = path.with_suffix(".json")
    r = subprocess.run([*RUN, "analyze", str(path), "--json", str(out)], capture_output=True, text=True, timeout=900)
    assert "Traceback" not in r.stderr, r.stderr
    return r, json.loads(out.read_text()) if out.exists() else None


@pytest.fixture(scope="module")
def work(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    from rigid.io import save_sweep

    d = tmp_path_factory.mktemp("plant_exports")
    log, _ = simulate_log("plant", "linear_chirp", fs_hz=500.0, duration_s=20.0, seed=21)
    plain = d / "plain.csv"
    save_sweep(log, plain, units={c: "mm" for c in log.channels if c.startswith("z")})
    rig = d / "plain.rig.toml"
    lines = plain.read_text(encoding="utf-8").splitlines()
    header, rows = [h.strip("\"") for h in lines[0].split(",")], [r.split(",") for r in lines[1:]]
    assert header[0] == "t"
    stamps = [(T0 + dt.timedelta(milliseconds=round(float(r[0]) * 1000))).strftime("%Y-%m-%d %H:%M:%S.%f")[:-3]
              for r in rows]
    assert all(abs(round(float(r[0]) * 1000) - float(r[0]) * 1000) < 1e-6 for r in rows)  # whole milliseconds
    plant = d / "plant.csv"
    preamble = ["ACME DataLogger DL-3000 - measurement export", "Device;DL-3000;SN 41-0932",
                "Project;Caster 2 mold oscillator", "Sample rate;500;Hz", ""]
    body = [";".join(["Zeitstempel", *header[1:]])]
    body += [";".join([s[:-4] + "," + s[-3:], *(c.replace(".", ",") for c in r[1:])]) for s, r in zip(stamps, rows)]
    plant.write_text("\n".join(preamble + body) + "\n", encoding="utf-8")
    shutil.copy(rig, d / "plant.rig.toml")
    (d / "plant.rig.toml").write_text(rig.read_text() + '\n[channels]\n"Zeitstempel" = "t"\n', encoding="utf-8")
    return {"dir": d, "plain": plain, "plant": plant, "rows": rows, "header": header, "stamps": stamps}  # type: ignore[dict-item]


def _close(a: object, b: object, rel: float, where: str) -> None:
    if isinstance(a, dict) and isinstance(b, dict):
        assert a.keys() == b.keys(), where
        for k in a:
            _close(a[k], b[k], rel, f"{where}.{k}")
    elif isinstance(a, list) and isinstance(b, list):
        assert len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b)):
            _close(x, y, rel, f"{where}[{i}]")
    elif isinstance(a, float) and isinstance(b, float):
        assert a == pytest.approx(b, rel=rel, abs=0), where
    else:
        assert a == b, where


def _same_numbers(a: dict, name: str, b: dict, rel: float = 1e-9) -> None:
    """Every parameter and mode of two reports equal (the logs hold the same values; ``a``'s
    log file ``name`` is the plain log's in ``b``) within ``rel``: two analyses of one log
    differ by rounding in the last digits (threaded reductions), far below any error bar."""
    for key in ("parameters", "modes"):
        _close(json.loads(json.dumps(a[key]).replace(name, "plain.csv")), b[key], rel, key)


_PLAIN: dict[str, tuple] = {}


def _plain(work) -> tuple[subprocess.CompletedProcess, dict]:
    """The plain log's report (analysed once)."""
    if "r" not in _PLAIN:
        _PLAIN["r"] = _analyze(work["plain"])
    r, rep = _PLAIN["r"]
    assert rep is not None, r.stderr
    return r, rep


def test_plant_export_gives_the_report_of_the_plain_log(work):
    r0, plain = _plain(work)
    r1, plant = _analyze(work["plant"])
    assert r1.returncode == r0.returncode, r1.stdout + r1.stderr
    assert plant is not None
    # its seconds come from integer nanoseconds, an ulp off the plain log's
    _same_numbers(plant, "plant.csv", plain)
    assert plant["source"]["start_time"] == "2026-03-14T08:15:02.124000"
    assert plant["source"]["start_time_from"] == "column"


def test_xlsx_log_gives_the_report_of_the_plain_log(work):
    openpyxl = pytest.importorskip("openpyxl")
    wb = openpyxl.Workbook()
    ws = wb.active
    ws.title = "Messdaten"
    ws.append(["ACME DataLogger export"])
    ws.append([])
    ws.append(work["header"])
    for r in work["rows"]:
        ws.append([float(c) for c in r])
    p = work["dir"] / "book.xlsx"
    wb.save(str(p))
    shutil.copy(work["plain"].with_suffix(".rig.toml"), work["dir"] / "book.rig.toml")
    r0, plain = _plain(work)
    r1, book = _analyze(p)
    assert r1.returncode == r0.returncode, r1.stdout + r1.stderr
    assert book is not None
    _same_numbers(book, "book.xlsx", plain)


def test_ambiguous_dates_are_one_line_exit_1(work):
    d = work["dir"]
    p = d / "amb.csv"
    day = dt.datetime(2026, 4, 3, 8, 15, 2)
    cells = [(day + dt.timedelta(milliseconds=2 * i)).strftime("%d/%m/%Y %H:%M:%S.%f")[:-3]
             for i in range(len(work["rows"]))]
    p.write_text("\n".join([",".join(["time", *work["header"][1:]])]
                           + [",".join([c, *r[1:]]) for c, r in zip(cells, work["rows"])]) + "\n", encoding="utf-8")
    shutil.copy(work["plain"].with_suffix(".rig.toml"), d / "amb.rig.toml")
    r, _ = _analyze(p)
    err = r.stderr.strip().splitlines()
    assert r.returncode == 1 and len(err) == 1, r.stderr
    assert "amb.csv" in err[0] and '[log] date_order = "day-first"' in err[0]
