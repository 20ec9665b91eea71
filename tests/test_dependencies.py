"""Every third-party module the package imports is a declared dependency (or an optional
extra whose absence the code handles): a `pip install .` must run `rigid demo`.  The floors are
the versions CI's lowest-versions job installs (.ci/lowest.txt)."""

import ast
import re
import sys
import tomllib
from pathlib import Path

import rigid

ROOT = Path(rigid.__file__).parent
PYPROJECT = ROOT.parent / "pyproject.toml"
LOWEST = ROOT.parent / ".ci" / "lowest.txt"
#: import name -> distribution name where they differ
DIST = {"control": "control", "pyarrow": "pyarrow", "mcap": "mcap", "jsonschema": "jsonschema", "tomli_w": "tomli-w"}
#: optional at run time: imported lazily with a clear error (extras) or a fallback (zstandard and
#: lz4 come with mcap, for its chunk compressions; rigid reads their frame headers when present)
OPTIONAL = {"asammdf", "nptdms", "orjson", "zstandard", "lz4", "openpyxl", "distributed", "dask"}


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


def _floor(requirement: str) -> tuple[str, str]:
    """``"name[extra]>=1.2"`` -> ``("name", "1.2")``; a requirement without a floor is an error."""
    m = re.fullmatch(r"([A-Za-z0-9_.-]+)(\[[^]]*\])?\s*>=\s*([0-9][0-9A-Za-z.]*)\s*", requirement)
    assert m, f"pyproject.toml: {requirement!r} has no plain floor (name>=version)"
    return m.group(1).lower().replace("_", "-"), m.group(3)


def _pins() -> dict[str, str]:
    pins = {}
    for line in LOWEST.read_text().splitlines():
        line = line.split("#")[0].strip()
        if line:
            name, _, version = line.partition("==")
            assert version, f".ci/lowest.txt: {line!r} is not name==version"
            pins[name.strip().lower().replace("_", "-")] = version.strip()
    return pins


def _release(version: str) -> tuple[int, ...]:
    parts = [int(p) for p in version.split(".")]
    return tuple(parts + [0] * (3 - len(parts)))


def test_lowest_versions_pin_every_floor():
    """CI's lowest-versions job installs each dependency at its floor: .ci/lowest.txt pins all of
    [project.dependencies] (and the extras it loads) to exactly the version pyproject.toml declares."""
    project = tomllib.loads(PYPROJECT.read_text())["project"]
    pins = _pins()
    core = dict(_floor(d) for d in project["dependencies"])
    unpinned = sorted(set(core) - set(pins))
    assert not unpinned, f"dependencies without a pin in .ci/lowest.txt: {unpinned}"
    extras = dict(_floor(d) for name, reqs in project["optional-dependencies"].items() if name != "test"
                  for d in reqs)
    wrong = {name: (pins[name], floor) for name, floor in {**extras, **core}.items()
             if name in pins and _release(pins[name]) != _release(floor)}
    assert not wrong, f".ci/lowest.txt pins differ from pyproject's floors (pin, floor): {wrong}"
    unknown = sorted(set(pins) - set(core) - set(extras))
    assert not unknown, f".ci/lowest.txt pins packages pyproject.toml does not declare: {unknown}"
