"""A read-only install without a writable home (a service account) runs: numba's on-disk cache
falls back to a temporary folder.

The package is copied into a fixed temporary folder (so numba's fallback cache is reused from one
test session to the next) and made unwritable: every ``__pycache__`` is replaced by a regular
*file* and ``HOME`` points below a regular file.  That stops writes even for root, who ignores
``chmod`` (the copy is ``chmod -R a-w`` too, which is what stops an ordinary user).
"""

from __future__ import annotations

import hashlib
import os
import shutil
import stat
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

import rigid

SRC = Path(rigid.__file__).parent


def _tree_digest() -> str:
    h = hashlib.sha256()
    for p in sorted(SRC.rglob("*.py")):
        h.update(str(p.relative_to(SRC)).encode())
        h.update(p.read_bytes())
    return h.hexdigest()[:12]


def _make_writable(root: Path) -> None:
    for dirpath, dirnames, filenames in os.walk(root):
        os.chmod(dirpath, 0o755)
        for f in filenames:
            os.chmod(os.path.join(dirpath, f), 0o644)


@pytest.fixture(scope="module")
def readonly_install() -> Path:
    parent = Path(tempfile.gettempdir()) / f"rigid-hostile-readonly-{os.getuid()}"
    base = parent / _tree_digest()
    for old in parent.glob("*"):  # this copy (rebuilt) and copies of older sources
        _make_writable(old)
        shutil.rmtree(old)
    shutil.copytree(SRC, base / "rigid", ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))  # keeps mtimes
    for d in [base / "rigid", *(p for p in (base / "rigid").rglob("*") if p.is_dir())]:
        (d / "__pycache__").write_text("not a folder: nothing can be cached here\n")
    for p in sorted(base.rglob("*"), reverse=True):
        os.chmod(p, stat.S_IMODE(p.stat().st_mode) & ~0o222)
    os.chmod(base, 0o555)
    yield base
    _make_writable(base)


def _env(install: Path, tmp_path: Path) -> dict:
    home_file = tmp_path / "home-is-a-file"
    home_file.write_text("")
    env = {k: v for k, v in os.environ.items() if not k.startswith(("NUMBA_CACHE", "XDG_", "MPLCONFIG"))}
    env.update(PYTHONPATH=str(install), HOME=str(home_file / "nonexistent"), PYTHONDONTWRITEBYTECODE="1")
    return env


def test_version_and_a_small_analysis_on_a_readonly_install(readonly_install, plant_log, tmp_path):
    env = _env(readonly_install, tmp_path)
    run = [sys.executable, "-m", "rigid.cli"]
    r = subprocess.run([*run, "--version"], capture_output=True, text=True, env=env, cwd=tmp_path, timeout=300)
    assert r.returncode == 0 and r.stdout.startswith("rigid "), r.stderr
    where = subprocess.run([sys.executable, "-c", "import rigid, os; print(rigid.__file__); "
                            "print(os.environ['NUMBA_CACHE_DIR'])"],
                           capture_output=True, text=True, env=env, cwd=tmp_path, timeout=300)
    assert where.returncode == 0, where.stderr
    module, cache = where.stdout.split()
    assert module.startswith(str(readonly_install)) and not cache.startswith(str(readonly_install))
    out = tmp_path / "r.json"
    r = subprocess.run([*run, "analyze", str(plant_log), "--json", str(out), "--html", str(tmp_path / "r.html")],
                       capture_output=True, text=True, env=env, cwd=tmp_path, timeout=900)
    assert r.returncode == 0, r.stderr
    assert out.exists() and (tmp_path / "r.html").exists()
    assert "Traceback" not in r.stderr and "Matplotlib" not in r.stderr and "mkdir" not in r.stderr, r.stderr


def test_an_explicit_numba_cache_dir_wins(readonly_install, tmp_path):
    env = _env(readonly_install, tmp_path)
    env["NUMBA_CACHE_DIR"] = str(tmp_path / "mine")
    r = subprocess.run([sys.executable, "-c", "import rigid, os; print(os.environ['NUMBA_CACHE_DIR'])"],
                       capture_output=True, text=True, env=env, timeout=300)
    assert r.stdout.strip() == str(tmp_path / "mine")
