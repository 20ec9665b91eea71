"""Advice a new user can follow, tried through the command line on short simulated logs.

- every remedy rigid prints names a rig-file key, [known] name, CLI option or parameter that exists;
- a cross-check disagreement on a short log or a weak peak blames the log, not the rig file; a
  fast (10-s) sweep gets bands over the range it resolves and a window;
- a didactic preset says so; an analysis that determines no mode is never "Healthy";
- one operating-window rule in ``analyze`` and ``whatif``, stand-in edges marked, ``1.0–5.0 Hz``;
- every log of a joint run in the fit line, the poor-fit note and ``--figures``.
"""

from __future__ import annotations

import argparse
import ast
import json
import re
from collections.abc import Iterator
from pathlib import Path

import pytest

from rigid.cli import build_parser, main

ROOT = Path(__file__).resolve().parents[2] / "rigid"


# -- the static walk over every reason and remedy string ---------------------------------------
def _cli_options() -> set[str]:
    """Every option of ``rigid`` (rigid/cli.py and rigid/history/cli.py) and of ``python -m
    rigid.bench`` (its parser is built inside its main: read from its add_argument calls)."""
    out: set[str] = set()

    def walk(p: argparse.ArgumentParser) -> None:
        for a in p._actions:
            out.update(a.option_strings)
            if isinstance(a, argparse._SubParsersAction):
                for sp in a.choices.values():
                    walk(sp)

    walk(build_parser())
    tree = ast.parse((ROOT / "bench.py").read_text(encoding="utf-8"))
    for node in ast.walk(tree):
        if isinstance(node, ast.Call) and getattr(node.func, "attr", "") == "add_argument":
            out.update(a.value for a in node.args if isinstance(a, ast.Constant) and str(a.value).startswith("-"))
    return out


def _leaf_keys(d: dict) -> set[str]:
    out: set[str] = set()
    for k, v in d.items():
        out |= _leaf_keys(v) if isinstance(v, dict) else {k}
    return out


def _universe() -> tuple[dict[str, set[str]], set[str]]:
    """The keys each rig-file table takes, and every name a remedy may cite."""
    from rigid.io import rig as rigmod
    from rigid.model import get_preset
    from rigid.model.paramfile import params_to_dict
    from rigid.parameters import ALIASES, report_names
    from rigid.report.problems import PLAUSIBILITY_KEYS

    cyl, geom, known = set(rigmod._CYL_KEYS), set(rigmod._GEOM_KEYS), set(rigmod.valid_known_names())
    tables = {"cylinder": cyl, "cylinder.left": cyl, "cylinder.right": cyl, "geometry": geom, "known": known,
              "plausibility": set(PLAUSIBILITY_KEYS), "rig": {"name", "dof"}}
    names = cyl | geom | known | set(PLAUSIBILITY_KEYS) | set(report_names(1)) | set(report_names(2)) | set(ALIASES)
    for preset in ("plant", "paper-1dof-spring"):
        names |= _leaf_keys(params_to_dict(get_preset(preset)))
    return tables, names


_TRIGGERS = ("[known]", "[cylinder", "--", "rig file", "give ", " set ", "check ")
#: a cited key: snake_case with a unit suffix (``chamber_volume_m3``, ``damping_heave_Ns_per_m``)
_KEY = re.compile(r"(?<![\w.\-/{])([a-z][a-z0-9]*(?:_[A-Za-z0-9]+)*_(?:m|m2|m3|kg|kgm2|Pa|N|Ns_per_m|N_per_m|"
                  r"Nm_per_rad|Nms_per_rad|N_per_rad|Ns_per_rad|m5_per_Ns|m3_per_s|hz|Hz|s))(?![\w(])")


