"""Comments tell the truth.  No comment or docstring in rigid/ narrates a machine-specific timing ("measured under load on
the 2-core machine: 12 ms"): such figures age with the machine and belong in benchmarks/README.md
or docs/, where their conditions are written down.  A sentence is flagged when it holds both a
duration figure (12 ms, 0.5 s, 3 us) and a narration (measured, under load, this machine, 2-core,
took, 3x faster, speed-up); a duration alone is physics (a 0.1 ms step, a 2 ms delay, t [ms]).  And every ``# noqa`` in
rigid/, tests/, benchmarks/ and tools/ names its codes and says why (ruff's RUF100, selected in
pyproject.toml, finds the unused ones)."""

from __future__ import annotations

import ast
import io
import re
import tokenize
from pathlib import Path

import rigid

ROOT = Path(rigid.__file__).parent

#: a duration figure: a number (or a range of two) and a time unit
_DUR = r"~?\d+(?:\.\d+)?(?:\s*(?:-|–|to)\s*~?\d+(?:\.\d+)?)?\s*(?:ms|s|us|µs|μs|ns|min)\b"
DURATION = re.compile(r"(?<![\w.])" + _DUR)
#: the length of a log, not a timing: "sweeps of 60 s and 10 min", "a 10-min log", "60 s long"
_RECORD = r"(?:sweeps?|logs?|windows?|segments?|records?|files?|tests?|runs?|stretch(?:es)?)"
LOG_LENGTH = re.compile(
    rf"\b{_RECORD}\s+of\s+(?:about\s+)?{_DUR}(?:\s*(?:,|and|or)\s*{_DUR})*"
    rf"|(?<![\w.])~?\d+(?:\.\d+)?[\s-]*(?:ms|s|min)[\s-]+(?:long\s+)?{_RECORD}\b|{_DUR}\s+long\b",
    re.IGNORECASE)
#: a narration of a measurement on some machine
NARRATION = re.compile(
    r"\bmeasured\b(?!\s+(?:channels?|pressures?|displacements?|flows?|values?|signals?|outputs?|ones\b|"
    r"quantit|data\b|states?\b|traces?|modes?\b|frequenc|numbers?|variation|against))|\bmeasurements?\b|\bunder\s+load\b|\bloaded\b|\bidle\b|\b\d+-core\b|\bcores?\b"
    r"|\bthis\s+machine\b|\b(?:reference|test|dev|our)\s+(?:machine|VM|box)\b|\bVM\b"
    r"|\d\s*x\s+(?:faster|slower|quicker)\b|\bspeed-?ups?\b|\btook\b|\bwall(?:-clock)?\b|\bCPU\b"
    r"|\bbenchmark(?:ed|s)?\b|\btimings?\b|\btimed\b|\bcost(?:s|ing)?\s+(?:about\s+|up\s+to\s+)?~?\d|\bspent\b|\bper\s+call\b",
    re.IGNORECASE)
#: a sentence ends at . ; ! or ? followed by white space
SENTENCE_END = re.compile(r"(?<=[.;!?])\s+")

# --- TEMPORARY: files others are rewriting; the lead cleans them after merging, then empties
# this set (the test then covers them too).  When the set was made, 5 sentences were flagged in
# four of them: bench.py 1, estimate/_noise_kernels.py 2, io/_csv_blocks.py 1, io/_pages.py 1. ---
PENDING_REWRITE: frozenset[str] = frozenset({})


def _passages(source: str) -> list[tuple[int, str]]:
    """(first line, text) of every comment block (consecutive comment lines) and docstring."""
    out: list[tuple[int, str]] = []
    block: list[str] = []
    start = last = 0
    for tok in tokenize.generate_tokens(io.StringIO(source).readline):
        if tok.type != tokenize.COMMENT:
            continue
        line = tok.start[0]
        if block and line != last + 1:
            out.append((start, " ".join(block)))
            block = []
        if not block:
            start = line
        block.append(tok.string.lstrip("#").strip())
        last = line
    if block:
        out.append((start, " ".join(block)))
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
            body = node.body
            if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant) \
                    and isinstance(body[0].value.value, str):
                out.append((body[0].lineno, " ".join(body[0].value.value.split())))
    return out


def narrated_timings(source: str) -> list[tuple[int, str]]:
    """(line, sentence) of each comment or docstring sentence that narrates a timing."""
    hits = []
    for line, text in _passages(source):
        for sentence in SENTENCE_END.split(" ".join(text.split())):
            if DURATION.search(LOG_LENGTH.sub(" ", sentence)) and NARRATION.search(sentence):
                hits.append((line, sentence))
    return hits


def _scan(pending: bool) -> dict[str, list[tuple[int, str]]]:
    found = {}
    for f in sorted(ROOT.rglob("*.py")):
        name = f.relative_to(ROOT).as_posix()
        if (name in PENDING_REWRITE) == pending:
            hits = narrated_timings(f.read_text(encoding="utf-8"))
            if hits:
                found[name] = hits
    return found


def test_no_module_narrates_machine_specific_timings():
    found = _scan(pending=False)
    report = "\n".join(f"rigid/{name}:{line}: {sentence[:160]}" for name, hits in found.items()
                       for line, sentence in hits)
    assert not found, ("comments/docstrings narrate machine-specific timings (say what and why; put the "
                       f"figure in benchmarks/README.md):\n{report}")


def test_pending_files_exist():
    """The temporary allow-list names files that exist (a renamed file must leave it)."""
    missing = sorted(n for n in PENDING_REWRITE if not (ROOT / n).is_file())
    assert not missing, f"PENDING_REWRITE names files that are gone: {missing}"


def test_the_scan_tells_narration_from_physics():
    narrated = ('# measured under load on the 2-core machine: 12 ms\nx = 1\n'
                '"""Module."""\n'
                'def f():\n    """The numpy form took ~10 ms a window."""\n'
                '# about 3x faster than scipy (0.4 s against 1.2 s)\ny = 2\n')
    physical = ('# a 0.1 ms step; the channel is delayed by 2 ms\nx = 1\n'
                'def f():\n    """Time t [ms] of the measured channel, sampled at 1 kHz (1 ms)."""\n'
                '# 5 s of log, the measured pressures\ny = 2\n')
    assert [line for line, _ in narrated_timings(narrated)] == [1, 6, 5]  # comments first, then docstrings
    assert narrated_timings(physical) == []


#: a noqa comment: its codes, then a reason after " - " (or in parentheses)
NOQA = re.compile(r"#\s*noqa\b(?P<rest>.*)$", re.IGNORECASE)
NOQA_WITH_REASON = re.compile(r":\s*[A-Z]+[0-9]+(?:\s*,\s*[A-Z]+[0-9]+)*\s*(?:-|–|—|\(|:)\s*\S")


def test_every_noqa_names_its_codes_and_a_reason():
    bare = []
    for folder in ("rigid", "tests", "benchmarks", "tools"):
        for f in sorted((ROOT.parent / folder).rglob("*.py")):
            name = f.relative_to(ROOT.parent).as_posix()
            if name.removeprefix("rigid/") in PENDING_REWRITE and name.startswith("rigid/"):
                continue
            for tok in tokenize.generate_tokens(io.StringIO(f.read_text(encoding="utf-8")).readline):
                m = NOQA.search(tok.string) if tok.type == tokenize.COMMENT else None
                if m and not NOQA_WITH_REASON.match(m.group("rest")):
                    bare.append(f"{name}:{tok.start[0]}: {tok.string}")
    assert not bare, "noqa without its codes and a reason (`# noqa: CODE - why`):\n" + "\n".join(bare)
