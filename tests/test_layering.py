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


def _module_name(path: Path) -> str:
    parts = ("rigid", *path.relative_to(ROOT).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _import_time_deps(path: Path, modules: set[str]) -> set[str]:
    """The rigid modules ``path`` imports when it is imported: module-level statements (inside
    ``if``/``try`` too), not function bodies and not ``if TYPE_CHECKING:`` blocks."""
    out: set[str] = set()

    def visit(body: list[ast.stmt]) -> None:
        for n in body:
            if isinstance(n, ast.If) and isinstance(n.test, ast.Name) and n.test.id == "TYPE_CHECKING":
                continue
            if isinstance(n, ast.Import):
                out.update(a.name for a in n.names)
            elif isinstance(n, ast.ImportFrom) and n.module and not n.level:
                out.add(n.module)
                out.update(f"{n.module}.{a.name}" for a in n.names)
            elif isinstance(n, ast.If | ast.Try):
                visit(n.body)
                visit(n.orelse)
                for h in getattr(n, "handlers", []):
                    visit(h.body)

    visit(ast.parse(path.read_text(encoding="utf-8")).body)
    return {m for m in out if m in modules}


def test_no_import_circle():
    # a circle of import-time imports works only in the order the interpreter happens to meet it
    files = {_module_name(f): f for f in ROOT.rglob("*.py")}
    graph = {m: _import_time_deps(f, set(files)) - {m} for m, f in files.items()}
    circles = []
    for start in graph:  # a depth-first search from each module back to itself
        stack, seen = [(start, (start,))], set()
        while stack:
            node, path = stack.pop()
            for nxt in graph[node]:
                if nxt == start:
                    circles.append(" -> ".join((*path, start)))
                elif nxt not in seen:
                    seen.add(nxt)
                    stack.append((nxt, (*path, nxt)))
    assert not circles, "\n".join(sorted(circles)[:10])
