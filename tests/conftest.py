import os
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import settings

# Tests live in sub-folders mirroring the packages; their shared helpers (cli_run, hard_meshes) live here.
sys.path.insert(0, str(Path(__file__).resolve().parent))

# CI runs the same Hypothesis examples every time (no flaky red builds); locally they vary.
settings.register_profile("ci", derandomize=True)
if os.environ.get("CI"):
    settings.load_profile("ci")


@pytest.fixture
def rng():
    return np.random.default_rng(12345)
