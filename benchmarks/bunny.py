"""Issue 2 acceptance run: the bundled bunny scaled to unit size.

Centred on the vertex mean, largest extent 1; T=200, 1,000 samples pushed 0.2
along the normals, sigma 0.0707, step bound 0.0866. Reports, over several seeds,
solve_seconds (warm JIT), the largest step relative to the bound, and MMD^2
against 20,000 fresh samples of the same pushed surface (same sigma).
"""

from __future__ import annotations

import statistics
import sys
import tempfile
from pathlib import Path

import numpy as np

from _common import ROOT, emit

SIGMA, STEP, STANDOFF, T, M = 0.0707, 0.0866, 0.2, 200, 1000


def unit_bunny(folder: str) -> str:
    import trimesh

    mesh = trimesh.load(str(ROOT / "sample_meshes" / "bunny.ply"), process=False)
    v = mesh.vertices - mesh.vertices.mean(axis=0)
    v = v / np.ptp(v, axis=0).max()
    path = str(Path(folder) / "bunny_unit.ply")
    trimesh.Trimesh(v, mesh.faces, process=False).export(path)
    return path


def main(seeds: int = 5) -> None:
    from emmd_cli.metrics import mmd2
    from emmd_cli.planner import PlanRequest, build_problem, solve

    with tempfile.TemporaryDirectory() as tmp:
        path = unit_bunny(tmp)
        runs = []
        fresh = fresh_w = None
        for seed in range(seeds):
            prob = build_problem(PlanRequest(input=path, horizon=T, samples=M, bandwidth=SIGMA, standoff=STANDOFF,
                                             max_step=STEP, seed=seed))
            if fresh is None:
                surf, normals, _ = prob.domain.draw(20000, np.random.default_rng(10_000))
                fresh, fresh_w = surf + STANDOFF * normals, np.full(20000, 1 / 20000)
                solve(prob)  # warm-up: JIT cache load is not solving
            res = solve(prob)
            m = res.metrics
            runs.append({"seed": seed, "solve_seconds": m["solve_seconds"], "mmd2_train": m["mmd2"],
                         "mmd2_fresh20k": mmd2(fresh, fresh_w, res.trajectory.states, SIGMA)[0],
                         "max_step_rel_excess": m["max_step"] / STEP - 1.0, "feasible": m["feasible"],
                         "iterations": m["iterations"], "evaluations": m["evaluations"], "coverage": m["coverage"]})
    med = lambda k: statistics.median(r[k] for r in runs)  # noqa: E731
    emit("bunny", {
        "settings": {"T": T, "M": M, "sigma": SIGMA, "max_step": STEP, "standoff": STANDOFF, "fresh_samples": 20000},
        "median_solve_seconds": med("solve_seconds"),
        "median_mmd2_fresh20k": med("mmd2_fresh20k"),
        "worst_mmd2_fresh20k": max(r["mmd2_fresh20k"] for r in runs),
        "worst_step_rel_excess": max(r["max_step_rel_excess"] for r in runs),
        "all_feasible": all(r["feasible"] for r in runs),
        "targets": {"solve_seconds": 0.5, "mmd2_fresh20k": 0.0045, "step_rel": 1e-3},
        "runs": runs,
    })


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 5)
