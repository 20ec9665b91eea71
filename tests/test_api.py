"""The top-level API: the stage verbs under names that do not collide with their packages, every
package's exports (each written once, rigid._exports), what importing costs, and the one rule
for the channels the analysis smooths."""

import ast
import importlib
import os
import subprocess
import sys
import types
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from rigid.estimate import analysis_channels
from rigid.identify.identify import state_channels
from rigid.io import check_sweep
from rigid.pipeline import ESTIMATE_CHANNELS


def test_stage_verbs_at_the_top_level():
    import rigid.calibrate
    import rigid.diagnose
    import rigid.identify

    assert rigid.identify_log is rigid.identify.identify
    assert rigid.diagnose_log is rigid.diagnose.diagnose
    assert rigid.calibrate_model is rigid.calibrate.calibrate
    assert {"identify_log", "diagnose_log", "calibrate_model"} <= set(rigid.__all__)


PACKAGES = ["rigid", "rigid.io", "rigid.estimate", "rigid.identify", "rigid.diagnose", "rigid.report", "rigid.model",
            "rigid.history"]


@pytest.mark.parametrize("name", PACKAGES)
def test_every_export_is_there_and_none_is_a_module(name):
    mod = importlib.import_module(name)
    assert len(mod.__all__) == len(set(mod.__all__)) > 0
    for export in mod.__all__:
        value = getattr(mod, export)
        assert not isinstance(value, types.ModuleType), f"{name}.{export}"
        assert export in dir(mod)
    star: dict = {}
    exec(f"from {name} import *", star)  # the star import is what is tested
    assert set(mod.__all__) <= set(star)


def _run(code: str) -> str:
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(Path(__file__).resolve().parents[1]),
                                                       os.environ.get("PYTHONPATH", "")]))
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, env=env)
    assert r.returncode == 0, r.stderr[-2000:]
    return r.stdout.strip()


HEAVY = ("numpy", "scipy", "numba", "pandas", "pyarrow", "matplotlib", "sqlalchemy", "jsonschema")


@pytest.mark.parametrize("code, absent", [
    ("import rigid", HEAVY),
    ("import contextlib, io\nfrom rigid.cli import main\nwith contextlib.redirect_stdout(io.StringIO()):\n"
     "    main(['--version'])", HEAVY),
    ("import rigid\nrigid.get_preset('plant'); rigid.model.PRESETS; import rigid.model.paramfile",
     ("scipy", "numba", "pandas")),
    ("import rigid.report._format, rigid.report._names", ("pandas", "scipy")),
])
def test_importing_is_light(code, absent):
    loaded = _run(code + f"\nimport sys\nprint([m for m in {list(absent)!r} if m in sys.modules])")
    assert loaded == "[]"


def test_a_function_named_as_its_module_wins_even_after_the_module_is_imported():
    code = """
import rigid.model.modes, rigid.model.simulate, rigid.history.trend, rigid.identify.identify
from rigid.model.modes import ModeSet
from rigid.model import modes, simulate
from rigid.history import trend
from rigid.identify import identify
import rigid, rigid.model, rigid.identify
import types
assert all(isinstance(f, types.FunctionType) for f in (modes, simulate, trend, identify))
assert rigid.model.modes is modes is rigid.modes and rigid.model.simulate is simulate is rigid.simulate
assert rigid.identify.identify is identify is rigid.identify_log and rigid.history.trend is trend
assert modes(rigid.get_preset("plant")).mechanical[0].freq_hz > 0
assert isinstance(ModeSet, type) and sys.modules["rigid.model.modes"].ModeSet is ModeSet
print("ok")
"""
    assert _run("import sys" + code) == "ok"


def test_a_deferred_module_is_loaded_once_by_concurrent_threads():
    code = """
import sys, threading
import rigid.model
assert "rigid.model.simulate" in sys.modules and "numba" not in sys.modules  # in place, not run
barrier, out = threading.Barrier(8), []
def use():
    barrier.wait()
    from rigid.model.simulate import SimResult, simulate
    out.append((SimResult, simulate))
threads = [threading.Thread(target=use) for _ in range(8)]
for t in threads:
    t.start()
for t in threads:
    t.join()
assert len(out) == 8 and len(set(out)) == 1 and out[0][1] is rigid.model.simulate
print("ok")
"""
    assert _run(code) == "ok"


def test_no_class_swap_of_a_module():
    root = Path(__file__).resolve().parents[1] / "rigid"
    swaps = [f"{f.relative_to(root)}:{node.lineno}" for f in root.rglob("*.py")
             for node in ast.walk(ast.parse(f.read_text(encoding="utf-8")))
             if isinstance(node, ast.Assign) and any(isinstance(t, ast.Attribute) and t.attr == "__class__"
                                                     for t in node.targets)]
    assert not swaps, swaps


def _log(dof, flows):
    t = np.arange(300) / 500.0
    s = 1e-3 * np.sin(2 * np.pi * 3 * t)
    if dof == 2:
        cols = {"t": t, "z_ref": s, "z_left": s, "z_right": s,
                **{c: 5e6 + 1e5 * s for c in ("p_left_a", "p_left_b", "p_right_a", "p_right_b")}}
        if flows:
            cols |= {c: 1e-4 * s for c in ("q_left_a", "q_left_b", "q_right_a", "q_right_b")}
    else:
        cols = {"t": t, "z_ref": s, "z": s, "p_a": 5e6 + 1e5 * s, "p_b": 5e6 - 1e5 * s}
        if flows:
            cols |= {"q_a": 1e-4 * s, "q_b": -1e-4 * s}
    return check_sweep(pd.DataFrame(cols))


@pytest.mark.parametrize("dof, flows, expected", [
    (2, True, ["z_left", "z_right", "p_left_a", "p_left_b", "p_right_a", "p_right_b"]),
    (2, False, ["z_left", "z_right"]),
    (1, True, ["z", "p_a", "p_b"]),
    (1, False, ["z"]),
])
def test_one_rule_for_the_analysis_channels(dof, flows, expected):
    log = _log(dof, flows)
    assert analysis_channels(log) == expected
    assert ESTIMATE_CHANNELS(log) == expected  # what analyze smooths
    assert state_channels(log, flows=log.has_flows) == expected  # what identify smooths
    # without chamber volumes identify does not run the continuity fit: no pressure rates needed
    assert analysis_channels(log, flows=False) == expected[:2 if dof == 2 else 1]
