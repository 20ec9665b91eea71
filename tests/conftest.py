import os
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import settings

# CI runs the property tests derandomised (reproducible); locally they explore new examples
settings.register_profile("ci", derandomize=True, deadline=None)
if os.environ.get("CI"):
    settings.load_profile("ci")

# pytest-xdist: the README's test command runs the suite on every core (``-n auto``; pyproject's
# addopts add ``--dist loadgroup --no-loadscope-reorder``).  Each test joins a group, by default
# its file; a group runs on one worker, so module- and session-scoped fixtures (the fleet, the
# fault probes' clean log) are built once.  Files whose tests share no costly fixture are split:
# "test" (each test alone) or "function" (a test function with all its parameters).  The groups
# are handed out in collection order with the longest first, so that the workers finish together.
_SPLIT = {
    "tests/test_notebooks.py": "test",
    "tests/hardening/test_hard_large.py": "test",
    "tests/hardening/test_hard_fuzz.py": "function",  # its module fixtures (a worker pool) are cheap
}
_LONGEST_FIRST = (  # measured with --durations (under load, so only the order counts)
    "tests/history/test_fleet.py",
    "tests/history/test_soak.py",
    "tests/hardening/test_hard_large.py",
    "tests/faults/test_fault_injection.py",
    "tests/history/test_trend_assessment.py",
    "tests/cli/test_cli_joint.py",
    "tests/faults/test_named_faults.py",
    "tests/test_joint.py",
    "tests/history/test_robust.py",
    "tests/cli/test_cli_advice.py",
    "tests/hardening/test_hard_fuzz.py",
    "tests/independent/test_acceptance.py",
    "tests/test_calibrate.py",
    "tests/test_calibrate_analysis.py",
    "tests/identify/test_spring_sides.py",
    "tests/identify/test_output_error.py",
    "tests/test_notebooks.py",
)


@pytest.hookimpl(optionalhook=True)
def pytest_xdist_auto_num_workers(config: pytest.Config) -> int:
    """``-n auto``: one worker per CPU this process may use (logical CPUs count: the tests wait on
    subprocesses and files as much as they compute)."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)


# Under xdist the numba kernels (``cache=True``) are compiled once, by two processes the controller
# starts (simulator; estimate, identify and replay kernels), before the workers run tests: with an
# empty cache (a fresh clone) every worker and every subprocess that gets to a kernel first
# would compile it at the same time.  The workers start and collect meanwhile.
_WARM_UP = (
    "from rigid.model import LinearChirp, SensorNoise, get_preset, simulate\n"
    "simulate(get_preset('plant'), LinearChirp(f0_hz=1.0, f1_hz=7.0, duration_s=2.0, stroke_m=0.004),"
    " mode='heave', rate_hz=500.0, noise=SensorNoise(), seed=0, flows=True)",
    "from rigid.pipeline import analyze\nanalyze(['data_samples/plant_heave_2mm.csv.gz'])",
)
_warming: list[subprocess.Popen] = []


@pytest.hookimpl(tryfirst=True)
def pytest_sessionstart(session: pytest.Session) -> None:
    if session.config.pluginmanager.hasplugin("dsession"):  # the xdist controller
        _warming.extend(subprocess.Popen([sys.executable, "-c", code], cwd=session.config.rootpath,
                                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
                        for code in _WARM_UP)


@pytest.hookimpl(optionalhook=True)
def pytest_xdist_node_collection_finished(node: object, ids: list[str]) -> None:
    """Hold the first tests back until the kernels are compiled (a failure shows in the tests)."""
    while _warming:
        _warming.pop().wait()


def _file_of(item: pytest.Item) -> str:
    return item.path.relative_to(item.config.rootpath).as_posix()


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    if not getattr(config.option, "loadgroup", False):  # set in an xdist worker under --dist loadgroup
        return  # a serial run keeps the collection order; only an xdist worker's collection is grouped
    rank = {name: i for i, name in enumerate(_LONGEST_FIRST)}
    items.sort(key=lambda item: rank.get(_file_of(item), len(rank)))  # stable: a file's order is kept
    for item in items:
        name = _file_of(item)
        split = _SPLIT.get(name)
        group = item.nodeid if split == "test" else f"{name}::{item.originalname}" if split == "function" else name
        item.add_marker(pytest.mark.xdist_group(group))


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20190101)
