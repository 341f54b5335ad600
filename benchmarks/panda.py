"""Issue 4 acceptance run: the Panda inspects two faces of the example box (examples/panda_box.yaml).

T=100, 2,000 samples, pose kernel, several seeds: solve_seconds (warm JIT), joint-limit
margin and largest velocity ratio (<= 1), exact camera clearance, and the seen share of
the two faces of interest against the other faces.
"""

from __future__ import annotations

import statistics
import sys

from _common import ROOT, emit

KEYS = ("solve_seconds", "feasible", "joint_limit_margin", "max_velocity_ratio", "min_clearance", "clearance_bound",
        "seen_share_of_interest", "seen_share_elsewhere", "seen_area_share", "mmd2", "iterations", "evaluations")


def main(seeds: int = 3) -> None:
    from emmd_cli.planner import PlanRequest, build_problem, solve

    spec = str(ROOT / "examples" / "panda_box.yaml")
    solve(build_problem(PlanRequest(spec=spec, robot="panda", horizon=10, samples=300)))  # warm-up
    runs = []
    for seed in range(seeds):
        m = solve(build_problem(PlanRequest(spec=spec, robot="panda", horizon=100, samples=2000, seed=seed))).metrics
        runs.append({k: m[k] for k in KEYS} | {"seed": seed})
    emit("panda", {
        "settings": {"T": 100, "samples": 2000, "spec": "examples/panda_box.yaml", "kernel": "pose", "dt": 0.1},
        "median_solve_seconds": statistics.median(r["solve_seconds"] for r in runs),
        "all_feasible": all(r["feasible"] for r in runs),
        "worst_joint_limit_margin": min(r["joint_limit_margin"] for r in runs),
        "worst_velocity_ratio": max(r["max_velocity_ratio"] for r in runs),
        "worst_min_clearance": min(r["min_clearance"] for r in runs),
        "median_seen_share_of_interest": statistics.median(r["seen_share_of_interest"] for r in runs),
        "median_seen_share_elsewhere": statistics.median(r["seen_share_elsewhere"] for r in runs),
        "targets": {"solve_seconds": 10.0},
        "runs": runs,
    })


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 3)
