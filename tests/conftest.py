import os

import numpy as np
import pytest
from hypothesis import settings

# CI runs the property tests derandomised (reproducible); locally they explore new examples
settings.register_profile("ci", derandomize=True, deadline=None)
if os.environ.get("CI"):
    settings.load_profile("ci")


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20190101)
