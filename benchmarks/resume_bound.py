"""How much a resume can recover: the cost of fixing a first half, with the trajectory constraints relaxed.

    python benchmarks/resume_bound.py [--seeds 3]

Issue 23 asks that a T=100 plan resumed (``--flown``) for 100 more steps reach at most 1.15 x the MMD^2 of one
T=200 plan. This script asks what any planner could reach when the first 100 steps are fixed, in a relaxation:
the states are free points of R^3, with no step bound and no continuity, and each set is optimized here by
SciPy's L-BFGS-B against 15,000 bunny samples of seed 998 (plain NumPy, not emmd's code), with the 200-point
automatic bandwidth, from emmd's own plans as starting points. Per seed:

- ``free_single``: 200 free points (from the T=200 plan);
- ``free_resumed``: the T=100 plan's 100 states fixed, 100 free points (from the resumed plan's);
- ``free_nested``: 100 free points at the 100-point bandwidth (from the T=100 plan), then 100 more as above:
  a first half that is itself optimal for 100 points, as a T=100 plan means to be.

Every set, and emmd's three trajectories, is scored by ``emmd evaluate`` against the dense reference of
``benchmarks/online.py`` (50,000 samples of seed 999, the T=200 plan's bandwidth). Reported: the ratios resumed /
single for the trajectories and for the free points. When the free points, which no dynamics hold back, lose
about as much as the trajectories by fixing their first half, the loss belongs to the nesting and not to the
resume.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
from pathlib import Path

import numpy as np
from scipy.optimize import minimize

from _common import emit, short_commit
from online import emmd, joined


def rbf(A: np.ndarray, B: np.ndarray, sigma: float) -> tuple[np.ndarray, np.ndarray]:
    """Gaussian kernel matrix (n, m) and the differences A_i - B_j (n, m, 3)."""
    D = A[:, None] - B[None]
    return np.exp(-0.5 * np.sum(D * D, axis=2) / sigma ** 2), D


def free_points(fixed: np.ndarray, start: np.ndarray, Y: np.ndarray, sigma: float) -> np.ndarray:
    """The points X (n, 3), from ``start``, minimizing the MMD^2 of [fixed; X] against the samples Y (equal
    weights) with bandwidth ``sigma`` (a length), by L-BFGS-B; ``fixed`` (k, 3) stays where it is."""
    T, M, k = len(fixed) + len(start), len(Y), len(fixed)

    def cost(v: np.ndarray) -> tuple[float, np.ndarray]:
        X = v.reshape(-1, 3)
        Kxx, Dxx = rbf(X, np.vstack([fixed, X]), sigma)
        Kxy, Dxy = rbf(X, Y, sigma)
        value = (2 * Kxx[:, :k].sum() + Kxx[:, k:].sum()) / T ** 2 - 2 * Kxy.sum() / (T * M)
        grad = (-2 / T ** 2 * np.einsum("ij,ijd->id", Kxx, Dxx) + 2 / (T * M) * np.einsum("ij,ijd->id", Kxy, Dxy))
        return value, grad.ravel() / sigma ** 2

    return minimize(cost, start.ravel(), jac=True, method="L-BFGS-B", options={"maxiter": 300}).x.reshape(-1, 3)


def states(csv: Path) -> np.ndarray:
    return np.loadtxt(csv, delimiter=",", skiprows=1)[:, -3:]


def write(points: np.ndarray, path: Path) -> Path:
    np.savetxt(path, np.column_stack([np.arange(len(points)), points]), delimiter=",", header="t,x,y,z", comments="")
    return path


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=3)
    args = ap.parse_args()
    runs = []
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        dense, target = d / "dense.csv", d / "target.csv"
        emmd("sample", "bunny", "--samples", 50000, "--seed", 999, "-o", dense)
        emmd("sample", "bunny", "--samples", 15000, "--seed", 998, "-o", target)
        Y = np.loadtxt(target, delimiter=",", skiprows=1)[:, :3]
        for seed in range(args.seeds):
            f, r, s = (d / f"{name}{seed}.csv" for name in ("first", "resumed", "single"))
            m_first = emmd("plan", "bunny", "-T", 100, "--seed", seed, "--json", "-q", "-o", f)
            emmd("plan", "bunny", "-T", 100, "--seed", seed, "--flown", f, "-q", "-o", r)
            bw = emmd("plan", "bunny", "-T", 200, "--seed", seed, "--json", "-q", "-o", s)["bandwidth"]
            F, R, S = states(f), states(r), states(s)
            first_free = free_points(np.zeros((0, 3)), F, Y, m_first["bandwidth"])
            sets = {"resumed": joined(f, r, d / f"fr{seed}.csv"), "single": s,
                    "free_single": write(free_points(np.zeros((0, 3)), S, Y, bw), d / f"fs{seed}.csv"),
                    "free_resumed": write(np.vstack([F, free_points(F, R, Y, bw)]), d / f"fr_free{seed}.csv"),
                    "free_nested": write(np.vstack([first_free, free_points(first_free, R, Y, bw)]),
                                         d / f"fn{seed}.csv")}
            score = {name: emmd("evaluate", path, "--samples", dense, "--bandwidth", bw, "--json")["mmd2"]
                     for name, path in sets.items()}
            runs.append({"seed": seed, "bandwidth": bw, "mmd2": score,
                         "trajectories_resumed_over_single": score["resumed"] / score["single"],
                         "free_resumed_over_free_single": score["free_resumed"] / score["free_single"],
                         "free_nested_over_free_single": score["free_nested"] / score["free_single"],
                         "free_resumed_over_trajectory_single": score["free_resumed"] / score["single"]})
    summary = {key: statistics.median(r[key] for r in runs) for key in runs[0] if "_over_" in key}
    emit("resume_bound", {"commit": short_commit(), "settings": vars(args), "summary": summary, "runs": runs})


if __name__ == "__main__":
    main()
