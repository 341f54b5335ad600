"""Plans bit for bit: the cases of ``make bench`` planned through the command line here and at a reference
commit, in one run, and each trajectory's SHA-256 compared.

    python benchmarks/identical.py [--reference COMMIT]      (default e234d0e, the commit before issue 19)

The reference is a temporary git worktree run by this same Python (``_common.launcher``). Each case runs
twice on each side and the second run is hashed: a drone's plan depends on whether the pose kernels were
compiled in the process or loaded from Numba's cache (the wind turbine at e234d0e: one trajectory when
compiled, another when loaded; found here, not yet explained), so both sides are compared with their
kernels loaded from the cache. Exit 1 when a trajectory differs.
"""

from __future__ import annotations

import argparse
import hashlib
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from _common import emit, launcher, reference_tree, remove_tree, ROOT, short_commit

CASES = {
    "bunny": ["bunny", "--horizon", "200", "--samples", "1000"],
    "mixture": ["--spec", "examples/mixture_box.yaml"],
    "two_agents": ["--spec", "examples/two_agents.yaml"],
    "drone_wind_turbine": ["wind_turbine", "--robot", "drone", "--horizon", "100"],
    "drone_portal_frame": ["portal_frame", "--robot", "drone", "--horizon", "100"],
    "drone_truss_bridge": ["truss_bridge", "--robot", "drone", "--horizon", "100"],
    "drone_submarine": ["submarine", "--robot", "drone", "--horizon", "100"],
    "panda_box": ["--spec", "examples/panda_box.yaml", "--robot", "panda", "--horizon", "100"],
}


def plan_hash(tree: Path, args: list[str], path: Path) -> dict:
    launch, env = launcher(tree)
    cmd = [*launch, "plan", *args, "--seed", "0", "-o", str(path), "--quiet"]
    for _ in range(2):  # the first run fills Numba's and the mesh cache
        rc = subprocess.run(cmd, cwd=tree, env=env).returncode
    if rc not in (0, 3):
        return {"exit": rc}
    with np.load(path) as z:
        traj = np.ascontiguousarray(z["trajectory"])
    return {"exit": rc, "shape": list(traj.shape), "sha256": hashlib.sha256(traj.tobytes()).hexdigest()}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reference", default="e234d0e")
    args = ap.parse_args()
    commit = short_commit()
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        ref = reference_tree(args.reference, tmp)
        try:
            hashes = {}
            for name, case in CASES.items():
                hashes[name] = {side: plan_hash(tree, case, tmp / f"{side}-{name}.npz")
                                for side, tree in (("current", ROOT), ("reference", ref))}
                same = hashes[name]["current"] == hashes[name]["reference"]
                print(f"{name}: {'identical' if same else 'DIFFERENT'}", file=sys.stderr)
        finally:
            remove_tree(ref)
    same = {name: h["current"] == h["reference"] for name, h in hashes.items()}
    emit("identical", {"commit": commit, "reference_commit": args.reference, "identical": same,
                       "all_identical": all(same.values()), "cases": hashes})
    return 0 if all(same.values()) else 1


if __name__ == "__main__":
    sys.exit(main())
