"""Issue 2 acceptance run: a 2-D three-component Gaussian mixture given only as samples.

The planner sees 5,000 samples (CSV) and nothing of the density. Reports the
T=100 path's MMD^2 against 20,000 fresh mixture samples next to the median
MMD^2 of 100 i.i.d. mixture draws (50 draws of 100), and the share of time near
each component (a point belongs to the component of highest responsibility)
against the component weights.
"""

from __future__ import annotations

import statistics
import tempfile
from pathlib import Path

import numpy as np

from _common import emit

WEIGHTS = np.array([0.5, 0.3, 0.2])
MEANS = np.array([[0.3, 0.3], [0.75, 0.65], [0.25, 0.8]])
SIGMAS = np.array([0.08, 0.06, 0.05])
T = 100


def draw(n, rng):
    comp = rng.choice(3, size=n, p=WEIGHTS)
    return MEANS[comp] + SIGMAS[comp, None] * rng.normal(size=(n, 2))


def responsibility(X):
    d2 = ((X[:, None] - MEANS[None]) ** 2).sum(-1)
    logp = np.log(WEIGHTS) - np.log(SIGMAS**2) - d2 / (2 * SIGMAS**2)
    return np.argmax(logp, axis=1)


def main(seeds: int = 3) -> None:
    from emmd_cli.metrics import mmd2
    from emmd_cli.planner import PlanRequest, build_problem, solve

    rng = np.random.default_rng(0)
    fresh = draw(20000, rng)
    fw = np.full(20000, 1 / 20000)
    runs = []
    with tempfile.TemporaryDirectory() as tmp:
        for seed in range(seeds):
            path = Path(tmp) / f"mix{seed}.csv"
            np.savetxt(path, draw(5000, np.random.default_rng(100 + seed)), delimiter=",", header="x,y",
                       comments="")
            prob = build_problem(PlanRequest(input=str(path), horizon=T, seed=seed))
            res = solve(prob)
            sigma = prob.sigma
            iid = [mmd2(fresh, fw, draw(T, rng)[None], sigma)[0] for _ in range(50)]
            share = np.bincount(responsibility(res.trajectory.states[0]), minlength=3) / T
            runs.append({"seed": seed, "bandwidth": sigma, "mmd2_path": mmd2(fresh, fw, res.trajectory.states, sigma)[0],
                         "mmd2_iid_median": statistics.median(iid), "time_share": share.tolist(),
                         "share_error_max": float(np.max(np.abs(share - WEIGHTS))),
                         "solve_seconds": res.metrics["solve_seconds"], "feasible": res.metrics["feasible"]})
    for r in runs:
        r["ratio_path_to_iid"] = r["mmd2_path"] / r["mmd2_iid_median"]
    emit("mixture2d", {
        "weights": WEIGHTS.tolist(),
        "worst_ratio_path_to_iid": max(r["ratio_path_to_iid"] for r in runs),
        "worst_share_error": max(r["share_error_max"] for r in runs),
        "targets": {"ratio_path_to_iid": 0.5, "share_error": 0.07},
        "runs": runs,
    })


if __name__ == "__main__":
    main()