def _strings() -> Iterator[tuple[str, int, str]]:
    """(file, line, text) of every string literal and f-string in rigid/ but docstrings (an
    f-string's fields read as ``{}``)."""
    for f in sorted(ROOT.rglob("*.py")):
        tree = ast.parse(f.read_text(encoding="utf-8"))
        skip: set[int] = set()
        for n in ast.walk(tree):
            if isinstance(n, (ast.Module, ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)) and n.body \
                    and isinstance(n.body[0], ast.Expr) and isinstance(n.body[0].value, ast.Constant):
                skip.add(id(n.body[0].value))
        for n in ast.walk(tree):
            if isinstance(n, ast.JoinedStr):
                skip |= {id(v) for v in n.values}
                yield str(f.relative_to(ROOT.parent)), n.lineno, "".join(
                    v.value if isinstance(v, ast.Constant) else "{}" for v in n.values)
            elif isinstance(n, ast.Constant) and isinstance(n.value, str) and id(n) not in skip:
                yield str(f.relative_to(ROOT.parent)), n.lineno, n.value


def cited_problems(text: str, options: set[str], tables: dict[str, set[str]], names: set[str]) -> list[str]:
    """What ``text`` cites that does not exist: options, ``[table] key``, ``X under [table]``, keys."""
    bad = [o for o in re.findall(r"(?<![\w-])(--[a-z][a-z0-9-]*)", text) if o not in options]
    for t, k in re.findall(r"\[([a-z_.]+)\]\s+([a-z][a-z0-9]*(?:_[A-Za-z0-9]+)+)", text):
        if t in tables and k not in tables[t]:
            bad.append(f"[{t}] {k}")
    for what, t in re.findall(r"\bgive (?:the |a |an )?([\w -]+?) under \[([a-z_.]+)\]", text):
        if t in tables and what.strip() not in tables[t]:
            bad.append(f"give {what} under [{t}]")
    bad += [f"key {k}" for k in _KEY.findall(text) if k not in names]
    return bad


def test_every_remedy_cites_what_exists():
    options = _cli_options()
    tables, names = _universe()
    bad = [f"{f}:{ln}: {cited_problems(s, options, tables, names)} in {s[:120]!r}"
           for f, ln, s in _strings() if any(t in s for t in _TRIGGERS) and cited_problems(s, options, tables, names)]
    assert not bad, "\n".join(bad)


def test_the_walker_catches_what_does_not_exist():
    options = _cli_options()
    tables, names = _universe()
    assert cited_problems("give the spring damping under [known] to split them", options, tables, names)
    assert cited_problems("check [cylinder] chamber_volume_m4", options, tables, names)
    assert cited_problems("rerun with --no-such-option", options, tables, names)
    assert cited_problems("set spring_damping_Ns_per_m in the rig file", options, tables, names)
    assert not cited_problems("give damping_heave_Ns_per_m under [known]; check chamber_volume_m3 in the rig "
                              "file, or rerun with --figures", options, tables, names)


# -- short simulated logs, analysed once -------------------------------------------------------
def _cli(capsys: pytest.CaptureFixture[str], *argv: object) -> tuple[int, str]:
    rc = main([str(a) for a in argv])
    out = capsys.readouterr()
    return rc, out.out + out.err


@pytest.fixture(scope="module")
def folder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("adv")


def _simulate(folder: Path, name: str, *args: str) -> tuple[Path, str]:
    import contextlib
    import io

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert main(["simulate", *args, "-o", str(folder / name)]) == 0
    return folder / name, buf.getvalue()


@pytest.fixture(scope="module")
def heave(folder: Path) -> Path:
    """A 10-s 1-7 Hz plant heave sweep at 500 Hz with flows: seed 3 gives a weak spurious
    pressure peak (17 Hz, 7 dB) beside the continuity fit's 44.9 Hz."""
    return _simulate(folder, "heave.csv.gz", "--preset", "plant", "--duration", "10", "--rate", "500",
                     "--stroke", "4mm", "--noise", "--seed", "3")[0]


