"""The drone on the truss bridge over 12 seeds, here and at a reference commit, every plan checked independently.

    python benchmarks/truss_seeds.py [--reference COMMIT] [--seeds 12]

Each side runs ``emmd plan truss_bridge --robot drone --seed S --json`` for S = 0..seeds-1 (the reference in a
temporary git worktree, ``_common.reference_tree``) and checks each CSV with ``independent_check.check_drone``
(exact distances from every waypoint and whole segment to the triangles, steps, turns; no planner code) against
the bounds the plan reports. Reported per side: exit codes, planner and independent verdicts, the seen utility
share of every seed and its median. Issue 20 asks for 12 of 12 exiting 0 without lowering that median by more
than 0.02.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from _common import ROOT, emit, launcher, reference_tree, remove_tree, short_commit

sys.path.insert(0, str(ROOT / "benchmarks"))
import independent_check as ic  # noqa: E402

MESH = ROOT / "sample_meshes" / "truss_bridge.stl"
TIMEOUT_S = 600


def geometry():
    import trimesh

    m = trimesh.load(str(MESH), process=False, force="mesh")
    return np.asarray(m.vertices, float), np.asarray(m.faces, np.int64)


def run_seed(tree: Path, seed: int, folder: Path, geom) -> dict:
    launch, env = launcher(tree)
    csv = folder / f"truss_{seed}.csv"
    p = subprocess.run([*launch, "plan", "truss_bridge", "--robot", "drone", "--seed", str(seed), "-o", str(csv),
                        "--json", "-q"], capture_output=True, text=True, env=env, cwd=str(tree), timeout=TIMEOUT_S)
    rec = {"seed": seed, "exit": p.returncode}
    try:
        m = json.loads(p.stdout)
    except json.JSONDecodeError:
        return {**rec, "error": p.stderr.strip()[-300:]}
    rec.update(planner_feasible=m["feasible"], seen_utility_share=m["seen_utility_share"],
               max_violation=m["max_violation"], restoration_rounds=m.get("restoration_rounds"))
    names, states = ic.read_plan_csv(csv)
    X = states[:, [names.index(k) for k in ("x", "y", "z", "qw", "qx", "qy", "qz")]]
    chk = ic.check_drone(X, *geom, m["max_step_bound"], m["max_turn_bound"], m["clearance_bound"], tol=1e-3)
    rec.update(independent_feasible=chk["feasible"], independent_violations=len(chk["violations"]))
    return rec


def side(tree: Path, seeds: int, geom) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        runs = []
        for s in range(seeds):
            runs.append(run_seed(tree, s, Path(tmp), geom))
            print(f"{tree.name} seed {s}: {runs[-1]}", file=sys.stderr)
    shares = [r["seen_utility_share"] for r in runs if "seen_utility_share" in r]
    return {"runs": runs, "exit_0": sum(r["exit"] == 0 for r in runs),
            "independent_feasible": sum(bool(r.get("independent_feasible")) for r in runs),
            "median_seen_utility_share": statistics.median(shares) if shares else None}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reference", default="HEAD", help="commit to compare with (default HEAD: the last commit)")
    ap.add_argument("--seeds", type=int, default=12)
    args = ap.parse_args()
    geom = geometry()
    current = side(ROOT, args.seeds, geom)
    with tempfile.TemporaryDirectory() as tmp:
        tree = reference_tree(args.reference, Path(tmp))
        try:
            reference = side(tree, args.seeds, geom)
        finally:
            remove_tree(tree)
    ref_commit = short_commit(args.reference)
    drop = (None if None in (current["median_seen_utility_share"], reference["median_seen_utility_share"]) else
            reference["median_seen_utility_share"] - current["median_seen_utility_share"])
    emit("truss_seeds", {"seeds": args.seeds, "reference": ref_commit, "current": current, "reference_run": reference,
                         "median_drop": drop, "targets": {"exit_0": args.seeds, "median_drop_at_most": 0.02}})
    return 0 if current["exit_0"] == args.seeds and drop is not None and drop <= 0.02 else 1


if __name__ == "__main__":
    sys.exit(main())
