import os

import numpy as np
import pytest
from hypothesis import settings

# CI runs the same Hypothesis examples every time (no flaky red builds); locally they vary.
settings.register_profile("ci", derandomize=True)
if os.environ.get("CI"):
    settings.load_profile("ci")


@pytest.fixture
def rng():
    return np.random.default_rng(12345)
