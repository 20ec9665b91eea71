"""The generated API reference (docs/api.md) is in step with the docstrings."""

import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_api_reference_is_up_to_date():
    r = subprocess.run([sys.executable, str(ROOT / "tools" / "make_api_docs.py"), "--check"], capture_output=True,
                       text=True, cwd=ROOT, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr + " - run python tools/make_api_docs.py"


# the design lives in docs/design.md: nothing may point outside the repository or to a tracker
_CITATION = re.compile("|".join([
    r"DESIGN\.md", r"CONTRACT\.md", r"STYLE\.md", r"\.\./shared", r"(?i:\bissues?\s+#?[0-9])", r"(?i:issues/[0-9])",
    r"(?<![\w&])#[0-9]{2}\b",
]))
_SCANNED = ("rigid", "tests", "docs", "benchmarks", "notebooks", "tools", "data_samples", "README.md")


def _text_files():
    for top in _SCANNED:
        p = ROOT / top
        for f in ([p] if p.is_file() else sorted(p.rglob("*"))):
            if f.is_file() and "__pycache__" not in f.parts:
                raw = f.read_bytes()
                if b"\0" in raw[:8192] or f.suffix in (".gz", ".mcap", ".parquet", ".png"):
                    continue  # binary (compressed samples, images)
                yield f, raw.decode("utf-8", errors="replace")


def test_no_citation_outside_the_repository():
    hits = [f"{f.relative_to(ROOT)}:{i}: {line.strip()[:90]}"
            for f, text in _text_files() for i, line in enumerate(text.splitlines(), 1)
            if _CITATION.search(line)]
    assert not hits, "cite docs/design.md (or another page of docs/) instead:\n" + "\n".join(hits)


def test_the_citation_rule_catches_what_it_must():
    # spelled apart so that this file passes the scan (and a plain grep for the same patterns)
    for bad in ("see DES" "IGN.md section 2", "CON" "TRACT.md section 4", "(iss" "ue 6, item 3)", "Iss" "ue 6, item 3.", "fixes " "#" "16",
                "../" "shared/x", "STY" "LE.md"):
        assert _CITATION.search(bad), bad
    for ok in ("docs/design.md section 2.3", "color #fff", "&" "#" "39;", "item 3", "issues a warning"):
        assert not _CITATION.search(ok), ok
