"""Every third-party module the package imports is a declared dependency (or an optional
extra whose absence the code handles): a `pip install .` must run `rigid demo`."""

import ast
import sys
import tomllib
from pathlib import Path

import rigid

ROOT = Path(rigid.__file__).parent
PYPROJECT = ROOT.parent / "pyproject.toml"
#: import name -> distribution name where they differ
DIST = {"control": "control", "pyarrow": "pyarrow", "mcap": "mcap", "jsonschema": "jsonschema", "tomli_w": "tomli-w"}
#: optional at run time: imported lazily with a clear error (extras) or a fallback
OPTIONAL = {"asammdf", "nptdms", "orjson", "zstandard", "openpyxl", "distributed", "dask"}


def _third_party_imports() -> set[str]:
    names = set()
    for f in ROOT.rglob("*.py"):
        for node in ast.walk(ast.parse(f.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                names |= {a.name.split(".")[0] for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                names.add(node.module.split(".")[0])
    return {n for n in names if n not in sys.stdlib_module_names and n != "rigid"}


def test_runtime_imports_are_declared_dependencies():
    deps = tomllib.loads(PYPROJECT.read_text())["project"]["dependencies"]
    declared = {d.split(">")[0].split("=")[0].split("<")[0].strip().lower() for d in deps}
    missing = sorted(n for n in _third_party_imports() - OPTIONAL if DIST.get(n, n).lower() not in declared)
    assert not missing, f"imported by rigid but not in [project] dependencies: {missing}"