@pytest.fixture(scope="module")
def pitch(folder: Path) -> Path:
    return _simulate(folder, "pitch.csv.gz", "--preset", "plant", "--duration", "10", "--rate", "500",
                     "--stroke", "4mm", "--excitation", "pitch", "--noise")[0]


@pytest.fixture(scope="module")
def heave_run(heave: Path, folder: Path) -> dict:
    import contextlib
    import io

    buf = io.StringIO()
    out = folder / "heave.json"
    with contextlib.redirect_stdout(buf), contextlib.redirect_stderr(buf):
        rc = main(["analyze", str(heave), "--json", str(out), "-v"])
    assert rc == 0
    return {"text": buf.getvalue(), "report": json.loads(out.read_text(encoding="utf-8"))}


def test_heave_analysis_gives_advice_that_exists(heave_run: dict):
    options = _cli_options()
    tables, names = _universe()
    text = heave_run["text"]
    assert "spring damping under [known]" not in text
    assert "viscous friction" in text and "no log and no [known] value splits them" in text
    assert not cited_problems(text.replace("\n", " "), options, tables, names)


def test_short_log_peak_agrees_with_the_continuity_fit(heave_run: dict):
    """The 10-s sweep (seed 3) had a spurious pressure peak at 17.3 Hz against the continuity
    fit's 44.9 Hz: its excitation range, read off the command's spectrum, ended at 5.25 Hz, so the
    peak search began inside the 3rd harmonic's band.  The search now starts above the top the
    sweep really reaches: no disagreement, no advice about the rig file."""
    text = " ".join(heave_run["text"].split())
    notes = " ".join(heave_run["report"]["warnings"])
    assert "disagree" not in notes, notes
    assert "check chamber_volume_m3" not in text and "check chamber_volume_m3" not in notes


@pytest.mark.parametrize(("duration_s", "prominence_db", "blames_log"),
                         [(10.0, 20.0, True), (60.0, 8.0, True), (60.0, 20.0, False), (None, 20.0, False)])
def test_a_disagreement_on_a_short_log_or_weak_peak_blames_the_log(duration_s, prominence_db, blames_log):
    """A cross-check disagreement on a log too short for a pressure peak, or with a weak peak,
    says so and that the rig file is not in question; only a clear peak on a long log points at
    the chamber volume."""
    from rigid.identify.oil_column import PEAK_LOG_MIN_S, _disagreement
    from rigid.identify.pressure_peak import IntegratedPeak

    peak = IntegratedPeak(log="s.csv", freq_hz=17.26, freq_std_hz=0.2, prominence_db=prominence_db)
    note = _disagreement(44.91, peak, -12.0, duration_s)
    assert "disagree" in note
    if blames_log:
        assert "the rig file is not in question" in note and "check chamber_volume_m3" not in note
        assert f"{PEAK_LOG_MIN_S:.0f} s or longer" in note
        assert ("too short" in note) == (duration_s is not None and duration_s < PEAK_LOG_MIN_S)
    else:
        assert "check chamber_volume_m3" in note and "not in question" not in note


def test_short_sweep_gets_bands_over_what_it_resolves_and_a_window(heave_run: dict):
    r = heave_run["report"]
    s = r["band_summary"]
    # the 3-period settling at 1 Hz takes the first 3 s (up to 2.8 Hz); the rest is banded
    assert s["f_lo_hz"] <= 3.0 and s["f_hi_hz"] >= 6.9, s
    w = r["operating_window_hz"]
    assert w is not None, r["operating_window_reason"]
    assert w[0] <= 2.5 <= w[1] <= 2.5 * 1.1 + 0.01  # the pitch mode is not measured: the heave region
    assert "Recommended operating window: " in heave_run["text"]


