"""The drone on a turbine-like triangle soup over 10 seeds: does any seed stall? Here and at a reference commit.

    python benchmarks/stalls.py [--reference COMMIT] [--seeds 10]

Issue 20, item 10: on the authors' 203 m turbine one seed stopped after 15 iterations with ``no progress`` at a seen
share of 0.16 while the others reached 0.70. Each side runs ``emmd plan MESH --robot drone --horizon 100 --standoff 5
--max-step 8 --seed S --json`` on ``tests/hard_meshes.turbine_soup`` (about 113 m tall, no shared vertices) and on the
bundled ``wind_turbine``, and reports per seed the exit code, stop reason, NCG iterations, seen area share and
seconds; per mesh the worst and best seen share and their ratio (the issue asks for worst >= 0.9 x best).
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

from _common import ROOT, emit, launcher, reference_tree, remove_tree, short_commit

sys.path.insert(0, str(ROOT / "tests"))
import hard_meshes  # noqa: E402

FLAGS = ["--robot", "drone", "--horizon", "100", "--standoff", "5", "--max-step", "8"]
TIMEOUT_S = 600
TARGET_RATIO = 0.9


def run_seed(tree: Path, mesh: str, seed: int, folder: Path) -> dict:
    launch, env = launcher(tree)
    out = folder / f"plan_{seed}.csv"
    p = subprocess.run([*launch, "plan", mesh, *FLAGS, "--seed", str(seed), "--json", "-q", "-o", str(out)],
                       capture_output=True, text=True, env=env, cwd=str(tree), timeout=TIMEOUT_S)
    rec = {"seed": seed, "exit": p.returncode}
    try:
        m = json.loads(p.stdout)
    except json.JSONDecodeError:
        return {**rec, "error": p.stderr.strip()[-300:]}
    return {**rec, **{k: m.get(k) for k in ("stop_reason", "iterations", "evaluations", "seen_area_share", "mmd2",
                                            "solve_seconds", "feasible")}}


def side(tree: Path, meshes: dict, seeds: int, folder: Path) -> dict:
    out = {}
    for name, mesh in meshes.items():
        runs = []
        for s in range(seeds):
            runs.append(run_seed(tree, mesh, s, folder))
            print(f"{tree.name} {name} seed {s}: {runs[-1]}", file=sys.stderr)
        shares = [r["seen_area_share"] for r in runs if r.get("seen_area_share") is not None]
        seconds = [r["solve_seconds"] for r in runs if r.get("solve_seconds") is not None]
        worst, best = (min(shares), max(shares)) if shares else (None, None)
        out[name] = {"runs": runs, "worst_seen": worst, "best_seen": best,
                     "worst_over_best": worst / best if shares and best > 0 else None,
                     "median_seen": statistics.median(shares) if shares else None,
                     "median_seconds": statistics.median(seconds) if seconds else None,
                     "exit_0": sum(r["exit"] == 0 for r in runs)}
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reference", default=None, help="commit to compare with (default: none)")
    ap.add_argument("--seeds", type=int, default=10)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        soup = hard_meshes.write(*hard_meshes.turbine_soup(0), Path(tmp) / "turbine_soup.obj")
        meshes = {"turbine_soup": str(soup), "wind_turbine": "wind_turbine"}
        current = side(ROOT, meshes, args.seeds, Path(tmp))
        payload = {"seeds": args.seeds, "flags": FLAGS, "current": current, "target_worst_over_best": TARGET_RATIO}
        if args.reference:
            tree = reference_tree(args.reference, Path(tmp))
            try:
                payload["reference_run"] = side(tree, meshes, args.seeds, Path(tmp))
            finally:
                remove_tree(tree)
            payload["reference"] = short_commit(args.reference)
    emit("stalls", payload)
    ok = all(v["worst_over_best"] is not None and v["worst_over_best"] >= TARGET_RATIO for v in current.values())
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
