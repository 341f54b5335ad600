import os
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import settings

# Tests live in sub-folders mirroring the packages; their shared helpers (cli_run, hard_meshes) live here.
sys.path.insert(0, str(Path(__file__).resolve().parent))

# pytest-xdist runs one worker per core, and each would start one Numba thread per core: the workers' parallel
# kernels then wait on each other's threads (a parallel call on a few rows, as a time-binned objective makes
# ten per evaluation, takes a scheduler tick instead of microseconds: 28 s for a 3 s test beside one other
# process). One Numba thread per worker, in its CLI subprocesses too; no result depends on it (every kernel
# row is computed alone, its sums in a fixed order).
if os.environ.get("PYTEST_XDIST_WORKER"):
    os.environ.setdefault("NUMBA_NUM_THREADS", "1")

# CI runs the same Hypothesis examples every time (no flaky red builds); locally they vary.
settings.register_profile("ci", derandomize=True)
if os.environ.get("CI"):
    settings.load_profile("ci")


@pytest.fixture
def rng():
    return np.random.default_rng(12345)
