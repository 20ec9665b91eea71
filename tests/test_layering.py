"""A stage imports only earlier stages and rigid.model, never a later one (docs/design.md section 4.1)."""

import ast
from pathlib import Path

import rigid

ORDER = ["io", "estimate", "identify", "diagnose", "report", "history"]
ROOT = Path(rigid.__file__).parent


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("rigid."):
            names.add(node.module.split(".")[1])
        elif isinstance(node, ast.Import):
            for a in node.names:
                if a.name.startswith("rigid."):
                    names.add(a.name.split(".")[1])
    return names


def test_stages_never_import_later_stages():
    bad = []
    for i, stage in enumerate(ORDER):
        later = set(ORDER[i + 1:])
        for f in (ROOT / stage).rglob("*.py"):
            hit = _imports(f) & later
            if hit:
                bad.append(f"{f.relative_to(ROOT)} imports {sorted(hit)}")
    assert not bad, bad


def test_model_and_io_are_independent():
    for f in (ROOT / "model").rglob("*.py"):
        assert not (_imports(f) & set(ORDER)), f
    for f in (ROOT / "io").rglob("*.py"):
        assert "model" not in _imports(f), f
