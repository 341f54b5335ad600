"""Issue 11 acceptance runs: a million samples, and a ten-thousand-step bunny, through the CLI.

1. Samples of a bumpy sphere-like surface (radius about 1) as NPY, as a new user would bring
   them: 1,000,000 samples, and a random 20,000-sample subset of them. ``emmd plan --horizon
   1000 --bandwidth 0.1 --max-step 0.05`` on each (default compression on the million). Both
   plans are scored here, independently of the planner (plain NumPy), by MMD^2 against 20,000
   fresh samples of the same surface at bandwidth 0.1. Target: solve <= 60 s, wall <= 90 s, and
   MMD^2(million plan) <= 1.1 x MMD^2(subset plan).
2. ``emmd plan bunny --horizon 10000``: it finishes, feasible.

Seconds are the CLI's own ``solve_seconds`` and ``wall_seconds`` (--json), measured with the JIT
cache warm (one small plan first).
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from _common import ROOT, emit

SIGMA, STEP, T = 0.1, 0.05, 1000
MILLION, SUBSET, FRESH = 1_000_000, 20_000, 20_000
EMMD = str(Path(sys.executable).parent / "emmd")


def bumpy_sphere(n: int, seed: int) -> np.ndarray:
    """n points on r(theta, phi) = 1 + 0.15 sin(4 theta) cos(3 phi) + 0.05 sin(9 theta + phi), directions uniform."""
    rng = np.random.default_rng(seed)
    v = rng.normal(size=(n, 3))
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    theta, phi = np.arccos(v[:, 2]), np.arctan2(v[:, 1], v[:, 0])
    r = 1.0 + 0.15 * np.sin(4 * theta) * np.cos(3 * phi) + 0.05 * np.sin(9 * theta + phi)
    return v * r[:, None]


def numpy_mmd2(X: np.ndarray, W: np.ndarray, sigma: float, chunk: int = 2000) -> float:
    """MMD^2 between the points X and uniform samples W, chunked plain NumPy (shares no planner code)."""
    def ksum(A, B):
        total = 0.0
        for i in range(0, len(A), chunk):
            a = A[i:i + chunk]
            r2 = np.sum(a * a, 1)[:, None] + np.sum(B * B, 1)[None] - 2.0 * a @ B.T
            total += float(np.exp(-np.maximum(r2, 0.0) / (2 * sigma**2)).sum())
        return total
    return ksum(X, X) / len(X) ** 2 - 2 * ksum(X, W) / (len(X) * len(W)) + ksum(W, W) / len(W) ** 2


def plan(args: list[str], out: str) -> dict:
    res = subprocess.run([EMMD, "plan", *args, "-o", out, "--json", "-q"], capture_output=True, text=True)
    if res.returncode != 0:
        raise SystemExit(f"emmd plan {' '.join(args)} failed ({res.returncode}): {res.stderr}")
    return json.loads(res.stdout)


def path_points(npz: str) -> np.ndarray:
    states = np.load(npz)["trajectory"]
    return states.reshape(-1, states.shape[-1])[:, :3]


def summary(m: dict) -> dict:
    keys = ("solve_seconds", "wall_seconds", "iterations", "evaluations", "stop_reason", "feasible", "mmd2",
            "compression", "restarts", "samples", "bandwidth")
    return {k: m.get(k) for k in keys}


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        million = bumpy_sphere(MILLION, 1)
        subset = million[np.random.default_rng(3).choice(MILLION, SUBSET, replace=False)]
        fresh = bumpy_sphere(FRESH, 2)
        np.save(f"{tmp}/million.npy", million)
        np.save(f"{tmp}/subset.npy", subset)
        common = ["--horizon", str(T), "--bandwidth", str(SIGMA), "--max-step", str(STEP)]
        plan(["bunny", "--horizon", "20"], f"{tmp}/warm.npz")  # JIT cache warm
        runs = {}
        for name in ("subset", "million"):
            m = plan([f"{tmp}/{name}.npy", *common], f"{tmp}/{name}.npz")
            runs[name] = {**summary(m), "mmd2_fresh20k": numpy_mmd2(path_points(f"{tmp}/{name}.npz"), fresh, SIGMA)}
        long = plan(["bunny", "--horizon", "10000"], f"{tmp}/bunny10k.npz")
    ratio = runs["million"]["mmd2_fresh20k"] / runs["subset"]["mmd2_fresh20k"]
    mil = runs["million"]
    emit("million", {
        "surface": "bumpy sphere r = 1 + 0.15 sin(4 theta) cos(3 phi) + 0.05 sin(9 theta + phi)",
        "options": {"horizon": T, "bandwidth": SIGMA, "max_step": STEP},
        "runs": runs,
        "mmd2_ratio_million_to_subset": ratio,
        "bunny_T10000": summary(long),
        "targets": {"solve_seconds": 60, "wall_seconds": 90, "mmd2_ratio": 1.1},
        "met": {"solve": mil["solve_seconds"] <= 60, "wall": mil["wall_seconds"]["total"] <= 90,
                "mmd2_ratio": ratio <= 1.1, "bunny_T10000_feasible": bool(long["feasible"])},
    })


if __name__ == "__main__":
    main()