def test_didactic_preset_says_so_and_an_analysis_of_nothing_is_never_healthy(folder: Path,
                                                                              capsys: pytest.CaptureFixture[str]):
    log, said = _simulate(folder, "p1.csv.gz", "--preset", "paper-1dof-spring", "--duration", "10", "--rate",
                          "1000", "--noise")
    assert "didactic" in said and "--preset plant" in said
    plant_said = _simulate(folder, "plant.csv.gz", "--preset", "plant", "--duration", "2", "--rate", "500")[1]
    assert "didactic" not in plant_said
    rc, text = _cli(capsys, "analyze", log, "--json", folder / "p1.json")
    assert rc == 0
    r = json.loads((folder / "p1.json").read_text(encoding="utf-8"))
    modes = [m for fam in ("mechanical", "integrated") for m in r["modes"][fam]]
    assert all(m["freq_hz"] is None for m in modes)  # nothing identified ...
    assert "Healthy" not in text  # ... so not healthy
    assert "Not conclusive" in text
    assert main(["analyze", str(log), "--json", str(folder / "p1b.json"), "--fail-on", "warning", "-q"]) == 4
    capsys.readouterr()


def test_negative_mass_is_never_healthy():
    from rigid.report._verdict import verdict

    report = {"status": "ok", "bands": [], "modes": {"mechanical": [{"freq_hz": 2.0, "dof": "heave"}]},
              "parameters": {"mass_kg": {"value": -152.0, "std": 57.0, "unit": "kg"}}}
    v = verdict(report)
    assert v["status"] == "warning" and not v["headline"].startswith("Healthy")
    assert any("negative" in p for p in v["points"])


def test_one_window_rule_in_analyze_and_whatif(heave: Path, heave_run: dict, folder: Path,
                                               capsys: pytest.CaptureFixture[str]):
    model = folder / "cal.toml"
    rc, _ = _cli(capsys, "calibrate", heave, "-o", model)
    assert rc == 0
    rc, text = _cli(capsys, "whatif", model, "--set", "spring.arm_m=1.6")
    assert rc == 0
    line = next(ln for ln in text.splitlines() if "operating window:" in ln)
    assert "[" not in line.split("(")[0], line  # never a Python list
    assert re.search(r"\d\.\d\*?–\d\.\d\*? Hz -> \d\.\d\*?–\d\.\d\*? Hz", line), line
    assert "*" in line and "* STAND-IN edge: it rests on the 2nd mechanical (pitch) mode" in text
    # the same rule without the stand-in mode is the analysis's window of the calibrating log
    measured = re.search(r"without the STAND-IN modes .*?-> (\d\.\d)–(\d\.\d) Hz", text)
    assert measured, text
    w = heave_run["report"]["operating_window_hz"]
    assert abs(float(measured.group(2)) - w[1]) <= 0.051
    rc, text = _cli(capsys, "whatif", model, "--vary", "spring.arm_m=1.2:1.6:3")
    assert rc == 0 and not re.search(r"\[\d", text) and "–" in text


def test_joint_run_covers_every_log(heave: Path, pitch: Path, folder: Path, capsys: pytest.CaptureFixture[str]):
    figs = folder / "figs"
    rc, text = _cli(capsys, "analyze", heave, pitch, "--json", folder / "joint.json", "--figures", figs)
    assert rc == 0
    flat = " ".join(text.split())
    fit = flat[flat.index("fit: "):]
    assert "heave.csv.gz: 6 channels" in fit and "pitch.csv.gz: 6 channels" in fit
    r = json.loads((folder / "joint.json").read_text(encoding="utf-8"))
    poor = [ch for ch, e in r["fit_by_log"]["pitch.csv.gz"].items() if (e.get("nrmse") or 0) > 0.10]
    if poor:  # the pitch log's pressures are fitted worse: the note names that log
        assert "The model does not explain" in flat and f"pitch.csv.gz: {poor[0]}" in flat
    names = sorted(p.name for p in figs.iterdir())
    assert any(n.startswith("heave-") for n in names) and any(n.startswith("pitch-") for n in names), names
