"""The first-run notice: one line when numba compiles, nothing when nothing compiles."""

import contextlib
import importlib
import io
import os
import subprocess
import sys
from pathlib import Path

import pytest
from numba import njit

from rigid._jit_notice import MESSAGE, announce_compilation


def test_one_line_at_the_first_compile_only():
    @njit(cache=False)
    def f(x):
        return x + 1

    @njit(cache=False)
    def g(x):
        return x * 2

    buf = io.StringIO()
    with announce_compilation(buf):
        assert f(1) == 2
        assert g(2) == 4  # a second compile in the same block says nothing more
    assert buf.getvalue() == MESSAGE + "\n"


def test_silent_when_everything_is_compiled_already():
    @njit(cache=False)
    def h(x):
        return x - 1

    assert h(1) == 0  # compiled before the block
    buf = io.StringIO()
    with announce_compilation(buf):
        assert h(3) == 2
    assert buf.getvalue() == ""


def test_listener_removed_after_the_block():
    @njit(cache=False)
    def k(x):
        return -x

    buf = io.StringIO()
    with announce_compilation(buf):
        pass
    assert k(1) == -1
    assert buf.getvalue() == ""


def _compiling_command(args):
    @njit(cache=False)
    def fresh(x):
        return x + 3

    assert fresh(1) == 4
    return 0


@pytest.mark.parametrize(("argv", "module", "name"), [
    (["analyze", "x.csv"], "rigid.cli", "cmd_analyze"), (["analyse", "x.csv"], "rigid.cli", "cmd_analyze"),
    (["demo"], "rigid.cli", "cmd_demo"), (["calibrate", "x.csv", "-o", "m.toml"], "rigid.cli", "cmd_calibrate"),
    (["simulate", "--preset", "plant", "-o", "x.csv"], "rigid.cli", "cmd_simulate"),
    (["batch", "logs", "--db", "h.db"], "rigid.history.cli", "cmd_batch")])
def test_every_compute_command_says_when_it_compiles(argv, module, name, monkeypatch, capsys):
    monkeypatch.setattr(importlib.import_module(module), name, _compiling_command)
    from rigid.cli import main

    assert main(argv) == 0
    assert capsys.readouterr().err == MESSAGE + "\n"


def test_a_command_that_does_not_compute_imports_no_numba_for_the_notice():
    from rigid._jit_notice import COMPUTE_COMMANDS, notice_for

    assert {"presets", "modes", "export", "trend", "fleet", "whatif"}.isdisjoint(COMPUTE_COMMANDS)
    buf = io.StringIO()
    with contextlib.redirect_stderr(buf), notice_for("presets"):
        _compiling_command(None)
    assert buf.getvalue() == ""


def test_a_cold_cache_simulate_says_so_once_and_a_warm_one_not(tmp_path):
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"),
               PYTHONPATH=os.pathsep.join([str(Path(__file__).resolve().parents[1]), os.environ.get("PYTHONPATH", "")]))
    cmd = [sys.executable, "-m", "rigid.cli", "simulate", "--preset", "paper-1dof", "--duration", "0.2",
           "-o", str(tmp_path / "s.csv")]
    cold = subprocess.run(cmd, capture_output=True, text=True, timeout=600, env=env)
    assert cold.returncode == 0, cold.stderr
    assert cold.stderr.count(MESSAGE) == 1
    warm = subprocess.run(cmd, capture_output=True, text=True, timeout=600, env=env)
    assert warm.returncode == 0 and MESSAGE not in warm.stderr
