"""Plans bit for bit: the cases of ``make bench`` planned through the command line, each trajectory's
SHA-256 recorded, and compared with a reference taken at another commit.

    python benchmarks/identical.py --save benchmarks/results/identical_REF.json   # at the reference commit
    python benchmarks/identical.py --compare benchmarks/results/identical_REF.json

Only the command line is used (``emmd plan ... -o case.npz``), so the script runs
unchanged on any commit. Exit 1 when a trajectory differs from the reference.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from _common import ROOT, emit

EMMD = Path(sys.executable).parent / "emmd"  # the console script beside this Python (the venv's)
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


def plan_hashes(folder: Path) -> dict:
    out = {}
    for name, args in CASES.items():
        path = folder / f"{name}.npz"
        cmd = [str(EMMD), "plan", *args, "--seed", "0", "-o", str(path), "--quiet"]
        rc = subprocess.run(cmd, cwd=ROOT).returncode
        if rc not in (0, 3):
            out[name] = {"exit": rc}
            continue
        with np.load(path) as z:
            traj = np.ascontiguousarray(z["trajectory"])
        out[name] = {"exit": rc, "shape": list(traj.shape), "sha256": hashlib.sha256(traj.tobytes()).hexdigest()}
        print(f"{name}: exit {rc}, {out[name].get('sha256', '')[:16]}", file=sys.stderr)
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--save", type=Path, help="write the hashes here (the reference)")
    ap.add_argument("--compare", type=Path, help="compare with a reference written by --save")
    args = ap.parse_args()
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True,
                            text=True).stdout.strip()
    with tempfile.TemporaryDirectory() as tmp:
        hashes = plan_hashes(Path(tmp))
    if args.save:
        args.save.write_text(json.dumps({"commit": commit, "cases": hashes}, indent=2, sort_keys=True) + "\n")
    if not args.compare:
        return 0
    ref = json.loads(args.compare.read_text())
    same = {name: hashes[name] == ref["cases"].get(name) for name in hashes}
    emit("identical", {"commit": commit, "reference_commit": ref["commit"], "identical": same,
                       "all_identical": all(same.values()), "cases": hashes})
    return 0 if all(same.values()) else 1


if __name__ == "__main__":
    sys.exit(main())
