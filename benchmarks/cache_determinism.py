"""Does a plan depend on whether the Numba kernels were compiled in this process or loaded from the cache?
In one run:

    python benchmarks/cache_determinism.py

Three processes share a fresh ``NUMBA_CACHE_DIR``: the first finds the cache empty, the second and third
find it filled. Each plans ``emmd plan bunny --robot drone -T 30 -M 800`` (which warms its kernels up:
:mod:`emmd_cli.kernels.warmup` compiles a cold family in a child process and loads it from the cache) and
then evaluates ``pose.cross_rows_grad`` on fixed inputs. Reported: the largest differences of the plan's poses
and of the kernel's rows between the first process and the second, and between the second and the third.
Before the child-process warm-up (8b53e0b) the first process compiled in-process, and its plan differed.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from _common import ROOT, emit, short_commit

CHILD = r"""
import json, sys
import numpy as np
from emmd_cli.kernels import pose
from emmd_cli.kernels.common import sample_blocks
from emmd_cli.planner import PlanRequest, plan
poses = plan(PlanRequest(input="bunny", robot="drone", horizon=30, samples=800)).trajectory.states[0]
rng = np.random.default_rng(0)
W = rng.normal(size=(800, 3)); V = rng.normal(size=(800, 3)); V /= np.linalg.norm(V, axis=1, keepdims=True)
X = rng.normal(size=(30, 3)); Z = rng.normal(size=(30, 3)); Z /= np.linalg.norm(Z, axis=1, keepdims=True)
p = rng.random(800); p /= p.sum()
order, blo, bhi, bstart = sample_blocks(W, 16)
rows = pose.cross_rows_grad(X, Z, np.ascontiguousarray(W[order].T), np.ascontiguousarray(V[order].T),
                            np.ascontiguousarray(p[order]), blo, bhi, bstart, 0.5, 0.5)[0]
json.dump({"rows": rows.tolist(), "poses": poses.tolist()}, sys.stdout)
"""


def run(cache: Path) -> dict:
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache), "PYTHONPATH": str(ROOT)}
    p = subprocess.run([sys.executable, "-c", CHILD], capture_output=True, text=True, env=env, check=True)
    return {k: np.asarray(v) for k, v in json.loads(p.stdout).items()}


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        first, second, third = (run(Path(tmp)) for _ in range(3))
    diff = {f"{key}_{name}": float(np.max(np.abs(a[key] - b[key])))
            for name, (a, b) in (("first_vs_second", (first, second)), ("second_vs_third", (second, third)))
            for key in ("rows", "poses")}
    emit("cache_determinism", {"commit": short_commit(), "max_abs_difference": diff})


if __name__ == "__main__":
    main()
