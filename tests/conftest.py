import os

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
_LONGEST_FIRST = (
    "tests/hardening/test_hard_large.py",
    "tests/history/test_fleet.py",
    "tests/hardening/test_hard_fuzz.py",
)


@pytest.hookimpl(optionalhook=True)
def pytest_xdist_auto_num_workers(config: pytest.Config) -> int:
    """``-n auto``: one worker per CPU this process may use (logical CPUs count: the tests wait on
    subprocesses and files as much as they compute)."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)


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
