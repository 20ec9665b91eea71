"""Every ``pip install`` hint in the docs, the README, the CI scripts and rigid's own messages
installs rigid from its source folder (``.``, ``'.[xlsx]'``), rigid's own distribution name, or a
package rigid declares as a dependency: never a stranger's distribution (``rigid`` on the public
package index is an unrelated project)."""

import re
import tomllib
from pathlib import Path

import rigid
from rigid._distribution import DISTRIBUTION, installed_version

ROOT = Path(__file__).resolve().parents[1]
PROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]

#: a requirement word after ``pip install``: a name or a path, extras, an optional floor, quotes
_WORD = re.compile(r"(?P<req>[A-Za-z0-9._/{}-]+(?:\[[A-Za-z0-9_,{}-]+\])?(?:[<>=!~]=?[0-9.*]+)?)")
_OPTIONS_WITH_VALUE = {"-c", "-r", "--constraint", "--requirement", "-t", "--target"}
#: prose after a hint ("pip install openpyxl for ...", "... or pip install ...")
_PROSE = {"or", "and", "for", "to", "in", "with", "from", "then", "the", "a", "if", "is"}


def _norm(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


def _declared() -> set[str]:
    reqs = list(PROJECT["dependencies"]) + [r for rs in PROJECT["optional-dependencies"].values() for r in rs]
    return {_norm(re.match(r"[A-Za-z0-9._-]+", r).group(0)) for r in reqs}


def _files() -> list[Path]:
    files = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md")), *sorted((ROOT / "rigid").rglob("*.py"))]
    return files + sorted(p for p in (ROOT / ".ci").iterdir() if p.is_file())


def _hints(text: str) -> list[str]:
    """The requirements of every ``pip install`` in ``text`` (a placeholder name like ``{package}`` left out)."""
    found = []
    for m in re.finditer(r"pip install\b", text):
        words = text[m.end():].split("\n", 1)[0].split()
        i = 0
        while i < len(words):
            raw = words[i]
            w = raw.replace("`", "").strip("'\"(),;:")
            w = w[:-1] if len(w) > 1 and w.endswith(".") else w  # the end of a sentence
            if w.lower() in _PROSE:
                break
            if w in _OPTIONS_WITH_VALUE:
                i += 2
                continue
            if w.startswith("-"):
                i += 1
                continue
            wm = _WORD.fullmatch(w)
            if not wm:
                break
            if "{" not in wm.group("req").split("[")[0]:  # a placeholder name: filled in elsewhere
                found.append(wm.group("req"))
            if raw.endswith(("`", '"', ")", ",", ";", ":")) or (raw.endswith(".") and len(w) > 1):  # span, clause
                break
            i += 1
    return found


def _not_ours(req: str, declared: set[str]) -> bool:
    if req.startswith((".", "/")):  # the source folder (or a path in it)
        return False
    name = _norm(re.match(r"[A-Za-z0-9._-]+", req).group(0))
    return name != _norm(DISTRIBUTION) and name not in declared


def test_the_distribution_name_is_ours():
    assert PROJECT["name"] == DISTRIBUTION
    assert _norm(DISTRIBUTION) != "rigid"
    assert PROJECT["scripts"]["rigid"] == "rigid.cli:main"  # the command keeps its name
    assert installed_version() == rigid.__version__ or installed_version().startswith(rigid.__version__)


def test_the_hint_reader_sees_a_stranger():
    declared = _declared()
    hints = _hints("pip install 'rigid[xlsx]' or `pip install rigid` or pip install -q '.[test]' openpyxl; "
                   "then pip install rigid. Or pip install .")
    assert hints == ["rigid[xlsx]", "rigid", ".[test]", "openpyxl", "rigid", "."]
    assert [_not_ours(h, declared) for h in hints] == [True, True, False, False, True, False]


def test_every_pip_install_hint_installs_rigid_or_a_declared_dependency():
    declared = _declared()
    bad, seen = [], 0
    for f in _files():
        text = f.read_text(encoding="utf-8", errors="replace")
        for h in _hints(text):
            seen += 1
            if _not_ours(h, declared):
                bad.append(f"{f.relative_to(ROOT)}: pip install {h}")
    assert seen >= 10  # the reader finds the hints at all
    assert not bad, "install hints naming a distribution that is not rigid's nor a declared dependency:\n" + \
        "\n".join(bad)
