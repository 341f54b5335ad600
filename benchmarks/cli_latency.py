"""Command-line latency: ``emmd --help`` and a warm-cache ``emmd plan sample_meshes/bunny.ply --horizon 100 -o p.csv``,
here and at a reference commit, in one run.

    python benchmarks/cli_latency.py [--reference COMMIT] [--repeats N]

The reference (default e234d0e, the commit before issue 19) is checked out as a temporary git worktree and
run by this same Python with the worktree first on ``PYTHONPATH`` (its kernels, meshes and examples linked
into its package as the installed layout has them), so both sides use the same interpreter and packages.
Each side gets untimed warm-up runs first (Numba's cache, the mesh cache), then the whole commands are
timed interleaved, ``--repeats`` times each; medians and the ratio are reported. Both run with
``PYTHONDONTWRITEBYTECODE`` unset, so their bytecode is cached as in any installed package.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _common import ROOT, emit, launcher, reference_tree, remove_tree

def wall(cmd: list[str], env: dict, cwd: Path) -> float:
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=cwd, env=env)
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reference", default="e234d0e")
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        ref = reference_tree(args.reference, tmp)
        try:
            sides = {"current": ROOT, "reference": ref}
            cmds = {}
            for name, tree in sides.items():
                launch, env = launcher(tree)
                cmds[name] = {"plan": launch + ["plan", "sample_meshes/bunny.ply", "--horizon", "100",
                                                "-o", str(tmp / f"{name}.csv"), "-q"],
                              "help": launch + ["--help"], "env": env, "cwd": tree}
            for c in cmds.values():  # warm-up: JIT caches, the mesh cache, bytecode
                for _ in range(2):
                    wall(c["plan"], c["env"], c["cwd"])
                wall(c["help"], c["env"], c["cwd"])
            times = {name: {"plan": [], "help": []} for name in cmds}
            for _ in range(args.repeats):
                for name, c in cmds.items():
                    for what in ("plan", "help"):
                        times[name][what].append(wall(c[what], c["env"], c["cwd"]))
        finally:
            remove_tree(ref)
    med = {name: {what: statistics.median(v) for what, v in t.items()} for name, t in times.items()}
    emit("cli_latency", {
        "command": "emmd plan sample_meshes/bunny.ply --horizon 100 -o p.csv (warm caches); emmd --help",
        "reference_commit": args.reference, "repeats": args.repeats,
        "plan_seconds_median": med["current"]["plan"], "reference_plan_seconds_median": med["reference"]["plan"],
        "plan_ratio": med["current"]["plan"] / med["reference"]["plan"],
        "help_seconds_median": med["current"]["help"], "reference_help_seconds_median": med["reference"]["help"],
        "targets": {"plan_ratio": 0.5, "help_seconds": 0.2}, "seconds": times})


if __name__ == "__main__":
    main()
