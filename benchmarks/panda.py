"""Issue 4 / issue 20 item 9: the Panda inspects two faces of the example box (examples/panda_box.yaml).

    python benchmarks/panda.py [--seeds 3] [--reference COMMIT]

T=100, 2,000 samples, pose kernel, several seeds: solve_seconds (warm JIT), joint-limit
margin and largest velocity ratio (<= 1), exact camera clearance, and the seen share of
the two faces of interest against the other faces. Each seed runs in its own process (JIT warm-up
first, not timed); with ``--reference`` the same seed runs at that commit (a git worktree) right
before, so both sides of each pair see the same machine load, and the report adds the median ratio
of solve seconds (current / reference) over the seeds.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
from pathlib import Path

from _common import ROOT, emit, json_from, reference_tree, remove_tree, short_commit

KEYS = ("solve_seconds", "feasible", "joint_limit_margin", "max_velocity_ratio", "min_clearance", "clearance_bound",
        "seen_share_of_interest", "seen_share_elsewhere", "seen_area_share", "mmd2", "iterations", "evaluations")
SPEC = "examples/panda_box.yaml"
TARGET_SECONDS, TARGET_SHARE = 1.5, 0.99


def one(tree: str, seed: int) -> None:
    """Warm up, then plan one seed with the code in ``tree``; print its metrics as JSON."""
    sys.path.insert(0, tree)
    from emmd_cli.planner import PlanRequest, build_problem, solve

    spec = str(Path(tree) / SPEC)
    solve(build_problem(PlanRequest(spec=spec, robot="panda", horizon=10, samples=300)))  # warm-up
    m = solve(build_problem(PlanRequest(spec=spec, robot="panda", horizon=100, samples=2000, seed=seed))).metrics
    print(json.dumps({k: m[k] for k in KEYS} | {"seed": seed}))


def run(tree: Path, seed: int) -> dict:
    return json_from([sys.executable, __file__, "--one", str(tree), str(seed)])


def summary(runs: list[dict]) -> dict:
    return {"median_solve_seconds": statistics.median(r["solve_seconds"] for r in runs),
            "all_feasible": all(r["feasible"] for r in runs),
            "worst_joint_limit_margin": min(r["joint_limit_margin"] for r in runs),
            "worst_velocity_ratio": max(r["max_velocity_ratio"] for r in runs),
            "worst_min_clearance": min(r["min_clearance"] for r in runs),
            "median_seen_share_of_interest": statistics.median(r["seen_share_of_interest"] for r in runs),
            "worst_seen_share_of_interest": min(r["seen_share_of_interest"] for r in runs),
            "median_seen_share_elsewhere": statistics.median(r["seen_share_elsewhere"] for r in runs),
            "runs": runs}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--reference", default=None, help="commit to compare with, seed by seed (default: none)")
    ap.add_argument("--one", nargs=2, metavar=("TREE", "SEED"), help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.one:
        one(args.one[0], int(args.one[1]))
        return 0
    current, reference = [], []
    with tempfile.TemporaryDirectory() as tmp:
        tree = reference_tree(args.reference, Path(tmp)) if args.reference else None
        try:
            for seed in range(args.seeds):
                if tree is not None:
                    reference.append(run(tree, seed))
                current.append(run(ROOT, seed))
                print(f"seed {seed}: {current[-1]}" + (f" reference {reference[-1]}" if reference else ""),
                      file=sys.stderr)
        finally:
            if tree is not None:
                remove_tree(tree)
    payload = {"settings": {"T": 100, "samples": 2000, "spec": SPEC, "kernel": "pose", "dt": 0.1},
               **summary(current),
               "targets": {"median_solve_seconds": TARGET_SECONDS, "median_seen_share_of_interest": TARGET_SHARE}}
    if reference:
        payload |= {"reference": short_commit(args.reference), "reference_run": summary(reference),
                    "median_seconds_ratio": statistics.median(c["solve_seconds"] / r["solve_seconds"]
                                                              for c, r in zip(current, reference))}
    emit("panda", payload)
    return 0


if __name__ == "__main__":
    sys.exit(main())
